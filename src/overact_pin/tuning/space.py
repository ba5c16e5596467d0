"""The genes of the EKF tuning: log10 bounds of the Qd and Rd diagonals (paper §3, spec §4).

The search space is "full" (one gene per diagonal entry, 2(2n + m) genes: 16 for the planar
arm, named ``"Qd_v1[0]"`` …) or "tied" (one gene per block, 6 genes: ``"Qd_v1"``, ``"Qd_v2"``,
``"Qd_v3"``, ``"Rd_m1"``, ``"Rd_m2"``, ``"Rd_m3"``), with log10 bounds; the default is ±2
decades around the untuned default of spec §2.
"""

from __future__ import annotations

import dataclasses
import difflib
from collections.abc import Mapping, Sequence
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, positive, positive_int
from ..allocators.ekf import EKFParams
from ..allocators.ekf_params import default_qd, default_rd
from ..exceptions import InvalidInput, UnknownName
from ..robot import Robot

Form = Literal["full", "tied"]

#: Blocks of the EKF diagonals, in the order of ``EKFParams.qd`` then ``EKFParams.rd`` (spec §2).
BLOCKS: tuple[str, ...] = ("Qd_v1", "Qd_v2", "Qd_v3", "Rd_m1", "Rd_m2", "Rd_m3")

#: The allocator the genes parametrise: the EKF, whose Qd and Rd diagonals they are (spec §2).
TUNED_ALLOCATOR = "ekf"

#: Half-width [decades] of the default search space around the untuned default (Stage 3 issue).
DEFAULT_DECADES = 2.0

#: Range of usable log10 bounds: 10**x stays a normal, positive, finite double with room for the
#: EKF's products of covariances (10**±300; the limits of float64 are about 10**±308).
LOG10_LIMITS = (-300.0, 300.0)


def _block_sizes(n: int, m: int) -> tuple[int, ...]:
    """Return the sizes of :data:`BLOCKS`: qd = [v1 (n), v2 (n), v3 (m)], rd = [m1, m2, m3]."""
    return (n, n, m, m, n, n)


def gene_names(n: int, m: int, form: Form = "full") -> tuple[str, ...]:
    """Names of the genes of the full (2(2n + m)) or tied (6) search space.

    Example
    -------
    >>> gene_names(3, 2, "tied")
    ('Qd_v1', 'Qd_v2', 'Qd_v3', 'Rd_m1', 'Rd_m2', 'Rd_m3')
    >>> gene_names(3, 2)[:4], len(gene_names(3, 2))
    (('Qd_v1[0]', 'Qd_v1[1]', 'Qd_v1[2]', 'Qd_v2[0]'), 16)
    """
    if form == "tied":
        return BLOCKS
    if form == "full":
        return tuple(f"{b}[{i}]" for b, size in zip(BLOCKS, _block_sizes(n, m), strict=True)
                     for i in range(size))
    raise UnknownName(f"unknown search-space form {form!r}; valid: 'full', 'tied'",
                      name=form, valid=["full", "tied"])


