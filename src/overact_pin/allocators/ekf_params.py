"""The EKF allocator's parameters (spec §2): covariance diagonals and the κ term, validated.

:class:`EKFParams` holds the diagonals of Q, R and P0 (``None`` = the spec §2 default for the
robot, resolved by :meth:`EKFParams.resolve`) and the singularity-escape term
κ = (1 + g det(J Jᵀ)/d_ref)^(−e) (paper eq 9); :meth:`EKFParams.tunable` names the genetic
tuner's genes.

Units and scale of the defaults. The state is v = (v1 = Δq [rad], v2 = Δq∘Δq [rad²],
v3 = Δy [output unit]); the measurements are m1 = the second-order model's residual
Δy − J Δq − … [output unit], m2 = the constraint v2 − v1∘v1 [rad²] and m3 = the κ
pseudo-measurement on v1 [rad]. So Qd = [v1 [rad²], v2 [rad⁴], v3 [output²]] and
Rd = [m1 [output²], m2 [rad⁴], m3 [rad²]]. The paper's untuned numbers (spec §2) are in metres
for its planar arm: the output blocks' defaults (Q's v3, R's m1) are those numbers times s_i²,
s = :attr:`~overact_pin.robot.Robot.output_scale` (the output row's own scale against the
system the numbers were calibrated on: 1 exactly on the planar arm and on the CMG pyramid; a
length ratio on any other arm, :mod:`overact_pin.robot.characteristic`); the blocks in radians
keep the paper's numbers. Their ratio (Q_v3 + R_m1) / Q_v1, a squared Jacobian gain, is the
damping of the filter's step: absolute numbers damped a 0.45 m arm as much as its smallest
singular value (issue 17).

Example
-------
>>> EKFParams.default(3, 2).qd[:3]
(0.0001, 0.0001, 0.0001)
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .._validation import as_array, positive
from ..exceptions import InvalidInput
from ..robot import Robot
from .params import AllocatorParams
from .tunable import TunableParameter

__all__ = ["DEFAULT_KAPPA_EXPONENT", "DEFAULT_KAPPA_GAIN", "DEFAULT_QD_BLOCKS",
           "DEFAULT_RD_BLOCKS", "EKFParams", "default_qd", "default_rd"]

# Untuned default covariances, one value per block (spec §2 [resolved]), for the planar arm:
# the output blocks (v3, m1) are multiplied by the robot's output_scale² per row (resolve).
DEFAULT_QD_BLOCKS = (1e-4, 1e-6, 1e-6)  # process: v1 = Δq [rad²], v2 = Δq∘Δq [rad⁴], v3 = Δy [m²]
DEFAULT_RD_BLOCKS = (1e-8, 1e-8, 2.5e-3)  # measurement: m1 [m²] (m), m2 [rad⁴] (n), m3 [rad²] (n)
# Singularity-escape term κ = (1 + gain·det(J Jᵀ))^(−exponent) (paper eq 9).
DEFAULT_KAPPA_GAIN = 1000.0  # [m⁻⁴ for the planar arm: det(J Jᵀ) has units m^(2m)]
DEFAULT_KAPPA_EXPONENT = 5.0


def _as_diagonal(x: Any, name: str) -> tuple[float, ...] | None:
    """Return a covariance diagonal as a tuple of floats > 0 (``None``: per-robot default)."""
    if x is None:
        return None
    arr = as_array(x, name, (None,))  # 1-D, numeric, finite
    if arr.size == 0:
        raise InvalidInput(f"{name} is empty, expected a covariance diagonal", name=name,
                           value=x)
    bad = np.flatnonzero(arr <= 0)
    if bad.size:
        i = int(bad[0])
        raise InvalidInput(
            f"{name}[{i}] = {float(arr[i])!r}, expected every entry > 0 (a covariance "
            f"diagonal); got {arr.tolist()}", name=name, value=arr)
    return tuple(float(v) for v in arr)


def _blocks(values: Sequence[float], sizes: Sequence[int]) -> tuple[float, ...]:
    """Repeat ``values[i]`` ``sizes[i]`` times (one scalar per block)."""
    return tuple(float(v) for v, k in zip(values, sizes, strict=True) for _ in range(k))


def _output_factors(robot: Robot) -> tuple[float, ...]:
    """Return s² per output row (m,), s = ``robot.output_scale``: the output blocks' factor."""
    return tuple(s * s for s in robot.output_scale)


