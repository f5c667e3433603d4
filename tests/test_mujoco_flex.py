"""The `mujoco-flex` plant: MuJoCo 4's 1-D flex rod built from the cable, its bending against
the documented rod energy and the closed forms, its grippers, and a short run."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from mjcable.cables import flex_rod
from mjcable.core.geometry import poses_from_shape
from mjcable.core.task import PlantMismatch, load_task
from mjcable.errors import ConfigError, TaskError
from mjcable.plants import make_plant
from mjcable.plants import mujoco_flex as F
from mjcable.runner import RunConfig, run_task
from mjcable.validation import cases as C
from mjcable.validation import references as ref

TASKS = Path(__file__).resolve().parents[1] / "tasks"
REPO_BENCHMARK = TASKS.parent / "benchmarks" / "reconfig-chain" / "tasks"


@pytest.fixture(scope="module")
def task():
    return load_task(TASKS / "bideform-tc1.toml")


def test_compiled_model_has_a_dim1_flex_with_the_expected_vertices(task):
    plant = F.MujocoFlexPlant(task, elements=20)
    m = plant.model
    assert m.nflex == 1 and int(m.flex_dim[0]) == 1
    # v_0 .. v_20 plus one ghost vertex behind each clamp
    assert int(m.flex_vertnum[0]) == 23 and int(m.flex_edgenum[0]) == 22
    assert m.flex_radius[0] == pytest.approx(0.5 * task.cable.diameter)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_DISCRETE
    assert m.neq == 1 and m.eq_type[0] == mujoco.mjtEq.mjEQ_FLEX
    # 19 free vertices with three slides each, two grippers with three joints each
    assert m.nv == 19 * 3 + 6
    paper = F.MujocoFlexPlant(task, elements=20, end_treatment="paper")
    assert int(paper.model.flex_vertnum[0]) == 21 and paper.model.nv == 17 * 3 + 6
    assert paper.vertices().shape == (21, 2)


def _rod_energy(x: np.ndarray, rest: np.ndarray, ei: float) -> float:
    """The documented discrete elastic rod energy, straight rest shape: sum over interior
    vertices of E I / (l0 + l1) |kb|^2, kb = 2 e0 x e1 / (|e0| |e1| + e0 . e1)."""
    total = 0.0
    for j in range(1, len(x) - 1):
        e0, e1 = x[j] - x[j - 1], x[j + 1] - x[j]
        kb = 2.0 * np.cross(e0, e1) / (np.linalg.norm(e0) * np.linalg.norm(e1) + e0 @ e1)
        total += ei / (rest[j - 1] + rest[j]) * float(kb @ kb)
    return total


@pytest.mark.parametrize("end", ["corrected", "paper"])
def test_bending_force_is_the_gradient_of_the_rod_energy_with_ei_from_e_and_d(end):
    cable = C.VALIDATION_CABLE
    p = flex_rod.RodParams.from_cable(cable, elements=6, end_treatment=end, damping=0.0)
    spec = mujoco.MjSpec()
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_DISCRETE
    spec.option.gravity = [0.0, 0.0, 0.0]
    h = flex_rod.add_rod(spec, p, "world", None)
    m = spec.compile()
    d = mujoco.MjData(m)
    d.qpos[:] = np.random.default_rng(3).normal(scale=0.01, size=m.nq)  # bent, out of plane too
    mujoco.mj_forward(m, d)
    x = d.flexvert_xpos.copy()
    rest = m.flexedge_length0.copy()
    ei = math.pi * cable.youngs_modulus * cable.diameter**4 / 64.0
    eps = 1e-7
    checked = 0
    for body in h.vertex_bodies:
        if body == "world":
            continue
        vert = int(np.flatnonzero(m.flex_vertbodyid == m.body(body).id)[0])
        for axis, c in enumerate("xyz"):
            xp, xm = x.copy(), x.copy()
            xp[vert, axis] += eps
            xm[vert, axis] -= eps
            force = -(_rod_energy(xp, rest, ei) - _rod_energy(xm, rest, ei)) / (2 * eps)
            got = d.qfrc_passive[m.joint(f"{body}_{c}").dofadr[0]]
            assert got == pytest.approx(force, rel=1e-5, abs=1e-9)
            checked += 1
    assert checked == 3 * len([b for b in h.vertex_bodies if b != "world"])


def test_small_load_cantilever_against_the_closed_form():
    """Measured at 20 elements: +0.125 % with corrected ends (second order), -7.4 % with the
    rigid first edge (first order); the continuum rod's P L^3 / (3 E I) computed here."""
    model = C.FlexRodModel()
    cable = C.VALIDATION_CABLE
    L, ei = cable.length, math.pi * cable.youngs_modulus * cable.diameter**4 / 64.0
    P = C.SMALL_LOAD * ei / L**2
    exact = P * L**3 / (3.0 * ei)
    tip = -model.cantilever(20, "corrected", "continuum", (0.0, -C.SMALL_LOAD))[-1, 1]
    assert tip / exact - 1.0 == pytest.approx(0.00125, abs=0.00005)
    assert model.last_strain < 1e-5
    tip = -model.cantilever(20, "paper", "continuum", (0.0, -C.SMALL_LOAD))[-1, 1]
    assert tip / exact - 1.0 == pytest.approx(-0.0737, abs=0.001)
    # a rod 1.5 times too stiff misses the closed form by far more than the bound
    stiff = C.FlexRodModel(stiffness_factor=1.5)
    tip = -stiff.cantilever(20, "corrected", "continuum", (0.0, -C.SMALL_LOAD))[-1, 1]
    assert abs(tip / exact - 1.0) > 0.3


