"""The four-CMG pyramid cluster: its URDF (generated for any skew angle) and its closed forms.

Geometry (Wie, *Space Vehicle Dynamics and Control*, 2nd ed., AIAA 2008, §7.3; spec/cmg.md)
-------------------------------------------------------------------------------------------
Four single-gimbal control moment gyros sit on the faces of a pyramid of skew angle β. CMG i
(i = 1…4) has

- gimbal axis g_i = R_z((i − 1)·90°) (sin β, 0, cos β) (the face normals),
- spin axis at δ_i = 0 s_i = R_z((i − 1)·90°) (0, 1, 0) (⟂ g_i),
- spin axis at δ_i: s_i cos δ_i + (g_i × s_i) sin δ_i (a right-handed turn about g_i),

so the momentum of the rotors in the bus frame is Wie's

    h(δ) = h0 [ −cβ s1 − c2 + cβ s3 + c4,
                 c1 − cβ s2 − c3 + cβ s4,
                 sβ (s1 + s2 + s3 + s4) ]

with s_i = sin δ_i, c_i = cos δ_i, and the torque axis of CMG i is ∂h_i/∂δ_i = g_i × h_i.

The URDF (:func:`pyramid_urdf`)
-------------------------------
A ``bus`` (root link), four ``gimbal{i}`` revolute joints and four ``rotor{i}`` continuous joints.
Each gimbal joint's frame has its columns (x, y, z) = (s_i × g_i, s_i, g_i), i.e. the origin
``rpy = (0, β, (i − 1)·π/2)`` (R = R_z R_y(β)) with ``axis = (0, 0, 1)``; each rotor joint spins
about ``(0, 1, 0)`` of its gimbal frame, so the spin axis of rotor i in the bus frame is the
y axis of link ``rotor{i}``. Pinocchio orders the joints depth first: gimbal1, rotor1,
gimbal2, …; the rotor joints' Pinocchio coordinates are (cos, sin) pairs.

Physical values (default; a representative small-satellite cluster, chosen, not a datasheet)
---------------------------------------------------------------------------------------------
- rotor: a 1.0 kg flywheel modelled as a uniform disc of radius 0.0566 m and thickness
  0.03 m: spin inertia I_s = m r²/2 = 1.6e-3 kg·m² (1.6017e-3, rounded), transverse
  I_t = m (3 r² + t²)/12 = 8.76e-4 kg·m²; rotor speed Ω = 625 rad/s (5968 rpm), hence
  h0 = I_s Ω = 1.0 N·m·s — our choice, of the order of the small CMGs of 50–100 kg agile
  satellites, and the unit momentum for which the SR-dither defaults (λ0 = 0.01, μ = 10)
  were tuned (spec/cmg.md: det AAᵀ in h0⁶);
- gimbal (frame, motor, bearings, slip ring): 0.6 kg, inertia 1.2e-3 kg·m² about each axis;
  gimbal rate limit 2 rad/s (output torque h0 δ̇ ≤ 2 N·m per CMG), gimbal motor torque limit
  0.5 N·m; gimbal angles unlimited in practice
  (slip rings), written as a revolute joint limited to ±4π so that q is the plain angle;
- bus: a 0.5 m cube of 50 kg, I = m a²/6 = 2.083 kg·m² about each axis;
- the CMGs sit 0.15 m from the bus centre, on the ±x, ±y sides (positions do not change h).

Example
-------
>>> import numpy as np
>>> delta = np.array([-np.pi / 2, 0.0, np.pi / 2, 0.0])
>>> (momentum(delta).round(4) + 0.0).tolist()   # the classic internal singularity, h = 2 cβ h0 x
[1.1549, 0.0, 0.0]
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, positive
from ..exceptions import InvalidInput, RobotModelError
from ..outputs import WeightedFrameAxes

#: Wie's skew angle [rad] for a nearly spherical momentum envelope (54.73° ≈ arctan √2).
DEFAULT_BETA = float(np.deg2rad(54.73))
#: Rotor spin inertia I_s [kg·m²] (1 kg steel disc of radius 0.0566 m: m r²/2).
ROTOR_SPIN_INERTIA = 1.6e-3
#: Rotor transverse inertia I_t [kg·m²] (same disc, 0.03 m thick: m (3r² + t²)/12).
ROTOR_TRANSVERSE_INERTIA = 8.76e-4
#: Rotor mass [kg].
ROTOR_MASS = 1.0
#: Rotor speed Ω [rad/s] (5968 rpm) of the default h0 = I_s Ω = 1 N·m·s.
ROTOR_SPEED = 625.0
#: Gimbal mass [kg] and inertia about each of its axes [kg·m²].
GIMBAL_MASS = 0.6
GIMBAL_INERTIA = 1.2e-3
#: Gimbal rate limit [rad/s], gimbal torque limit [N·m], gimbal angle limit [rad].
GIMBAL_RATE_LIMIT = 2.0
GIMBAL_TORQUE_LIMIT = 0.5
GIMBAL_ANGLE_LIMIT = 4 * math.pi
#: Bus: 0.5 m cube of 50 kg, inertia m a²/6 [kg·m²] about each axis.
BUS_MASS = 50.0
BUS_SIZE = 0.5
BUS_INERTIA = BUS_MASS * BUS_SIZE**2 / 6
#: Distance [m] of each CMG from the bus centre.
MOUNT_RADIUS = 0.15

#: Joint and frame names of the generated URDF, CMG 1…4.
GIMBAL_JOINTS = ("gimbal1", "gimbal2", "gimbal3", "gimbal4")
ROTOR_JOINTS = ("rotor1", "rotor2", "rotor3", "rotor4")
ROTOR_FRAMES = ("rotor1_link", "rotor2_link", "rotor3_link", "rotor4_link")
#: The spin axis of each rotor in its own link frame.
SPIN_AXIS_LOCAL = (0.0, 1.0, 0.0)


def _beta(beta: float) -> float:
    b = positive(beta, "beta")
    if not b < math.pi / 2:
        raise InvalidInput(f"beta = {beta!r} rad, expected a skew angle in (0, pi/2)",
                           name="beta", value=beta)
    return b


def _rz(k: int) -> FloatArray:
    """Rotation by k·90° about z, exact (entries 0, ±1)."""
    c, s = ((1, 0), (0, 1), (-1, 0), (0, -1))[k % 4]
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], dtype=float)


def gimbal_axes(beta: float = DEFAULT_BETA) -> FloatArray:
    """Return the gimbal axes g_i (4, 3) in the bus frame: R_z((i−1)·90°) (sin β, 0, cos β).

    Example
    -------
    >>> (gimbal_axes(np.pi / 4)[1].round(4) + 0.0).tolist()
    [0.0, 0.7071, 0.7071]
    """
    b = _beta(beta)
    g1 = np.array([math.sin(b), 0.0, math.cos(b)])
    return np.stack([_rz(k) @ g1 for k in range(4)])


def spin_axes_at_zero(beta: float = DEFAULT_BETA) -> FloatArray:
    """Return the spin axes s_i = h_i(0)/h0 (4, 3) at δ = 0: R_z((i−1)·90°) (0, 1, 0)."""
    _beta(beta)
    return np.stack([_rz(k) @ np.array([0.0, 1.0, 0.0]) for k in range(4)])


def _fmt(x: float) -> str:
    return repr(float(x))


def pyramid_urdf(
    beta: float = DEFAULT_BETA,
    *,
    rotor_spin_inertia: float = ROTOR_SPIN_INERTIA,
    rotor_speed: float = ROTOR_SPEED,
    rotor_transverse_inertia: float = ROTOR_TRANSVERSE_INERTIA,
    rotor_mass: float = ROTOR_MASS,
) -> str:
    """Return the URDF text of the pyramid cluster for skew angle ``beta`` [rad].

    The shipped ``urdf/cmg_pyramid.urdf`` is ``pyramid_urdf()`` (a test checks it).

    Parameters
    ----------
    beta
        Skew angle β [rad] in (0, π/2) (default 54.73°).
    rotor_spin_inertia
        I_s [kg·m²] (> 0), inertia of each rotor about its spin axis.
    rotor_speed
        Ω [rad/s] (> 0): documented in the file (h0 = I_s Ω) and used as the rotor joints'
        velocity limit (×1.2); URDF has no field for a nominal speed.
    rotor_transverse_inertia
        I_t [kg·m²] (> 0) about the rotor's two transverse axes.
    rotor_mass
        [kg] (> 0).

    Returns
    -------
    str
        The URDF XML.

    Example
    -------
    >>> import pinocchio as pin
    >>> model = pin.buildModelFromXML(pyramid_urdf())
    >>> model.nq, model.nv
    (12, 8)
    """
    b = _beta(beta)
    i_s = positive(rotor_spin_inertia, "rotor_spin_inertia")
    omega = positive(rotor_speed, "rotor_speed")
    i_t = positive(rotor_transverse_inertia, "rotor_transverse_inertia")
    mass = positive(rotor_mass, "rotor_mass")
    h0 = i_s * omega
    lines = [
        '<?xml version="1.0"?>',
        "<!--",
        "  Four-CMG pyramid cluster (B. Wie, Space Vehicle Dynamics and Control, 2nd ed., 2008,",
        "  section 7.3). GENERATED by overact_pin.systems.cmg.pyramid_urdf(); do not edit.",
        f"  skew angle beta = {_fmt(b)} rad ({math.degrees(b):.4f} deg)",
        "  gimbal axis g_i = Rz((i-1) 90 deg) (sin beta, 0, cos beta): joint frame rpy =",
        "  (0, beta, (i-1) pi/2), axis z; spin axis of rotor i = y of link rotor<i>_link,",
        "  = Rz((i-1) 90 deg) (0, 1, 0) at zero gimbal angle. Total rotor momentum (Wie):",
        "  h = h0 [-cb s1 - c2 + cb s3 + c4, c1 - cb s2 - c3 + cb s4, sb (s1 + s2 + s3 + s4)].",
        f"  rotor: mass {_fmt(mass)} kg, spin inertia I_s = {_fmt(i_s)} kg m^2, transverse",
        f"  I_t = {_fmt(i_t)} kg m^2, nominal speed {_fmt(omega)} rad/s"
        f" ({omega * 60 / (2 * math.pi):.0f} rpm),",
        f"  h0 = I_s Omega = {h0:.6g} N m s (a small-satellite mini-CMG).",
        f"  gimbal: {GIMBAL_MASS} kg, {GIMBAL_INERTIA} kg m^2 per axis, rate limit"
        f" {GIMBAL_RATE_LIMIT} rad/s, torque {GIMBAL_TORQUE_LIMIT} N m;",
        "  angle unlimited in practice (slip rings), written +-4 pi so q is the plain angle.",
        f"  bus: {BUS_SIZE} m cube of {BUS_MASS} kg, I = m a^2 / 6 = {BUS_INERTIA:.6g} kg m^2.",
        "-->",
        '<robot name="cmg_pyramid">',
        '  <material name="grey"><color rgba="0.7 0.7 0.72 1.0"/></material>',
        '  <material name="blue"><color rgba="0.15 0.35 0.8 1.0"/></material>',
        '  <material name="orange"><color rgba="0.95 0.5 0.1 1.0"/></material>',
        '  <link name="bus">',
        "    <inertial>",
        f'      <mass value="{_fmt(BUS_MASS)}"/>',
        f'      <inertia ixx="{_fmt(BUS_INERTIA)}" ixy="0" ixz="0" iyy="{_fmt(BUS_INERTIA)}"'
        f' iyz="0" izz="{_fmt(BUS_INERTIA)}"/>',
        "    </inertial>",
        f'    <visual><geometry><box size="{BUS_SIZE} {BUS_SIZE} {BUS_SIZE}"/></geometry>'
        '<material name="grey"/></visual>',
        "  </link>",
    ]
    lim = _fmt(GIMBAL_ANGLE_LIMIT)
    for k in range(4):
        i = k + 1
        mount = _rz(k) @ np.array([MOUNT_RADIUS, 0.0, 0.0])
        yaw = (0.0, math.pi / 2, math.pi, -math.pi / 2)[k]
        lines += [
            f"  <!-- CMG {i}: gimbal axis Rz({90 * k} deg) (sin beta, 0, cos beta) -->",
            f'  <joint name="gimbal{i}" type="revolute">',
            f'    <parent link="bus"/><child link="gimbal{i}_link"/>',
            f'    <origin xyz="{_fmt(mount[0] + 0.0)} {_fmt(mount[1] + 0.0)} 0.0"'
            f' rpy="0.0 {_fmt(b)} {_fmt(yaw)}"/>',
            '    <axis xyz="0 0 1"/>',
            f'    <limit lower="-{lim}" upper="{lim}" velocity="{_fmt(GIMBAL_RATE_LIMIT)}"'
            f' effort="{_fmt(GIMBAL_TORQUE_LIMIT)}"/>',
            "  </joint>",
            f'  <link name="gimbal{i}_link">',
            "    <inertial>",
            f'      <mass value="{_fmt(GIMBAL_MASS)}"/>',
            f'      <inertia ixx="{_fmt(GIMBAL_INERTIA)}" ixy="0" ixz="0"'
            f' iyy="{_fmt(GIMBAL_INERTIA)}" iyz="0" izz="{_fmt(GIMBAL_INERTIA)}"/>',
            "    </inertial>",
            '    <visual><geometry><box size="0.04 0.04 0.14"/></geometry>'
            '<material name="blue"/></visual>',
            "  </link>",
            f'  <joint name="rotor{i}" type="continuous">',
            f'    <parent link="gimbal{i}_link"/><child link="rotor{i}_link"/>',
            '    <origin xyz="0 0 0" rpy="0 0 0"/>',
            '    <axis xyz="0 1 0"/>',
            f'    <limit velocity="{_fmt(1.2 * omega)}" effort="0.1"/>',
            "  </joint>",
            f'  <link name="rotor{i}_link">',
            "    <inertial>",
            f'      <mass value="{_fmt(mass)}"/>',
            f'      <inertia ixx="{_fmt(i_t)}" ixy="0" ixz="0" iyy="{_fmt(i_s)}" iyz="0"'
            f' izz="{_fmt(i_t)}"/>',
            "    </inertial>",
            '    <visual><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>'
            '<geometry><cylinder radius="0.0566" length="0.03"/></geometry>'
            '<material name="orange"/></visual>',
            "  </link>",
        ]
    lines += ["</robot>", ""]
    return "\n".join(lines)


def build_model(beta: float = DEFAULT_BETA, **urdf_options: Any) -> pin.Model:
    """Return the Pinocchio model of :func:`pyramid_urdf` (``urdf_options`` are passed on).

    Example
    -------
    >>> [build_model().names[i] for i in (1, 2, 3)]
    ['gimbal1', 'rotor1', 'gimbal2']
    """
    text = pyramid_urdf(beta, **urdf_options)
    try:
        return pin.buildModelFromXML(text)
    except (RuntimeError, ValueError) as e:  # pragma: no cover - the text is generated
        raise RobotModelError(f"the generated CMG URDF does not parse: {e}") from e


def gimbal_v_indices(model: pin.Model) -> np.ndarray:
    """Return the indices (4,) of the gimbal rates in Pinocchio's v for a model of this URDF."""
    return np.array([model.joints[model.getJointId(n)].idx_v for n in _joint_ids(model,
                                                                                  GIMBAL_JOINTS)])


