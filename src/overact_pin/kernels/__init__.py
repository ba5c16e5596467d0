"""Compiled kernels (numba) beside the numpy reference implementations.

Every kernel is a plain-loop transcription of a numpy implementation of the package and is
tested against it step by step (``tests/kernels/``). The modules import numba when they are
first imported; this package's ``__init__`` and :mod:`.backend` do not, so ``import
overact_pin`` stays free of numba (and of its ~0.5 s import). Kernels are compiled with
``cache=True``: the first use after an install compiles them (seconds), later processes load
them from numba's cache (``__pycache__`` beside these modules, or ``$NUMBA_CACHE_DIR``).
``benchmarks/bench_cold_start.py`` measures the cold start of ``reproduce`` (the README states
the figure): it compiles the manoeuvre kernel and its callees only (the closed-loop and design
stages run numpy, :data:`overact_pin.pipeline.stages.CLOSED_LOOP_BACKEND` and
:data:`~overact_pin.pipeline.stages.DESIGN_BACKEND`).

Modules
-------
backend
    ``"numba" | "numpy"`` selection, decided once per process (``backend_scope`` for a block);
    thread bound ``workers``.
ekf
    The EKF allocator step (any n, m): one filter, a batch (rows on threads), and the planar
    arm's kinematics plus the step in one call.
classical
    Pseudo-inverse, damped least squares (constant / Nakamura), the singularity-robust inverse
    with dither (Wie, Bailey & Heiberg 2001; the CMG cluster's classical law), gradient
    projection: single and batch forms.
planar
    Closed-form y, J, H of planar arms (revolute z joints, output ``"xy"``) over a batch.
chain
    The batched y, J, H of any serial chain (``Robot.kinematics_batch``'s pass, compiled): the
    numba batches of the open-loop driver use it.
maneuver
    The open-loop manoeuvre batch of one tuning generation (EKF, planar arm) as one kernel.
planar_dynamics
    Planar RNEA, forward dynamics and the closed loop's right-hand side.
threads
    Rows of the batch kernels split over Python threads (the kernels release the GIL).
dopri5
    The closed loop's Dormand–Prince 5(4) interval with the planar right-hand side inside (one
    call per control interval).
closed_loop
    The whole closed loop of a planar arm with the EKF allocator in one call.

What stays with Pinocchio, and why
----------------------------------
A kernel computes a model quantity only where it can do so exactly (a closed form checked
against Pinocchio to round-off when the tables are built, :func:`.planar.planar_geometry`,
:func:`.planar_dynamics.planar_inertia`):

- **planar arms**: y, J, H (``planar``) and M, C, g (``planar_dynamics``) are closed forms of
  the serial chain in the plane; they are computed in the kernels.
- **other serial chains** (the Panda, URDF chains in 3-D, prismatic or continuous joints):
  single-configuration y, J, H (``Robot.kinematics``) are Pinocchio calls; the batches
  (``Robot.kinematics_batch``) are closed forms of the serial chain built from Pinocchio's model
  (joint placements and axes, read once per robot, :mod:`overact_pin.robot.batch`), in numpy,
  compiled in ``chain`` for the numba batches of the open-loop driver
  (:func:`overact_pin.open_loop.batched.batch_kinematics`).
- **general outputs** (the CMG cluster's momentum output,
  :mod:`overact_pin.outputs.weighted_axes`): the single configuration is a Pinocchio call; the
  batch, a vectorised closed form (one rotation per gimbal axis), stays in numpy: 0.14 ms for
  1440 configurations against 9.7 ms for the compiled EKF batch step of the same rows (1.4 %),
  so a kernel would not show in a generation.
- **dynamics of every robot but the planar arms**: M(q), C(q, v), g(q) stay with Pinocchio
  (RNEA/ABA). Re-deriving 3-D spatial algebra, joint models and frame conventions would
  duplicate Pinocchio's model handling (a second source of truth that must be kept in step with
  every URDF feature), for a gain limited to the Python call overhead of one Pinocchio call per
  step (≈ 2–5 µs), not its arithmetic. The kernels take J and H as inputs
  (``ekf.ekf_step``/``ekf_batch``, ``classical.*``) and the manoeuvre batch of these robots
  keeps the numpy driver with the compiled allocator step and, for serial chains, the compiled
  kinematics.

The allocators' own arithmetic (the EKF, SVD-based pseudo-inverse and gradient projection,
damped least squares, the SR inverse with dither) is robot-independent and compiled for every
robot. The QP allocator is not: its single step is one DAQP call (compiled code already),
its batch is the package's active-set box-QP solver (:mod:`overact_pin.allocators.box_qp`),
which stays in numpy.
"""
