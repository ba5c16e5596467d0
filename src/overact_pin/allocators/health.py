"""The typed health record of an allocator at one step, shared by every allocator.

An allocator reports how healthy its internal state is (for the EKF: the extreme eigenvalues of
the covariance P, its finiteness, and which rows a sufficient test has already certified) as a
:class:`Health`; the simulators turn it into a stability verdict with :meth:`Health.verdict`
(spec §2, Song & Grizzle). Allocators without an internal state report an empty record
(:meth:`Health.empty`), whose verdict is ``None`` (no monitor).

Example
-------
>>> import numpy as np
>>> h = Health(p_eig_min=np.array([1e-3, 1e-20]), p_eig_max=np.array([1.0, 1.0]),
...            finite=np.array([True, True]))
>>> h.verdict(bound=np.full(2, 1e3), cond_limit=1e12).tolist()
[True, False]
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._validation import FloatArray

BoolArray = NDArray[np.bool_]

__all__ = ["Health"]


@dataclasses.dataclass(frozen=True)
class Health:
    """Health of B rows (or of one filter: B = 1) at one step.

    Attributes
    ----------
    p_eig_min, p_eig_max
        λ_min and λ_max of the state covariance (B,) (NaN where not computed: not finite, or
        ``certified``); ``None`` for an allocator without a covariance.
    finite
        Internal state finite (B,) bool; ``None`` when the allocator has no state.
    certified
        (B,) bool: rows a sufficient test proved to pass the eigenvalue rule without computing
        the eigenvalues (the EKF's screened monitor); ``None`` = no row certified.
    """

    p_eig_min: FloatArray | None = None
    p_eig_max: FloatArray | None = None
    finite: BoolArray | None = None
    certified: BoolArray | None = None

    @classmethod
    def empty(cls) -> Health:
        """Return the record of an allocator without internal state (no verdict)."""
        return _EMPTY

    @classmethod
    def from_record(cls, record: Mapping[str, Any]) -> Health:
        """Read the keys ``p_eig_min``, ``p_eig_max``, ``finite``, ``certified`` of a monitor.

        Parameters
        ----------
        record
            A :meth:`~overact_pin.allocators.base.BatchAllocator.monitor` dictionary (other
            keys are ignored); an empty one gives :meth:`empty`.

        Returns
        -------
        Health
        """
        if not record:
            return _EMPTY
        lo, hi = record.get("p_eig_min"), record.get("p_eig_max")
        fin, cert = record.get("finite"), record.get("certified")
        return cls(
            p_eig_min=None if lo is None else np.asarray(lo, dtype=np.float64),
            p_eig_max=None if hi is None else np.asarray(hi, dtype=np.float64),
            finite=None if fin is None else np.asarray(fin, dtype=bool),
            certified=None if cert is None else np.asarray(cert, dtype=bool),
        )

    @property
    def has_eigenvalues(self) -> bool:
        """True when the record carries covariance eigenvalues."""
        return self.p_eig_min is not None and self.p_eig_max is not None

    def verdict(self, bound: FloatArray, cond_limit: float) -> BoolArray | None:
        """Rows that pass the stability monitor, or ``None`` for an allocator without one.

        A row passes when its state is finite and ``λ_min > λ_max / cond_limit``,
        ``0 < λ_max ≤ bound`` (NaN bound: no upper bound), both finite; a ``certified`` row
        passes the eigenvalue part without eigenvalues (spec §2).

        Parameters
        ----------
        bound
            Upper bound on λ_max per row (B,) (NaN: none).
        cond_limit
            Largest accepted condition number λ_max/λ_min.

        Returns
        -------
        numpy.ndarray or None
            (B,) bool.
        """
        ok: BoolArray | None = None
        lo, hi = self.p_eig_min, self.p_eig_max
        if lo is not None and hi is not None:
            with np.errstate(invalid="ignore"):
                ok = (lo > hi / cond_limit) & (hi > 0.0)
                ok &= ~(hi > bound)  # NaN bound: no upper bound
                ok &= np.isfinite(lo) & np.isfinite(hi)
            if self.certified is not None:
                ok |= self.certified
        if self.finite is not None:
            ok = self.finite if ok is None else ok & self.finite
        return ok


_EMPTY = Health()
