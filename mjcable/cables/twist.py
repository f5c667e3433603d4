"""The chain's twist springs: :func:`add_twist_springs`.

A MuJoCo ball joint's spring is isotropic: its torque is ``-k r`` with ``r`` the joint's rotation
vector (``mju_subQuat`` of ``qpos`` and ``qpos_spring``, in the child body's frame). A round rod
resists twist less than bending (GJ = EI / (1 + nu), see :mod:`mjcable.cables.chain_params`),
so with the joints' stiffness set to the bending k_j each ball joint gets one actuator that adds
the torque ``(k_j - k_t) r_x`` about the capsule's axis (body x): the joint then resists
bending with k_j and twist with k_t, the diagonal stiffness of a discrete Cosserat rod in
rotation-vector strains, to first order in the joint's rotation (with k_t != k_j the exact
gradient of that energy differs from this torque by about r x (K r) / 2, second order).

The actuator is MuJoCo's own ``general`` actuator on the ball joint, gear (1, 0, 0): its length
is ``r_x`` (MuJoCo's ``mju_quat2Vel`` of the joint's quaternion, the rotation wrapped to
[-pi, pi]), its force ``bias = (k_j - k_t) * length`` with no gain, so ``ctrl`` has no effect.
MuJoCo evaluates it inside every step, at the step's positions, like its own explicit joint
springs (computed in C, it costs a fraction of what a Python force per step did).
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

#: The suffix of a twist spring's actuator name: joint ``cable/j3`` gets ``cable/j3_twist``.
SUFFIX = "_twist"


def add_twist_springs(
    spec: mujoco.MjSpec,
    joints: Sequence[str],
    bending: np.ndarray,
    twist: np.ndarray,
) -> list[str]:
    """Add to `spec` one twist-correcting actuator per ball joint of `joints` (by name), whose
    springs are `bending` (N m / rad, one per joint) and should resist twist with `twist`.
    Their spring reference must be the identity (mjchain builds rest angles into the body
    frames). Returns the actuators' names."""
    gain = np.asarray(bending, dtype=float) - np.asarray(twist, dtype=float)
    if gain.shape != (len(joints),):
        raise ValueError("add_twist_springs: one bending and one twist stiffness per joint")
    names = []
    for name, k in zip(joints, gain, strict=True):
        joint = spec.joint(name)
        if joint is None or joint.type != mujoco.mjtJoint.mjJNT_BALL:
            raise ValueError(f"add_twist_springs: joint {name!r} is not a ball joint")
        actuator = spec.add_actuator(
            name=name + SUFFIX, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT
        )
        actuator.gear[:6] = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # about the child body's x
        actuator.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        actuator.gainprm[0] = 0.0
        actuator.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        actuator.biasprm[:3] = [0.0, float(k), 0.0]
        actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        names.append(actuator.name)
    return names


def twist_actuator_ids(model: mujoco.MjModel, joints: Sequence[str]) -> np.ndarray:
    """The ids in `model` of the twist springs :func:`add_twist_springs` gave `joints`."""
    return np.array([model.actuator(name + SUFFIX).id for name in joints], dtype=int)
