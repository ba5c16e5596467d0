"""Structured robust H-infinity PI / PID design of the outer position loop (paper §5, spec §6).

Per axis, the identified model of subsystem A (spec §5) seen by the outer loop is

    G(s) = t1 / (s (s + t2))          from the velocity command u_d [m/s] to the position y [m],

with (t1, t2) anywhere in a box [t1_lo, t1_hi] x [t2_lo, t2_hi] (t1 and t2 in [1/s]). The same
controller K(s) is used on both axes, u_d = K (y_d - y). The design problem is::

    minimise    gamma = max_box || S / S_des ||_inf
    subject to  max_box || T_c ||_inf < 1 / c_max      (small gain on the cross-coupling c)
                the closed loop is stable at every model of the box,

with S = s (s + t2) dK / chi the output sensitivity, S_des = s^2 / (s^2 + 2 xi wd s + wd^2) the
template, T_c = (t1 nK + t2 s dK) / chi the transfer seen by the coupling, K = nK / dK, and
chi = s (s + t2) dK + t1 nK the closed-loop characteristic polynomial. For the PI,
chi = s^3 + t2 s^2 + t1 kp s + t1 ki and

    S / S_des = (s + t2)(s^2 + 2 xi wd s + wd^2) / chi,   T_c = (t2 s^2 + t1 kp s + t1 ki) / chi.

S / S_des -> 1 at high frequency, so gamma >= 1; T_c -> 1 at DC, so ||T_c||_inf >= 1 and the
coupling constraint needs c_max < 1 (c_max >= 1 is also the model's own stability limit). For
small gains ||T_c||_inf - 1 is of the order of ki / (t2 kp) + t1 kp / t2^2: ||T_c||_inf -> 1 when
kp -> 0 *and* ki / kp -> 0 (with ki / kp fixed it does not: 1.18 for ki / kp = 1.5, t1 = t2 = 10):
for every c_max < 1 the constraint alone can be met, at the price of performance.

Method (a nonsmooth, sampled-uncertainty, multi-start local method):

1. *Models*: the vertices of the box plus an interior grid (``grid``, default 3 x 3).
2. *Frequency evaluation*: ``|S/S_des|^2`` and ``|T_c|^2`` are ratios of polynomials in omega^2 (the
   squared magnitudes of the polynomials on j omega), so each is one matrix product of their
   coefficients (candidates x models, order + 1) with the powers of omega^2 (order + 1,
   frequencies), vectorised with numpy. The largest peaks of every response are then refined
   around their grid maxima by a vectorised section search in log omega (the many-point form of
   golden section) and a parabolic step, and the analytic limits at omega = 0 and omega -> inf
   are included, so the sampled value is accurate to ~1e-9.
3. *Optimisation*: Nelder-Mead on the log-gains of an exact penalty
   ``max gamma + mu * max(0, max ||T_c|| - bound)`` (unstable candidates are rejected), from the
   best of a batch of random starts drawn with ``np.random.default_rng(rng)``; the best strictly
   feasible point visited is kept, so the optimiser never returns a violating design.
4. *Refinement*: the design is re-evaluated with exact H-infinity norms (slycot ``ab13dd`` through
   :func:`control.norm`, after a stability check of the closed-loop poles) on a denser model grid
   (``validation_grid``, default 7 x 7). If the dense check finds a violation or an unstable
   model, those models join the optimisation set, the constraint is backed off by the violation,
   and the problem is solved again.

The paper (MATLAB structured H-infinity) reports K = 6.56 + 13.74/s (:data:`PAPER_GAINS`) for
c_max = 0.66, xi = 0.7, wd = 3 rad/s on an identified box it does not print; see
:class:`PIDesign` for what that controller achieves on plausible boxes.

Modules, one concept each, in the order of the method: :mod:`~overact_pin.hinf.structure`
(the tunable controller: PI, PID), :mod:`~overact_pin.hinf.box` (the (t1, t2) box, its model
grids, the frequency grid, input checks), :mod:`~overact_pin.hinf.frequency` (step 2, the
batched sampled evaluation), :mod:`~overact_pin.hinf.exact` (the exact transfers and H∞ norms),
:mod:`~overact_pin.hinf.design` (the result :class:`PIDesign` and :func:`evaluate_design`) and
:mod:`~overact_pin.hinf.synthesis` (steps 3–4, :func:`synthesize_pi`). A general structured H∞
tuner (``overact_pin.structured``) can reuse the result, exact-check and structure modules and
stand beside ``synthesis`` as another way to compute the gains.

Example
-------
>>> from overact_pin.hinf import synthesize_pi
>>> d = synthesize_pi((8.0, 12.0), (12.0, 16.0), c_max=0.66)
>>> d.feasible, round(d.gamma_perf, 2), d.gamma_coupling < 1 / 0.66
(True, 1.48, True)
"""


from __future__ import annotations

from ..paper import TEMPLATE_WD, TEMPLATE_XI
from .box import _model_grid, default_frequencies, default_n_f
from .design import PIDesign, _design_from, evaluate_design
from .exact import _hinf_norm, closed_loop_transfers
from .frequency import _Family
from .structure import STRUCTURES, ControllerStructure, controller_structure
from .synthesis import PAPER_GAINS, synthesize_pi

#: Template damping and bandwidth [rad/s] (paper §5: xi = 0.7, omega_d = 3 rad/s).
DEFAULT_XI = TEMPLATE_XI
DEFAULT_WD = TEMPLATE_WD

# The package's own internals used by its tests and benchmarks (not public API).
_INTERNALS = (_Family, _design_from, _hinf_norm, _model_grid)

__all__ = [
    "DEFAULT_WD",
    "DEFAULT_XI",
    "PAPER_GAINS",
    "STRUCTURES",
    "ControllerStructure",
    "PIDesign",
    "closed_loop_transfers",
    "controller_structure",
    "default_frequencies",
    "default_n_f",
    "evaluate_design",
    "synthesize_pi",
]
