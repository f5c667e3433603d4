"""The chain's twist springs against MuJoCo's own quaternion maths and a round rod's GJ."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from mjcable.cables.chain_params import ChainParams
from mjcable.cables.twist import add_twist_springs, twist_actuator_ids

_ONE_BALL = """
<mujoco>
  <option gravity="0 0 0"/>
  <worldbody>
    <body name="link">
      <joint name="j0" type="ball" stiffness="{k}"/>
      <geom type="capsule" fromto="0 0 0 0.1 0 0" size="0.01" mass="0.1"/>
      <body name="link2" pos="0.1 0 0">
        <joint name="j1" type="ball" stiffness="{k}"/>
        <geom type="capsule" fromto="0 0 0 0.1 0 0" size="0.01" mass="0.1"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def _model(k_b: float, k_t: float) -> mujoco.MjModel:
    """Two ball joints of bending stiffness `k_b` with twist springs for `k_t`."""
    spec = mujoco.MjSpec.from_string(_ONE_BALL.format(k=k_b))
    add_twist_springs(spec, ["j0", "j1"], np.full(2, k_b), np.full(2, k_t))
    return spec.compile()


def _quat(rotvec: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_axisAngle2Quat(q, rotvec / np.linalg.norm(rotvec), np.linalg.norm(rotvec))
    return q


def test_twist_springs_measure_the_rotation_vector_along_the_capsule():
    """Each spring's length is the x component (child frame) of its joint's rotation vector,
    for quaternions of either sign of w (the rotation wrapped to [-pi, pi])."""
    model = _model(1.0, 0.5)
    data = mujoco.MjData(model)
    ids = twist_actuator_ids(model, ["j0", "j1"])
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = rng.standard_normal((2, 4))
        q /= np.linalg.norm(q, axis=1, keepdims=True)  # either sign of w
        data.qpos[:] = q.ravel()
        mujoco.mj_forward(model, data)
        expected = []
        for quat in q:
            rotvec = np.zeros(3)
            mujoco.mju_subQuat(rotvec, quat, np.array([1.0, 0, 0, 0]))
            expected.append(rotvec[0])
        np.testing.assert_allclose(data.actuator_length[ids], expected, atol=1e-12)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_a_bent_or_twisted_joint_resists_with_bending_or_twist_stiffness(axis):
    """The static restoring torque of MuJoCo's spring plus the correction: -k_t alpha about the
    capsule's axis, -k_b beta about either bending axis, at a finite angle (0.4 rad)."""
    k_b, k_t = 2.0, 2.0 / 1.3
    model = _model(k_b, k_t)
    data = mujoco.MjData(model)
    rotvec = np.zeros(3)
    rotvec[axis] = 0.4
    data.qpos[:4] = _quat(rotvec)
    data.qpos[4:] = [1, 0, 0, 0]
    data.ctrl[:] = 5.0  # no gain: the springs ignore ctrl
    mujoco.mj_forward(model, data)
    torque = (data.qfrc_spring + data.qfrc_actuator)[:3]
    expected = np.zeros(3)
    expected[axis] = -(k_t if axis == 0 else k_b) * 0.4
    np.testing.assert_allclose(torque, expected, atol=1e-12)
    assert np.all(data.qfrc_actuator[3:] == 0.0)  # the straight joint feels nothing


def test_chain_twist_stiffness_is_gj_over_the_joint_spacing():
    """k_t = G J / l_j with G = E / (2 (1 + nu)), J = pi d^4 / 32, from the material alone."""
    E, d, nu = 120e6, 0.005, 0.38
    params = ChainParams(0.6, d, E, 0.03, segments=12, poisson_ratio=nu)
    G, J = E / (2 * (1 + nu)), math.pi * d**4 / 32
    np.testing.assert_allclose(params.twist_stiffness, G * J / params.joint_spacing, rtol=1e-12)
    with pytest.raises(ValueError, match="poisson_ratio"):
        ChainParams(0.6, d, E, 0.03, poisson_ratio=0.6)


def test_twist_springs_refuse_a_hinge():
    spec = mujoco.MjSpec.from_string(
        '<mujoco><worldbody><body><joint name="h" type="hinge"/><geom size="0.1"/></body>'
        "</worldbody></mujoco>"
    )
    with pytest.raises(ValueError, match="not a ball joint"):
        add_twist_springs(spec, ["h"], np.ones(1), np.ones(1))
    with pytest.raises(ValueError, match="not a ball joint"):
        add_twist_springs(spec, ["missing"], np.ones(1), np.ones(1))
