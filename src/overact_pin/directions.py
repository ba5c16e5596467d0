"""Deterministic, evenly spread unit directions of an m-dimensional output space.

- m = 1: alternately +1 and −1;
- m = 2: N equally spaced angles θ_i = 2πi/N, d_i = (cos θ_i, sin θ_i) (bit for bit the
  directions of today's manoeuvre suite, :func:`overact_pin.maneuvers.sample_directions`);
- m = 3: the Fibonacci sphere, z_i = 1 − (2i + 1)/N, azimuth i × golden angle (the same
  formula as the manoeuvre suite's);
- m ≥ 4: the R_m low-discrepancy (Kronecker) sequence of Roberts (2018), x_i = frac(½ + i α) with
  α_j = φ_m^−j, φ_m the real root > 1 of x^(m+1) = x + 1, mapped to the sphere through the
  inverse normal CDF and normalised (a Gaussian direction is uniform on the sphere), then
  spread by :data:`REPULSION_STEPS` deterministic steps of Riesz-energy repulsion (each point
  moves along the tangent of Σ_j (x_i − x_j)/‖x_i − x_j‖^m by half its nearest-neighbour
  distance, halved every 30 steps): the inverse-CDF map alone leaves near-coincident pairs.

Example
-------
>>> d = unit_directions(3, 36)
>>> d.shape, bool(np.allclose(np.linalg.norm(d, axis=1), 1.0))
((36, 3), True)
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import ndtri

from ._validation import FloatArray, positive_int

#: The golden angle [rad] of the Fibonacci sphere.
GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))


#: Repulsion steps of the m ≥ 4 directions.
REPULSION_STEPS = 100


def _repel(d: FloatArray) -> FloatArray:
    """Spread unit vectors ``d`` (N, m) by :data:`REPULSION_STEPS` repulsion steps."""
    m = d.shape[1]
    for it in range(REPULSION_STEPS):
        diff = d[:, None, :] - d[None, :, :]
        r2 = np.einsum("ijk,ijk->ij", diff, diff)
        np.fill_diagonal(r2, np.inf)
        f = np.einsum("ijk,ij->ik", diff, r2 ** (-0.5 * m))
        f -= np.einsum("ik,ik->i", f, d)[:, None] * d
        norm = np.maximum(np.linalg.norm(f, axis=1, keepdims=True), 1e-300)
        d = d + (0.5 ** (1 + it / 30)) * np.sqrt(r2.min(axis=1))[:, None] * f / norm
        d /= np.linalg.norm(d, axis=1, keepdims=True)
    return d


def _generalised_golden_ratio(m: int) -> float:
    """Return the real root > 1 of x^(m+1) = x + 1 (Newton from 2; converges in a few steps)."""
    x = 2.0
    for _ in range(100):
        step = (x ** (m + 1) - x - 1.0) / ((m + 1) * x**m - 1.0)
        x -= step
        if abs(step) < 1e-16:
            break
    return x


def unit_directions(m: int, n_directions: int) -> FloatArray:
    """Return N deterministic unit directions (N, m) spread evenly over the unit sphere S^(m−1).

    Parameters
    ----------
    m
        Output dimension (≥ 1).
    n_directions
        Number of directions N (≥ 1).

    Returns
    -------
    numpy.ndarray
        ``(N, m)`` unit vectors (see the module docstring for each m).

    Raises
    ------
    InvalidInput
        ``m`` or ``n_directions`` not a positive integer.

    Example
    -------
    >>> (unit_directions(2, 4).round(12) + 0.0).tolist()
    [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]
    """
    m = positive_int(m, "m")
    n = positive_int(n_directions, "n_directions")
    i = np.arange(n, dtype=np.float64)
    if m == 1:
        return np.where(np.arange(n) % 2 == 0, 1.0, -1.0)[:, None]
    if m == 2:
        theta = 2.0 * np.pi * i / n
        return np.stack([np.cos(theta), np.sin(theta)], axis=1)
    if m == 3:
        z = 1.0 - (2.0 * i + 1.0) / n
        r = np.sqrt(np.maximum(1.0 - z * z, 0.0))
        phi = GOLDEN_ANGLE * i
        return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
    g = _generalised_golden_ratio(m)
    alpha = g ** -np.arange(1, m + 1, dtype=np.float64)
    x = np.mod(0.5 + (i + 1.0)[:, None] * alpha[None, :], 1.0)
    gauss = ndtri(x)
    d = gauss / np.linalg.norm(gauss, axis=1, keepdims=True)
    return d if n == 1 else _repel(d)


__all__ = ["GOLDEN_ANGLE", "REPULSION_STEPS", "unit_directions"]
