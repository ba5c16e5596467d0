"""The compiled path of the open-loop manoeuvres: the planar arm's EKF, with trajectories.

With the numba backend, the EKF on a planar arm under the radius rule runs the tuning's
manoeuvre kernel (:func:`overact_pin.kernels.maneuver.planar_maneuvers`), which steps as the
compiled single filter does: a replay of a tuned point gives the tuning's numbers bit for bit.

Example
-------
>>> from overact_pin import Robot, make_allocator
>>> from overact_pin.maneuvers import ManeuverSuite
>>> robot, suite = Robot.planar_3r(), ManeuverSuite(n_directions=2)
>>> alloc = make_allocator("pinv", robot)
>>> planar_runs(robot, alloc, suite.directions(2), suite, radius=1.194) is None  # not the EKF
True
"""

from __future__ import annotations

import numpy as np

from .._validation import FloatArray
from ..allocators.base import Allocator
from ..maneuvers import ManeuverSuite
from ..robot import Robot
from .runs import REASON_DTYPE, Runs


def planar_runs(robot: Robot, alloc: Allocator, directions: FloatArray, suite: ManeuverSuite,
                *, radius: float) -> Runs | None:
    """Run the compiled EKF of a planar arm: the tuning's manoeuvre kernel, with trajectories.

    ``None`` unless ``alloc`` is the EKF with the numba backend on a planar arm. ``radius`` is
    the radius rule's sphere (the caller applies this path under that rule only). The end
    reasons are the radius rule's: ``"envelope"`` where the sphere was reached, ``"failed"``
    where a value went non-finite or the monitor failed, else ``"t_max"``.
    """
    if alloc.name != "ekf" or getattr(alloc, "backend", "numpy") != "numba":
        return None
    from ..kernels.planar import planar_geometry_or_none

    geom = planar_geometry_or_none(robot)
    if geom is None:
        return None
    from ..kernels.maneuver import planar_maneuvers

    R = len(directions)
    k = planar_maneuvers(robot, [alloc.params] * R, directions,  # type: ignore[list-item]
                         suite, geometry=geom, radius=radius, workers=1, record=True)
    failed = ~(np.asarray(k.finite, dtype=bool) & np.asarray(k.stable, dtype=bool))
    reason = np.where(np.asarray(k.reached, dtype=bool), "envelope",
                      np.where(failed, "failed", "t_max")).astype(REASON_DTYPE)
    return Runs(n_steps=k.n_steps, reached=k.reached,
                deviation_deg=np.degrees(np.arccos(np.clip(k.min_cos, -1.0, 1.0))),
                time=k.time, p_eig_min=k.p_eig_min, p_eig_max=k.p_eig_max, finite=k.finite,
                stable=k.stable, end_reason=reason, q=k.q, y=k.y)


__all__ = ["planar_runs"]
