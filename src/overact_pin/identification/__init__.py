"""Identification of the block "allocator + robot" as the coupled first-order model (paper §4).

Model (spec §5, eq 10 [resolved]): the output rate follows

    ẏ = (1/s) C_c (t1 ẏ_d − t2 ẏ),   C_c = [[1, c], [c, 1]],

i.e. per axis t1/(s + t2) from ẏ_d to ẏ, coupled through c; the 2×2 transfer is

    ẏ(s) = t1 / (s² + 2 t2 s + t2²(1 − c²)) · [[s + t2(1 − c²), c s], [c s, s + t2(1 − c²)]] ẏ_d(s)

with DC gain (t1/t2)·I, stable iff ``|c|`` < 1. Units: t1, t2 [1/s], c dimensionless.

**m outputs** (documented choice): ``C_c = I + c/(m − 1)·(11ᵀ − I)`` (:func:`coupling_matrix`).
It is the spec's matrix for m = 2 and keeps ``‖C_c − I‖₂ = |c|`` for every m, so the small-gain
constraint of the H∞ design (spec §6: ‖T_c‖∞ < 1/c_max, c entering as w2 = c·z2) keeps its
meaning; it is stable for ``|c|`` < 1 (eigenvalues 1 + c and 1 − c/(m − 1)). For m = 1 there is no
coupling (c = 0).

**Per-direction fit.** Manoeuvre i is a step command ẏ_d = V d_i from t = 0 (spec §3). In the
direction-aligned frame (along-track e_a = d_i, cross-track e_c) the spec's 2×2 model holds with
input V e_a. With the modes λ± = t2(1 ± c) of C_c and G = t1/t2 (static gain), the continuous
response from rest is

    along(t) = G V [1 − (e^{−λ+ t} + e^{−λ− t})/2],   cross(t) = G V (e^{−λ− t} − e^{−λ+ t})/2.

The open loop records positions y_k at t_k = k Ts, and the measured rate of step k is
z_k = (y_{k+1} − y_k)/Ts, the **average** of ẏ over [t_k, t_{k+1}] (not a point sample). With
φ(λ) = (1 − e^{−λ Ts})/(λ Ts), (1/Ts)∫_{t_k}^{t_{k+1}} e^{−λ t} dt = φ(λ) e^{−λ t_k}, so the
model of sample k is, in closed form (:func:`averaged_step_response`),

    along_k = G V [1 − (φ(λ+) e^{−λ+ t_k} + φ(λ−) e^{−λ− t_k})/2]
    cross_k = G V (φ(λ−) e^{−λ− t_k} − φ(λ+) e^{−λ+ t_k})/2.

For c = 0, along_k = G V (1 − φ aᵏ) with a = e^{−t2 Ts}: it obeys the zero-order-hold recursion
z_{k+1} = a z_k + G V (1 − a) of the point-sampled response, but starts from
z_0 = G V (1 − φ) > 0 instead of 0, i.e. it leads the point samples by a fraction δ = ln φ / ln a
of a sample (δ → ½ as t2 Ts → 0). Fitting point samples to averaged data would bias t2. The
recursion is used only for the initial guess; (G, t2, c) are then fitted jointly by
:func:`scipy.optimize.least_squares` to both channels with the closed form above (analytic
Jacobian), so with c ≠ 0 the along-track channel is the coupled model's, not t1/(s + t2).
t1 = G t2.

**c** is the coupling the model needs to reproduce the cross-track transient: small-time
expansion gives cross/along → c as t → 0 (both rates start as t1 V t and t1 c V t), and the
cross-track rate decays to 0 (zero DC gain). For m = 2 the cross-track axis is e_a rotated by
+90° and c is signed; for m ≥ 3 the cross-track rate is a vector in the (m − 1)-dimensional
complement of d_i, projected on its principal axis (first right singular vector over the fit
window, oriented so that c ≥ 0); the remaining component is unexplained by the model and counted
in the residual. c_max = ``|c|`` of the worst-deviation manoeuvre (paper §4, Fig 9);
:attr:`Identification.c_max_all` is the maximum over all directions.

**Fit window** (the part of the manoeuvre before the speed collapses near saturation, spec §5):
``window = ρ`` in (0, 1] (default 0.9) fits the samples from t = 0 up to (excluding) the first
sample whose along-track rate is below ρ × its running peak: the step transient and the cruise,
not the deceleration at the workspace boundary (where the stretched arm's Jacobian loses its
radial rank and the speed collapses, a nonlinearity the linear model does not describe). This
rule needs neither the reach nor the saturation radius, so it applies to every robot. A drop of
more than 1 − ρ in mid-course (another singularity) also ends the window; the transient that
determines t1, t2 and c is always inside. ``window = (t_start, t_end)`` [s] fits the samples whose
interval [t_k, t_{k+1}] lies in that span instead.

Example
-------
>>> from types import SimpleNamespace
>>> import numpy as np
>>> from overact_pin.identification import averaged_step_response, identify
>>> ts, V, K = 0.01, 1.0, 100
>>> d = np.array([[1.0, 0.0], [0.0, 1.0]])
>>> a, c = averaged_step_response(9.0, 10.0, 0.3, speed=V, ts=ts, n=K)  # aligned frame
>>> rates = np.stack([a[:, None] * u + c[:, None] * np.array([-u[1], u[0]]) for u in d])
>>> y = np.concatenate([np.zeros((2, 1, 2)), np.cumsum(rates * ts, axis=1)], axis=1)
>>> res = SimpleNamespace(directions=d, t=ts * np.arange(K + 1), y=y, n_steps=np.array([K, K]),
...                       deviation_deg=np.array([10.0, 12.0]),
...                       suite=SimpleNamespace(speed=V, ts=ts))
>>> ident = identify(res)
>>> print(f"{ident.t1_nominal:.4f} {ident.t2_nominal:.4f} {ident.c_max:.4f}")
9.0000 10.0000 0.3000
"""

from .fit import MIN_FIT_SAMPLES, REQUIRED_FIELDS, identify
from .model import averaged_step_response, coupled_model, coupling_matrix, model_step_response
from .result import Identification
from .window import DEFAULT_WINDOW, validate_window

__all__ = ["DEFAULT_WINDOW", "MIN_FIT_SAMPLES", "REQUIRED_FIELDS", "Identification",
           "averaged_step_response", "coupled_model", "coupling_matrix", "identify",
           "model_step_response", "validate_window"]