def _joint_ids(model: pin.Model, names: Sequence[str]) -> list[str]:
    missing = [n for n in names if not model.existJointName(n)]
    if missing:
        raise RobotModelError(f"model {model.name!r} has no joint(s) {missing}: not a CMG "
                              f"pyramid model (expected {list(names)})", value=missing)
    return list(names)


def configuration(model: pin.Model, delta: ArrayLike,
                  rotor_angles: ArrayLike | None = None) -> FloatArray:
    """Return the Pinocchio configuration (nq,) for gimbal δ (4,) and rotor angles (4,) [rad].

    Example
    -------
    >>> configuration(build_model(), [0.1, 0.2, 0.3, 0.4]).shape
    (12,)
    """
    d = as_array(delta, "delta", (4,))
    r = np.zeros(4) if rotor_angles is None else as_array(rotor_angles, "rotor_angles", (4,))
    q = pin.neutral(model)
    for name, a in zip(_joint_ids(model, GIMBAL_JOINTS), d, strict=True):
        q[model.joints[model.getJointId(name)].idx_q] = a
    for name, a in zip(_joint_ids(model, ROTOR_JOINTS), r, strict=True):
        iq = model.joints[model.getJointId(name)].idx_q
        q[iq], q[iq + 1] = math.cos(a), math.sin(a)
    return q


