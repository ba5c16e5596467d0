"""What an allocator lets the genetic tuner change: its tunable parameters and their bounds.

Each parameter class declares its tunable fields with :meth:`AllocatorParams.tunable`
(``DLSParams().tunable(robot)``), a tuple of :class:`TunableParameter`: the field's name, its
untuned default, its bounds and whether it is searched on a log or a linear scale. The tuner
(:class:`overact_pin.tuning.ParameterSpace`) turns them into genes: ``log10(value)`` on a log
scale, the value itself on a linear one.

=========================  =======================================  ========================
allocator                  tunable parameters (scale)               fixed
=========================  =======================================  ========================
``"ekf"``                  Qd, Rd diagonals (log, ±2 decades)       κ constants, P0 = Q
``"dls"``                  λ (log); Nakamura variant also w0 (log)  variant
``"gradient_projection"``  null-space gain k (linear, [0, 10])      rcond
``"qp"``                   damping ρ (log, ±2 decades)              rate limits (the robot's)
``"sr_dither"``            λ0, μ (log), ε0, ω (linear)              phases
=========================  =======================================  ========================

Example
-------
>>> p = TunableParameter("damping", default=0.01, lower=1e-4, upper=1.0, unit="m")
>>> p.gene_bounds, p.to_gene(0.01), p.from_gene(-2.0)
((-4.0, 0.0), -2.0, 0.01)
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

from .._validation import positive
from ..exceptions import InvalidInput, UnknownName

Scale = Literal["log", "linear"]
SCALES: tuple[str, ...] = ("log", "linear")

#: Half-width [decades] of the log bounds around a default when a declaration does not say
#: otherwise (the EKF's default search space, Stage 3 issue).
DEFAULT_DECADES = 2.0


@dataclasses.dataclass(frozen=True)
class TunableParameter:
    """One tunable field of an allocator's parameters, with its search bounds.

    Parameters
    ----------
    name
        The field of the parameter dataclass (``"damping"``), or for the EKF a gene name
        (``"Qd_v1[0]"``).
    default
        The untuned value (the field's default) [``unit``].
    lower, upper
        Bounds of the search [``unit``], ``lower < upper`` (> 0 on a log scale).
    scale
        ``"log"`` (genes are log10 of the value) or ``"linear"`` (genes are the value).
    unit
        Unit of the value, for tables (``"m"``, ``"rad/s"``, ``""``).
    doc
        One line saying what the parameter does.

    Raises
    ------
    InvalidInput
        Bounds not finite, ``lower >= upper``, a log bound ≤ 0, or a default outside them.
    """

    name: str
    default: float
    lower: float
    upper: float
    scale: Scale = "log"
    unit: str = ""
    doc: str = ""

    def __post_init__(self) -> None:
        if self.scale not in SCALES:
            raise UnknownName(f"unknown scale {self.scale!r} of parameter {self.name!r}; valid: "
                              "'log', 'linear'", name=self.scale, valid=list(SCALES))
        for field in ("default", "lower", "upper"):
            value = getattr(self, field)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(
                    value):
                raise InvalidInput(f"{field} of parameter {self.name!r} = {value!r}, expected a "
                                   "finite number", name=field, value=value)
            object.__setattr__(self, field, float(value))
        if not self.lower < self.upper:
            raise InvalidInput(f"bounds of parameter {self.name!r}: lower = {self.lower!r} >= "
                               f"upper = {self.upper!r}, expected lower < upper",
                               name=self.name, value=(self.lower, self.upper))
        if self.scale == "log":
            positive(self.lower, f"lower bound of {self.name!r} (log scale)")
        if not self.lower <= self.default <= self.upper:
            raise InvalidInput(f"default of parameter {self.name!r} = {self.default!r} is outside "
                               f"its bounds [{self.lower!r}, {self.upper!r}]",
                               name=self.name, value=self.default)

    @classmethod
    def decades(cls, name: str, default: float, *, decades: float = DEFAULT_DECADES,
                unit: str = "", doc: str = "") -> TunableParameter:
        """Return a log-scale parameter searched ±``decades`` around its (positive) ``default``.

        The bounds are computed on the gene scale (``log10(default) ± decades``), so the
        genes are exactly those of the EKF's :class:`~overact_pin.tuning.SearchSpace`.

        Example
        -------
        >>> TunableParameter.decades("damping", 1e-4).gene_bounds
        (-6.0, -2.0)
        """
        centre = math.log10(positive(default, name))
        half = positive(decades, "decades")
        return cls(name, default, 10.0 ** (centre - half), 10.0 ** (centre + half), "log",
                   unit, doc)

    @property
    def gene_bounds(self) -> tuple[float, float]:
        """``(lower, upper)`` on the gene scale (log10 of the bounds on a log scale)."""
        return self.to_gene(self.lower), self.to_gene(self.upper)

    def to_gene(self, value: float) -> float:
        """Return the gene of ``value`` (log10 on a log scale)."""
        return math.log10(value) if self.scale == "log" else float(value)

    def from_gene(self, gene: float) -> float:
        """Return the value of ``gene`` (10**gene on a log scale)."""
        return 10.0 ** float(gene) if self.scale == "log" else float(gene)


__all__ = ["DEFAULT_DECADES", "SCALES", "Scale", "TunableParameter"]
