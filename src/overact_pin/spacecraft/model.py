"""The free-flying spacecraft: a bus carrying the four-CMG pyramid, as one Pinocchio model.

The cluster's URDF (:func:`overact_pin.systems.cmg.pyramid_urdf`) is loaded with a free-flyer
root joint (``pin.buildModelFromXML(urdf, pin.JointModelFreeFlyer())``), so the ``bus`` link is
the body of the free-flyer joint, and the bus's mass and inertia are then set to the
spacecraft's through Pinocchio's public ``model.inertias``. Gravity is set to zero: in orbit
the spacecraft is in free fall (the uniform part of gravity moves the centre of mass along its
orbit and exerts no torque; gravity-gradient and other environmental torques are neglected).

Coordinates (Pinocchio's order, depth first)
--------------------------------------------
- q (nq = 19): bus position in the inertial frame [m] (3), bus attitude as the unit quaternion
  (x, y, z, w) of the rotation bus → inertial (4), then per CMG i the gimbal angle δ_i [rad]
  and the rotor angle as (cos, sin) (gimbal1, rotor1, gimbal2, ...).
- v (nv = 14): bus linear velocity [m/s] and angular velocity ω [rad/s], both in the **bus
  frame** (Pinocchio's LOCAL convention for the free-flyer), then per CMG δ̇_i and the rotor
  rate φ̇_i relative to its gimbal [rad/s].

Physical values (default; a representative agile microsatellite, chosen, not a datasheet)
-----------------------------------------------------------------------------------------
- bus: 100 kg, principal inertia diag(10, 11, 9) kg·m² about its centre (a ≈ 0.75 m box of
  uniform density has m a²/6 ≈ 9.4 kg·m²; distinct principal moments so that the gyroscopic
  couplings of a real bus appear), CoM at the bus origin;
- cluster (from :mod:`overact_pin.systems.cmg`): 4 × (0.6 kg gimbal + 1 kg rotor), 0.15 m
  from the centre on ±x, ±y (the system CoM stays at the bus origin), rotor spin inertia
  1.6e-3 kg·m² at Ω = 625 rad/s: h0 = 1 N·m·s per CMG, envelope ≈ 3.2 N·m·s, i.e. a peak slew
  rate of about 0.3 rad/s (18°/s) for this bus — an agile small satellite;
- total mass 106.4 kg, total inertia diag(10.082, 11.082, 9.152) kg·m² at δ = 0 about the
  bus origin, which is the system's centre of mass (:meth:`Spacecraft.total_inertia`).

Example
-------
>>> sc = build_spacecraft()
>>> sc.model.nq, sc.model.nv, sc.h0
(19, 14, 1.0)
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, positive
from ..exceptions import InvalidInput, RobotModelError
from ..systems import cmg

#: Bus mass [kg] (a 100 kg-class microsatellite).
DEFAULT_BUS_MASS = 100.0
#: Bus inertia about its centre, in the bus frame [kg·m²] (principal, distinct moments).
DEFAULT_BUS_INERTIA = (10.0, 11.0, 9.0)


def spd_inertia(inertia: ArrayLike, name: str = "bus_inertia") -> FloatArray:
    """Return ``inertia`` as a (3, 3) symmetric positive definite rigid-body inertia [kg·m²].

    Accepts the principal moments (3,) or a full matrix (3, 3). Checks symmetry (to 1e-12
    relative), positive definiteness and the triangle inequalities of the principal moments
    (I_a + I_b ≥ I_c: a rigid body's inertia must satisfy them).

    Raises
    ------
    InvalidInput
        Not (3,) or (3, 3), non-finite, not symmetric, not positive definite, or violating the
        triangle inequalities; the message gives the value and the eigenvalues.

    Example
    -------
    >>> spd_inertia([10.0, 11.0, 9.0]).diagonal().tolist()
    [10.0, 11.0, 9.0]
    """
    arr = as_array(inertia, name)
    if arr.shape == (3,):
        arr = np.diag(arr)
    if arr.shape != (3, 3):
        raise InvalidInput(f"{name} has shape {arr.shape}, expected (3,) principal moments or "
                           "(3, 3)", name=name, value=arr.shape)
    scale = float(np.max(np.abs(arr)))
    if not np.allclose(arr, arr.T, rtol=0.0, atol=1e-12 * max(scale, 1e-300)):
        raise InvalidInput(f"{name} = {arr.tolist()} is not symmetric", name=name,
                           value=arr.tolist())
    ev = np.linalg.eigvalsh(arr)
    if not ev[0] > 0.0:
        raise InvalidInput(f"{name} = {arr.tolist()} is not positive definite (eigenvalues "
                           f"{ev.tolist()} kg m^2), expected a symmetric positive definite "
                           "inertia", name=name, value=arr.tolist())
    if ev[0] + ev[1] < ev[2] * (1.0 - 1e-12):
        raise InvalidInput(f"{name} = {arr.tolist()} has principal moments {ev.tolist()} that "
                           "violate the triangle inequality I1 + I2 >= I3 of a rigid body",
                           name=name, value=arr.tolist())
    return 0.5 * (arr + arr.T)


@dataclasses.dataclass(frozen=True, eq=False)
class Spacecraft:
    """A free-flying bus with the CMG pyramid (build it with :func:`build_spacecraft`).

    Attributes
    ----------
    model
        The Pinocchio model (free-flyer root, nq = 19, nv = 14); do not mutate.
    beta
        Skew angle β of the pyramid [rad].
    rotor_speed
        Nominal rotor rate Ω relative to the gimbal [rad/s].
    h0
        Momentum of one rotor I_s Ω [N·m·s] (I_s read from the model).
    bus_mass
        [kg].
    bus_inertia
        (3, 3) about the bus centre, bus frame [kg·m²].
    gimbal_v, rotor_v
        (4,) indices of δ̇_i and φ̇_i in v.
    gimbal_q, rotor_q
        (4,) indices of δ_i in q, and of the cos entry of each rotor's (cos, sin) pair.
    """

    model: pin.Model
    beta: float
    rotor_speed: float
    h0: float
    bus_mass: float
    bus_inertia: FloatArray
    gimbal_v: np.ndarray
    rotor_v: np.ndarray
    gimbal_q: np.ndarray
    rotor_q: np.ndarray

    @property
    def actuated_v(self) -> np.ndarray:
        """Indices (8,) of the actuated joints in v: the four gimbals, then the four rotors."""
        return np.concatenate([self.gimbal_v, self.rotor_v])

    def configuration(self, *, attitude: ArrayLike | None = None,
                      delta: ArrayLike | None = None,
                      rotor_angles: ArrayLike | None = None) -> FloatArray:
        """Return q (19,) for a bus attitude (x, y, z, w), gimbal and rotor angles [rad].

        The bus sits at the origin; ``attitude`` defaults to the identity and is normalised.

        Example
        -------
        >>> float(build_spacecraft().configuration(delta=[0.1, 0, 0, 0])[7])
        0.1
        """
        q = pin.neutral(self.model)
        if attitude is not None:
            quat = as_array(attitude, "attitude", (4,))
            n = float(np.linalg.norm(quat))
            if n == 0.0:
                raise InvalidInput("attitude = (0, 0, 0, 0), expected a non-zero quaternion "
                                   "(x, y, z, w)", name="attitude", value=quat)
            q[3:7] = quat / n
        d = np.zeros(4) if delta is None else as_array(delta, "delta", (4,))
        r = np.zeros(4) if rotor_angles is None else as_array(rotor_angles, "rotor_angles", (4,))
        q[self.gimbal_q] = d
        q[self.rotor_q] = np.cos(r)
        q[self.rotor_q + 1] = np.sin(r)
        return q

    def velocity(self, *, omega: ArrayLike | None = None, delta_dot: ArrayLike | None = None,
                 rotor_rates: ArrayLike | None = None) -> FloatArray:
        """Return v (14,): bus at rest in translation, body rate ω (3,) [rad/s], δ̇, φ̇ (4,).

        ``rotor_rates`` defaults to the nominal Ω for every rotor.
        """
        v = np.zeros(self.model.nv)
        if omega is not None:
            v[3:6] = as_array(omega, "omega", (3,))
        if delta_dot is not None:
            v[self.gimbal_v] = as_array(delta_dot, "delta_dot", (4,))
        v[self.rotor_v] = (np.full(4, self.rotor_speed) if rotor_rates is None
                           else as_array(rotor_rates, "rotor_rates", (4,)))
        return v

    def total_inertia(self, q: ArrayLike) -> FloatArray:
        """Return the inertia (3, 3) [kg·m²] of the whole spacecraft, rotors frozen, at q.

        About the bus origin in the bus frame (the rotational block of the joint-space inertia
        matrix: the composite rigid body of every link).
        """
        qq = as_array(q, "q", (self.model.nq,))
        data = self.model.createData()
        M = pin.crba(self.model, data, qq)
        return np.array(M[3:6, 3:6])


def build_spacecraft(beta: float = cmg.DEFAULT_BETA, *,
                     bus_inertia: ArrayLike = DEFAULT_BUS_INERTIA,
                     bus_mass: float = DEFAULT_BUS_MASS,
                     rotor_speed: float = cmg.ROTOR_SPEED,
                     rotor_spin_inertia: float = cmg.ROTOR_SPIN_INERTIA) -> Spacecraft:
    """Return the free-flying spacecraft: bus of the given inertia with the CMG pyramid.

    Parameters
    ----------
    beta
        Pyramid skew angle [rad] in (0, π/2) (default 54.73°).
    bus_inertia
        The bus's inertia about its centre in the bus frame [kg·m²]: principal moments (3,)
        or a symmetric positive definite (3, 3) (:func:`spd_inertia`). Default diag(10, 11, 9).
    bus_mass
        [kg] (> 0), default 100.
    rotor_speed
        Nominal rotor speed Ω [rad/s] (> 0), default 625.
    rotor_spin_inertia
        I_s [kg·m²] (> 0), default 1.6e-3 (so h0 = I_s Ω = 1 N·m·s).

    Raises
    ------
    InvalidInput
        A parameter out of range; ``bus_inertia`` not SPD (the message names it).

    Example
    -------
    >>> sc = build_spacecraft(bus_inertia=[20.0, 20.0, 15.0])
    >>> sc.bus_inertia.diagonal().tolist(), sc.gimbal_v.tolist()
    ([20.0, 20.0, 15.0], [6, 8, 10, 12])
    """
    inertia = spd_inertia(bus_inertia)
    mass = positive(bus_mass, "bus_mass")
    omega = positive(rotor_speed, "rotor_speed")
    text = cmg.pyramid_urdf(beta, rotor_spin_inertia=rotor_spin_inertia, rotor_speed=omega)
    try:
        model = pin.buildModelFromXML(text, pin.JointModelFreeFlyer())
    except (RuntimeError, ValueError) as e:  # pragma: no cover - the text is generated
        raise RobotModelError(f"the generated CMG URDF does not parse: {e}") from e
    root = 1
    if model.joints[root].nv != 6:  # pragma: no cover - guaranteed by the root joint given
        raise RobotModelError("the spacecraft model's first joint is not a free flyer")
    model.inertias[root] = pin.Inertia(mass, np.zeros(3), inertia)
    model.gravity = pin.Motion.Zero()   # free fall: the orbit's gravity acts on the CoM only
    model.name = "spacecraft_cmg_pyramid"

    def idx(names: tuple[str, ...], attr: str) -> np.ndarray:
        return np.array([getattr(model.joints[model.getJointId(n)], attr) for n in names])

    i_s = float(np.asarray(model.inertias[model.getJointId(cmg.ROTOR_JOINTS[0])].inertia)[1, 1])
    return Spacecraft(
        model=model, beta=float(beta), rotor_speed=omega, h0=i_s * omega, bus_mass=mass,
        bus_inertia=inertia,
        gimbal_v=idx(cmg.GIMBAL_JOINTS, "idx_v"), rotor_v=idx(cmg.ROTOR_JOINTS, "idx_v"),
        gimbal_q=idx(cmg.GIMBAL_JOINTS, "idx_q"), rotor_q=idx(cmg.ROTOR_JOINTS, "idx_q"),
    )


def rotation_angle(quat: ArrayLike) -> float:
    """Return the rotation angle [rad] in [0, π] of the unit quaternion (x, y, z, w)."""
    qq = np.asarray(quat, dtype=float)
    return 2.0 * math.atan2(float(np.linalg.norm(qq[:3])), abs(float(qq[3])))


__all__ = [
    "DEFAULT_BUS_INERTIA",
    "DEFAULT_BUS_MASS",
    "Spacecraft",
    "build_spacecraft",
    "rotation_angle",
    "spd_inertia",
]
