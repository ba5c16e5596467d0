"""The one robot interface of overact_pin: a Pinocchio model seen through ``y, J, T, M, C``.

Every stage (allocators, simulations, tuning, identification, validation) asks a :class:`Robot`
for the controlled output ``y = h(q)``, its Jacobian ``J``, its kinematic Hessian ``T`` and the
rigid-body dynamics ``M, C``; none of them touches Pinocchio. A robot is swapped by constructing
another :class:`Robot`.

Conventions
-----------
- ``q`` (n,) [rad or m] holds one coordinate per actuated joint, in chain order: plain angles for
  revolute *and* continuous joints (a continuous joint's Pinocchio ``(cos, sin)`` pair is built
  internally), displacements for prismatic joints. ``v`` (n,) are the joint rates.
- The output is the linear part of the end-effector frame's position, expressed in the world
  axes with the frame's origin as reference point (Pinocchio's ``LOCAL_WORLD_ALIGNED``), reduced
  to the selected rows: ``"xy"`` = rows (0, 1), m = 2; ``"position"`` = rows (0, 1, 2), m = 3; or
  an explicit list of rows.
- Actuated joints are the joints that move the end-effector frame (its support chain). Every other
  joint (a gripper's fingers, another branch) is locked at its neutral position with Pinocchio's
  ``buildReducedModel``; its bodies stay in the dynamics, rigidly attached.
- ``H[i, j, k] = ∂²y_i / ∂q_j ∂q_k`` (m, n, n), symmetric in (j, k).
- Arrays returned by the single-configuration methods are fresh (never views of the robot's
  Pinocchio data, nor of the input); a Robot is not thread-safe (it owns one ``pin.Data``), use
  one per thread or process (it pickles).

Speed
-----
The single-configuration methods are the allocators' hot path: an input that already is a finite
float64 ndarray of the right shape is passed to Pinocchio as is (a check of well under a
microsecond); anything else goes through the full validation and conversion. See
``benchmarks/bench_robot.py`` for the cost against the bare Pinocchio calls.

Files
-----
- :mod:`.model`: the :class:`Robot` class; :mod:`.coordinates`: plain q ↔ Pinocchio q;
  :mod:`.dynamics`: M, C, g, ABA, RNEA; :mod:`.batch`: the batched forward kinematics;
  :mod:`.loading`: URDF / example-robot-data loading, joint kinds, reduction to the chain;
  :mod:`.chains`: which chain (the default end effector), locked root and branches;
  :mod:`.output`: row selections; :mod:`.resources`: shipped URDFs; :mod:`.workspace`: start
  configuration and reach estimates.

Example
-------
>>> import numpy as np
>>> from overact_pin import Robot
>>> robot = Robot.planar_3r()
>>> robot.n, robot.m, robot.reach
(3, 2, 1.2)
>>> q0 = np.array([5 * np.pi / 6, 2 * np.pi / 3, 2 * np.pi / 3])
>>> y, J, H = robot.kinematics(q0)
>>> (np.round(J, 4) + 0.0).tolist()  # + 0.0 turns -0.0 into 0.0
[[0.0, 0.2, -0.2], [0.0, 0.3464, 0.3464]]
"""

from .model import Robot
from .output import OUTPUT_ROWS, OutputSpec
from .resources import shipped_urdf
from .workspace import default_q0, envelope_distances, envelope_is_ball, workspace_radius

__all__ = ["OUTPUT_ROWS", "OutputSpec", "Robot", "default_q0", "envelope_distances",
           "envelope_is_ball", "shipped_urdf", "workspace_radius"]
