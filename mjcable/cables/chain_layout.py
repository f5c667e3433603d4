"""Laying the MuJoCo capsule chain (:mod:`mjcable.cables.mjchain`) along a planar polyline: the
capsules' directions (:func:`layout_angles`), its joints' turning angles, and the tiny
imperfection that makes a straight chain buckle the same way every run.
"""

from __future__ import annotations

import math

import numpy as np

from mjcable.cables.chain_params import ChainParams
from mjcable.core.geometry import wrap_angle


def layout_angles(
    params: ChainParams,
    points: np.ndarray,
    end_angles: tuple[float, float] | None = None,
    *,
    tol: float = 1e-12,
) -> np.ndarray:
    """(M,) directions of the capsules that lay the chain along `points` (K >= 2, any planar
    frame, absolute angles in that frame).

    The end capsules point along `end_angles` (default: the polyline's first and last chords,
    i.e. the grippers' phi of :func:`~mjcable.core.geometry.poses_from_shape`); the interior ones
    start from the polyline resampled at the chain's node arc lengths and are corrected, by the
    smallest change (Gauss-Newton, minimum norm), so that the chain's tip lands exactly on the
    polyline's last point. Raises ValueError if the ends are farther apart than the chain spans.
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2 or not np.all(np.isfinite(pts)):
        raise ValueError("layout_angles: expected a (K >= 2, 2) array of finite points")
    lengths = params.segment_lengths
    if end_angles is None:
        d1, d2 = pts[1] - pts[0], pts[-1] - pts[-2]
        end_angles = (math.atan2(d1[1], d1[0]), math.atan2(d2[1], d2[0]))
    chord = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    total = chord.sum()
    s_nodes = np.concatenate([[0.0], np.cumsum(lengths)]) * (total / params.length)
    s_pts = np.concatenate([[0.0], np.cumsum(chord)])
    ref = np.stack([np.interp(s_nodes, s_pts, pts[:, i]) for i in range(2)], axis=1)
    d = np.diff(ref, axis=0)
    theta = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    theta[0] = end_angles[0] + 2 * np.pi * np.round((theta[0] - end_angles[0]) / (2 * np.pi))
    theta = theta[0] + np.concatenate([[0.0], np.cumsum(wrap_angle(np.diff(theta)))])
    theta[-1] = theta[-2] + wrap_angle(end_angles[1] - theta[-2])
    target = pts[-1] - pts[0]
    ref_inner = theta[1:-1].copy()
    for _ in range(50):
        tip = (lengths[:, None] * np.stack([np.cos(theta), np.sin(theta)], axis=1)).sum(axis=0)
        r = target - tip
        if np.linalg.norm(r) <= tol * params.length:
            break
        inner = theta[1:-1]
        jac = np.stack([-lengths[1:-1] * np.sin(inner), lengths[1:-1] * np.cos(inner)])  # (2, M-2)
        jjt = jac @ jac.T + 1e-12 * params.length**2 * np.eye(2)
        # Minimum-norm step towards the reference that satisfies the linearised closure.
        rhs = r + jac @ (inner - ref_inner)
        theta[1:-1] = ref_inner + jac.T @ np.linalg.solve(jjt, rhs)
    tip = (lengths[:, None] * np.stack([np.cos(theta), np.sin(theta)], axis=1)).sum(axis=0)
    gap = float(np.linalg.norm(target - tip))
    if gap > 1e-6 * params.length:
        raise ValueError(
            f"layout_angles: cannot lay a {params.length:.4g} m chain with these end angles "
            f"between points {np.linalg.norm(target):.4g} m apart (closure gap {gap * 1e3:.3f} mm)"
        )
    return theta


def joint_angles(theta: np.ndarray) -> np.ndarray:
    """(M-1,) turning angle at each joint from (M,) capsule directions."""
    return wrap_angle(np.diff(theta))


#: Amplitude (rad per joint) of :func:`imperfection`.
IMPERFECTION = 1e-5


def imperfection(params: ChainParams, angles: np.ndarray) -> np.ndarray:
    """`angles` plus, where the chain is exactly straight (all angles below 1e-9 rad), tiny
    joint angles in the shape of the first clamped-clamped buckling mode's
    curvature, cos(2 pi s / L), amplitude :data:`IMPERFECTION` (about a micrometre of shape).

    A perfectly straight simulated cable that is pushed together never buckles: nothing breaks
    its symmetry, and the compression goes into the end weld instead (seen: 4 mm of weld gap on
    a straight task). A real cable is never perfectly straight; this stands for that, and makes
    it buckle the same way every run (toward +y when the cable runs along +x)."""
    angles = np.asarray(angles, dtype=float)
    if np.abs(angles).max(initial=0.0) >= 1e-9:
        return angles
    s = np.cumsum(params.segment_lengths)[:-1]
    return angles + IMPERFECTION * np.cos(2.0 * np.pi * s / params.length)