def default_qd(robot: Robot) -> tuple[float, ...]:
    """Return the untuned Q diagonal (2n+m,) for ``robot``: spec §2's, v3 times s².

    s = ``robot.output_scale`` (m,).
    """
    q1, q2, q3 = DEFAULT_QD_BLOCKS
    n = robot.n
    return (*_blocks((q1, q2), (n, n)), *(q3 * f for f in _output_factors(robot)))


def default_rd(robot: Robot) -> tuple[float, ...]:
    """Return the untuned R diagonal (m+2n,) for ``robot``: spec §2's, m1 times s².

    s = ``robot.output_scale`` (m,).
    """
    r1, r2, r3 = DEFAULT_RD_BLOCKS
    n = robot.n
    return (*(r1 * f for f in _output_factors(robot)), *_blocks((r2, r3), (n, n)))


@dataclasses.dataclass(frozen=True)
class EKFParams(AllocatorParams):
    """Parameters of the EKF allocator (spec §2). Frozen and validated.

    The diagonals depend on the robot's sizes; ``None`` means "the spec §2 default for the
    robot the allocator is built for", resolved by :meth:`resolve` (the allocator's ``params``
    are always resolved). Explicit diagonals are checked against the robot's sizes then.

    Parameters
    ----------
    qd
        Diagonal of the process covariance Q (2n+m,), ordered [v1 (n) [rad²], v2 (n) [rad⁴],
        v3 (m) [output unit²]]; every entry > 0. Default (spec §2): [1e-4, 1e-6, 1e-6 s_i²]
        per block, with s = ``robot.output_scale`` (1 on the planar arm; see the module
        docstring).
    rd
        Diagonal of the measurement covariance R (m+2n,), ordered [m1 (m) [output unit²],
        m2 (n) [rad⁴], m3 (n) [rad²]]; every entry > 0. Default (spec §2):
        [1e-8 s_i², 1e-8, 2.5e-3] per block.
    p0
        Diagonal of the initial covariance P0 (2n+m,); ``None`` (default, spec §2): P0 = Q,
        i.e. ``qd`` — kept ``None`` by :meth:`resolve` so that a variant with another ``qd``
        keeps P0 = Q (see :attr:`p0_diagonal`).
    kappa_gain
        g in κ = (1 + g det(J Jᵀ)/d_ref)^(−e), ≥ 0 (paper eq 9: 1000), with d_ref the robot's
        :attr:`~overact_pin.robot.Robot.kappa_reference` (1 on the planar arm: scale-free
        elsewhere; :mod:`overact_pin.robot.characteristic`). Note that g = 0 makes
        κ ≡ 1 (always pushing); use ``kappa=False`` to remove the term.
    kappa_exponent
        e in κ, > 0 (paper eq 9: 5).
    kappa
        ``False`` replaces κ by 0: the same filter without the singularity-escape term (the
        comparison of spec §2).

    Examples
    --------
    >>> p = EKFParams.tied(1e-4, 1e-6, 1e-6, 1e-8, 1e-8, 2.5e-3, n=3, m=2)
    >>> len(p.qd), len(p.rd)
    (8, 8)
    >>> p == EKFParams.default(3, 2)
    True
    >>> EKFParams().resolve(__import__("overact_pin").Robot.planar_3r()) == p
    True
    """

    qd: tuple[float, ...] | None = None
    rd: tuple[float, ...] | None = None
    p0: tuple[float, ...] | None = None
    kappa_gain: float = DEFAULT_KAPPA_GAIN
    kappa_exponent: float = DEFAULT_KAPPA_EXPONENT
    kappa: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "qd", _as_diagonal(self.qd, "qd"))
        object.__setattr__(self, "rd", _as_diagonal(self.rd, "rd"))
        object.__setattr__(self, "p0", _as_diagonal(self.p0, "p0"))
        object.__setattr__(self, "kappa_gain",
                           positive(self.kappa_gain, "kappa_gain", strict=False))
        object.__setattr__(self, "kappa_exponent",
                           positive(self.kappa_exponent, "kappa_exponent"))
        if not isinstance(self.kappa, (bool, np.bool_)):
            raise InvalidInput(f"kappa = {self.kappa!r}, expected True or False",
                               name="kappa", value=self.kappa)
        object.__setattr__(self, "kappa", bool(self.kappa))

    @classmethod
    def tied(cls, q1: float, q2: float, q3: float, r1: float, r2: float, r3: float, *,
             n: int, m: int, **others: Any) -> EKFParams:
        """One scalar per block (the "tied" parametrisation of spec §2, 6 scalars).

        ``q1, q2, q3`` are the Q entries of v1 (n), v2 (n), v3 (m); ``r1, r2, r3`` the R entries
        of m1 (m), m2 (n), m3 (n). ``others`` are the remaining fields (``kappa=False`` ...).
        """
        blocks = {"q1": q1, "q2": q2, "q3": q3, "r1": r1, "r2": r2, "r3": r3}
        vals = {k: positive(v, k) for k, v in blocks.items()}
        qd = _blocks((vals["q1"], vals["q2"], vals["q3"]), (n, n, m))
        rd = _blocks((vals["r1"], vals["r2"], vals["r3"]), (m, n, n))
        return cls(qd=qd, rd=rd, **others)

    @classmethod
    def default(cls, n: int, m: int, **others: Any) -> EKFParams:
        """Return spec §2's untuned numbers as explicit diagonals (n joints, m outputs).

        Those of the planar arm (output scale 1): for a robot, :meth:`resolve` scales the
        output blocks by its ``output_scale`` squared.
        """
        return cls.tied(*DEFAULT_QD_BLOCKS, *DEFAULT_RD_BLOCKS, n=n, m=m, **others)

    def resolve(self, robot: Robot) -> EKFParams:
        """Return explicit ``qd`` and ``rd`` for ``robot`` (defaults filled in).

        A default diagonal is spec §2's numbers with its output block (Q's v3, R's m1) times
        ``robot.output_scale`` squared row by row (see the module docstring); a given diagonal
        is kept as it is. Sizes are checked, also of ``p0``, which stays ``None`` ("P0 = Q") if
        it was.

        Raises
        ------
        InvalidInput
            A diagonal's length does not match the robot's n and m.
        """
        n, m = robot.n, robot.m
        qd = self.qd or default_qd(robot)
        rd = self.rd or default_rd(robot)
        p0 = self.p0 or qd
        for name, val, what in (("qd", qd, "[v1 (n), v2 (n), v3 (m)]"),
                                ("rd", rd, "[m1 (m), m2 (n), m3 (n)]"),
                                ("p0", p0, "[v1 (n), v2 (n), v3 (m)]")):
            if len(val) != 2 * n + m:
                raise InvalidInput(
                    f"{name} has {len(val)} entries, expected 2n+m = {2 * n + m} ordered {what} "
                    f"for robot {robot.name!r} (n = {n}, m = {m})",
                    name=name, value=len(val))
        return dataclasses.replace(self, qd=qd, rd=rd)

    def tunable(self, robot: Robot, *, form: str = "full") -> tuple[TunableParameter, ...]:
        """Return the EKF tuning's genes: each Qd, Rd entry (block if ``form="tied"``), log.

        ±2 decades around this instance's resolved diagonals (spec §2 defaults), named like
        the genes of :class:`overact_pin.tuning.SearchSpace` (``"Qd_v1[0]"`` or ``"Qd_v1"``),
        whose bounds these are; the tuner keeps using that space for the EKF.
        """
        Tunable = TunableParameter
        r = self.resolve(robot)
        n, m = robot.n, robot.m
        values = (*r.qd, *r.rd)  # type: ignore[misc]
        names = ("Qd_v1", "Qd_v2", "Qd_v3", "Rd_m1", "Rd_m2", "Rd_m3")
        sizes = (n, n, m, m, n, n)
        starts = np.cumsum((0, *sizes[:-1]))
        if form == "tied":
            return tuple(Tunable.decades(b, values[int(s)], doc=f"block {b} of the diagonal")
                         for b, s in zip(names, starts, strict=True))
        if form != "full":
            raise InvalidInput(f"form = {form!r}, expected 'full' or 'tied'", name="form",
                               value=form)
        return tuple(Tunable.decades(f"{b}[{i}]", values[int(s) + i], doc=f"entry of {b}")
                     for b, s, size in zip(names, starts, sizes, strict=True)
                     for i in range(size))

    def covariance_scale(self) -> float:
        """``max(Qd ∪ P0)`` [state units²]: the scale of the monitor's growth bound (spec §2)."""
        diag = [np.max(v) for v in (self.qd, self.p0) if v is not None]
        return float(max(diag)) if diag else math.nan

    @property
    def p0_diagonal(self) -> tuple[float, ...] | None:
        """The diagonal of P0 in use: ``p0``, or ``qd`` when ``p0`` is ``None`` (spec §2)."""
        return self.qd if self.p0 is None else self.p0
