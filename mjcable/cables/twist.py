"""The chain's twist springs: :class:`TwistSprings`.

A MuJoCo ball joint's spring is isotropic: its torque is ``-k r`` with ``r`` the joint's rotation
vector (``mju_subQuat`` of ``qpos`` and ``qpos_spring``, in the child body's frame). A round rod
resists twist less than bending (GJ = EI / (1 + nu), see
:mod:`mjcable.cables.chain_params`), so with the joints' stiffness set to the bending k_j this
adds, before every physics step, the torque ``(k_j - k_t) r_x`` about the capsule's axis (body x):
the joint then resists bending with k_j and twist with k_t, the diagonal stiffness of a discrete
Cosserat rod in rotation-vector strains, to first order in the joint's rotation (with k_t != k_j
the exact gradient of that energy differs from this torque by about r x (K r) / 2, second order).
The torque is written to ``qfrc_applied`` and held over the step, like MuJoCo's own explicit
joint springs.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np


class TwistSprings:
    """Twist correction for the ball joints `joints` of `model` (found by name), whose springs
    are `bending` (N m / rad, one per joint) and should resist twist with `twist`. Their spring
    reference must be the identity (mjchain builds rest angles into the body frames)."""

    def __init__(
        self,
        model: mujoco.MjModel,
        joints: Sequence[str],
        bending: np.ndarray,
        twist: np.ndarray,
    ):
        qadr, dofs = [], []
        for name in joints:
            joint = model.joint(name)
            if int(joint.type[0]) != int(mujoco.mjtJoint.mjJNT_BALL):
                raise ValueError(f"TwistSprings: joint {name!r} is not a ball joint")
            qadr.append(int(joint.qposadr[0]))
            dofs.append(int(joint.dofadr[0]))  # the first dof: rotation about body x
        self._quat = np.asarray(qadr)[:, None] + np.arange(4)
        self._dofs = np.asarray(dofs)
        self.gain = np.asarray(bending, dtype=float) - np.asarray(twist, dtype=float)
        if self.gain.shape != (len(dofs),):
            raise ValueError("TwistSprings: one bending and one twist stiffness per joint")

    def twist_angles(self, data: mujoco.MjData) -> np.ndarray:
        """Each joint's rotation vector along its capsule (rad), as ``mju_quat2Vel`` gives it:
        2 atan2(|v|, w) v_x / |v| for the quaternion (w, v), taken with w >= 0 (the rotation
        wrapped to [-pi, pi])."""
        q = data.qpos[self._quat]
        w = q[:, 0]
        sin_half = np.sqrt(q[:, 1] ** 2 + q[:, 2] ** 2 + q[:, 3] ** 2)
        # (a vanishing rotation has v_x = 0 too: the floor only keeps the quotient finite)
        scale = np.arctan2(sin_half, np.abs(w)) / np.maximum(sin_half, 1e-300)
        return (2.0 * np.copysign(scale, w)) * q[:, 1]

    def apply(self, data: mujoco.MjData) -> None:
        """Write the correction torques for the current ``qpos`` into ``qfrc_applied``."""
        data.qfrc_applied[self._dofs] = self.gain * self.twist_angles(data)