def test_first_frequency_eigenproblem_and_time_history_agree():
    """Measured at 20 elements, corrected ends: omega_1 0.211 % below Euler-Bernoulli; the
    simulated, undamped tip history gives the eigenproblem's omega_1 to 1e-7."""
    model = C.FlexRodModel()
    cable = model.cable
    w_ref = ref.cantilever_frequencies(cable.bending_rigidity, cable.linear_density, cable.length)
    w = model.frequencies(20, "corrected", "continuum")
    assert w[0] / w_ref[0] - 1.0 == pytest.approx(-0.00211, abs=0.00005)
    w_sim, _ = model.simulated_frequencies(20, "corrected", "continuum", periods=6)
    assert w_sim[0] == pytest.approx(w[0], rel=1e-5)
    assert w_sim[1] == pytest.approx(w[1], rel=1e-4)


def test_the_rod_ends_follow_the_commanded_poses(task):
    plant = F.MujocoFlexPlant(task)
    m, d = plant.model, plant.data
    start = plant.poses()
    target = start + np.array([[0.01, -0.02, 0.15], [-0.03, 0.02, -0.2]])
    for k in range(1, 51):
        plant.move(start + (target - start) * k / 50, 0.01)
    np.testing.assert_array_equal(plant.poses(), target)
    verts = d.flexvert_xpos[: m.flex_vertnum[0]]  # ghost, v_0, ..., v_n, ghost
    for end, (tip, ghost) in enumerate(((1, 0), (-2, -1))):
        np.testing.assert_allclose(verts[tip, :2], target[end, :2], atol=1e-12)
        t = verts[ghost] - verts[tip] if end else verts[tip] - verts[ghost]
        assert math.atan2(t[1], t[0]) == pytest.approx(target[end, 2], abs=1e-9)
    points = plant.measure()
    np.testing.assert_allclose(points[[0, -1]], target[:, :2], atol=1e-12)
    diag = plant.diagnostics()
    assert diag["max_plane_deviation_m"] == 0.0
    assert diag["max_strain"] < 1e-4


def test_options_and_mismatch(task):
    with pytest.raises(ConfigError, match="elements"):
        make_plant("mujoco-flex", task, elements=2)
    with pytest.raises(ConfigError, match="end_treatment"):
        make_plant("mujoco-flex", task, end_treatment="grasp")
    with pytest.raises(TaskError, match="natural_curvature"):
        F.MujocoFlexPlant(task.with_mismatch(PlantMismatch(natural_curvature=0.03)))
    nominal = flex_rod.bending_stiffness(F.MujocoFlexPlant(task).model).copy()
    scaled = F.MujocoFlexPlant(task.with_mismatch(PlantMismatch(bending_scale=1.5)))
    np.testing.assert_allclose(flex_rod.bending_stiffness(scaled.model), 1.5 * nominal, rtol=1e-12)
    assert nominal.size == scaled.params.bending_vertices == 21


def test_a_shipped_task_runs_to_success_on_the_flex_rod(task):
    """Measured: e_mean 0.60 mm (equilibrium planner, 20 elements, corrected ends)."""
    summary = run_task(task, RunConfig(model="mujoco-flex")).summary
    assert summary["success"], summary["reason"]
    assert summary["e_mean_mm"] < 0.7
    assert summary["diagnostics"]["model"] == "mujoco-flex"
    assert summary["diagnostics"]["max_strain"] < 1e-4


def test_paper_ends_hold_the_first_edge_rigid(task):
    plant = F.MujocoFlexPlant(task, end_treatment="paper")
    target = plant.poses() + np.array([[0.0, 0.0, 0.2], [0.0, 0.0, 0.0]])
    plant.move(target, 0.3)
    v = plant.vertices()
    h = plant.params.spacing
    np.testing.assert_allclose(
        v[1], v[0] + h * np.array([math.cos(target[0, 2]), math.sin(target[0, 2])]), atol=1e-12
    )


def test_a_straight_rod_pushed_together_buckles_to_its_left():
    """Measured on bmdeform-tc1 (straight), ends 1 cm closer: it bows 45 mm toward +y; without
    the imperfection it stays straight and its edges shorten by 2 %."""
    task = load_task(TASKS / "bmdeform-tc1.toml")
    plant = F.MujocoFlexPlant(task)
    start = plant.poses()
    target = start - np.array([[0.0, 0.0, 0.0], [0.01, 0.0, 0.0]])
    for k in range(1, 101):
        plant.move(start + (target - start) * k / 100, 0.01)
    plant.move(target, 1.0)
    bow = plant.vertices()[:, 1] - start[0, 1]
    assert bow.max() > 0.04 and bow.min() > -1e-9
    assert plant.diagnostics()["max_strain"] < 1e-3


def test_the_rod_is_held_at_the_tasks_grasp_poses():
    # A task made on the chain gives its grasp angles (its end chords differ from them).
    path = sorted(REPO_BENCHMARK.glob("bench-bmdeform-c-to-s-*.toml"))[0]
    task = load_task(path)
    assert task.initial_poses is not None
    chords = poses_from_shape(task.initial)
    assert np.abs(chords[:, 2] - task.initial_poses[:, 2]).max() > 0.01
    plant = make_plant("mujoco-flex", task)
    np.testing.assert_allclose(plant.poses(), task.initial_poses, atol=1e-9)
