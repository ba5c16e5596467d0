"""Attitude error (unit quaternion) and the per-axis PD/PID attitude law τ_d.

Conventions
-----------
Quaternions are Pinocchio's (x, y, z, w) of the rotation bus → inertial frame (q[3:7] of the
free-flyer configuration). The error of the attitude q relative to the target q_d is
q_e = q_d* ⊗ q (the body's rotation away from the target, in body axes), taken on the short
way round (w_e ≥ 0); its vector part e = sin(φ/2) n gives 2e ≈ φ n, the rotation vector, for
small errors, and ‖2 e‖ ≤ 2 in general (a bounded PD torque on a large slew).

Law (Wie, *Space Vehicle Dynamics and Control*, §7.3.1, quaternion feedback)::

    τ_d = −k_p ⊙ (2 e) − k_d ⊙ ω − k_i ⊙ ∫ 2 e dt      [N·m]

per body axis, ω the body rate [rad/s]. :meth:`AttitudePD.from_bandwidth` sets
k_p = J_ii ω_n², k_d = 2 ζ ω_n J_ii (each axis a second-order loop of natural frequency ω_n and
damping ζ for small errors, J_ii the spacecraft's total inertia).

Example
-------
>>> import numpy as np
>>> q_d = axis_angle_quaternion([0, 0, 1], np.pi / 6)
>>> e = quaternion_error([0, 0, 0, 1], q_d)
>>> round(float(2 * np.arcsin(np.linalg.norm(e))), 12), float(np.sign(e[2]))   # 30°, about −z
(0.523598775598, -1.0)
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, positive
from ..exceptions import InvalidInput

#: Default closed-loop natural frequency of each attitude axis [rad/s] and damping ratio:
#: a 30° slew of the default spacecraft settles to 0.1° in 14.2 s, asking at most 0.83 N·m
#: and 0.83 N·m·s (peak rate 0.082 rad/s) of a cluster good for 2 N·m per CMG at the rate
#: limit and a 3.2 N·m·s envelope (chosen; not from the paper, which has no spacecraft).
DEFAULT_OMEGA_N = 0.4
DEFAULT_ZETA = 0.9


def quaternion_multiply(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Return the Hamilton product a ⊗ b of quaternions (x, y, z, w) (4,)."""
    ax, ay, az, aw = np.asarray(a, dtype=float)
    bx, by, bz, bw = np.asarray(b, dtype=float)
    return np.array([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz])


def quaternion_conjugate(a: ArrayLike) -> FloatArray:
    """Return the conjugate (inverse of a unit quaternion) (x, y, z, w) → (−x, −y, −z, w)."""
    x, y, z, w = np.asarray(a, dtype=float)
    return np.array([-x, -y, -z, w])


def axis_angle_quaternion(axis: ArrayLike, angle: float) -> FloatArray:
    """Return the unit quaternion (x, y, z, w) of the rotation by ``angle`` [rad] about ``axis``.

    Raises
    ------
    InvalidInput
        ``axis`` of zero length or not (3,).
    """
    ax = as_array(axis, "axis", (3,))
    n = float(np.linalg.norm(ax))
    if n == 0.0:
        raise InvalidInput("axis = (0, 0, 0) has zero length, expected a non-zero rotation axis",
                           name="axis", value=ax.tolist())
    half = 0.5 * float(angle)
    return np.concatenate([math.sin(half) * ax / n, [math.cos(half)]])


def quaternion_error(q: ArrayLike, q_d: ArrayLike) -> FloatArray:
    """Return the vector part e (3,) of q_e = q_d* ⊗ q on the short way round (w_e ≥ 0)."""
    qe = quaternion_multiply(quaternion_conjugate(q_d), q)
    return qe[:3] if qe[3] >= 0.0 else -qe[:3]


def error_angle(q: ArrayLike, q_d: ArrayLike) -> float:
    """Return the pointing error [rad] in [0, π]: the angle of q_d* ⊗ q."""
    qe = quaternion_multiply(quaternion_conjugate(q_d), q)
    return 2.0 * math.atan2(float(np.linalg.norm(qe[:3])), abs(float(qe[3])))


def _gains(x: ArrayLike, name: str, strict: bool) -> tuple[float, float, float]:
    arr = as_array(x, name)
    arr = np.broadcast_to(arr, (3,)) if arr.ndim == 0 else arr
    if arr.shape != (3,) or np.any(arr <= 0 if strict else arr < 0):
        raise InvalidInput(f"{name} = {np.asarray(x).tolist()}, expected a scalar or three "
                           f"per-axis gains {'> 0' if strict else '>= 0'}", name=name,
                           value=np.asarray(x).tolist())
    return (float(arr[0]), float(arr[1]), float(arr[2]))


@dataclasses.dataclass(frozen=True)
class AttitudePD:
    """Per-axis quaternion-feedback PD (PID with ``ki``) attitude law.

    Parameters
    ----------
    kp
        (3,) or scalar [N·m/rad] (> 0), on 2e (≈ the rotation-vector error).
    kd
        (3,) or scalar [N·m·s/rad] (≥ 0), on the body rate ω.
    ki
        (3,) or scalar [N·m/(rad·s)] (≥ 0), on ∫ 2e dt (0: PD).

    Example
    -------
    >>> law = AttitudePD.from_bandwidth(np.diag([10.0, 11.0, 9.0]), omega_n=0.5)
    >>> law.kp
    (2.5, 2.75, 2.25)
    """

    kp: tuple[float, float, float]
    kd: tuple[float, float, float]
    ki: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "kp", _gains(self.kp, "kp", True))
        object.__setattr__(self, "kd", _gains(self.kd, "kd", False))
        object.__setattr__(self, "ki", _gains(self.ki, "ki", False))

    @classmethod
    def from_bandwidth(cls, inertia: ArrayLike, *, omega_n: float = DEFAULT_OMEGA_N,
                       zeta: float = DEFAULT_ZETA) -> AttitudePD:
        """PD with k_p = J_ii ω_n², k_d = 2 ζ ω_n J_ii from the inertia's diagonal (3, 3)."""
        J = as_array(inertia, "inertia", (3, 3))
        wn = positive(omega_n, "omega_n")
        z = positive(zeta, "zeta")
        d = np.diag(J)
        return cls(kp=tuple(d * wn**2), kd=tuple(2 * z * wn * d))

    def torque(self, error: FloatArray, omega: FloatArray,
               integral: FloatArray | None = None) -> FloatArray:
        """Return τ_d (3,) [N·m] for the quaternion error e (3,), body rate ω (3,) [rad/s].

        ``integral`` is ∫ 2e dt (3,) [rad·s] (ignored when ``ki`` is zero).
        """
        tau = -np.asarray(self.kp) * (2.0 * error) - np.asarray(self.kd) * omega
        if integral is not None and any(self.ki):
            tau = tau - np.asarray(self.ki) * integral
        return tau

    def describe(self) -> str:
        """One-line description, e.g. ``"PD kp=(...) kd=(...)"``."""
        kind = "PID" if any(self.ki) else "PD"
        out = f"{kind} kp={tuple(round(k, 4) for k in self.kp)} kd=" \
              f"{tuple(round(k, 4) for k in self.kd)}"
        return out + (f" ki={tuple(round(k, 4) for k in self.ki)}" if any(self.ki) else "")


__all__ = [
    "DEFAULT_OMEGA_N",
    "DEFAULT_ZETA",
    "AttitudePD",
    "axis_angle_quaternion",
    "error_angle",
    "quaternion_conjugate",
    "quaternion_error",
    "quaternion_multiply",
]