def momentum_output(model: pin.Model, *, rotor_speed: float = ROTOR_SPEED,
                    h0: float | None = None) -> WeightedFrameAxes:
    """Return the rotors' momentum h(q) (3,) [N·m·s] of a model of this URDF as an output.

    The weights are w_i = I_s,i Ω with I_s,i read from the model (rotor i's inertia about its
    spin axis) and Ω = ``rotor_speed`` [rad/s] (> 0); or, given ``h0`` [N·m·s] (> 0), w_i = h0
    (needed on :func:`lock_rotors`' model, whose rotor joints are gone: their inertia is merged
    into the gimbals, their frames remain).

    Example
    -------
    >>> model = build_model()
    >>> momentum_output(model).weights.round(12).tolist()   # I_s Ω = 1.6e-3 × 625
    [1.0, 1.0, 1.0, 1.0]
    >>> momentum_output(lock_rotors(model), h0=2.0).nv
    4
    """
    axes = [SPIN_AXIS_LOCAL] * 4
    if h0 is not None:
        return WeightedFrameAxes(model, ROTOR_FRAMES, axes, [positive(h0, "h0")] * 4)
    omega = positive(rotor_speed, "rotor_speed")
    axis = np.array(SPIN_AXIS_LOCAL)
    weights = []
    for name in _joint_ids(model, ROTOR_JOINTS):
        inertia = model.inertias[model.getJointId(name)]
        weights.append(float(axis @ np.asarray(inertia.inertia) @ axis) * omega)
    return WeightedFrameAxes(model, ROTOR_FRAMES, axes, weights)


