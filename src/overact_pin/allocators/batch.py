"""The batch form of an allocator: B simulations in lock-step, and the plain-loop reference.

:class:`BatchAllocator` is what :meth:`Allocator.batched <overact_pin.allocators.base.Allocator.\
batched>` returns (one vectorised implementation per allocator); :class:`LoopBatch` runs B single
allocators in a Python loop and is what the vectorised batches are tested against.

Example
-------
>>> import numpy as np
>>> from overact_pin import Robot
>>> from overact_pin.allocators import make_allocator
>>> robot = Robot.planar_3r()
>>> batch = make_allocator("pinv", robot).loop_batch(2)
>>> Q = np.full((2, 3), 0.5)
>>> batch.step(Q, np.tile([0.0, 0.1], (2, 1)), robot.kinematics_batch(Q)).shape
(2, 3)
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from .._validation import FloatArray, as_array
from ..exceptions import InvalidInput
from ..kernels.backend import Backend
from ..robot import Robot
from .derived import DerivedState
from .health import Health
from .params import AllocatorParams

if TYPE_CHECKING:
    from .base import Allocator

__all__ = ["BatchAllocator", "Kinematics", "LoopBatch"]

#: ``(Y (B, m), J (B, m, n), H (B, m, n, n))`` of :meth:`Robot.kinematics_batch`.
Kinematics = tuple[FloatArray, FloatArray, FloatArray]


class BatchAllocator(DerivedState):
    """B simulations of one allocator type in lock-step (rows may have their own parameters).

    Attributes
    ----------
    size
        Current number of rows B (shrinks with :meth:`keep`).
    params
        The rows' parameters (resolved), in row order.
    """

    #: Attributes :meth:`_build` derives (buffers and their views, modules): not pickled, rebuilt.
    _derived: ClassVar[tuple[str, ...]] = ()

    #: ``"numba"`` or ``"numpy"``: set by :meth:`Allocator.batched` to the allocator's backend.
    backend: Backend = "numpy"

    def __init__(self, robot: Robot, ts: float, params: Sequence[AllocatorParams]) -> None:
        self.robot = robot
        self.ts = ts
        self.params = list(params)
        self.size = len(self.params)
        self._arrays()

    def _arrays(self) -> None:  # noqa: B027 - batches without per-row parameters keep this
        """(Re)derive the per-row parameter arrays from :attr:`params`.

        Called at construction and by :meth:`keep` after dropping rows, so the arrays always
        follow :attr:`params` (one rule for every batch; state arrays are :meth:`_keep`'s).
        """

    def _build(self) -> None:  # noqa: B027 - batches without derived buffers keep this
        """(Re)build the attributes listed in :attr:`_derived`."""

    def _rebuild(self) -> None:
        """Rebuild the :attr:`_derived` buffers on unpickling: :meth:`_build`."""
        self._build()

    def reset(self, Q0: Any) -> None:
        """Restart every row at ``Q0`` (B, n) (or one configuration (n,) for every row)."""
        Q0 = np.asarray(Q0, dtype=float)
        if Q0.shape == (self.robot.n,):
            Q0 = np.broadcast_to(Q0, (self.size, self.robot.n))
        Q0 = as_array(Q0, "Q0", (self.size, self.robot.n))
        self._reset(Q0)

    def _reset(self, Q0: FloatArray) -> None:  # noqa: B027 - stateless batches keep this
        """Clear the batch state."""

    @abc.abstractmethod
    def step(self, Q: FloatArray, Ydot_d: FloatArray, kin: Kinematics) -> FloatArray:
        """Compute one sample for every row → Q̇_d (B, n) [rad/s].

        ``Q`` (B, n), ``Ydot_d`` (B, m), ``kin`` = (Y, J, H) at ``Q`` from
        :meth:`Robot.kinematics_batch`. Inputs are trusted (no validation: this is the hot
        loop).
        """

    def keep(self, mask: Any) -> None:
        """Keep only the rows where ``mask`` (B,) is true (finished manoeuvres are dropped)."""
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != (self.size,):
            raise InvalidInput(f"mask has shape {mask.shape}, expected ({self.size},)",
                               name="mask", value=mask.shape)
        self.params = [p for p, k in zip(self.params, mask, strict=True) if k]
        self.size = int(mask.sum())
        self._arrays()
        self._keep(mask)

    def _keep(self, mask: FloatArray) -> None:  # noqa: B027 - stateless batches keep this
        """Slice the internal state arrays with ``mask`` (the parameters are :meth:`_arrays`')."""

    def monitor(self) -> dict[str, FloatArray]:
        """Per-row health at the last step (e.g. ``{"p_eig_min": (B,), "p_eig_max": (B,)}``)."""
        return {}

    def health(self, *, bound: FloatArray | None = None,
               cond_limit: float | None = None) -> Health:
        """Return the :class:`Health` of every row at the last step.

        Parameters
        ----------
        bound, cond_limit
            When given, the caller needs only the verdict of
            :meth:`Health.verdict(bound, cond_limit) <Health.verdict>`: a batch may then skip
            work for rows it can certify (``certified``; their eigenvalues are NaN). The
            default reads :meth:`monitor` and ignores them.

        Returns
        -------
        Health
        """
        return Health.from_record(self.monitor())


class LoopBatch(BatchAllocator):
    """Reference :class:`BatchAllocator`: B independent single allocators in a Python loop.

    Slow by design: it is what the vectorised batches are tested against. It ignores ``kin``
    (each single allocator asks the robot itself) and its :meth:`monitor` stacks the last step
    of each row's single :meth:`Allocator.monitor`.
    """

    def __init__(self, allocator_type: type[Allocator], robot: Robot, *, ts: float,
                 params: Sequence[AllocatorParams]) -> None:
        super().__init__(robot, ts, params)
        self._allocs = [allocator_type(robot, ts, p) for p in self.params]

    def _reset(self, Q0: FloatArray) -> None:
        for a, q in zip(self._allocs, Q0, strict=True):
            a.reset(q)

    def step(self, Q: FloatArray, Ydot_d: FloatArray, kin: Kinematics) -> FloatArray:
        """Step each row's single allocator (``kin`` is ignored)."""
        return np.stack([a.step(q, u) for a, q, u in zip(self._allocs, Q, Ydot_d, strict=True)])

    def _keep(self, mask: FloatArray) -> None:
        self._allocs = [a for a, k in zip(self._allocs, mask, strict=True) if k]

    def monitor(self) -> dict[str, FloatArray]:
        """Stack the last step of each row's single monitor (B,)."""
        records = [a.monitor() for a in self._allocs]
        if not records or not records[0]:
            return {}
        return {key: np.array([r[key][-1] if len(r[key]) else np.nan for r in records])
                for key in records[0]}
