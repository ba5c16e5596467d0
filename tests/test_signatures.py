"""Public signatures: keyword-only arguments after the first few (BRIEF, STYLE.md).

Every public function and method of every public module takes at most ``MAX_POSITIONAL``
positional-or-keyword parameters (``self``/``cls`` not counted); the rest follow a ``*``. The
generated ``__init__`` of a dataclass is left out (its parameters are the fields, in the order
the class documents; the package builds its results and parameters by name). The exceptions
below are each justified; one that is fixed may simply leave the list.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import pkgutil
from collections.abc import Callable, Iterator
from typing import Any

import overact_pin

MAX_POSITIONAL = 3

#: Array kernels of a hot path, called positionally by their single and batched forms (a
#: keyword costs on every step), or functions with the argument order of their mathematics.
KERNELS = {
    "allocators.dls.damping_squared": "λ² of DLS on (M, λ, nakamura, w0): single and batch step",
    "allocators.dls.dls_rates": "the DLS array function shared by the single and batch steps",
    "allocators.ekf_filter.ekf_update": "the one EKF update (spec §2), on one filter or a stack",
    "allocators.gradient_projection.gp_rates": "the array function of the single and batch steps",
    "allocators.qp.qp_rates": "the array function of the single and batch steps",
    "robot.limits.rate_bounds": "per-step bounds (q limits, rate limits, q, Ts) of the QP",
    "robot.limits.step_within_limits": "the per-step integration of every simulation",
    "spacecraft.dynamics.JointRateLoops.step": "one sample (q, v, v_d, Ts) of the rate loops",
    "structured.norms.certified_norm": "a state-space realisation (A, B, C, D), as in control",
    "structured.norms.hinf_norm": "a state-space realisation (A, B, C, D), as in control",
    "structured.norms.sigma_max": "(A, B, C, D) and the frequencies: the norm's definition",
    "structured.delay_margin.loop_delay_margin": "(A, B, C, D) and the frequencies",
    "dopri.dopri5": "the initial-value problem (rhs, y0, t0, t1), solve_ivp's three in order",
    "structured.solver.bfgs": "the bounded problem (oracle, x0, lower, upper)",
    "structured.solver.polish": "the bounded problem (oracle, start, lower, upper)",
    "structured.engine.Engine.gradient": "the engine's inner loop (x, block i, j, ω0)",
    "structured.engine.Engine.spec_at": "the engine's inner loop (x, spec k, models, ω)",
}

#: Required arguments that together state one problem, none with a default.
PROBLEMS = {
    "allocators.ekf_params.EKFParams.tied": "the six block values q1, q2, q3, r1, r2, r3 of the "
                                            "tied parametrisation (spec §2), in its order",
    "closed_loop.simulate_closed_loop": "robot, allocator, controller, reference, duration",
    "hinf.design.evaluate_design": "the gains and synthesize_pi's box (t1, t2) and c_max",
    "hinf.exact.closed_loop_transfers": "the structure, gains and one model (t1, t2)",
    "spacecraft.design.design_attitude_pd": "the identified box (t1, t2, c_max) and the inertia",
    "outputs.weighted_axes.WeightedFrameAxes.__init__": "model, frames, axes and weights",
}

#: Optional parameters that are still positional, in another helper's area this session (file
#: ownership of the brief): reported to the owner, who makes them keyword-only.
OWNER_TO_FIX = {
    "structured.paper.pi_problem": "hinf: xi, wd have defaults",
    "structured.paper.synthesize_pi_structured": "hinf: xi, wd have defaults",
    "structured.engine.Engine.__init__": "hinf: omega, eps, models have defaults",
    "structured.interconnect.Interconnection.__init__": "hinf: inputs, points have defaults",
    "structured.interconnect.Interconnection.closed_loop": "hinf: w_cols, rows, models have "
                                                           "defaults",
}
ALLOWED = KERNELS | PROBLEMS | OWNER_TO_FIX


def _public_modules() -> Iterator[Any]:
    yield overact_pin
    for info in pkgutil.walk_packages(overact_pin.__path__, "overact_pin."):
        if not any(part.startswith("_") for part in info.name.split(".")[1:]):
            yield importlib.import_module(info.name)


def _callables() -> Iterator[tuple[str, Callable[..., Any]]]:
    """``(dotted name without "overact_pin.", function)`` of every public function/method."""
    for module in _public_modules():
        prefix = module.__name__.removeprefix("overact_pin").lstrip(".")
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
                continue
            where = f"{prefix}.{name}" if prefix else name
            if inspect.isfunction(obj):
                yield where, obj
            elif inspect.isclass(obj):
                generated = dataclasses.is_dataclass(obj) and obj.__dataclass_params__.init
                for attr, member in vars(obj).items():
                    if attr.startswith("_") and attr != "__init__":
                        continue
                    if attr == "__init__" and generated:
                        continue
                    fn = getattr(member, "__func__", member)  # classmethod, staticmethod
                    if inspect.isfunction(fn):
                        yield f"{where}.{attr}", fn


def positional(fn: Callable[..., Any]) -> list[str]:
    """The positional-or-keyword parameters of ``fn``, ``self``/``cls`` left out."""
    return [p.name for p in inspect.signature(fn).parameters.values()
            if p.kind is inspect.Parameter.POSITIONAL_OR_KEYWORD and p.name not in ("self", "cls")]


def test_public_callables_take_keywords_after_the_first_few():
    offenders = {name: positional(fn) for name, fn in _callables()
                 if len(positional(fn)) > MAX_POSITIONAL and name not in ALLOWED}
    assert not offenders, f"make these keyword-only after {MAX_POSITIONAL}: {offenders}"


def test_the_scan_sees_functions_methods_and_classmethods():
    names = dict(_callables())
    assert {"kinematic.simulate_kinematic", "robot_spec.RobotSpec.from_cli",
            "allocators.make_allocator", "robot.model.Robot.from_urdf",
            "allocators.batch.LoopBatch.__init__"} <= set(names)
    assert "allocators.ekf_params.EKFParams.__init__" not in names  # generated by dataclass
    assert positional(names["kinematic.simulate_kinematic"]) == ["robot", "allocator", "q0"]
    assert positional(names["robot_spec.RobotSpec.from_cli"]) == ["urdf", "example"]

    def five(a, b, c, d, e=0):  # what the rule rejects
        return a

    assert len(positional(five)) > MAX_POSITIONAL