def lock_rotors(model: pin.Model) -> pin.Model:
    """Return ``model`` with the rotor joints locked (the allocation model: q = δ, n = nv = 4).

    The rotor angle does not change h; Pinocchio's ``buildReducedModel`` merges each rotor's
    inertia into its gimbal and keeps the ``rotor{i}_link`` frames.

    Example
    -------
    >>> reduced = lock_rotors(build_model())
    >>> [reduced.names[j] for j in range(1, reduced.njoints)]
    ['gimbal1', 'gimbal2', 'gimbal3', 'gimbal4']
    """
    ids = [int(model.getJointId(n)) for n in _joint_ids(model, ROTOR_JOINTS)]
    return pin.buildReducedModel(model, ids, pin.neutral(model))


def _delta(delta: ArrayLike) -> FloatArray:
    d = as_array(delta, "delta")
    if d.ndim < 1 or d.shape[-1] != 4:
        raise InvalidInput(f"delta has shape {d.shape}, expected (..., 4) gimbal angles",
                           name="delta", value=d.shape)
    return d


def momentum(delta: ArrayLike, *, beta: float = DEFAULT_BETA, h0: float = 1.0) -> FloatArray:
    """Wie's closed form h(δ) (..., 3) [N·m·s] for gimbal angles δ (..., 4) [rad].

    Example
    -------
    >>> (momentum(np.zeros(4)).round(12) + 0.0).tolist()
    [0.0, 0.0, 0.0]
    """
    d = _delta(delta)
    b, h = _beta(beta), positive(h0, "h0")
    cb, sb = math.cos(b), math.sin(b)
    s, c = np.sin(d), np.cos(d)
    s1, s2, s3, s4 = np.moveaxis(s, -1, 0)
    c1, c2, c3, c4 = np.moveaxis(c, -1, 0)
    return h * np.stack([-cb * s1 - c2 + cb * s3 + c4,
                         c1 - cb * s2 - c3 + cb * s4,
                         sb * (s1 + s2 + s3 + s4)], axis=-1)


