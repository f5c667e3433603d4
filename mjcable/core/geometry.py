"""Small planar geometry helpers shared by tasks, planners and plants.

Poses are arrays of shape (2, 3): one row (x, y, phi) per end-effector. As in the paper's
eqs. 6-7, end 1 holds c1 with the cable leaving along phi1 (c2 = c1 + l_s e(phi1)), end 2 holds
c_N with the cable arriving along phi2 (c_{N-1} = c_N - l_s e(phi2)).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def unit(angle: np.ndarray | float) -> np.ndarray:
    """e(phi) = (cos phi, sin phi), stacked along the last axis."""
    angle = np.asarray(angle, dtype=float)
    return np.stack([np.cos(angle), np.sin(angle)], axis=-1)


def wrap_angle(angle: np.ndarray | float) -> np.ndarray:
    """Wrap to (-pi, pi]."""
    return -((-np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi)


def wrap_angle_low(angle: Any) -> Any:
    """Wrap to [-pi, pi) (a float for a scalar): a tie at +-pi goes to -pi, where
    :func:`wrap_angle` gives +pi. The planners', the oracle's and the task checks' angle
    differences use this side (their results depend on it at a tie)."""
    wrapped = (np.asarray(angle, dtype=float) + np.pi) % (2.0 * np.pi) - np.pi
    return float(wrapped) if wrapped.ndim == 0 else wrapped


def quat_z(angle: float) -> np.ndarray:
    """The unit quaternion (w, x, y, z) of a rotation by `angle` (rad) about z."""
    return np.array([math.cos(0.5 * angle), 0.0, 0.0, math.sin(0.5 * angle)])


def poses_from_shape(points: np.ndarray) -> np.ndarray:
    """End-effector poses (2, 3) that hold a cable of this shape (eqs. 6-7 inverted)."""
    d1 = points[1] - points[0]
    d2 = points[-1] - points[-2]
    return np.array(
        [
            [points[0, 0], points[0, 1], np.arctan2(d1[1], d1[0])],
            [points[-1, 0], points[-1, 1], np.arctan2(d2[1], d2[0])],
        ]
    )


def clamped_points(poses: np.ndarray, l_s: float) -> np.ndarray:
    """(4, 2): c1, c2, c_{N-1}, c_N from poses (eqs. 6-7)."""
    p1, p2 = poses[0, :2], poses[1, :2]
    return np.array([p1, p1 + l_s * unit(poses[0, 2]), p2 - l_s * unit(poses[1, 2]), p2])


def segment_angles(points: np.ndarray) -> np.ndarray:
    """(N-1,) direction of each chord, unwrapped along the cable so neighbours differ by < pi."""
    d = np.diff(points, axis=0)
    return np.unwrap(np.arctan2(d[:, 1], d[:, 0]))


def resample_by_arclength(polyline: np.ndarray, n: int) -> np.ndarray:
    """n points spaced evenly by arc length along a polyline (its ends kept)."""
    seg = np.linalg.norm(np.diff(polyline, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    target = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(target, s, polyline[:, k]) for k in range(2)], axis=1)


def self_intersects(points: np.ndarray) -> bool:
    """Whether the polyline through `points` crosses or touches itself: any two non-adjacent
    chords that intersect (collinear overlaps and shared end points included)."""
    a, b = points[:-1, None, :], points[1:, None, :]  # chord i, as rows
    c, d = points[None, :-1, :], points[None, 1:, :]  # chord j, as columns

    def cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]

    o1, o2 = cross(b - a, c - a), cross(b - a, d - a)
    o3, o4 = cross(d - c, a - c), cross(d - c, b - c)
    # Straddling on both sides (or touching); the box test rejects collinear chords apart.
    low_ab, high_ab = np.minimum(a, b), np.maximum(a, b)
    low_cd, high_cd = np.minimum(c, d), np.maximum(c, d)
    boxes = np.all((low_ab <= high_cd) & (low_cd <= high_ab), axis=-1)
    hit = (o1 * o2 <= 0.0) & (o3 * o4 <= 0.0) & boxes
    m = len(points) - 1
    i, j = np.triu_indices(m, k=2)  # non-adjacent pairs only
    return bool(np.any(hit[i, j]))
