"""The genes of any allocator's tuning, from the parameters it declares tunable (issue 15).

The EKF keeps its :class:`~overact_pin.tuning.SearchSpace` (the Qd and Rd diagonals, full or
tied); every other allocator is tuned over a :class:`ParameterSpace`, built from its
parameter class's :meth:`~overact_pin.allocators.AllocatorParams.tunable` declaration: one gene
per tunable field, log10 of the value on a log scale, the value itself on a linear one. The
fields that are not tuned keep the values of ``base`` (the DLS variant, the QP rate limits).

Both spaces have the same interface (``allocator``, ``names``, ``size``, ``lower``,
``upper``, ``bounds``, ``check_robot``, ``to_params``, ``to_genes``, ``default_genes``,
``to_dict``), which is all the search, its evaluators and its checkpoint use.

Example
-------
>>> from overact_pin import Robot
>>> space = space_for(Robot.planar_3r(), "dls")
>>> space.names, space.lower, space.upper
(('damping',), (-4.0,), (0.0,))
>>> space.to_params([-3.0]).damping
0.001
"""

from __future__ import annotations

import dataclasses
from typing import Any, Union

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array
from ..allocators import AllocatorParams, allocator_class, make_params
from ..allocators.tunable import TunableParameter
from ..exceptions import InvalidInput
from ..robot import Robot
from .space import Form, SearchSpace


