"""Pickling without derived attributes: the one ``__getstate__``/``__setstate__`` of allocators.

An allocator or batch lists in ``_derived`` the attributes it derives from its state (bound
methods, buffers and their views, imported modules): they are left out of the pickle and rebuilt
by :meth:`DerivedState._rebuild` on unpickling, so the state itself (e.g. the EKF's v, P)
survives and nothing that would not pickle, or would come back as a copy instead of a view, is
stored.

Example
-------
>>> import pickle
>>> import numpy as np
>>> from overact_pin import Robot
>>> from overact_pin.allocators import make_allocator
>>> ekf = make_allocator("ekf", Robot.planar_3r())
>>> _ = ekf.step(np.full(3, 0.5), np.array([0.1, 0.0]))
>>> "_work" in ekf.__getstate__(), "_v" in ekf.__getstate__()   # buffers out, state in
(False, True)
>>> bool(np.array_equal(pickle.loads(pickle.dumps(ekf)).state, ekf.state))
True
"""

from __future__ import annotations

import abc
from typing import Any, ClassVar

__all__ = ["DerivedState"]


class DerivedState(abc.ABC):
    """Base of :class:`~overact_pin.allocators.base.Allocator` and its batch: see the module."""

    #: Attributes rebuilt by :meth:`_rebuild` on unpickling (each subclass lists its own).
    _derived: ClassVar[tuple[str, ...]] = ()

    @abc.abstractmethod
    def _rebuild(self) -> None:
        """(Re)build the attributes listed in :attr:`_derived` from the rest of the state."""

    def __getstate__(self) -> dict[str, Any]:
        """Return the pickled state: every attribute but those listed in :attr:`_derived`."""
        state = self.__dict__.copy()
        for key in self._derived:
            state.pop(key, None)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._rebuild()
