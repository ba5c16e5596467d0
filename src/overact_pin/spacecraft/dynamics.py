"""Free-flyer dynamics under the joints' rate loops: Pinocchio's ``aba``, nothing added.

Generalised forces
------------------
The bus (free-flyer joint) receives no force or torque (no external torque, no gravity: a
spacecraft in free fall, orbital and environmental torques neglected). Every *actuated* joint
j ∈ A (the gimbals and the rotors of the CMG cluster) is driven by the paper's low-level rate
controller (paper §2, spec §1) generalised to a floating base:

    τ_A = K M_AA(q) (v_d,A − v_A) + Ĉ_A(q, v),

with M_AA the actuated block of the joint-space inertia matrix, Ĉ_A the actuated rows of the
nonlinear effects (Coriolis, centrifugal, gyroscopic; no gravity), K = diag(k_j) the loop gains
[1/s] and v_d,A the held rate commands. It is evaluated in one call as the actuated rows of
``pin.rnea(q, v, a)`` with a_A = K(v_d,A − v_A) and zero elsewhere (= M_{A·} a + Ĉ_A). With a
fixed base this is exactly the paper's law; on a floating base the bus's own acceleration is
not compensated (the controller only knows its joint), so the loop is a first-order lag up to
that (small) coupling.

**Rotors**: held at the nominal speed Ω by the same law with v_d = Ω (a stiff P rate loop with
the model's feedforward, gain ``k_r``), not by an exact constraint: the rotor rate relative to
its gimbal sags by about (bus acceleration along the spin axis)/k_r: measured ≤ 8e-4 rad/s
(1.3e-6 relative) during the 30° slews of :mod:`overact_pin.spacecraft.slew`, 1e-5 rad/s in
the one-rotor torque-free tumble of the tests (where Euler's equations with constant stored
momentum then agree to 1.3e-8 relative).

The state's time derivative is ``(v, pin.aba(q, v, τ))``: the simulator adds no physics of its
own (tested against ``pin.aba`` and against M⁻¹(τ − nle) at random states).

Integration on the configuration manifold
-----------------------------------------
Over one sampling interval starting at q_k, the configuration is written q(t) =
``pin.integrate(q_k, θ(t))`` with θ ∈ R^nv, and θ̇ = D(θ)⁻¹ v where D = ``pin.dIntegrate(q_k,
θ, ARG1)`` (the Jacobian of the exponential map: exact kinematics of the quaternion, not the
first-order θ̇ ≈ v). The Euclidean ODE in z = (θ, v) is integrated by
:func:`~overact_pin.spacecraft.integrators.integrate_interval`, then q_{k+1} =
``pin.integrate(q_k, θ(ts))``: the quaternion stays unit to round-off.

Example
-------
>>> import numpy as np
>>> from overact_pin.spacecraft import build_spacecraft
>>> sc = build_spacecraft()
>>> dyn = JointRateLoops(sc.model, sc.actuated_v, np.full(8, 100.0))
>>> q, v = sc.configuration(), sc.velocity()
>>> dyn.acceleration(q, v, v[sc.actuated_v]).round(9).tolist() == [0.0] * 14
True
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike
from scipy.linalg import lapack

from .._validation import FloatArray, positive_vector
from ..exceptions import InvalidInput
from .integrators import (
    DEFAULT_ATOL,
    DEFAULT_INTEGRATOR,
    DEFAULT_RTOL,
    DEFAULT_SUBSTEPS,
    RHS,
    integrate_interval,
)


class JointRateLoops:
    """The free-flying multibody system with rate loops on its actuated joints.

    Parameters
    ----------
    model
        A Pinocchio model (its root joint a free flyer, or any joints).
    actuated_v
        (k,) indices in v of the actuated joints (1-DoF each).
    gains
        (k,) rate-loop gains [1/s] (> 0).

    Raises
    ------
    InvalidInput
        Indices out of range or repeated; gains of the wrong length or not positive.
    """

    def __init__(self, model: pin.Model, actuated_v: ArrayLike, gains: ArrayLike) -> None:
        idx = np.asarray(actuated_v)
        if (idx.ndim != 1 or not np.issubdtype(idx.dtype, np.integer)
                or np.any(idx < 0) or np.any(idx >= model.nv)
                or len(np.unique(idx)) != idx.size):
            raise InvalidInput(f"actuated_v = {idx.tolist()}, expected distinct integer indices "
                               f"in [0, {model.nv})", name="actuated_v", value=idx.tolist())
        self.model = model
        self.data = model.createData()
        self.actuated_v = idx.astype(int)
        self.gains = positive_vector(gains, "gains", idx.size)
        self._zero_tau = np.zeros(model.nv)
        self._order = np.argsort(self.actuated_v, kind="stable")
        srt = self.actuated_v[self._order]
        self._sel: slice | np.ndarray = (slice(int(srt[0]), int(srt[-1]) + 1)
                                         if np.array_equal(srt, np.arange(srt[0], srt[-1] + 1))
                                         else srt)
        #: (idx_v, nv) of the joints with several velocity coordinates (free flyer,
        #: spherical...), whose block of dIntegrate is not the identity.
        self._blocks = [(int(j.idx_v), int(j.nv)) for j in model.joints[1:] if j.nv > 1]
        #: Right-hand-side evaluations since construction.
        self.evaluations = 0

    def torque(self, q: FloatArray, v: FloatArray, v_d: FloatArray) -> FloatArray:
        """Generalised forces τ (nv,) [N·m]: the rate loops' on A, zero on the bus.

        ``v_d`` (k,) are the held rate commands of the actuated joints [rad/s].
        """
        A = self.actuated_v
        a = np.zeros(self.model.nv)
        a[A] = self.gains * (v_d - v[A])
        full = pin.rnea(self.model, self.data, q, v, a)
        tau = self._zero_tau.copy()
        tau[A] = full[A]
        return tau

    def acceleration(self, q: FloatArray, v: FloatArray, v_d: FloatArray) -> FloatArray:
        """Return v̇ (nv,) = ``pin.aba(q, v, τ(q, v, v_d))``."""
        self.evaluations += 1
        return np.asarray(pin.aba(self.model, self.data, q, v, self.torque(q, v, v_d)))

    def interval_rhs(self, q0: FloatArray, v_d: FloatArray) -> RHS:
        """Return f(t, z) of the local-coordinate ODE over an interval starting at ``q0``.

        z = (θ, v) (2 nv,), q = ``pin.integrate(q0, θ)``, θ̇ = dIntegrate(q0, θ)⁻¹ v (solved
        block by block: the multi-DoF joints' blocks, identity for 1-DoF joints), v̇ =
        :meth:`acceleration`. ``v_d`` (k,) is held.
        """
        model, data, nv = self.model, self.data, self.model.nv
        blocks = self._blocks
        sel = self._sel  # the actuated joints, sorted (a slice when they are contiguous)
        gains = self.gains[self._order]
        vd = np.asarray(v_d, dtype=float)[self._order]
        arg1 = pin.ARG1
        gesv = lapack.dgesv
        integrate, rnea, aba, dint = pin.integrate, pin.rnea, pin.aba, pin.dIntegrate

        def f(t: float, z: FloatArray) -> FloatArray:
            theta, v = z[:nv], z[nv:]
            q = integrate(model, q0, theta)
            a = np.zeros(nv)
            a[sel] = gains * (vd - v[sel])
            full = rnea(model, data, q, v, a)
            tau = np.zeros(nv)
            tau[sel] = full[sel]
            out = np.empty(2 * nv)
            out[:nv] = v
            if blocks:
                D = dint(model, q0, theta, arg1)
                for i, n in blocks:
                    out[i:i + n] = gesv(D[i:i + n, i:i + n], v[i:i + n])[2]
            out[nv:] = aba(model, data, q, v, tau)
            self.evaluations += 1
            return out

        return f

    def step(self, q: FloatArray, v: FloatArray, v_d: FloatArray, ts: float, *,
             method: str = DEFAULT_INTEGRATOR, substeps: int = DEFAULT_SUBSTEPS,
             rtol: float = DEFAULT_RTOL,
             atol: float = DEFAULT_ATOL) -> tuple[FloatArray, FloatArray, int]:
        """Advance (q, v) over one interval of ``ts`` [s] with the commands ``v_d`` held.

        Returns ``(q1 (nq,), v1 (nv,), evaluations)``; the integrator options are those of
        :func:`~overact_pin.spacecraft.integrators.integrate_interval`.
        """
        nv = self.model.nv
        z0 = np.concatenate([np.zeros(nv), v])
        z1, nfev = integrate_interval(self.interval_rhs(q, v_d), z0, ts, method=method,
                                      substeps=substeps, rtol=rtol, atol=atol)
        return np.asarray(pin.integrate(self.model, q, z1[:nv])), z1[nv:].copy(), nfev


__all__ = ["JointRateLoops"]
