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
3. *Start points*: a batch of random log-gains and the small-gain ray, screened at once with
   the exact penalty ``max gamma + mu * max(0, max ||T_c|| - bound)`` of step 2 (random
   numbers from ``np.random.default_rng(rng)``); the best few, and the best one that meets the
   coupling bound, start the tuner.
4. *Optimisation and certification*: the general structured tuner
   (:func:`overact_pin.structured.tune_structured`: peak singular-vector subgradients, BFGS on
   the max function, exact penalty continuation) on the grid of step 1; every reported norm is
   then certified exactly (Hamiltonian / Bruinsma–Steinbuch, cross-checked with slycot
   ``ab13dd``) on a denser model grid (``validation_grid``, default 7 x 7), and the models that
   violate the constraint there join the optimisation. The dedicated Nelder–Mead method this
   replaced is kept as :func:`~overact_pin.hinf.reference.synthesize_pi_reference`.

The paper (MATLAB structured H-infinity) reports K = 6.56 + 13.74/s (:data:`PAPER_GAINS`) for
c_max = 0.66, xi = 0.7, wd = 3 rad/s on an identified box it does not print; see
:class:`PIDesign` for what that controller achieves on plausible boxes.

Modules, one concept each, in the order of the method: :mod:`~overact_pin.hinf.structure`
(the tunable controller: PI, PID), :mod:`~overact_pin.hinf.box` (the (t1, t2) box, its model
grids, the frequency grid, input checks), :mod:`~overact_pin.hinf.frequency` (step 2, the
batched sampled evaluation), :mod:`~overact_pin.hinf.exact` (the exact transfers and H∞ norms),
:mod:`~overact_pin.hinf.design` (the result :class:`PIDesign` and :func:`evaluate_design`),
:mod:`~overact_pin.hinf.synthesis` (steps 3–4, :func:`synthesize_pi`) and
:mod:`~overact_pin.hinf.reference` (the dedicated Nelder–Mead reference).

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
