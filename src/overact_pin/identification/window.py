"""The fit window of the identification: a fraction of the peak speed, or a time span.

``window = ρ`` in (0, 1] ends the window at the first sample whose along-track rate drops below
ρ × its running peak (the speed collapse near saturation, spec §5); ``window = (t_start,
t_end)`` [s] keeps the samples whose interval lies in that span
(:mod:`overact_pin.identification` explains the rule).

Example
-------
>>> import numpy as np
>>> window_mask(0.9, np.array([0.5, 1.0, 1.0, 0.5]), 0.01 * np.arange(4), ts=0.01).tolist()
[True, True, True, False]
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .._validation import FloatArray, as_array
from ..exceptions import InvalidInput

__all__ = ["DEFAULT_WINDOW", "validate_window", "window_mask"]

#: Default fit window: fraction ρ of the running peak along-track speed below which the
#: manoeuvre's speed is considered collapsed (spec §5: fit "before the speed collapses near
#: saturation"; 0.9 keeps the transient and the cruise, see the module docstring).
DEFAULT_WINDOW = 0.9


def validate_window(window: Any) -> float | tuple[float, float]:
    """Check a fit window: a fraction in (0, 1] or a time span (t_start, t_end) [s].

    Example
    -------
    >>> validate_window(0.9), validate_window([0.0, 0.5])
    (0.9, (0.0, 0.5))
    """
    if isinstance(window, bool):
        raise InvalidInput(f"window = {window!r}, expected a fraction in (0, 1] or a time span "
                           "(t_start, t_end) [s]", name="window", value=window)
    if isinstance(window, (int, float, np.integer, np.floating)):
        rho = float(window)
        if not (np.isfinite(rho) and 0.0 < rho <= 1.0):
            raise InvalidInput(f"window = {window!r}, expected a fraction of the peak speed in "
                               "(0, 1]", name="window", value=window)
        return rho
    if isinstance(window, Sequence) and not isinstance(window, str) and len(window) == 2:
        span = as_array(window, "window", (2,))
        if not (span[0] >= 0.0 and span[1] > span[0]):
            raise InvalidInput(f"window = {tuple(window)!r}, expected a time span "
                               "0 <= t_start < t_end [s]", name="window", value=window)
        return (float(span[0]), float(span[1]))
    raise InvalidInput(f"window = {window!r}, expected a fraction in (0, 1] or a time span "
                       "(t_start, t_end) [s]", name="window", value=window)


def window_mask(window: float | tuple[float, float], along: FloatArray, tk: FloatArray, *,
                ts: float) -> np.ndarray:
    """Boolean (K,) mask of the samples in the fit window."""
    if isinstance(window, tuple):
        eps = 1e-9 * ts
        return (tk >= window[0] - eps) & (tk + ts <= window[1] + eps)
    peak = np.maximum.accumulate(along)
    drop = np.flatnonzero((along[1:] < window * peak[:-1]) & (peak[:-1] > 0))
    end = int(drop[0]) + 1 if drop.size else along.size
    mask = np.zeros(along.size, dtype=bool)
    mask[:end] = True
    return mask
