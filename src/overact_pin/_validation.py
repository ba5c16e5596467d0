"""Input checks shared by every module (private).

Each helper returns a clean ``float64`` array or raises
:class:`~overact_pin.exceptions.InvalidInput` naming the argument, the bad value and what was
expected.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import InvalidInput

FloatArray = NDArray[np.float64]

_F64 = np.dtype(np.float64)
_isfinite = math.isfinite


def is_finite_float64(x: Any, shape: tuple[int, ...]) -> bool:
    """Tell whether ``x`` is a float64 ndarray of ``shape`` whose entries are all finite.

    The hot-path input check of the package (sub-microsecond for a small clean ndarray): the
    sum of float entries is finite iff every entry is (NaN and ±inf propagate). An overflow of
    finite entries gives ``False``; callers then run the full check (:func:`as_array`), which
    accepts the array. Never raises.

    Examples
    --------
    >>> import numpy as np
    >>> is_finite_float64(np.zeros(3), (3,)), is_finite_float64(np.array([1.0, np.nan]), (2,))
    (True, False)
    """
    return (x.__class__ is np.ndarray and x.shape == shape and x.dtype is _F64
            and _isfinite(sum(x.tolist())))


def is_finite_float64_rows(X: Any, width: int) -> bool:
    """Tell whether ``X`` is a float64 ndarray (B, ``width``) whose entries are all finite.

    The batch form of :func:`is_finite_float64` (one vectorised sum).
    """
    return (X.__class__ is np.ndarray and X.ndim == 2 and X.shape[1] == width
            and X.dtype is _F64 and _isfinite(float(X.sum())))


def checked_vector(x: Any, name: str, size: int) -> FloatArray:
    """``x`` as a finite float64 vector of length ``size`` — fast when it already is one.

    The hot-path version of :func:`as_vector`: a clean ndarray (:func:`is_finite_float64`) is
    returned as is (no copy, ~0.3 µs); anything else goes through the full check, which raises
    :class:`~overact_pin.exceptions.InvalidInput` naming the value.
    """
    if is_finite_float64(x, (size,)):
        return x
    return as_vector(x, name, size)


def as_array(
    x: ArrayLike, name: str, shape: Sequence[int | None] | None = None, *, finite: bool = True
) -> FloatArray:
    """Return ``x`` as a float64 array, checking its shape (``None`` = any size) and finiteness."""
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise InvalidInput(f"{name} = {x!r} is not numeric", name=name, value=x) from e
    if shape is not None:
        ok = arr.ndim == len(shape) and all(
            s is None or s == d for s, d in zip(shape, arr.shape, strict=False)
        )
        if not ok:
            expected = "(" + ", ".join("any" if s is None else str(s) for s in shape)
            expected += ",)" if len(shape) == 1 else ")"
            raise InvalidInput(
                f"{name} has shape {arr.shape}, expected {expected}",
                name=name,
                value=arr.shape,
            )
    if finite and not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))
        raise InvalidInput(
            f"{name} contains non-finite values (NaN or inf) at index "
            f"{tuple(int(i) for i in bad[0])}: {arr!r}",
            name=name,
            value=arr,
        )
    return arr


def as_vector(x: ArrayLike, name: str, size: int) -> FloatArray:
    """Return ``x`` as a finite float64 vector of length ``size``."""
    return as_array(x, name, (size,))


def positive(x: float, name: str, *, strict: bool = True) -> float:
    """Return ``x`` as a float, checking it is finite and positive (or non-negative)."""
    try:
        val = float(x)
    except (TypeError, ValueError) as e:
        raise InvalidInput(f"{name} = {x!r} is not a number", name=name, value=x) from e
    if not np.isfinite(val) or (val <= 0 if strict else val < 0):
        expected = "> 0" if strict else ">= 0"
        raise InvalidInput(f"{name} = {x!r}, expected a finite value {expected}", name=name,
                           value=x)
    return val


def positive_int(x: Any, name: str, *, minimum: int = 1) -> int:
    """Return ``x`` as an int >= ``minimum``."""
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)):
        raise InvalidInput(f"{name} = {x!r}, expected an integer >= {minimum}", name=name, value=x)
    if x < minimum:
        raise InvalidInput(f"{name} = {x!r}, expected an integer >= {minimum}", name=name, value=x)
    return int(x)


def positive_vector(x: ArrayLike, name: str, size: int | None = None) -> FloatArray:
    """Return a finite float64 vector whose entries are all > 0."""
    arr = as_array(x, name, (size,))
    if np.any(arr <= 0):
        i = int(np.argmax(arr <= 0))
        raise InvalidInput(
            f"{name}[{i}] = {float(arr[i])!r}, expected every entry > 0 (got {arr.tolist()})",
            name=name,
            value=arr,
        )
    return arr
