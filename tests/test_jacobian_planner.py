"""The model-free `jacobian` planner: its Jacobian estimate against the exact one on a cable that
holds still, its bounds and limits, its options, and what it reaches on the mass-spring cable."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import TASKS
from qs_plant import QuasiStaticPlant

from mjcable.core.geometry import poses_from_shape
from mjcable.core.task import load_task
from mjcable.errors import ConfigError
from mjcable.planners import PlannerContext, make_planner
from mjcable.planners.jacobian import JacobianPlanner
from mjcable.runner import RunConfig, run_task


def _setup(name: str, **options):
    """A quasi-static plant (the cable is at its elastica equilibrium for every pose, so its
    true Jacobian is the model's, exact) and a jacobian planner reset on it."""
    task = load_task(TASKS / f"{name}.toml")
    plant = QuasiStaticPlant(task)
    ctx = PlannerContext.from_task(task)
    planner = make_planner("jacobian", ctx, **options)
    planner.reset(plant.measure(), plant.poses())
    return task, plant, ctx, planner


def _explore(plant, planner) -> int:
    """Follow the planner's exploration on the plant; returns the steps it took."""
    poses, steps = plant.poses(), 0
    while planner.queue:
        poses = planner.plan(plant.measure(), poses, plant.measure())
        plant.move(poses, 0.01)
        steps += 1
    planner.observe(plant.measure(), poses)  # the sample after the last step closes the fit
    assert not planner.exploring
    return steps


def _error(planner, plant) -> float:
    """Relative Frobenius error of the estimate's free columns, both in one step's bound."""
    free, bound = planner.free, planner.bound
    true = plant.model.jacobian(plant.eq)[:, free] * bound[free]
    return float(np.linalg.norm(planner.jac_scaled - true) / np.linalg.norm(true))


@pytest.mark.parametrize("name", ["bideform-tc1", "bmdeform-tc2", "uideform-tc5"])
def test_exploration_recovers_the_true_jacobian_of_a_still_cable(name):
    task, plant, ctx, planner = _setup(name)
    start = plant.poses()
    steps = _explore(plant, planner)
    assert steps == 4 * 5 * int(task.dof.sum())  # one 20-step doublet per free coordinate
    assert np.array_equal(plant.poses(), start)  # every doublet ends where it started
    # A doublet's slope is a central difference over +-5 steps (+-1.5 mm, +-4 mrad).
    assert _error(planner, plant) < 0.01
    assert np.all(planner.jacobian[:, ~task.dof.ravel()] == 0.0)


def _ramps(plant, planner, rng, count: int, length: int) -> list[float]:
    """Steady ramps out along random scaled directions and back to the start pose; the
    estimate's error after each return."""
    base = plant.poses().ravel()
    errors = []
    for _ in range(count):
        direction = np.zeros(6)
        direction[planner.free] = rng.uniform(-0.5, 0.5, int(planner.free.sum()))
        for k in list(range(1, length + 1)) + list(range(length - 1, -1, -1)):
            poses = (base + k * direction * planner.bound).reshape(2, 3)
            plant.move(poses, 0.01)
            planner.observe(plant.measure(), poses)
        errors.append(_error(planner, plant))
    return errors


def test_broyden_updates_converge_to_the_true_jacobian(rng):
    """From an estimate 30 % off, steady motions about a fixed pose bring it to the true J.
    Each update removes (a fraction `rate` of) the error along its own direction only, so the
    error falls ramp by ramp (measured: 0.28, 0.27, 0.24, ... 0.02 after 30 ramps)."""
    _, plant, _, planner = _setup("bmdeform-tc2")
    _explore(plant, planner)
    true = planner.jac_scaled.copy()
    noise = rng.normal(size=true.shape)
    planner.jac_scaled = true + 0.3 * np.linalg.norm(true) / np.linalg.norm(noise) * noise
    before = _error(planner, plant)
    assert 0.29 < before < 0.31
    errors = _ramps(plant, planner, rng, count=30, length=32)
    assert planner.updates > 0
    assert errors[-1] < 0.05
    assert errors[9] < 0.7 * before and errors[19] < 0.5 * errors[9]
    # It never gets worse by more than J's own change along a ramp (a few tenths of a percent).
    assert all(b <= a + 0.005 for a, b in zip([before] + errors, errors, strict=False))


def test_plain_one_step_broyden_also_converges(rng):
    """The textbook update (window 1, no steadiness guard) on random steps: on a cable with no
    dynamics every secant is exact up to J's change over one step."""
    _, plant, _, planner = _setup("bideform-tc1", window=1, steady_steps=1, rate=1.0)
    _explore(plant, planner)
    planner.jac_scaled = planner.jac_scaled * rng.uniform(0.5, 1.5, planner.jac_scaled.shape)
    before = _error(planner, plant)
    base = plant.poses().ravel()
    for _ in range(30):
        offset = np.where(planner.free, rng.uniform(-3, 3, 6), 0.0) * planner.bound
        plant.move((base + offset).reshape(2, 3), 0.01)
        planner.observe(plant.measure(), (base + offset).reshape(2, 3))
    assert planner.updates == 30
    assert _error(planner, plant) < 0.05 < 0.2 < before


@pytest.mark.parametrize("setup", ["UIDeform", "BIDeform", "BMDeform"])
def test_every_step_within_its_bound_fixed_coordinates_held(setup):
    task, plant, ctx, planner = _setup(f"{setup.lower()}-tc5", refresh_mm=2.0)
    poses = plant.poses()
    for _ in range(400):  # exploration, control, refreshes
        target = planner.plan(plant.measure(), poses, task.desired)
        step = np.abs(target - poses)
        assert np.all(step <= ctx.step_bound * (1 + 1e-12))
        assert np.all(step[~task.dof] == 0.0)
        plant.move(target, 0.01)
        poses = target
    assert planner.explorations > 1  # a refresh happened
    assert np.abs(poses - poses_from_shape(task.initial)).max() > 0.01  # it went somewhere


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("explore_steps", 0),
        ("explore_steps", 2.5),
        ("explore_fraction", 0.0),
        ("explore_fraction", 1.5),
        ("window", 0),
        ("steady_steps", True),
        ("steady_tol", -0.1),
        ("min_motion", float("nan")),
        ("rate", 0.0),
        ("rate", 2.0),
        ("gain", -0.01),
        ("far_gain", 0.001),  # below gain
        ("far_mm", 0.0),
        ("reg", float("inf")),
        ("max_span", 1.2),
        ("max_stretch", -1e-4),
        ("refresh_mm", -1.0),
        ("refresh_hold", -1),
        ("gain", "0.01"),
    ],
)
def test_bad_options_name_the_option(option, value):
    task = load_task(TASKS / "bmdeform-tc5.toml")
    with pytest.raises(ConfigError, match=option):
        JacobianPlanner(PlannerContext.from_task(task), **{option: value})


