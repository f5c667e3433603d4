"""The planar workspace every task must lie in: the region of the table plane that both KUKA
iiwa 14 arms of the `mujoco-iiwa` scene reach with the gripper pointing down.

Task coordinates are metres in the table-plane frame (x right, y away from the viewer); the scene
(`mjcable.plants.mujoco_iiwa`) places its arm bases so that every point of this box is reachable,
and a test checks that it is.
"""

from __future__ import annotations

import numpy as np

#: Axis-aligned box in the task plane, metres: (x_min, x_max, y_min, y_max).
BOX = (-0.05, 0.75, -0.35, 0.35)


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
