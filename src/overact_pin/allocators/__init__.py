"""Allocators: desired output rate ẏ_d (m,) → desired joint rates q̇_d (n,), one file each.

=========================  ==========================================================  ===========
name                       law                                                         parameters
=========================  ==========================================================  ===========
``"ekf"``                  the paper's extended Kalman filter (spec §2, eqs 7–9)       EKFParams
``"pinv"``                 Moore–Penrose pseudo-inverse q̇ = J⁺ẏ_d                      PinvParams
``"dls"``                  damped least squares q̇ = Jᵀ(JJᵀ + λ²I)⁻¹ẏ_d (eq 6),          DLSParams
                           constant λ or Nakamura–Hanafusa (λ grows as det JJᵀ → 0)
``"gradient_projection"``  q̇ = J⁺ẏ_d + (I − J⁺J) k ∇w, w = √det(JJᵀ) (Yoshikawa)       GPParams
``"qp"``                   joint-rate-limited least squares (qpsolvers + daqp,         QPParams
                           optional extra ``pip install overact_pin[qp]``)
=========================  ==========================================================  ===========

Every allocator follows :class:`~overact_pin.allocators.base.Allocator`: ``reset(q0)``,
``step(q, ydot_d) -> qdot_d``, ``ts``, ``params``, ``monitor()`` and ``batched(size, params)``.

Example
-------
>>> import numpy as np
>>> from overact_pin import Robot
>>> from overact_pin.allocators import available_allocators, make_allocator
>>> available_allocators()
['dls', 'ekf', 'gradient_projection', 'pinv', 'qp']
>>> dls = make_allocator("dls", Robot.planar_3r(), damping=0.02)
>>> dls.params.damping
0.02
"""

from __future__ import annotations

from typing import Any

from ..exceptions import UnknownName
from ..robot import Robot
from .base import (
    DEFAULT_TS,
    Allocator,
    AllocatorParams,
    BatchAllocator,
    LoopBatch,
    NoParams,
    make_params,
)
from .dls import DLS, DLSParams
from .ekf import EKF, BatchEKF, EKFParams
from .gradient_projection import GPParams, GradientProjection
from .health import Health
from .pinv import PinvParams, PseudoInverse
from .qp import QPAllocator, QPParams, qp_available
from .resolve import allocator_name_for, resolve_allocator
from .sr_dither import BatchSRDither, SRDither, SRDitherParams

#: Registry: name → allocator class. Every module is imported with the package: none needs an
#: optional dependency at import time (``"qp"`` checks for qpsolvers and daqp when it is built,
#: and says how to install them), so one dict of classes is all the registry needs.
_REGISTRY: dict[str, type[Allocator]] = {
    cls.name: cls for cls in (DLS, EKF, GradientProjection, PseudoInverse, QPAllocator, SRDither)
}


def available_allocators() -> list[str]:
    """Return the registered allocator names, sorted.

    ``"qp"`` is listed even when its optional dependencies are missing; building it then says
    how to install them.
    """
    return sorted(_REGISTRY)


def allocator_class(name: str) -> type[Allocator]:
    """Return the :class:`Allocator` subclass registered as ``name``.

    Raises
    ------
    UnknownName
        ``name`` is not registered (the message lists the valid names).
    """
    if name not in _REGISTRY:
        valid = available_allocators()
        raise UnknownName(f"unknown allocator {name!r}; valid names: {', '.join(valid)}",
                          name=name, valid=valid)
    return _REGISTRY[name]


def make_allocator(name: str, robot: Robot, ts: float = DEFAULT_TS, *,
                   params: AllocatorParams | None = None, backend: str | None = None,
                   **overrides: Any) -> Allocator:
    """Build the allocator ``name`` for ``robot``.

    Parameters
    ----------
    name
        One of :func:`available_allocators`.
    robot
        The robot (m ≤ n).
    ts
        Sampling period [s] (default 0.01 s, paper §3.1).
    params
        The allocator's parameter dataclass; ``None`` = defaults.
    backend
        ``"numba"``, ``"numpy"`` or ``None`` (numba where it imports); see :class:`Allocator`.
    **overrides
        Parameter fields (``kappa=False``, ``damping=0.05``, ``variant="nakamura"``...).

    Raises
    ------
    UnknownName
        Unknown allocator or parameter name (the message lists the valid ones).
    InvalidInput
        Invalid parameter values, or a robot with m > n.
    SolverError
        ``"qp"`` without its optional dependencies (names ``pip install overact_pin[qp]``).

    Examples
    --------
    >>> from overact_pin import Robot
    >>> make_allocator("ekf", Robot.planar_3r(), kappa=False).params.kappa
    False
    """
    return allocator_class(name)(robot, ts, params, backend=backend, **overrides)


__all__ = [
    "DEFAULT_TS",
    "DLS",
    "DLSParams",
    "EKF",
    "EKFParams",
    "GPParams",
    "Allocator",
    "AllocatorParams",
    "BatchAllocator",
    "BatchEKF",
    "GradientProjection",
    "Health",
    "LoopBatch",
    "NoParams",
    "PinvParams",
    "PseudoInverse",
    "QPParams",
    "SRDither",
    "SRDitherParams",
    "BatchSRDither",
    "allocator_class",
    "allocator_name_for",
    "available_allocators",
    "make_allocator",
    "make_params",
    "qp_available",
    "resolve_allocator",
]
