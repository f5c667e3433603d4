"""The MuJoCo capsule chain (mjcable.cables.mjchain) and the `mujoco` plant with ideal grippers."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import textwrap

import mujoco
import numpy as np
import pytest
from scipy.optimize import minimize

from mjcable.cables import mjchain
from mjcable.cables.chain_params import ChainParams
from mjcable.core.geometry import poses_from_shape, unit
from mjcable.core.task import task_from_dict
from mjcable.errors import ConfigError, PlantFailure
from mjcable.plants import Plant, make_plant
from mjcable.plants.mujoco_cable import MujocoCablePlant

L, N = 0.7, 10
L_S = L / (N - 1)
CABLE = {
    "length": L,
    "points": N,
    "diameter": 0.004,
    "youngs_modulus": 100e6,
    "damping": 25.0,
    "linear_density": 0.02,
}
STRAIGHT = np.column_stack([np.linspace(0.0, L, N), np.zeros(N)])
#: The fast idealisation: hinges about the plane normal, floating, the paper's end capsules.
HINGE = {"planar": True, "on_table": False, "end_treatment": "paper"}


def make_task(initial: np.ndarray, plant: dict | None = None):
    data = {
        "name": "t",
        "setup": "BMDeform",
        "cable": dict(CABLE),
        "shape": {"initial": initial.tolist(), "desired": initial.tolist()},
    }
    if plant:
        data["plant"] = plant
    return task_from_dict(data)


def n_model_equilibrium(g1, g2, n: int = N) -> np.ndarray:
    """The paper's discrete elastica (eqs. 6-7 clamps, uniform joint springs) between two poses:
    minimise sum (theta_{i+1} - theta_i)^2 with the end point fixed."""
    g1, g2 = np.asarray(g1, float), np.asarray(g2, float)
    l_s = L / (n - 1)

    def full(th):
        return np.concatenate([[g1[2]], th, [g2[2]]])

    def points(th):
        d = l_s * unit(full(th))
        return np.vstack([g1[:2], g1[:2] + np.cumsum(d, axis=0)])

    res = minimize(
        lambda th: float(np.sum(np.diff(full(th)) ** 2)),
        np.linspace(g1[2], g2[2], n - 1)[1:-1],
        constraints=[{"type": "eq", "fun": lambda th: points(th)[-1] - g2[:2]}],
        method="SLSQP",
        options={"ftol": 1e-15, "maxiter": 500},
    )
    assert res.success, res.message
    return points(res.x)


CURVED = n_model_equilibrium((0.0, 0.0, 0.6), (0.5, 0.05, -0.5))


# ---------------------------------------------------------------------------------------------
# The chain builder


def _held_chain(params: ChainParams, points: np.ndarray):
    """A chain between two joint-driven grippers, laid along `points`."""
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.002
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    grips = []
    for e in (1, 2):
        body = spec.worldbody.add_body(name=f"g{e}")
        for axis in ([1, 0, 0], [0, 1, 0]):
            body.add_joint(type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis)
        body.add_joint(name=f"g{e}_phi", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1])
        body.mass, body.inertia = 100.0, [1.0, 1.0, 1.0]
        body.ipos, body.iquat = [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]
        body.explicitinertial = True
        grips.append(body)
    handles = mjchain.add_chain(spec, grips[0], params, points, holder="g2")
    model = spec.compile()
    data = mujoco.MjData(model)
    g = poses_from_shape(points)
    for e in (0, 1):
        adr = model.joint(f"g{e + 1}_phi").qposadr[0]
        data.qpos[adr - 2 : adr + 1] = g[e]
    mjchain.set_shape(model, data, handles)
    mujoco.mj_forward(model, data)
    return model, data, handles


@pytest.mark.parametrize("segments", [10, 20, 40])
def test_chain_builds_and_lies_along_the_shape(segments):
    params = ChainParams.from_cable(make_task(CURVED).cable, segments=segments)
    model, data, h = _held_chain(params, CURVED)
    assert len(h.bodies) == segments and len(h.joints) == segments - 1
    assert len(h.node_sites) == segments + 1
    assert model.njnt == 6 + segments - 1  # two 3-dof grippers + the ball joints
    for name in h.joints:
        assert model.joint(name).type == mujoco.mjtJoint.mjJNT_BALL
    chain_mass = sum(model.body(b).mass[0] for b in h.bodies)
    assert chain_mass == pytest.approx(CABLE["linear_density"] * L, rel=1e-12)
    pts = mjchain.chain_points(model, data, h)
    assert pts.shape == (segments + 1, 2)
    # rigid capsules of the documented lengths, ends on the task's end points and end angles
    np.testing.assert_allclose(np.linalg.norm(np.diff(pts, axis=0), axis=1), params.segment_lengths)
    np.testing.assert_allclose(pts[0], CURVED[0], atol=1e-12)
    np.testing.assert_allclose(pts[-1], CURVED[-1], atol=1e-9)
    g = poses_from_shape(CURVED)
    np.testing.assert_allclose(
        pts[1], pts[0] + params.segment_lengths[0] * unit(g[0, 2]), atol=1e-12
    )
    np.testing.assert_allclose(
        pts[-2], pts[-1] - params.segment_lengths[-1] * unit(g[1, 2]), atol=1e-9
    )
    # the weld is satisfied by the layout, and the measured N points follow the shape
    gap, angle = mjchain.end_gap(model, data, h)
    assert gap < 1e-9 and angle < 1e-6
    assert np.abs(mjchain.measure(model, data, h, N) - CURVED).max() < 0.01
    assert mjchain.plane_deviation(model, data, h) < 1e-12


def test_chain_params_validation_and_mapping():
    cable = make_task(STRAIGHT).cable
    p = ChainParams.from_cable(cable)
    ei = CABLE["youngs_modulus"] * math.pi * CABLE["diameter"] ** 4 / 64
    assert p.bending_rigidity == pytest.approx(ei)
    np.testing.assert_allclose(p.joint_stiffness, ei / (L / 20))
    paper = ChainParams.from_cable(cable, bending_law="paper")
    np.testing.assert_allclose(paper.joint_stiffness, 3 * ei / (L / 20))
    corr = ChainParams.from_cable(cable, end_treatment="corrected")
    assert corr.segment_lengths.sum() == pytest.approx(L)
    assert corr.segment_lengths[0] == pytest.approx(0.5 * L / 19)
    np.testing.assert_allclose(corr.joint_stiffness, ei / (L / 19))
    for bad in (
        {"segments": 2},
        {"bending_law": "x"},
        {"end_treatment": "x"},
        {"joint_factors": (1.0,)},
        {"damping": -1.0},
    ):
        with pytest.raises(ValueError):
            ChainParams.from_cable(cable, **bad)
    # [plant] mismatch: factors per chain joint, natural curvature kept as a curvature
    task = make_task(
        STRAIGHT,
        {"bending_scale": 2.0, "stiffness_scatter": 0.2, "natural_curvature": 0.05, "seed": 3},
    )
    q = ChainParams.from_task(task, segments=20)
    np.testing.assert_allclose(q.joint_factors, task.mismatch.joint_factors(19))
    np.testing.assert_allclose(q.rest_angle_array, 0.05 / L_S * (L / 20))
    np.testing.assert_allclose(q.joint_stiffness, ei / (L / 20) * task.mismatch.joint_factors(19))


def _cantilever(params: ChainParams, torque: float, seconds: float):
    """Root fixed, tip free, no gravity, a pure torque about z on the last capsule."""
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.002
    spec.option.gravity = [0.0, 0.0, 0.0]
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    h = mjchain.add_chain(spec, spec.worldbody.add_body(name="base"), params)
    model = spec.compile()
    data = mujoco.MjData(model)
    data.xfrc_applied[model.body(h.bodies[-1]).id, 5] = torque
    for _ in range(round(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)
    mujoco.mj_kinematics(model, data)
    xmat = data.xmat[model.body(h.bodies[-1]).id].reshape(3, 3)
    return mjchain.chain_points(model, data, h), math.atan2(xmat[1, 0], xmat[0, 0])


@pytest.mark.parametrize(
    "segments, law, ends",
    [
        (10, "continuum", "paper"),
        (20, "continuum", "paper"),
        (20, "continuum", "corrected"),
        (20, "paper", "paper"),
        (40, "continuum", "corrected"),
    ],
)
def test_joint_stiffness_from_a_cantilever_with_a_tip_torque(segments, law, ends):
    # A stiffer, shorter cable than the paper's so the cantilever settles in a few seconds.
    params = ChainParams(
        length=0.5,
        diameter=0.004,
        youngs_modulus=10e9,
        linear_density=0.02,
        segments=segments,
        bending_law=law,
        end_treatment=ends,
    )
    ei, length = params.bending_rigidity, params.length
    torque = 0.2 * ei / length  # tip rotation 0.2 rad for the continuum rod
    pts, rotation = _cantilever(params, torque, 5.0)
    # A pure end moment loads every joint with the same moment: joint angle = torque / k_j.
    law_factor = 1.0 if law == "continuum" else 3.0
    k = law_factor * ei / params.joint_spacing
    assert params.joint_stiffness == pytest.approx(np.full(segments - 1, k))
    expected_rotation = (segments - 1) * torque / k
    assert rotation == pytest.approx(expected_rotation, rel=1e-6)
    theta = np.arange(segments) * torque / k
    tip = (params.segment_lengths[:, None] * unit(theta)).sum(axis=0)
    np.testing.assert_allclose(pts[-1], tip, atol=1e-7)
    if law == "continuum" and ends == "corrected":
        # The half-length end capsules make the joints tile [0, L]: the continuum rod exactly,
        # a circular arc of radius EI / torque.
        assert rotation == pytest.approx(torque * length / ei, rel=1e-6)
        radius = ei / torque
        assert pts[-1, 1] == pytest.approx(radius * (1 - math.cos(length / radius)), rel=1e-5)
    if ends == "paper":
        # the first capsule is rigid in the clamp: the free length is L - l_j
        assert rotation == pytest.approx(
            torque * (length - params.joint_spacing) / (law_factor * ei)
        )


def test_rest_angles_and_joint_factors():
    base = dict(length=0.5, diameter=0.004, youngs_modulus=10e9, linear_density=0.02, segments=10)
    rest = np.linspace(-0.05, 0.1, 9)
    pts, rotation = _cantilever(ChainParams(**base, rest_angles=tuple(rest)), 0.0, 0.5)
    assert rotation == pytest.approx(rest.sum(), abs=1e-9)
    factors = np.linspace(0.5, 2.0, 9)
    params = ChainParams(**base, joint_factors=tuple(factors))
    torque = 0.1 * params.bending_rigidity / params.length
    _, rotation = _cantilever(params, torque, 5.0)
    k = params.bending_rigidity / params.joint_spacing
    assert rotation == pytest.approx(np.sum(torque / (k * factors)), rel=1e-6)


# ---------------------------------------------------------------------------------------------
# The plant


def test_plant_protocol_and_registry():
    task = make_task(CURVED)
    plant = make_plant("mujoco", task, **HINGE)
    assert isinstance(plant, MujocoCablePlant) and isinstance(plant, Plant)
    np.testing.assert_array_equal(plant.poses(), poses_from_shape(CURVED))
    m = plant.measure()
    assert m.shape == (N, 2) and m is not plant.measure()
    np.testing.assert_allclose(m[0], CURVED[0], atol=1e-12)
    np.testing.assert_allclose(m[-1], CURVED[-1], atol=1e-8)
    assert plant.time == 0.0
    plant.move(plant.poses(), 0.01)
    assert plant.time == pytest.approx(0.01)
    diag = plant.diagnostics()
    json.dumps(diag)
    for key in ("max_plane_deviation_m", "max_strain", "steps", "timestep", "segments"):
        assert key in diag
    assert diag["steps"] == 5 and diag["segments"] == 20 and diag["timestep"] == 0.002


def test_the_default_chain_twists_with_gj_and_the_hinge_chain_has_no_twist_springs():
    """A joint of the default chain twisted by 0.3 rad about its capsule resists with
    k_t = k_j / (1 + nu), bent by 0.3 rad with k_j (MuJoCo's spring plus the twist spring); the
    hinge chain has no twist springs (nothing to twist)."""
    task = make_task(STRAIGHT)
    plant = MujocoCablePlant(task, poisson_ratio=0.4)
    m, d = plant.model, plant.data
    k_j = float(plant.params.joint_stiffness[5])
    joint = m.joint(plant.handles.joints[5])
    adr, dof = int(joint.qposadr[0]), int(joint.dofadr[0])
    for axis, k in ((0, k_j / 1.4), (2, k_j)):
        quat = np.zeros(4)
        mujoco.mju_axisAngle2Quat(quat, np.eye(3)[axis], 0.3)
        d.qpos[adr : adr + 4] = quat
        mujoco.mj_forward(m, d)
        torque = (d.qfrc_spring + d.qfrc_actuator)[dof : dof + 3]
        np.testing.assert_allclose(torque, -0.3 * k * np.eye(3)[axis], rtol=1e-9, atol=1e-15)
    assert MujocoCablePlant(task, **HINGE).model.nu == 0


def test_plant_options_are_checked():
    task = make_task(STRAIGHT)
    for bad in (
        {"segments": 2},
        {"timestep": 0.0},
        {"bending_law": "stiff"},
        {"end_treatment": "x"},
        {"max_strain": -1},
        {"on_table": "yes"},
    ):
        with pytest.raises(ConfigError):
            MujocoCablePlant(task, **bad)


def _hold(plant, seconds: float) -> None:
    g = plant.poses()
    for _ in range(round(seconds / 0.01)):
        plant.move(g, 0.01)


def test_holds_the_straight_task_at_rest():
    plant = MujocoCablePlant(make_task(STRAIGHT), **HINGE)
    _hold(plant, 1.0)
    assert np.abs(plant.measure() - STRAIGHT).max() < 1e-9
    assert plant.diagnostics()["max_plane_deviation_m"] < 1e-9


def test_holds_a_curved_equilibrium_when_the_chain_is_the_tasks_model():
    # With M = N - 1 capsules of length l_s, "paper" ends and the continuum law the chain *is*
    # the N-point model the task's shape is an equilibrium of: it stays put (micrometres).
    plant = MujocoCablePlant(make_task(CURVED), segments=N - 1, **HINGE)
    _hold(plant, 1.5)
    assert np.abs(plant.measure() - CURVED).max() < 5e-5
    # A finer chain settles nearer the continuum elastica: ~8 mm from the 10-point shape.
    fine = MujocoCablePlant(make_task(CURVED), segments=20, **HINGE)
    _hold(fine, 1.5)
    assert 1e-3 < np.abs(fine.measure() - CURVED).max() < 0.02


def test_ideal_grippers_move_the_ends_exactly_and_the_cable_stays_in_plane():
    plant = MujocoCablePlant(make_task(CURVED), **HINGE)
    g0 = plant.poses()
    g1 = g0 + np.array([[0.03, -0.02, 0.25], [-0.05, 0.04, -0.3]])
    for i in range(1, 101):
        plant.move(g0 + (g1 - g0) * i / 100, 0.01)
        pts = mjchain.chain_points(plant.model, plant.data, plant.handles)
        g = plant.poses()
        # end 1 is a child of its gripper: exact; end 2 is welded: micrometres
        np.testing.assert_allclose(pts[0], g[0, :2], atol=1e-12)
        l0 = plant.params.segment_lengths[0]
        np.testing.assert_allclose(pts[1], g[0, :2] + l0 * unit(g[0, 2]), atol=1e-12)
        assert np.linalg.norm(pts[-1] - g[1, :2]) < 2e-5
    np.testing.assert_array_equal(plant.poses(), g1)
    m = plant.measure()
    np.testing.assert_allclose(m[0], g1[0, :2], atol=1e-12)
    np.testing.assert_allclose(m[-1], g1[1, :2], atol=2e-5)
    diag = plant.diagnostics()
    assert diag["max_plane_deviation_m"] < 1e-3
    assert diag["max_end_gap_m"] < 1e-4 and diag["max_end_angle_gap_rad"] < 2e-3
    assert diag["max_strain"] < 1e-3


def test_angles_go_the_short_way_round():
    plant = MujocoCablePlant(make_task(STRAIGHT))
    g = plant.poses()
    target = g.copy()
    target[1, 2] += 2 * math.pi + 0.01  # the same direction, plus a little
    plant.move(target, 0.05)
    np.testing.assert_array_equal(plant.poses(), target)
    assert plant.diagnostics()["max_joint_bend_rad"] < 0.05  # it did not whirl round


def test_on_table_rests_in_its_plane_with_friction():
    task = make_task(CURVED)
    plant = MujocoCablePlant(task, friction=0.5)
    g0 = plant.poses()
    _hold(plant, 0.2)
    rest = plant.measure()
    g1 = g0 + np.array([[0.0, 0.0, 0.0], [0.05, -0.05, 0.2]])
    for i in range(1, 51):
        plant.move(g0 + (g1 - g0) * i / 50, 0.01)
    for i in range(1, 51):
        plant.move(g1 + (g0 - g1) * i / 50, 0.01)
    _hold(plant, 0.2)
    diag = plant.diagnostics()
    assert diag["on_table"] and diag["friction"] == 0.5
    assert diag["max_plane_deviation_m"] < 1e-3
    assert plant.data.ncon > 0
    # friction: back at the same poses, the cable does not come back to the same shape
    assert np.abs(plant.measure() - rest).max() > 1e-4


def test_runs_are_deterministic():
    def run():
        plant = MujocoCablePlant(make_task(CURVED))
        g0 = plant.poses()
        for i in range(1, 41):
            plant.move(g0 + np.array([[0.01, 0.0, 0.1], [-0.02, 0.01, -0.2]]) * i / 40, 0.01)
        return plant.measure(), plant.data.qpos.copy()

    (m1, q1), (m2, q2) = run(), run()
    np.testing.assert_array_equal(m1, m2)
    np.testing.assert_array_equal(q1, q2)


def test_pulling_the_ends_apart_fails_with_a_reason():
    plant = MujocoCablePlant(make_task(STRAIGHT))
    g0 = plant.poses()
    g1 = g0 + np.array([[0.0, 0.0, 0.0], [0.2 * L, 0.0, 0.0]])
    with pytest.raises(PlantFailure) as info:
        for i in range(1, 101):
            plant.move(g0 + (g1 - g0) * i / 100, 0.01)
    reason = info.value.reason
    assert reason.startswith("overstretched: strain") and "gripper 2" in reason
    assert plant.time < 1.0  # caught early, not at the end of the pull
    with pytest.raises(PlantFailure) as again:  # refuses to go on
        plant.move(g0, 0.01)
    assert again.value.reason == reason
    assert plant.diagnostics()["failure"] == reason


def test_a_diverged_state_is_reported():
    plant = MujocoCablePlant(make_task(STRAIGHT))
    plant.data.qvel[plant.model.joint(plant.handles.joints[3]).dofadr[0]] = np.nan
    with pytest.raises(PlantFailure, match="^diverged: "):
        plant.move(plant.poses(), 0.01)


def test_plant_mismatch_reaches_the_joints():
    nominal = MujocoCablePlant(make_task(CURVED), **HINGE)
    _hold(nominal, 1.0)
    task = make_task(CURVED, {"natural_curvature": 0.1, "bending_scale": 1.5})
    plant = MujocoCablePlant(task, **HINGE)
    model, h = plant.model, plant.handles
    k = plant.params.joint_stiffness
    assert k[0] == pytest.approx(1.5 * plant.params.bending_rigidity / (L / 20))
    np.testing.assert_allclose([model.jnt_stiffness[model.joint(j).id] for j in h.joints], k)
    rest = 0.1 / L_S * (L / 20)  # the same rest curvature as the task's N-point model
    for b in h.bodies[1:]:
        np.testing.assert_allclose(
            model.body(b).quat, [math.cos(rest / 2), 0, 0, math.sin(rest / 2)]
        )
    # A uniform rest curvature and a stiffness scale only change the clamps' moments, never a
    # clamped equilibrium shape (the total turning between the clamps is fixed) ...
    _hold(plant, 1.0)
    assert np.abs(plant.measure() - nominal.measure()).max() < 1e-4
    # ... a scatter of the joint stiffnesses does.
    scattered = MujocoCablePlant(make_task(CURVED, {"stiffness_scatter": 0.5, "seed": 1}), **HINGE)
    _hold(scattered, 1.0)
    assert np.abs(scattered.measure() - nominal.measure()).max() > 1e-3


RENDER_SCRIPT = textwrap.dedent(
    """
    import numpy as np
    from tests.test_mujoco_cable import CURVED, make_task
    from mjcable.plants.mujoco_cable import MujocoCablePlant
    plant = MujocoCablePlant(make_task(CURVED))
    plain = plant.render(320, 240)
    img = plant.render(320, 240, {"desired": CURVED + [0.0, -0.1], "current": plant.measure()})
    assert img.shape == (240, 320, 3) and img.dtype == np.uint8, (img.shape, img.dtype)
    changed = (img != plain).any(axis=2)
    assert changed.sum() > 100, changed.sum()
    r, g, b = (img[changed].astype(float).mean(axis=0))
    assert g > r + 40, (r, g, b)  # green and cyan markers
    plant.close()
    print("ok")
    """
)


def test_render_draws_markers():
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    proc = subprocess.run(
        [sys.executable, "-c", RENDER_SCRIPT], cwd=root, env=env, capture_output=True, text=True
    )
    if proc.returncode != 0 and ("gl" in proc.stderr.lower() or "display" in proc.stderr.lower()):
        if "AssertionError" not in proc.stderr:
            pytest.skip(f"no off-screen OpenGL here: {proc.stderr.strip().splitlines()[-1]}")
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr


def test_grasp_end_treatment_holds_l_s_in_each_gripper():

    p = ChainParams(
        0.7, 0.004, 100e6, 0.02, segments=20, end_treatment="grasp", grasp_length=0.7 / 9
    )
    lengths = p.segment_lengths
    assert lengths.sum() == pytest.approx(0.7)
    assert lengths[0] == lengths[-1] == pytest.approx(0.7 / 9)
    k = p.joint_stiffness
    assert k[0] == pytest.approx(2 * k[1]) and k[-1] == pytest.approx(2 * k[1])
    with pytest.raises(ValueError, match="grasp_length"):
        ChainParams(0.7, 0.004, 100e6, 0.02, end_treatment="grasp", grasp_length=0.4)


def test_only_hinges_hold_a_floating_chain_in_its_plane():
    """A straight floating cable, its joints nudged at random (1 mrad/s), pushed together by
    0.1 m: with ball joints nothing brings it back to its plane (0.2 mm off it measured);
    hinges keep it there. On the table, gravity and contact do (test below)."""
    from conftest import TASKS

    from mjcable.core.geometry import poses_from_shape
    from mjcable.core.task import load_task
    from mjcable.plants.mujoco_cable import MujocoCablePlant

    task = load_task(TASKS / "bmdeform-tc1.toml")  # starts straight and taut
    assert np.ptp(task.initial[:, 1]) < 1e-9
    deviation = {}
    for planar in (True, False):
        plant = MujocoCablePlant(task, planar=planar, on_table=False, end_treatment="paper")
        dofs = plant._ball_dofs
        plant.data.qvel[dofs] = 1e-3 * np.random.default_rng(0).standard_normal(dofs.size)
        poses = poses_from_shape(task.initial)
        target = poses + [[0, 0, 0], [-0.1, 0, 0]]
        for k in range(1, 201):
            plant.move(poses + (target - poses) * k / 200, 0.01)
        deviation[planar] = plant.diagnostics()["max_plane_deviation_m"]
    assert deviation[True] < 1e-6
    assert deviation[False] > 1e-4


def _chain_to_a_raised_gripper(end_pitch: bool):
    """A straight 0.5 m planar chain from gripper 1 to gripper 2 held 0.5 mm above gripper 1's
    plane, 3 s without gravity: (weld gap, node positions)."""
    params = ChainParams(0.5, 0.004, 100e6, 0.02, segments=20)
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.002
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.gravity = [0.0, 0.0, 0.0]
    g1 = spec.worldbody.add_body(name="g1")
    spec.worldbody.add_body(name="g2", pos=[0.5, 0.0, 5e-4])  # the straight tip + 0.5 mm z
    handles = mjchain.add_chain(spec, g1, params, holder="g2")
    pitch = mjchain.make_planar(spec, handles, end_pitch=end_pitch)
    assert len(pitch) == (2 if end_pitch else 0)
    model = spec.compile()
    data = mujoco.MjData(model)
    for _ in range(1500):
        mujoco.mj_step(model, data)
    gap, _ = mjchain.end_gap(model, data, handles)
    return gap, data.site_xpos[mjchain.node_site_ids(model, handles)].copy()


def test_end_pitch_hinges_let_the_planar_chain_meet_a_gripper_out_of_its_plane():
    """Gripper 2 0.5 mm out of gripper 1's plane (an arm's tracking error): the planar chain is
    rigid out of its plane, so without the end pitch hinges the weld stays open by about that
    much (> 0.4 mm) and the tip stays in the plane; with them the chain tilts to meet the gripper
    (weld < 0.02 mm) and its in-plane shape is unchanged."""
    rigid_gap, rigid = _chain_to_a_raised_gripper(end_pitch=False)
    gap, tilted = _chain_to_a_raised_gripper(end_pitch=True)
    assert rigid_gap > 4e-4 and abs(rigid[-1, 2]) < 1e-6
    assert gap < 2e-5 and abs(tilted[-1, 2] - 5e-4) < 2e-5
    assert np.abs(tilted[:, :2] - rigid[:, :2]).max() < 1e-5