def test_unknown_option_is_refused():
    task = load_task(TASKS / "bmdeform-tc5.toml")
    with pytest.raises(TypeError):
        make_planner("jacobian", PlannerContext.from_task(task), gian=0.01)


@pytest.mark.parametrize(("name", "e_mean"), [("bideform-tc1", 0.021), ("bmdeform-tc5", 0.030)])
def test_reaches_gentle_tasks_on_the_mass_spring_cable(name, e_mean):
    """Measured e_mean: 0.021 mm (bideform-tc1) and 0.030 mm (bmdeform-tc5, a straight, taut
    cable: the grippers never part farther than its length plus max_stretch), where the
    runner's stall floor (5 um/s) ends the last stage."""
    task = load_task(TASKS / f"{name}.toml")
    result = run_task(task, RunConfig(model="mass-spring", planner="jacobian"))
    s = result.summary
    assert s["success"], s["reason"]
    assert s["e_mean_mm"] < 1.5 * e_mean
    assert s["jacobian_exploration_steps"] >= 4 * 5 * int(task.dof.sum())
    assert s["jacobian_broyden_updates"] > 0
    assert np.isfinite(s["jacobian_condition"])
    poses = result.log.arrays()["poses"]
    span = np.linalg.norm(poses[:, 3:5] - poses[:, 0:2], axis=1)
    # Exploring the taut cable parts them by up to max_stretch (1e-3) of its length.
    assert span.max() <= task.cable.length * (1 + 1e-3)
