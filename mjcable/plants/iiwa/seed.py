"""The analytic seed of the IK: a closed-form joint configuration of one iiwa 14 for a planar
tcp pose (tool axis down, cable along phi).

The planar posture keeps joints 3 and 5 at zero, so joints 2, 4 and 6 bend about parallel axes
in the vertical plane through the base axis and the wrist: a two-link problem (upper arm and
forearm) for the wrist point, the elbow raised on the target's side (so the two arms' elbows
point away from each other), joint 6 keeping the tool axis vertical, joint 7 setting the yaw.
Joint 1 has two mirror branches half a turn apart (+1: towards the target, -1: away from it,
the arm bent backwards).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from mjcable.core.geometry import wrap_angle

#: Link lengths of the iiwa 14 (m): base to shoulder (joint 2), shoulder to elbow (joint 4),
#: elbow to wrist (joint 6), wrist to flange (attachment_site).
SHOULDER, UPPER, FORE, WRIST = 0.36, 0.42, 0.40, 0.126
#: Flange to tcp along the tool axis (models/gripper.xml).
TCP = 0.1

#: The tool yaw of one arm's planar posture on one branch: a0 + s1 * q1 + s7 * q7, as (a0, s1, s7).
Yaw = tuple[float, float, float]
#: Per arm, the :data:`Yaw` of branch +1 and of branch -1.
YawModel = list[list[Yaw]]


def fit_yaw_model(model: mujoco.MjModel, qadr: np.ndarray, tcp: list[int]) -> YawModel:
    """Per arm (qpos addresses ``qadr[7 i : 7 i + 7]``, tcp site ``tcp[i]``) and mirror branch
    (+1, -1), the tool yaw of the planar posture as a0 + s1 * q1 + s7 * q7 (found by forward
    kinematics; exact because joints 2, 4 and 6 then bend about parallel axes and the tool
    axis is along joint 1's)."""
    data = mujoco.MjData(model)
    out = []
    for i in range(2):
        adr = qadr[7 * i : 7 * i + 7]
        branches = []
        for b in (1.0, -1.0):

            def yaw(q1: float, q7: float, adr=adr, i=i, b=b) -> float:
                data.qpos[:] = 0.0
                # A planar posture as arm_seed() builds it (q2 = 0.5, forearm at 0.2 rad).
                data.qpos[adr] = (q1, b * 0.5, 0.0, b * 0.3, 0.0, -b * 0.2, q7)
                mujoco.mj_kinematics(model, data)
                rot = data.site_xmat[tcp[i]].reshape(3, 3)
                return math.atan2(rot[1, 0], rot[0, 0])

            a0 = yaw(0.0, 0.0)
            s1 = float(np.sign(wrap_angle(yaw(0.1, 0.0) - a0)))
            s7 = float(np.sign(wrap_angle(yaw(0.0, 0.1) - a0)))
            branches.append((a0, s1, s7))
        out.append(branches)
    return out


def planar_arm(w: np.ndarray, elbow: float) -> tuple[float, float, float]:
    """For the wrist point `w` in the base frame: the azimuth theta of the wrist about the
    base axis, the shoulder angle q2 and the forearm's angle from the base axis (rad). The
    elbow is raised on the target's side for `elbow` = 1 (-1: the other side); a wrist out of
    reach gets the stretched arm pointing at it."""
    theta = math.atan2(w[1], w[0])
    r, z = math.hypot(w[0], w[1]), w[2] - SHOULDER
    d = min(math.hypot(r, z), UPPER + FORE - 1e-6)
    alpha = math.atan2(r, z)
    cos_b = (UPPER**2 + d**2 - FORE**2) / (2.0 * UPPER * d)
    q2 = alpha + elbow * math.acos(min(1.0, max(-1.0, cos_b)))
    fore = math.atan2(r - UPPER * math.sin(q2), z - UPPER * math.cos(q2))
    return theta, q2, fore


def arm_seed(
    pose: np.ndarray,
    base: tuple[np.ndarray, np.ndarray],
    plane_z: float,
    branches: list[Yaw],
    near: np.ndarray,
    limits: tuple[np.ndarray, np.ndarray],
    margin: float,
    elbow: float,
) -> np.ndarray:
    """The 7 joints of one arm that put its tcp at the planar `pose` (x, y, phi) in the plane
    z = `plane_z` when reachable: the planar solution (:func:`planar_arm`) on the mirror branch
    within `limits` (lower, upper; less `margin`) whose joints 1 and 7 are closest to `near`'s.
    `base` is the arm base's world position and rotation matrix, `branches` its
    :data:`Yaw` per branch (:func:`fit_yaw_model`)."""
    lo, hi = limits
    pb, rb = base
    wrist = np.array([pose[0], pose[1], plane_z + WRIST + TCP])
    theta, q2, fore = planar_arm(rb.T @ (wrist - pb), elbow)
    best, best_cost = None, math.inf
    for b, (a0, s1, s7) in zip((1.0, -1.0), branches, strict=True):
        q1 = float(wrap_angle(theta if b > 0 else theta + math.pi))
        q7 = float(wrap_angle(s7 * (pose[2] - a0 - s1 * q1)))
        joints = np.array([q1, b * q2, 0.0, -b * (fore - q2), 0.0, -b * fore, q7])
        inside = np.all(joints >= lo + margin) and np.all(joints <= hi - margin)
        cost = abs(float(wrap_angle(q1 - near[0]))) + abs(q7 - near[6])
        cost += 0.0 if inside else 100.0
        if cost < best_cost:
            best, best_cost = joints, cost
    return best