@dataclasses.dataclass(frozen=True)
class ParameterSpace:
    """The genes of a (non-EKF) allocator's tuning: its declared tunable parameters.

    Use :meth:`for_allocator` rather than the constructor.

    Parameters
    ----------
    allocator
        Registry name of the allocator (``"dls"``, ...).
    n, m
        The robot's numbers of joints and outputs.
    parameters
        The tunable fields (G,), in gene order.
    base
        The allocator's parameters (resolved for the robot); the genes replace the tunable
        fields, the others stay.
    """

    allocator: str
    n: int
    m: int
    parameters: tuple[TunableParameter, ...]
    base: AllocatorParams

    def __post_init__(self) -> None:
        cls = allocator_class(self.allocator)
        if not isinstance(self.base, cls.Params):
            raise InvalidInput(f"base is a {type(self.base).__name__}, expected "
                               f"{cls.Params.__name__} for the {self.allocator!r} allocator",
                               name="base", value=self.base)
        params = tuple(self.parameters)
        if not params:
            raise InvalidInput(f"the {self.allocator!r} allocator declares no tunable parameter "
                               "(nothing to tune)", name="parameters", value=params)
        fields = {f.name for f in dataclasses.fields(self.base)}
        for p in params:
            if not isinstance(p, TunableParameter) or p.name not in fields:
                raise InvalidInput(f"tunable parameter {p!r} is not a TunableParameter naming a "
                                   f"field of {type(self.base).__name__} ({sorted(fields)})",
                                   name="parameters", value=p)
        object.__setattr__(self, "parameters", params)

    @classmethod
    def for_allocator(cls, robot: Robot, allocator: str,
                      base: AllocatorParams | None = None) -> ParameterSpace:
        """Return the space that ``allocator``'s parameter class declares for ``robot``.

        Parameters
        ----------
        robot
            Gives n, m (and the robot-dependent bounds and fixed values).
        allocator
            Registry name (``"dls"``, ``"gradient_projection"``, ``"qp"``, ``"sr_dither"``).
        base
            Its parameters (default: the defaults), e.g. ``DLSParams(variant="nakamura")``;
            their values are the untuned defaults the bounds are centred on.

        Example
        -------
        >>> from overact_pin import Robot
        >>> from overact_pin.allocators import DLSParams
        >>> ParameterSpace.for_allocator(Robot.planar_3r(), "dls",
        ...                              DLSParams(variant="nakamura")).names
        ('damping', 'w0')
        """
        params = make_params(allocator_class(allocator), base, {}).resolve(robot)
        return cls(allocator=allocator, n=robot.n, m=robot.m,
                   parameters=params.tunable(robot), base=params)

    # ------------------------------------------------------------------ derived values
    @property
    def names(self) -> tuple[str, ...]:
        """Gene names (G,): the tunable fields."""
        return tuple(p.name for p in self.parameters)

    @property
    def size(self) -> int:
        """Number of genes G."""
        return len(self.parameters)

    @property
    def lower(self) -> tuple[float, ...]:
        """Lower bounds of the genes (G,) (log10 on a log scale)."""
        return tuple(p.gene_bounds[0] for p in self.parameters)

    @property
    def upper(self) -> tuple[float, ...]:
        """Upper bounds of the genes (G,)."""
        return tuple(p.gene_bounds[1] for p in self.parameters)

    @property
    def bounds(self) -> FloatArray:
        """Gene bounds (G, 2), ``[lower, upper]``."""
        return np.stack([np.array(self.lower), np.array(self.upper)], axis=1)

    @property
    def default_genes(self) -> FloatArray:
        """The genes of the untuned ``base`` (G,)."""
        return self.to_genes(self.base)

    def check_robot(self, robot: Robot) -> None:
        """Raise :class:`InvalidInput` if the space was built for other n, m than ``robot``'s."""
        if (self.n, self.m) != (robot.n, robot.m):
            raise InvalidInput(
                f"search space is for n = {self.n}, m = {self.m}; robot {robot.name!r} has "
                f"n = {robot.n}, m = {robot.m}", name="space", value=(self.n, self.m),
            )

    def to_params(self, genes: ArrayLike) -> AllocatorParams:
        """Return the parameters of one gene vector (G,) (genes outside the bounds are accepted)."""
        g = as_array(genes, "genes", (self.size,))
        values = {p.name: p.from_gene(x) for p, x in zip(self.parameters, g.tolist(),
                                                          strict=True)}
        return dataclasses.replace(self.base, **values)

    def to_genes(self, params: AllocatorParams) -> FloatArray:
        """Return the gene vector (G,) of ``params`` (of the allocator's parameter type)."""
        if not isinstance(params, type(self.base)):
            raise InvalidInput(f"params is a {type(params).__name__}, expected "
                               f"{type(self.base).__name__}", name="params", value=params)
        return np.array([p.to_gene(getattr(params, p.name)) for p in self.parameters])

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (for JSON and settings hashes)."""
        return {"allocator": self.allocator, "n": self.n, "m": self.m,
                "names": list(self.names), "lower": list(self.lower), "upper": list(self.upper),
                "scales": [p.scale for p in self.parameters], "base": self.base.to_dict(),
                "base_type": type(self.base).__name__,
                "first_generation": "uniform in the bounds, row 0 the untuned default"}


#: What the search tunes over: the EKF's diagonals or another allocator's declared parameters.
TuningSpace = Union[SearchSpace, ParameterSpace]  # noqa: UP007 - a runtime alias


def space_for(robot: Robot, allocator: str = "ekf", *, base: AllocatorParams | None = None,
              form: Form = "full") -> TuningSpace:
    """Return the default search space of ``allocator`` on ``robot``.

    ``"ekf"``: :meth:`SearchSpace.default` (``form`` full or tied, ±2 decades); any other:
    :meth:`ParameterSpace.for_allocator` (``base`` fixes the untuned values and the fields
    that are not tuned).

    Raises
    ------
    UnknownName
        ``allocator`` is not registered (the message lists the valid names).
    InvalidInput
        The allocator declares no tunable parameter (``"pinv"``).

    Example
    -------
    >>> from overact_pin import Robot
    >>> space_for(Robot.planar_3r(), "ekf", form="tied").size
    6
    """
    if allocator == "ekf":
        from ..allocators import EKFParams

        if base is not None and not isinstance(base, EKFParams):
            raise InvalidInput(f"base is a {type(base).__name__}, expected EKFParams",
                               name="base", value=base)
        return SearchSpace.default(robot, form=form, base=base)
    return ParameterSpace.for_allocator(robot, allocator, base)


def default_genes(space: TuningSpace) -> FloatArray:
    """Return the genes of the untuned default of a space (G,) (the centre of an EKF space)."""
    if isinstance(space, SearchSpace):
        return space.center
    return space.default_genes


__all__ = ["ParameterSpace", "TuningSpace", "default_genes", "space_for"]