# ---------------------------------------------------------------------- search space
@dataclasses.dataclass(frozen=True)
class SearchSpace:
    """The genes of the EKF tuning: log10 bounds of the Qd and Rd diagonal entries (spec §4).

    Use :meth:`default` rather than the constructor.

    Parameters
    ----------
    n, m
        The robot's numbers of joints and outputs.
    lower, upper
        log10 bounds per gene (G,), ``lower < upper``.
    form
        ``"full"`` (G = 2(2n + m)) or ``"tied"`` (G = 6).
    base
        The other EKF parameters (κ constants, P0); the genes replace its ``qd`` and ``rd``
        (``p0 = None`` keeps P0 = Q, spec §2).

    Example
    -------
    >>> from overact_pin import Robot
    >>> space = SearchSpace.default(Robot.planar_3r(), form="tied")
    >>> space.names[0], space.lower[0], space.upper[0]
    ('Qd_v1', -6.0, -2.0)
    >>> round(space.to_params(space.center).rd[-1], 12)  # the untuned default of spec §2
    0.0025
    """

    n: int
    m: int
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    form: Form = "full"  # spec §2: the 2(2n + m) diagonal entries
    base: EKFParams = dataclasses.field(default_factory=EKFParams)

    def __post_init__(self) -> None:
        object.__setattr__(self, "n", positive_int(self.n, "n"))
        object.__setattr__(self, "m", positive_int(self.m, "m"))
        names = gene_names(self.n, self.m, self.form)
        G = len(names)
        lo = as_array(self.lower, "lower", (G,))
        hi = as_array(self.upper, "upper", (G,))
        for name, a, b in zip(names, lo.tolist(), hi.tolist(), strict=True):
            for side, x in (("lower", a), ("upper", b)):
                if not LOG10_LIMITS[0] <= x <= LOG10_LIMITS[1]:
                    raise InvalidInput(
                        f"bounds of gene {name!r}: {side} = {x!r} (log10) gives the covariance "
                        f"entry 10**{x!r} = {10.0 ** min(x, 308.0):.3g}, which double precision "
                        f"cannot use; expected log10 bounds in [{LOG10_LIMITS[0]:g}, "
                        f"{LOG10_LIMITS[1]:g}]", name=name, value=(float(a), float(b)))
            if not a < b:
                raise InvalidInput(
                    f"bounds of gene {name!r}: lower = {a!r} >= upper = {b!r} (log10), expected "
                    "lower < upper", name=name, value=(float(a), float(b)),
                )
        if not isinstance(self.base, EKFParams):
            raise InvalidInput(f"base is a {type(self.base).__name__}, expected EKFParams",
                               name="base", value=self.base)
        object.__setattr__(self, "lower", tuple(float(x) for x in lo))
        object.__setattr__(self, "upper", tuple(float(x) for x in hi))

    # ------------------------------------------------------------------ constructors
    @classmethod
    def default(
        cls,
        robot: Robot,
        form: Form = "full",
        *,
        decades: float = DEFAULT_DECADES,
        bounds: Mapping[str, Sequence[float]] | None = None,
        base: EKFParams | None = None,
    ) -> SearchSpace:
        """±``decades`` around the untuned default of spec §2, with optional explicit bounds.

        The centre is the robot's untuned diagonals (:meth:`EKFParams.resolve`: spec §2's
        numbers, the output blocks times ``robot.output_scale`` squared, unchanged on the planar
        arm).

        Parameters
        ----------
        robot
            Gives n, m and the output scale of the untuned default.
        form
            ``"full"`` or ``"tied"``.
        decades
            Half-width of every gene's bounds [decades] (default 2).
        bounds
            ``{gene name: (lower, upper)}`` log10 bounds replacing the default ones. In the full
            form a block name (``"Qd_v1"``) sets every entry of that block.
        base
            Other EKF parameters (default :class:`EKFParams` ()).

        Raises
        ------
        UnknownName
            A name in ``bounds`` is not a gene (the message lists the valid names).
        InvalidInput
            A bound pair that is not two finite numbers with lower < upper.

        Example
        -------
        >>> from overact_pin import Robot
        >>> s = SearchSpace.default(Robot.planar_3r(), bounds={"Rd_m3": (-3.0, -1.0)})
        >>> s.lower[-3:], s.upper[-1]
        ((-3.0, -3.0, -3.0), -1.0)
        """
        n, m = robot.n, robot.m
        names = gene_names(n, m, form)
        half = positive(decades, "decades")
        center = _default_center(robot, form)
        lower = center - half
        upper = center + half
        for key, pair in (bounds or {}).items():
            targets = _targets(names, key, form)
            lo_hi = as_array(pair, f"bounds[{key!r}]", (2,))
            for i in targets:
                lower[i], upper[i] = lo_hi
        return cls(n=n, m=m, lower=tuple(lower), upper=tuple(upper), form=form,
                   base=EKFParams() if base is None else base)

    # ------------------------------------------------------------------ derived values
    @property
    def allocator(self) -> str:
        """Name of the allocator whose parameters the genes are (``make_allocator`` name)."""
        return TUNED_ALLOCATOR

    @property
    def names(self) -> tuple[str, ...]:
        """Gene names (G,)."""
        return gene_names(self.n, self.m, self.form)

    @property
    def size(self) -> int:
        """Number of genes G."""
        return len(self.lower)

    @property
    def bounds(self) -> FloatArray:
        """log10 bounds (G, 2), ``[lower, upper]``."""
        return np.stack([np.array(self.lower), np.array(self.upper)], axis=1)

    @property
    def center(self) -> FloatArray:
        """Middle of the bounds (G,) (the untuned default for :meth:`default` spaces)."""
        return 0.5 * (np.array(self.lower) + np.array(self.upper))

    def check_robot(self, robot: Robot) -> None:
        """Raise :class:`InvalidInput` if the space was built for other n, m than ``robot``'s."""
        if (self.n, self.m) != (robot.n, robot.m):
            raise InvalidInput(
                f"search space is for n = {self.n}, m = {self.m}; robot {robot.name!r} has "
                f"n = {robot.n}, m = {robot.m}", name="space", value=(self.n, self.m),
            )

    def diagonals(self, genes: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``(qd (2n+m,), rd (m+2n,))`` of one gene vector (log10 values)."""
        g = as_array(genes, "genes", (self.size,))
        vals = 10.0 ** g
        if self.form == "tied":
            vals = np.repeat(vals, _block_sizes(self.n, self.m))
        k = 2 * self.n + self.m
        return vals[:k], vals[k:]

    def to_params(self, genes: ArrayLike) -> EKFParams:
        """Return the :class:`EKFParams` of one gene vector (G,) (log10 values).

        Genes outside the bounds are accepted (the bounds constrain the search only).
        """
        qd, rd = self.diagonals(genes)
        return dataclasses.replace(self.base, qd=tuple(qd.tolist()), rd=tuple(rd.tolist()))

    def to_genes(self, params: EKFParams) -> FloatArray:
        """Return the gene vector (G,) of ``params`` (log10 of its diagonals).

        Raises
        ------
        InvalidInput
            ``params`` has no explicit diagonals of this space's sizes, or (tied form) a block
            whose entries differ.
        """
        if not isinstance(params, EKFParams) or params.qd is None or params.rd is None:
            raise InvalidInput("params must be EKFParams with explicit qd and rd (use "
                               "EKFParams.default(n, m) or .resolve(robot))",
                               name="params", value=params)
        k = 2 * self.n + self.m
        if len(params.qd) != k or len(params.rd) != k:
            raise InvalidInput(f"params has {len(params.qd)} qd and {len(params.rd)} rd entries, "
                               f"expected {k} each for n = {self.n}, m = {self.m}",
                               name="params", value=params)
        full = np.log10(np.concatenate([params.qd, params.rd]))
        if self.form == "full":
            return full
        parts = np.split(full, np.cumsum(_block_sizes(self.n, self.m))[:-1])
        for name, part in zip(BLOCKS, parts, strict=True):
            if not np.all(part == part[0]):
                raise InvalidInput(f"block {name} of params is not uniform ({10.0 ** part}); the "
                                   "tied space has one value per block", name=name, value=part)
        return np.array([part[0] for part in parts])

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (for JSON and settings hashes)."""
        return {"n": self.n, "m": self.m, "form": self.form, "names": list(self.names),
                "lower": list(self.lower), "upper": list(self.upper),
                "base": self.base.to_dict()}


def _default_center(robot: Robot, form: Form) -> FloatArray:
    """log10 of the robot's untuned diagonals (spec §2, output blocks scaled, EKFParams.resolve).

    Tied form: one value per block, the block's mean log10 (its value when uniform, as for
    every output whose rows share one scale).
    """
    full = np.log10(np.array(default_qd(robot) + default_rd(robot)))
    if form == "full":
        return full
    parts = np.split(full, np.cumsum(_block_sizes(robot.n, robot.m))[:-1])
    return np.array([p[0] if np.all(p == p[0]) else float(np.mean(p)) for p in parts])


def _targets(names: tuple[str, ...], key: str, form: Form) -> list[int]:
    """Return the genes a ``bounds`` key sets (a gene, or a whole block in the full form)."""
    if key in names:
        return [names.index(key)]
    if form == "full" and key in BLOCKS:
        return [i for i, nm in enumerate(names) if nm.startswith(key + "[")]
    valid = list(names) + (list(BLOCKS) if form == "full" else [])
    close = difflib.get_close_matches(str(key), valid, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    raise UnknownName(f"unknown gene name {key!r}{hint}; valid names ({form} form): "
                      f"{', '.join(valid)}", name=key, valid=valid)