def momentum_jacobian(delta: ArrayLike, *, beta: float = DEFAULT_BETA,
                      h0: float = 1.0) -> FloatArray:
    """Return A = ∂h/∂δ (..., 3, 4) [N·m·s/rad]; column i is CMG i's torque axis g_i × h_i."""
    d = _delta(delta)
    b, h = _beta(beta), positive(h0, "h0")
    cb, sb = math.cos(b), math.sin(b)
    s, c = np.sin(d), np.cos(d)
    s1, s2, s3, s4 = np.moveaxis(s, -1, 0)
    c1, c2, c3, c4 = np.moveaxis(c, -1, 0)
    rows = [np.stack([-cb * c1, s2, cb * c3, -s4], axis=-1),
            np.stack([-s1, -cb * c2, s3, cb * c4], axis=-1),
            np.stack([sb * c1, sb * c2, sb * c3, sb * c4], axis=-1)]
    return h * np.stack(rows, axis=-2)


def momentum_hessian(delta: ArrayLike, *, beta: float = DEFAULT_BETA,
                     h0: float = 1.0) -> FloatArray:
    """Return H[..., i, j, k] = ∂²h_i/∂δ_j∂δ_k (..., 3, 4, 4), diagonal in (j, k)."""
    d = _delta(delta)
    b, h = _beta(beta), positive(h0, "h0")
    cb, sb = math.cos(b), math.sin(b)
    s, c = np.sin(d), np.cos(d)
    s1, s2, s3, s4 = np.moveaxis(s, -1, 0)
    c1, c2, c3, c4 = np.moveaxis(c, -1, 0)
    diag = h * np.stack([np.stack([cb * s1, c2, -cb * s3, -c4], axis=-1),
                         np.stack([-c1, cb * s2, c3, -cb * s4], axis=-1),
                         np.stack([-sb * s1, -sb * s2, -sb * s3, -sb * s4], axis=-1)], axis=-2)
    out = np.zeros((*d.shape[:-1], 3, 4, 4))
    idx = np.arange(4)
    out[..., idx, idx] = diag
    return out


