"""Steering laws and allocators side by side on the same slew (issue 14 §3, paper Fig 12).

:func:`compare_slews` runs one :func:`~overact_pin.spacecraft.slew.simulate_slew` per law,
same spacecraft, slew, controller and settings, and returns a :class:`SlewComparison`: a table
(slew time, final pointing error, worst and RMS torque error, peak gimbal rate, fraction of
samples at the rate limit, min det AAᵀ, momentum drift) and a Fig-12-style figure
(:func:`~overact_pin.spacecraft.plotting.plot_slews`).

Laws are given as steering laws, allocator objects, or names (:func:`steering_law`):
``"pinv"`` and ``"sr_dither"`` are this sub-package's scalar laws (:mod:`.steering`); any other
name is an allocator of the package's registry (``"ekf"``, ...) built by
:func:`overact_pin.allocators.make_allocator` on ``Robot.cmg_pyramid(beta, h0)`` (q = δ, y = h)
and driven through :class:`~.steering.AllocatorSteering`; ``"allocator:<name>"`` forces the
registry's version of a name (e.g. ``"allocator:pinv"``).

Example
-------
>>> from overact_pin.spacecraft import build_spacecraft, Slew
>>> sc = build_spacecraft()
>>> cmp = compare_slews(sc, ["pinv", "sr_dither"], Slew([0, 0, 1], 0.2), duration=1.0)
>>> [row["steering"] for row in cmp.rows()]
['pinv', 'sr_dither']
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ..exceptions import InvalidInput
from .model import Spacecraft
from .slew import Slew, SlewResult, simulate_slew
from .steering import AllocatorSteering, PseudoInverse, SRDitherSteering, law_name

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Columns of :meth:`SlewComparison.rows` and their units.
COLUMNS: tuple[tuple[str, str], ...] = (
    ("steering", ""), ("completed", ""), ("slew_time", "s"), ("final_error_deg", "deg"),
    ("max_torque_error", "N m"), ("rms_torque_error", "N m"), ("max_gimbal_rate", "rad/s"),
    ("saturation_fraction", ""), ("min_det_aat", "h0^6"), ("momentum_drift", "N m s"),
)


def steering_law(name: str, spacecraft: Spacecraft) -> Any:
    """Return the steering law called ``name`` for ``spacecraft`` (module docstring).

    Raises
    ------
    UnknownName
        Not ``"pinv"``, ``"sr_dither"`` nor an allocator of the registry (from
        :func:`~overact_pin.allocators.make_allocator`).
    """
    if name == "pinv":
        return PseudoInverse(spacecraft.beta, spacecraft.h0)
    if name == "sr_dither":
        return SRDitherSteering(spacecraft.beta, spacecraft.h0)
    from ..allocators import make_allocator
    from ..robot import Robot

    registry_name = name.split(":", 1)[1] if name.startswith("allocator:") else name
    robot = Robot.cmg_pyramid(spacecraft.beta, spacecraft.h0)
    steer = AllocatorSteering(make_allocator(registry_name, robot))
    steer.name = name   # "allocator:pinv" stays distinct from "pinv" in tables
    return steer


@dataclasses.dataclass(frozen=True)
class SlewComparison:
    """The same slew under several steering laws.

    Attributes
    ----------
    results
        One :class:`~overact_pin.spacecraft.slew.SlewResult` per law, in the order given.
    """

    results: tuple[SlewResult, ...]

    def result(self, steering: str) -> SlewResult:
        """Return the run of the law named ``steering`` (InvalidInput if none)."""
        for res in self.results:
            if res.steering == steering:
                return res
        names = [r.steering for r in self.results]
        raise InvalidInput(f"no run named {steering!r}, expected one of {names}",
                           name="steering", value=steering)

    def rows(self) -> list[dict[str, Any]]:
        """One dict per law with the :data:`COLUMNS` (NaN slew time if not complete)."""
        out = []
        for r in self.results:
            out.append({
                "steering": r.steering, "completed": r.completed, "slew_time": r.slew_time,
                "final_error_deg": r.final_error_deg, "max_torque_error": r.max_torque_error,
                "rms_torque_error": float(np.sqrt(np.mean(r.torque_error**2)))
                if r.torque_error.size else 0.0,
                "max_gimbal_rate": r.max_gimbal_rate,
                "saturation_fraction": r.saturation_fraction, "min_det_aat": r.min_det_aat,
                "momentum_drift": r.momentum_drift,
            })
        return out

    def table(self) -> str:
        """Return the rows as a Markdown table (units in the header)."""
        head = [f"{c} [{u}]" if u else c for c, u in COLUMNS]
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for row in self.rows():
            cells = []
            for c, _ in COLUMNS:
                v = row[c]
                if isinstance(v, str):
                    cells.append(v)
                elif isinstance(v, bool):
                    cells.append("yes" if v else "no")
                elif c == "slew_time" and not math.isfinite(v):
                    cells.append("—")
                else:
                    cells.append(f"{v:.3g}")
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines)

    def plot(self, fig: Figure | None = None) -> Figure:
        """Fig-12-style figure of every run (:func:`~.plotting.plot_slews`)."""
        from .plotting import plot_slews

        return plot_slews(*self.results, fig=fig)


def compare_slews(spacecraft: Spacecraft, laws: Sequence[Any], slew: Slew, *,
                  duration: float = 30.0, **options: Any) -> SlewComparison:
    """Simulate ``slew`` once per law (names, laws or allocators) with the same settings.

    Parameters
    ----------
    spacecraft
        :func:`~overact_pin.spacecraft.model.build_spacecraft`'s model.
    laws
        Names (:func:`steering_law`), steering laws or allocator-like objects.
    slew
        The manoeuvre.
    duration
        Simulated time [s].
    **options
        Passed to :func:`~overact_pin.spacecraft.slew.simulate_slew` (``controller``, ``ts``,
        ``rate_limit``, ``integrator``...).

    Returns
    -------
    SlewComparison

    Raises
    ------
    InvalidInput
        No law, or two laws with the same name.
    """
    if not laws:
        raise InvalidInput("compare_slews() needs at least one steering law", name="laws",
                           value=laws)
    built = [steering_law(x, spacecraft) if isinstance(x, str) else x for x in laws]
    names = [law_name(x if not callable(getattr(x, "step", None)) else AllocatorSteering(x))
             if not isinstance(x, AllocatorSteering) else x.name for x in built]
    if len(set(names)) != len(names):
        raise InvalidInput(f"steering laws {names} repeat a name, expected distinct laws",
                           name="laws", value=names)
    return SlewComparison(tuple(simulate_slew(spacecraft, law, slew, duration=duration,
                                              **options) for law in built))


__all__ = ["COLUMNS", "SlewComparison", "compare_slews", "steering_law"]
