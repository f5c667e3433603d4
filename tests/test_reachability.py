"""The oracle's models (mjcable.experiments.oracle) and the shipped tasks they vet
(mjcable.experiments.taskgen)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import TASKS

from mjcable.cables.statics import chain_statics
from mjcable.core.geometry import poses_from_shape, resample_by_arclength
from mjcable.core.task import PlantMismatch, load_task
from mjcable.experiments.oracle import arclength_weights, best_error


def test_arclength_weights_resample_an_equal_segment_polyline():
    rng = np.random.default_rng(3)
    angles = np.cumsum(rng.normal(scale=0.4, size=20))
    polyline = np.vstack([[0.0, 0.0], np.cumsum(0.035 * np.c_[np.cos(angles), np.sin(angles)], 0)])
    for n in (5, 10, 21):
        expected = resample_by_arclength(polyline, n)
        assert np.abs(arclength_weights(21, n) @ polyline - expected).max() < 1e-12


@pytest.mark.parametrize("name", ["bideform-tc4", "bmdeform-tc3"])
def test_mujoco_chain_settles_where_chain_statics_says(name):
    """The oracle's model of the chain is the chain: driven along the same pose path, the MuJoCo
    chain settles within 0.01 mm of chain_statics' equilibrium, while it is more than 5 mm from
    the 10-point desired shape at the desired poses."""
    from mjcable.plants.mujoco_cable import MujocoCablePlant

    task = load_task(TASKS / f"{name}.toml")
    plant = MujocoCablePlant(task, planar=True, on_table=False, end_treatment="paper")
    g0, g1 = poses_from_shape(task.initial), poses_from_shape(task.desired)
    for k in range(1, 201):
        plant.move(g0 + (g1 - g0) * k / 200, 0.02)
    plant.move(g1, 3.0)
    measured = plant.measure()

    statics = chain_statics(task)
    eq = statics.solve_from_points(g0, resample_by_arclength(task.initial, 21))
    for s in np.linspace(0.0, 1.0, 41)[1:]:
        eq = statics.continue_to(eq, g0 + (g1 - g0) * s)
    predicted = arclength_weights(21, task.cable.points) @ eq.points
    assert np.linalg.norm(measured - predicted, axis=1).max() < 1e-5
    assert np.linalg.norm(measured - task.desired, axis=1).max() > 5e-3


@pytest.mark.parametrize(
    "options, tolerance",
    [({"planar": True, "on_table": False}, 1e-5), ({"friction": 0.0}, 5e-5)],
    ids=["hinges", "ball-joints-on-a-frictionless-table"],
)
def test_corrected_chain_settles_where_its_statics_say(options, tolerance):
    """The same for the default's second-order ends (half-length end capsules): the chain in
    its plane settles within 0.01 mm of corrected_chain_statics' equilibrium, the default
    ball-joint chain on a frictionless table within 0.05 mm (measured 0.023: its contacts are
    soft), and the plant returns that model as its statics."""
    from mjcable.cables.statics import corrected_chain_statics
    from mjcable.plants.mujoco_cable import MujocoCablePlant

    task = load_task(TASKS / "bmdeform-tc3.toml")
    plant = MujocoCablePlant(task, **options)
    statics = plant.statics()
    reference = corrected_chain_statics(task)
    assert statics.n == reference.n == 39 and np.array_equal(statics.k, reference.k)
    g0, g1 = poses_from_shape(task.initial), poses_from_shape(task.desired)
    for k in range(1, 201):
        plant.move(g0 + (g1 - g0) * k / 200, 0.02)
    plant.move(g1, 3.0)
    measured = plant.measure()

    eq = statics.solve_from_points(g0, resample_by_arclength(task.initial, statics.n))
    for s in np.linspace(0.0, 1.0, 41)[1:]:
        eq = statics.continue_to(eq, g0 + (g1 - g0) * s)
    predicted = arclength_weights(statics.n, task.cable.points) @ eq.points
    assert np.linalg.norm(measured - predicted, axis=1).max() < tolerance
    # the chain's nodes are the odd model points; the even ones between them lie midway on
    # straight capsules
    mid = eq.points[2:-2:2]
    assert np.abs(mid - 0.5 * (eq.points[1:-3:2] + eq.points[3:-1:2])).max() < 1e-6


def test_chain_of_n_minus_1_capsules_is_the_planners_model():
    task = load_task(TASKS / "bideform-tc4.toml")
    assert best_error(task)["e_mean_mm"] < 1e-3
    assert best_error(task, chain_statics(task, task.cable.points - 1))["e_mean_mm"] < 1e-3
    # The 20-capsule chain cannot take the 10-point shape exactly, but close (taskgen's bound).
    gap = best_error(task, chain_statics(task))["e_mean_mm"]
    assert 0.1 < gap < 0.7


def test_chain_statics_carries_the_plants_scatter():
    """The oracle's model of the 20-capsule chain: 21 points L/20 apart; joint weights in the
    ratio of the chain's joint stiffnesses, 3 EI / l_j times the factor 1 + U(-0.3, 0.3) drawn
    for each of the 19 joints from the seed (the [plant] table's definition), so, normalised to
    mean 1, f_j / mean(f); rest angle: the N-point model's 0.03 rad per l_s is a curvature
    0.03 / l_s, so L/20 of cable bends 0.03 / l_s * L/20. All from numpy and the task's
    numbers, not from PlantMismatch or ChainParams."""
    mismatch = PlantMismatch(stiffness_scatter=0.3, natural_curvature=0.03, seed=0)
    task = load_task(TASKS / "bideform-tc1.toml").with_mismatch(mismatch)
    nominal = chain_statics(load_task(TASKS / "bideform-tc1.toml"))
    scattered = chain_statics(task)
    length = task.cable.length
    for model in (nominal, scattered):
        assert model.n == 21 and model.l_s == pytest.approx(length / 20, rel=1e-15)
    assert np.allclose(nominal.k, 1.0, rtol=0, atol=1e-15) and not np.any(nominal.gamma0)
    factors = 1.0 + np.random.default_rng(0).uniform(-0.3, 0.3, size=19)
    assert np.allclose(scattered.k, factors / factors.mean(), rtol=1e-12, atol=0)
    assert np.ptp(scattered.k) > 0.1  # a real scatter, not a near-uniform draw
    assert np.allclose(scattered.gamma0, 0.03 / task.cable.segment_length * length / 20)


def test_shipped_tasks_are_what_taskgen_makes():
    """`mjcable make-tasks` rebuilds tasks/ (to round-off), so the shipped files pass its checks:
    every desired shape away from a fold and, for BIDeform and BMDeform, within
    MAX_MODEL_GAP_MM of a shape the 20-capsule chain can take."""
    from mjcable.experiments.taskgen import make_tasks

    made = make_tasks()
    assert len(made) == 18
    for task in made:
        shipped = load_task(TASKS / f"{task.name}.toml")
        assert shipped.setup == task.setup
        assert shipped.expect_unreachable == task.expect_unreachable
        assert np.abs(shipped.initial - task.initial).max() < 1e-9
        assert np.abs(shipped.desired - task.desired).max() < 1e-9


def test_check_model_gap_refuses_a_shape_the_chain_cannot_take():
    from mjcable.experiments.taskgen import MAX_MODEL_GAP_MM, check_model_gap

    task = load_task(TASKS / "bideform-tc4.toml")
    assert check_model_gap(task) <= MAX_MODEL_GAP_MM
    # The same shape made sharper: a zig-zag of +-0.3 rad on the chords, re-chained at l_s.
    from mjcable.core.geometry import segment_angles

    angles = segment_angles(task.desired) + 0.3 * (-1.0) ** np.arange(task.cable.points - 1)
    l_s = task.cable.segment_length
    steps = l_s * np.c_[np.cos(angles), np.sin(angles)]
    sharp = np.vstack([task.desired[0], task.desired[0] + np.cumsum(steps, axis=0)])
    with pytest.raises(RuntimeError, match="cannot take the desired shape"):
        check_model_gap(replace(task, desired=sharp))


def test_the_oracle_does_not_stretch_the_cable():
    """uideform-tc2 with one arm: the shape model's stiff end spring would let an unconstrained
    optimum pull the grippers 9 cm beyond the cable's length; the oracle keeps the stretch
    within MAX_STRETCH_FRACTION * L (1e-5 L) and the error stays large."""
    from mjcable.experiments.oracle import MAX_STRETCH_FRACTION

    task = load_task(TASKS / "uideform-tc2.toml")
    best = best_error(task)
    assert best["stretch_m"] <= 1.1 * MAX_STRETCH_FRACTION * task.cable.length
    poses = np.array(best["poses"])
    assert np.linalg.norm(poses[1, :2] - poses[0, :2]) < task.cable.length
    assert best["e_mean_mm"] > 20.0


def test_error_bounds_come_from_the_plants_own_statics():
    from mjcable.experiments.oracle import error_bounds
    from mjcable.plants import make_plant

    task = load_task(TASKS / "bideform-tc4.toml")
    # The planner's own model: nothing to bound.
    assert error_bounds(task, make_plant("mass-spring", task).statics()) == {}
    hinge = {"planar": True, "on_table": False, "end_treatment": "paper"}
    assert error_bounds(task, make_plant("mujoco", task, segments=9, **hinge).statics()) == {}
    # A finer chain, and a scattered cable: the best any poses give on that plant.
    chain = error_bounds(task, make_plant("mujoco", task, **hinge).statics())["oracle_best"]
    assert 0.1 < chain["e_mean_mm"] < 0.7  # a gap, within taskgen's bound
    assert len(chain["shape"]) == task.cable.points  # observed at the task's N points
    mismatched = task.with_mismatch(PlantMismatch(stiffness_scatter=0.3, seed=0))
    scattered = error_bounds(mismatched, make_plant("mass-spring", mismatched).statics())
    assert scattered["oracle_best"]["e_mean_mm"] > 0.3
    # An unreachable task gets the planner-model bound as well.
    ui = load_task(TASKS / "uideform-tc2.toml")
    assert error_bounds(ui, None)["best_reachable"]["e_mean_mm"] > 5.0
    # On a table (the default) the chain's statics depend on its friction history: no oracle.
    assert make_plant("mujoco", task).statics() is None


def test_oracle_over_seeds_varies_with_the_draw_and_vanishes_without_scatter():
    from mjcable.experiments.batch_report import seed_table
    from mjcable.experiments.oracle import oracle_over_seeds

    task = load_task(TASKS / "bmdeform-tc5.toml")
    uniform = PlantMismatch(bending_scale=1.5, natural_curvature=0.03, seed=0)
    assert oracle_over_seeds(task, uniform, range(3)).max() < 1e-3  # changes no clamped shape
    mismatch = replace(uniform, stiffness_scatter=0.3)
    scattered = oracle_over_seeds(task, mismatch, range(3))
    assert scattered.min() > 0.05 and np.ptp(scattered) > 0.05
    table = seed_table([str(TASKS / "bmdeform-tc5.toml")], mismatch, range(3))
    assert "| bmdeform-tc5 |" in table and "3/3" in table


@pytest.mark.parametrize("model", ["mass-spring", "mujoco"])
def test_the_oracle_follows_a_generated_tasks_path(model):
    """On its generating model, the oracle reaches a generated task's desired shape (the end of
    its generating path, one of the oracle's starts) to within 0.01 mm."""
    from mjcable.experiments import benchgen

    tasks, _ = benchgen.make_benchmark(
        2, 3, setups=("BMDeform",), families=("inversion", "rotation"), model=model
    )
    for task in tasks:
        statics = benchgen.statics_for(task.cable, model).model
        best = best_error(task, statics)
        assert best["e_mean_mm"] < 0.01, task.name
        assert np.linalg.norm(np.array(best["shape"]) - task.desired, axis=1).max() < 1e-5