class EnvelopePoint(NamedTuple):
    """The momentum envelope in one direction (the saturation surface's supporting point).

    Attributes
    ----------
    support
        max over δ of u·h(δ) [N·m·s] = h0 Σ_i √(1 − (u·g_i)²).
    delta
        (4,) gimbal angles [rad] reaching it (each rotor's momentum turned towards u).
    h
        (3,) momentum there [N·m·s].
    """

    support: float
    delta: FloatArray
    h: FloatArray


def envelope(u: ArrayLike, *, beta: float = DEFAULT_BETA, h0: float = 1.0) -> EnvelopePoint:
    """Return the maximal momentum along the unit direction ``u`` (3,) (closed form).

    Each rotor's momentum h_i turns in the plane ⟂ g_i; u·h_i is maximal when h_i points along
    u's projection on that plane: δ_i = atan2(u·(g_i × s_i), u·s_i), u·h_i = h0 ‖u − (u·g_i)g_i‖.

    Example
    -------
    >>> round(envelope([0, 0, 1]).support, 6)   # 4 h0 sin β
    3.26576
    >>> round(envelope([1, 0, 0]).support, 6)   # 2 h0 (1 + cos β)
    3.15486
    """
    uu = as_array(u, "u", (3,))
    norm = float(np.linalg.norm(uu))
    if norm == 0.0:
        raise InvalidInput("u = (0, 0, 0), expected a non-zero direction", name="u", value=uu)
    uu = uu / norm
    hh = positive(h0, "h0")
    g, s = gimbal_axes(beta), spin_axes_at_zero(beta)
    t = np.cross(g, s)
    delta = np.arctan2(t @ uu, s @ uu)
    h = momentum(delta, beta=beta, h0=hh)
    return EnvelopePoint(float(uu @ h), delta, h)


def envelope_axes(*, beta: float = DEFAULT_BETA, h0: float = 1.0) -> dict[str, float]:
    """Return the envelope support [N·m·s] along ±x, ±y, ±z (keys ``"+x"``, ..., ``"-z"``).

    Closed forms: 2 h0 (1 + cos β) along ±x and ±y, 4 h0 sin β along ±z.
    """
    out = {}
    for k, axis in enumerate("xyz"):
        for sign in (1.0, -1.0):
            u = np.zeros(3)
            u[k] = sign
            out[("+" if sign > 0 else "-") + axis] = envelope(u, beta=beta, h0=h0).support
    return out


