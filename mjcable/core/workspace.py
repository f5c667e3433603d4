"""The planar workspace the two KUKA iiwa 14 arms of the `mujoco-iiwa` scene reach, and the grasp
poses they can hold. A task run on `mujoco-iiwa` must lie in it (the plant's ``check_task``); the
benchmark generator keeps every path in it, so its tasks run on every plant.

Task coordinates are metres in the table-plane frame (x right, y away from the viewer); the scene
(`mjcable.plants.mujoco_iiwa`) hangs the arms' bases above (0.2, 0) (arm 1, cable end 1) and
(0.5, 0) (arm 2, end 2), so that every point of :data:`BOX` is within reach, and a test checks
that it is.

What the arms really follow (measured with the plant's own differential IK,
``mjcable.plants.iiwa.ik.DualArmIK``, kinematics only, targets moved at the planners' speed
limits of 0.03 m/s and 0.08 rad/s; "fails" = IK residual above 1 mm):

* One arm alone follows straight paths from the home poses to x = -0.05 m, y on a 0.1 m grid,
  phi in {0, +-0.8, +-1.6, +-2.4} within 0.02 mm (arm 1; the rest of that grid was not run),
  and both follow the generating paths of 52 `make-benchmark` tasks (every setup and family)
  within 0.02 mm. The analytic seed (a planar posture) misses some poses only for phi in
  2.36-2.88 rad, where joint 7 meets its limit.
* The arms keep each other at a distance (the IK's collision avoidance): grippers driven
  towards each other (3 centres x 3 heights x 3 chord directions x 4 end-angle pairs) fail
  from a gap of 0.17-0.27 m (median 0.22 m) where both arms started on their own side; of 138
  random two-arm moves in the box, the 59 that failed did so at a gap of 0.17-0.26 m, but one:
  end 1 far beyond its base (x 0.56 m) at phi 2.28 rad, 0.52 m from end 2.
* The starting posture depends on where each gripper starts: an arm whose initial target lies
  beyond its base towards the other arm (end 1 at x > 0.2, end 2 at x < 0.5) is seeded in its
  mirror posture, elbow towards the other arm, and fails even at a 0.36-0.5 m gap. Moving
  across later, from its own side, is fine.

:func:`pose_reachable` and :func:`poses_reachable` are conservative rules built on these
figures; a pair of poses that passes them can still fail on a path that brings the arms closer.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

#: Axis-aligned box in the task plane, metres: (x_min, x_max, y_min, y_max).
BOX = (-0.05, 0.75, -0.35, 0.35)

#: Task-plane (x, y) of the arms' bases (arm 1 holds end 1), as models/scene.xml places them.
ARM_BASES = ((0.2, 0.0), (0.5, 0.0))

#: Largest |phi| (rad, wrapped) a gripper may be asked to hold: 2.4 rad was followed from the
#: home poses everywhere on the measured grid, but one move to 2.28 rad far beyond the arm's
#: base failed, and the seed posture misses from 2.36 rad.
MAX_ABS_PHI = 2.0

#: Closest the two grippers may come, m: above the largest gap (0.27 m) at which the arms'
#: collision avoidance was seen to make the IK miss its targets.
MIN_GRIPPER_GAP = 0.30


def first_point_outside(points: np.ndarray) -> int | None:
    """Index of the first point outside :data:`BOX`, or None if all are inside."""
    x_min, x_max, y_min, y_max = BOX
    x, y = points[:, 0], points[:, 1]
    outside = (x < x_min) | (x > x_max) | (y < y_min) | (y > y_max)
    idx = np.flatnonzero(outside)
    return int(idx[0]) if idx.size else None


def describe() -> str:
    x_min, x_max, y_min, y_max = BOX
    return f"x in [{x_min}, {x_max}] m, y in [{y_min}, {y_max}] m"


def pose_reachable(end: int, pose: np.ndarray, start: bool = False) -> bool:
    """Whether the arm of cable end `end` (0 or 1) can hold the cable at `pose` (x, y, phi):
    the position inside :data:`BOX`, |phi| <= MAX_ABS_PHI; with `start` (the initial grasp,
    which decides the arm's posture), also on the arm's own side of its base (end 1 at
    x <= 0.2, end 2 at x >= 0.5)."""
    x_min, x_max, y_min, y_max = BOX
    x, y, phi = (float(v) for v in pose)
    if not (x_min <= x <= x_max and y_min <= y <= y_max):
        return False
    if abs(math.remainder(phi, 2.0 * math.pi)) > MAX_ABS_PHI:
        return False
    if start:
        base_x = ARM_BASES[end][0]
        return x <= base_x if end == 0 else x >= base_x
    return True


def poses_reachable(poses: np.ndarray, start: bool = False) -> bool:
    """:func:`pose_reachable` for both ends, and the grippers at least MIN_GRIPPER_GAP apart."""
    poses = np.asarray(poses, dtype=float).reshape(2, 3)
    if not all(pose_reachable(end, poses[end], start) for end in (0, 1)):
        return False
    return float(np.linalg.norm(poses[1, :2] - poses[0, :2])) >= MIN_GRIPPER_GAP


def check_task_inside(task: Any, plant: str) -> None:
    """Raise a TaskError naming the first point of the task's initial or desired shape outside
    :data:`BOX` (for a plant, named in the message, whose arms reach only the box)."""
    from mjcable.errors import TaskError

    for where, points in (("shape.initial", task.initial), ("shape.desired", task.desired)):
        bad = first_point_outside(points)
        if bad is not None:
            x, y = points[bad]
            raise TaskError(
                task.source,
                f"{where}[{bad}]",
                f"point ({x:.3f}, {y:.3f}) m is outside the arms' workspace {describe()} ({plant})",
            )