def singular_gimbal_angles(u: ArrayLike, signs: Sequence[int], *,
                           beta: float = DEFAULT_BETA) -> FloatArray:
    """Return the gimbal angles (4,) [rad] of a singular configuration of singular direction u.

    At a singularity every torque axis g_i × h_i is ⟂ u, so h_i is along ±(u − (u·g_i) g_i)
    (for u not parallel to any g_i); ``signs`` (4,) of ±1 choose the branch of each CMG. All
    +1 is the saturation surface (:func:`envelope`); mixed signs give internal singularities.

    Example
    -------
    >>> (np.rad2deg(singular_gimbal_angles([1, 0, 0], [1, -1, 1, 1])).round(6) + 0.0).tolist()
    [-90.0, 0.0, 90.0, 0.0]
    """
    uu = as_array(u, "u", (3,))
    sg = np.asarray(signs)
    if sg.shape != (4,) or not np.all(np.isin(sg, (-1, 1))):
        raise InvalidInput(f"signs = {signs!r}, expected four entries of +1 or -1",
                           name="signs", value=signs)
    g, s = gimbal_axes(beta), spin_axes_at_zero(beta)
    proj = uu[None, :] - (g @ uu)[:, None] * g
    if np.any(np.linalg.norm(proj, axis=1) < 1e-12):
        raise InvalidInput(f"u = {uu.tolist()} is parallel to a gimbal axis: its singular "
                           "configurations are not isolated", name="u", value=uu)
    target = sg[:, None] * proj
    t = np.cross(g, s)
    return np.arctan2(np.einsum("ij,ij->i", t, target), np.einsum("ij,ij->i", s, target))


class Singularity(NamedTuple):
    """Singularity analysis of a gimbal configuration.

    Attributes
    ----------
    det
        det(A Aᵀ) [N³·m³·s³ squared = h0⁶].
    direction
        (3,) unit singular direction u (the left singular vector of A's smallest singular value).
    kind
        ``"elliptic"`` (no null motion leaves: the quadratic form Nᵀ diag(u·h_i) N of the
        null-space basis N is definite), ``"hyperbolic"`` (indefinite), ``"degenerate"``
        (semi-definite), or ``"nonsingular"`` when rank A = 3 (σ_min > ``tol`` h0).
    h_norm
        ‖h‖ [N·m·s].
    """

    det: float
    direction: FloatArray
    kind: str
    h_norm: float


def classify(delta: ArrayLike, *, beta: float = DEFAULT_BETA, h0: float = 1.0,
             tol: float = 1e-9) -> Singularity:
    """Classify the gimbal configuration ``delta`` (4,) (Bedrossian's / Kurokawa's test).

    Along a null motion Δδ (A Δδ = 0) the momentum along u changes at second order by
    −½ Σ_i (u·h_i) Δδ_i²; if that form is definite on the null space, no null motion leaves
    the singular surface (elliptic), else some does (hyperbolic).

    Example
    -------
    >>> classify(np.deg2rad([-90.0, 0.0, 90.0, 0.0])).kind
    'elliptic'
    """
    d = as_array(delta, "delta", (4,))
    A = momentum_jacobian(d, beta=beta, h0=h0)
    U, sv, Vt = np.linalg.svd(A)
    det = float(np.linalg.det(A @ A.T))
    h = momentum(d, beta=beta, h0=h0)
    u = U[:, -1]
    if sv[-1] > tol * h0:
        return Singularity(det, u, "nonsingular", float(np.linalg.norm(h)))
    b = _beta(beta)
    s, t = spin_axes_at_zero(b), np.cross(gimbal_axes(b), spin_axes_at_zero(b))
    hi = h0 * (np.cos(d)[:, None] * s + np.sin(d)[:, None] * t)  # (4, 3) each CMG's momentum
    rank = int(np.sum(sv > tol * h0))
    N = Vt[rank:].T  # (4, 4 - rank)
    Q = N.T @ np.diag(hi @ u) @ N
    ev = np.linalg.eigvalsh(Q)
    scale = max(float(np.max(np.abs(ev))), 1e-300)
    if np.all(ev > tol * scale) or np.all(ev < -tol * scale):
        kind = "elliptic"
    elif np.any(ev > tol * scale) and np.any(ev < -tol * scale):
        kind = "hyperbolic"
    else:
        kind = "degenerate"
    return Singularity(det, u, kind, float(np.linalg.norm(h)))


__all__ = [
    "DEFAULT_BETA",
    "GIMBAL_JOINTS",
    "ROTOR_FRAMES",
    "ROTOR_JOINTS",
    "ROTOR_SPEED",
    "ROTOR_SPIN_INERTIA",
    "SPIN_AXIS_LOCAL",
    "EnvelopePoint",
    "Singularity",
    "build_model",
    "classify",
    "configuration",
    "envelope",
    "envelope_axes",
    "gimbal_axes",
    "gimbal_v_indices",
    "lock_rotors",
    "momentum",
    "momentum_hessian",
    "momentum_jacobian",
    "momentum_output",
    "pyramid_urdf",
    "singular_gimbal_angles",
    "spin_axes_at_zero",
]
