"""The route planner's refinement on the relaxed cable (mjcable.planners.route.refine), driven
against the planner's own model as the plant (a cable with no friction: relaxed at once)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import task_dict

from mjcable.cables.shape_model import ElasticaModel
from mjcable.core.task import task_from_dict
from mjcable.errors import ConfigError
from mjcable.planners import PlannerContext, make_planner
from mjcable.planners.route.refine import RefineSettings, RelaxedNewton

N, L = 10, 0.6


def _drive(refiner, model, eq, desired, bound, start_at=None):
    """Run the refinement with `model` as the plant; every commanded pose within `bound` of
    the last. Returns (best poses, best error, the plant's equilibrium at the end)."""
    manoeuvre = refiner.run(eq.points, eq.poses, desired, start_at=start_at)
    last = eq.poses
    poses = next(manoeuvre)
    while True:
        assert np.all(np.abs(poses - last) <= bound * (1 + 1e-9) + 1e-15)
        eq, last = model.continue_to(eq, poses), poses
        try:
            poses = manoeuvre.send(eq.points)
        except StopIteration as stop:
            return stop.value[0], stop.value[1], eq


@pytest.mark.parametrize("refine_from", ["off the goal", "at the goal"])
def test_refinement_steps_to_the_desired_shape_on_an_exact_plant(refine_from):
    """The desired shape is the model's equilibrium at known poses; from poses 20 mm and
    0.1 rad away the refinement (no dither needed: no friction) ends at those poses' shape, and
    started there it stays (its step is its own fixed point)."""
    model = ElasticaModel(N, L / (N - 1))
    goal_poses = np.array([[0.0, 0.0, 0.4], [0.5, 0.05, -0.3]])
    goal = model.solve(goal_poses, np.linspace(0.4, -0.3, N - 1))
    start_poses = goal_poses + (
        np.array([[0, 0, 0.1], [-0.02, 0.01, -0.1]]) if refine_from == "off the goal" else 0.0
    )
    eq = model.continue_to(goal, start_poses)
    context = PlannerContext(n=N, l_s=L / (N - 1), dof=np.ones((2, 3), bool))
    settings = RefineSettings(
        amplitude_m=0.005,
        amplitude_rad=0.02,
        iterations=4,
        radius=0.05,
        budget_steps=10**6,
        leave_m=0.01,
    )
    scale = np.tile([2 / L, 2 / L, 1.0], 2)
    refiner = RelaxedNewton(
        context, model, settings, scale, lambda g: g, np.random.default_rng(0), lambda eq, g: True
    )
    best, error, plant = _drive(refiner, model, eq, goal.points, context.step_bound)
    start_error = float(np.linalg.norm(eq.points - goal.points, axis=1).mean())
    assert np.allclose(plant.poses, best)  # it ends at the poses it reports
    assert error == pytest.approx(np.linalg.norm(plant.points - goal.points, axis=1).mean())
    if refine_from == "off the goal":
        assert start_error > 5e-3
        assert error < 1e-5 and np.abs(best - goal_poses).max() < 1e-3
    else:
        assert error < 1e-9 and len(refiner.errors_mm) == 1  # one relaxation, no step


@pytest.mark.parametrize("allowed", [True, False])
def test_refinement_from_the_goal_relaxes_there_first(allowed):
    """Started 20 mm and 0.1 rad off the goal poses with `start_at` the goal poses, the first
    relaxation is at the goal (on an exact plant: the desired shape, nothing left to step);
    where the model's checks refuse the move it relaxes where it is, as without."""
    model = ElasticaModel(N, L / (N - 1))
    goal_poses = np.array([[0.0, 0.0, 0.4], [0.5, 0.05, -0.3]])
    goal = model.solve(goal_poses, np.linspace(0.4, -0.3, N - 1))
    eq = model.continue_to(goal, goal_poses + np.array([[0, 0, 0.1], [-0.02, 0.01, -0.1]]))
    start_error_mm = 1e3 * float(np.linalg.norm(eq.points - goal.points, axis=1).mean())
    assert start_error_mm > 5.0
    refiner, _, context = _refiner(10**6, check=lambda e, g: allowed)
    best, error, plant = _drive(
        refiner, model, eq, goal.points, context.step_bound, start_at=goal_poses
    )
    assert refiner.started_at == ("goal" if allowed else "stall")
    if allowed:
        assert refiner.errors_mm[0] < 1e-6 and error < 1e-9
        assert np.array_equal(best, goal_poses) and len(refiner.errors_mm) == 1
    else:
        assert refiner.errors_mm[0] == pytest.approx(start_error_mm, rel=1e-6)
        assert np.array_equal(best, eq.poses)  # every step refused too: it stays


@pytest.mark.parametrize(
    "option, value",
    [
        ("refine_from", "somewhere"),
        ("refine_iterations", -1),
        ("refine_iterations", 1.5),
        ("refine_mm", 0.0),
        ("dither_mm", -5.0),
        ("dither_rad", float("nan")),
    ],
)
def test_bad_refinement_options_name_the_option(option, value):
    context = PlannerContext.from_task(task_from_dict(task_dict(), "<t>"))
    with pytest.raises(ConfigError, match=option):
        make_planner("route", context, **{option: value})


def _refiner(budget_steps, check=lambda eq, g: True, iterations=4):
    model = ElasticaModel(N, L / (N - 1))
    context = PlannerContext(n=N, l_s=L / (N - 1), dof=np.ones((2, 3), bool))
    settings = RefineSettings(
        amplitude_m=0.005,
        amplitude_rad=0.01,
        iterations=iterations,
        radius=0.05,
        budget_steps=budget_steps,
        leave_m=0.01,
    )
    scale = np.tile([2 / L, 2 / L, 1.0], 2)
    rng = np.random.default_rng(0)
    return RelaxedNewton(context, model, settings, scale, lambda g: g, rng, check), model, context


@pytest.mark.parametrize("budget", [100, 1000, 2300, 6000])
def test_the_refinement_keeps_to_its_budget_of_control_steps(budget):
    """A budget shorter than one relaxation yields nothing; longer ones are never overrun, also
    where every step is refused (a plant that does not move: the error never falls, each step
    costs a second move and relaxation). One relaxation: 12 cycles whose amplitude falls
    linearly from full to 1/12, each with the period at which its dither reaches 0.9 x
    0.03 m/s (5 mm at full amplitude; the 0.01 rad one is faster at 0.9 x 0.08 rad/s), and a
    0.5 s hold, in 10 ms control steps."""
    refiner, model, context = _refiner(budget)
    goal_poses = np.array([[0.0, 0.0, 0.4], [0.5, 0.05, -0.3]])
    eq = model.solve(goal_poses, np.linspace(0.4, -0.3, N - 1))
    desired = eq.points + 0.01  # unreachable: every step is tried, none is better
    manoeuvre = refiner.run(eq.points, eq.poses, desired)
    count = 0
    try:
        next(manoeuvre)
        count = 1
        while True:
            manoeuvre.send(eq.points)  # the cable never moves
            count += 1
    except StopIteration:
        pass
    full = math.ceil(2 * math.pi * 0.005 / (0.9 * 0.03) / 0.01)  # 117 steps
    relaxation = sum(math.ceil(full * (12 - c) / 12) for c in range(12)) + 50
    assert refiner.relax_steps() == relaxation == 815
    assert count <= budget
    if budget < relaxation:
        assert count == 0
    else:
        assert count >= relaxation  # at least the first relaxation ran


@pytest.mark.parametrize("refine_from", ["stall", "goal"])
@pytest.mark.parametrize("name", ["bideform-tc3", "bmdeform-tc2"])
def test_route_refines_where_its_closed_loop_stalls_on_a_mismatched_cable(name, refine_from):
    """On a quasi-static cable unlike the model (issue 2's mismatch), with refinement on and
    any stall refined: it runs (busy, not ended by the runner's stall rule), the run ends by a
    stall after it, not by the timeout, and at the error of the poses it kept, which on a cable
    without friction (a relaxation changes nothing) is no worse than where it started. From
    the stall, the first relaxation leaves the error as it was (no friction); from the goal it
    is at the plan's goal poses, where the mismatched cable's error differs."""
    from conftest import QUASI_STATIC, TASKS

    from mjcable.core.task import load_task
    from mjcable.experiments.batch import mismatch_with_seed
    from mjcable.runner import RunConfig, run_task

    task = load_task(TASKS / f"{name}.toml").with_mismatch(mismatch_with_seed(0))
    # no identification: a kept fit turns the refinement off (the next test)
    options = {
        "refine_iterations": 3,
        "refine_mm": 1e-3,
        "refine_from": refine_from,
        "identify_rounds": 0,
    }
    config = RunConfig(model=QUASI_STATIC, planner="route", planner_options=options)
    summary = run_task(task, config).summary
    errors = summary["route_refined_mm"]
    assert len(errors) >= 2, errors  # the first relaxation and at least one step
    assert summary["stage_ends"][-1]["end"] == "stalled"
    start, kept = summary["route_refine_start_mm"], errors[-1]
    assert summary["route_refine_from"] == refine_from
    if refine_from == "stall":
        assert errors[0] == pytest.approx(start, abs=1e-4)
    else:
        assert abs(errors[0] - start) > 1e-3
    assert kept == pytest.approx(min(errors[1:] if refine_from == "goal" else errors), abs=1e-4)
    if refine_from == "stall" or kept <= start + 1e-4:  # better than the stall: held there
        assert kept <= start + 1e-4
        assert summary["e_mean_mm"] == pytest.approx(kept, abs=1e-4)
    else:  # the loop takes the cable back from the poses kept, to about where it stalled
        assert summary["e_mean_mm"] <= max(start, kept) + 1e-3


@pytest.mark.parametrize("timeout_s", [20.0, 30.0])
def test_the_refinement_ends_before_the_runners_stage_timeout(timeout_s, monkeypatch):
    """With a budget (refine_s) far beyond the runner's stage timeout, the refinement is cut to
    end before it (the context carries the timeout): the last stage ends by the stall rule,
    after at least one relaxation. Uncut, the same run is ended by the timeout."""
    from conftest import QUASI_STATIC, TASKS

    from mjcable.core.task import load_task
    from mjcable.experiments.batch import mismatch_with_seed
    from mjcable.planners.route.execution import Execution
    from mjcable.runner import RunConfig, run_task

    task = load_task(TASKS / "bmdeform-tc2.toml").with_mismatch(mismatch_with_seed(0))
    options = {
        "refine_iterations": 8,
        "refine_mm": 1e-3,
        "refine_s": 600.0,
        "identify_rounds": 0,  # a kept fit turns the refinement off
    }
    config = RunConfig(
        model=QUASI_STATIC, planner="route", planner_options=options, stage_timeout_s=timeout_s
    )
    summary = run_task(task, config).summary
    assert summary["route_refined_mm"], "the refinement ran"
    assert summary["stage_ends"][-1]["end"] == "stalled", summary["stage_ends"]
    monkeypatch.setattr(Execution, "_refine_settings", lambda self: self.refine)
    uncut = run_task(task, config).summary
    assert uncut["stage_ends"][-1]["end"] == "timeout", uncut["stage_ends"]
    assert "did not converge" in uncut["reason"]


def test_a_refinement_with_no_time_left_lets_the_closed_loop_go_on():
    """A stage timeout that leaves no time for one relaxation when the loop stalls: no
    refinement runs, and the run ends like any other (no exception escapes the planner)."""
    from conftest import QUASI_STATIC, TASKS

    from mjcable.core.task import load_task
    from mjcable.experiments.batch import mismatch_with_seed
    from mjcable.runner import RunConfig, run_task

    task = load_task(TASKS / "bmdeform-tc2.toml").with_mismatch(mismatch_with_seed(0))
    options = {"refine_iterations": 8, "refine_mm": 1e-3, "identify_rounds": 0}
    config = RunConfig(
        model=QUASI_STATIC, planner="route", planner_options=options, stage_timeout_s=10.0
    )
    summary = run_task(task, config).summary
    assert summary["route_refine_start_mm"] is not None  # the loop stalled: it was due
    assert summary["route_refined_mm"] == []  # but had no time
    assert summary["stage_ends"][-1]["end"] in ("stalled", "tolerance"), summary["stage_ends"]


def test_the_scatter_floor_of_noisy_shapes_is_their_mean_noise_distance():
    """Shapes of a still cable with Gaussian noise sigma per coordinate: the floor is the mean
    distance of one noisy point from its true place, sigma sqrt(pi / 2) (the Rayleigh mean),
    computed here from a large sample of the noise itself, not from the planner's formula."""
    from collections import deque

    rng = np.random.default_rng(3)
    sigma = 0.5e-3
    cable = np.column_stack([np.linspace(0, L, N), np.zeros(N)])
    planner = make_planner("route", PlannerContext(N, L, "BIDeform"))
    window = deque((cable + rng.normal(0, sigma, cable.shape) for _ in range(21)), maxlen=21)
    sample = np.linalg.norm(rng.normal(0, sigma, (200000, 2)), axis=1).mean()
    assert planner._scatter_floor(window) == pytest.approx(sample, rel=0.12)
    still = deque([cable, cable.copy()], maxlen=21)  # still and exact
    assert planner._scatter_floor(still) == 0.0


def test_noisy_measurements_do_not_start_the_refinement():
    """Perception noise of 0.5 mm puts a cable at the goal 0.6 mm off as measured, above
    `refine_mm`: the refinement does not start (the diagnostics say why) and the run is the
    one without refinement, to the bit. Where the scatter is not looked at, it starts."""
    from conftest import TASKS

    from mjcable.core.task import load_task
    from mjcable.perception import Perception
    from mjcable.planners.route import execution
    from mjcable.runner import RunConfig, run_task

    task = load_task(TASKS / "bideform-tc2.toml")

    def run(**options):
        config = RunConfig(
            model="mass-spring",
            planner="route",
            planner_options=options,
            perception=Perception(noise_mm=0.5, seed=0),
        )
        return run_task(task, config).summary

    default, off = run(), run(refine_iterations=0)
    assert default["route_refined_mm"] == [] and default["route_refine_start_mm"] is None
    assert default["route_refine_skipped"].startswith("measured shapes scatter")
    assert default["final_shape"] == off["final_shape"]
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(execution, "STEADY_MM", math.inf)
        assert run()["route_refined_mm"] != []


def test_a_cable_lagging_on_the_way_is_relaxed_at_the_planned_poses():
    """On a cable that static friction holds behind its equilibrium (tests/qs_plant.py), the
    planner relaxes it at planned poses where it lags the model by more than `relax_mm`, and
    the relaxation frees it (the next measured shape is the equilibrium). On the cable without
    friction, and with `relax_mm=0`, no relaxation."""
    from conftest import TASKS

    from mjcable.core.task import load_task
    from mjcable.runner import RunConfig, run_task

    task = load_task(TASKS / "bmdeform-tc4.toml")

    def run(plant, **options):
        config = RunConfig(model=f"qs_plant:{plant}", planner="route", planner_options=options)
        return run_task(task, config).summary

    sticky = run("StickyPlant")
    lags = sticky["route_relaxed_lags_mm"]
    assert lags and min(lags) > 1.0, lags
    assert len(lags) < sticky["route_stages"]  # at most once per planned pose, not the last
    unrelaxed = run("StickyPlant", relax_mm=0.0)
    assert "route_relaxed_lags_mm" not in unrelaxed

    def worst_stage_end(summary):
        return max(end["e_profile_mm"] for end in summary["stage_ends"])

    # freed at the planned poses, the cable ends each stage near its profile; held, far off
    assert worst_stage_end(sticky) < 0.25 * worst_stage_end(unrelaxed)
    assert "route_relaxed_lags_mm" not in run("QuasiStaticPlant")


def test_no_refinement_where_a_fitted_model_steers():
    """The same mismatched cable with the identification on: a fit is kept, its loop ends at
    the cable's optimum, and the refinement does not start (the diagnostics say why)."""
    from conftest import QUASI_STATIC, TASKS

    from mjcable.core.task import load_task
    from mjcable.experiments.batch import mismatch_with_seed
    from mjcable.runner import RunConfig, run_task

    task = load_task(TASKS / "bmdeform-tc4.toml").with_mismatch(mismatch_with_seed(0))
    options = {"refine_iterations": 3, "refine_mm": 1e-3}
    summary = run_task(
        task, RunConfig(model=QUASI_STATIC, planner="route", planner_options=options)
    ).summary
    assert any(round_["kept"] for round_ in summary["route_identified"])
    assert summary["route_refined_mm"] == []
    assert summary["route_refine_skipped"] == "a fitted model steers"


def test_a_lag_that_a_relaxation_does_not_move_turns_the_relaxations_off():
    """A mismatched cable without friction lags the model by more than `relax_mm` at a
    planned pose, but the relaxation moves it not at all: one relaxation, then they are off
    (the diagnostics say so), and the stages close their loops as without them."""
    from conftest import QUASI_STATIC, TASKS

    from mjcable.core.task import load_task
    from mjcable.experiments.batch import mismatch_with_seed
    from mjcable.runner import RunConfig, run_task

    task = load_task(TASKS / "bmdeform-tc4.toml").with_mismatch(mismatch_with_seed(0))
    summary = run_task(task, RunConfig(model=QUASI_STATIC, planner="route")).summary
    lags = summary["route_relaxed_lags_mm"]
    assert len(lags) == 1 and lags[0] > 1.0, lags
    assert summary["route_relax_off"].startswith("a relaxation moved the cable 0.000 mm")
    assert summary["route_stages"] > 2  # there were planned poses left to relax at


def test_a_new_run_turns_the_relaxations_on_again():
    """A relaxation that found no friction turns them off for its run only: reset() (the
    start of the next run) restores `relax_mm`."""
    planner = make_planner("route", PlannerContext(N, L, "BIDeform"), relax_mm=2.0)
    planner.relax_above = 0.0  # as a relaxation that moved nothing leaves it
    cable = np.column_stack([np.linspace(0, L * 0.9, N), np.zeros(N)])
    poses = np.array([[0.0, 0.0, 0.0], [L * 0.9, 0.0, 0.0]])
    planner.reset(cable, poses)
    assert planner.relax_above == pytest.approx(2.0e-3)


def _at_first_planned_pose():
    """The route planner on bmdeform-tc4 (60 s stage timeout), reset and planned, the tracked
    branch set at the start: (planner, the first planned poses, the model's equilibrium
    there)."""
    from conftest import TASKS

    from mjcable.core.task import load_task

    task = load_task(TASKS / "bmdeform-tc4.toml")
    planner = make_planner("route", PlannerContext.from_task(task, stage_timeout_s=60.0))
    planner.reset(task.initial, task.grasp_poses())
    planner.profiles(task.initial, task.desired, task.cable.segment_length, None)
    assert len(planner._internal) >= 2
    poses = planner._internal[0].poses
    planner._track = planner._model_start(task.initial, task.grasp_poses())
    here = planner.model.solve(planner._to_model(poses), planner._track.theta, planner._track.mu)
    return planner, poses, here


def _drive_relaxation(manoeuvre, measured):
    """Every pose `manoeuvre` commands, sent the shape `measured()` after each."""
    commanded = [next(manoeuvre)]
    try:
        while True:
            commanded.append(manoeuvre.send(measured()))
    except StopIteration:
        return commanded


def test_a_relaxation_on_the_way_in_the_last_stage_must_end_before_its_timeout():
    """At a planned pose where the cable lags the model by 3 mm, `_lag` asks for a relaxation;
    in the runner's last stage it does so only while one relaxation (every dither cycle and
    the hold) still ends `STAGE_END_MARGIN_S` before the stage's timeout, else it says why.
    A relaxation asked for keeps the model's equilibrium there as the tracked branch."""
    from mjcable.planners.route import execution

    planner, poses, here = _at_first_planned_pose()
    lagging = here.points + np.array([0.0, 3e-3])  # 3 mm off, every point alike
    # one relaxation: 815 control steps (the refinement's test above); the last stage's 60 s
    # less the 2 s margin: 5800 steps of 0.01 s
    relax_steps, limit = 815, 5800
    assert execution.STAGE_END_MARGIN_S == 2.0 and planner.context.dt == 0.01

    def ask(steps_so_far):  # steps in the runner's last stage so far; 0: not in it
        planner._relaxed_at, planner._relaxed = -1, set()
        planner._final_steps = steps_so_far
        planner._diag.pop("route_relax_skipped", None)
        asked = planner._lag(lagging, poses)
        return None if asked is None else asked[0]

    assert ask(0) == pytest.approx(3e-3)  # not the last stage: no timeout to meet
    assert planner._track is not None and np.allclose(planner._track.points, here.points)
    assert ask(limit - relax_steps) == pytest.approx(3e-3)  # it just fits
    assert ask(limit - relax_steps + 1) is None
    assert planner._diag["route_relax_skipped"] == "no time left in the last stage"
    assert planner._relaxed == set()


@pytest.mark.parametrize(
    "left_after, relaxations",
    [
        ((0.1,), 1),  # freed: within relax_mm (1 mm of the 3 mm lag left: 0.3 mm)
        ((0.9,), 1),  # 2.7 mm left, more than 3/4 of the lag: a second would not help
        ((0.4, 0.1), 2),  # 1.2 mm left, then 0.3 mm
        ((0.7, 0.5, 0.37, 0.2), 3),  # 2.1, 1.5, 1.11 mm: still off, but three at most
    ],
)
def test_a_relaxation_that_frees_the_cable_in_part_is_repeated(left_after, relaxations):
    """A relaxation on the way that leaves the cable more than `relax_mm` from the model's
    equilibrium, but at most 3/4 of its lag before, is repeated, at most three times in all
    (the shapes each relaxation ends at are given: the fraction of the 3 mm offset left)."""
    from mjcable.planners.route import execution

    assert execution.RELAX_GAIN == 0.75 and execution.RELAX_REPEATS == 3
    planner, poses, here = _at_first_planned_pose()
    offset = np.array([0.0, 3e-3])
    lag, at = planner._lag(here.points + offset, poses)
    assert lag == pytest.approx(3e-3) and at is planner._track
    lags = planner._diag["route_relaxed_lags_mm"]
    commanded = _drive_relaxation(  # the shape each relaxation (the len(lags)-th) measures
        planner._relaxation(here.points + offset, poses, lag, at),
        lambda: here.points + left_after[len(lags) - 1] * offset,
    )
    assert len(lags) == relaxations
    expected = [3.0] + [round(3.0 * f, 3) for f in left_after[: relaxations - 1]]
    assert lags == pytest.approx(expected, abs=1e-3)
    assert np.allclose(commanded[-1], poses)  # it ends holding the planned pose
    assert "route_relax_off" not in planner._diag  # the cable moved: friction held it


def test_a_relaxation_the_model_allows_no_dither_for_teaches_nothing():
    """Where the model refuses every dither cycle (a taut cable), the relaxation only holds:
    the cable not moving says nothing of friction, so relaxations stay on, and that stage's
    closed loop runs (it is not marked relaxed); the diagnostics count it."""
    planner, poses, here = _at_first_planned_pose()
    lagging = here.points + np.array([0.0, 3e-3])
    lag, at = planner._lag(lagging, poses)
    assert planner._relaxed == {0}
    planner._move_allowed = lambda eq, target: False
    # the cable does not move
    commanded = _drive_relaxation(planner._relaxation(lagging, poses, lag, at), lambda: lagging)
    assert all(np.array_equal(c, poses) for c in commanded)  # held, never dithered
    assert planner._diag["route_relax_undithered"] == 1
    assert "route_relax_off" not in planner._diag and planner.relax_above == 1e-3
    assert planner._relaxed == set()


@pytest.mark.parametrize("first_step, relaxations", [(1, 2), (5800 - 815 - 100, 1)])
def test_a_repeat_in_the_last_stage_must_also_end_before_its_timeout(first_step, relaxations):
    """In the runner's last stage (its step count going on with every command), the cable
    freed in part (1.2 mm of the 3 mm left, then 0.3 mm) is relaxed again only where a second
    relaxation of 815 steps still ends 5800 steps into the stage; 100 steps short, it is not."""
    planner, poses, here = _at_first_planned_pose()
    offset = np.array([0.0, 3e-3])
    planner._final_steps = first_step
    lag, at = planner._lag(here.points + offset, poses)
    lags = planner._diag["route_relaxed_lags_mm"]

    def measured():
        planner._final_steps += 1  # as plan() counts each step of the last stage
        return here.points + (0.4, 0.1)[len(lags) - 1] * offset

    _drive_relaxation(planner._relaxation(here.points + offset, poses, lag, at), measured)
    assert len(lags) == relaxations


def test_a_repeat_the_model_allows_no_dither_for_ends_the_repeats():
    """The second relaxation of a cable freed in part, every dither refused: it only holds,
    is counted, and no third follows (the lag left would have asked for one)."""
    planner, poses, here = _at_first_planned_pose()
    offset = np.array([0.0, 3e-3])
    lag, at = planner._lag(here.points + offset, poses)
    lags = planner._diag["route_relaxed_lags_mm"]
    allowed = planner._move_allowed
    planner._move_allowed = lambda eq, target: len(lags) < 2 and allowed(eq, target)
    _drive_relaxation(
        planner._relaxation(here.points + offset, poses, lag, at),
        lambda: here.points + (0.7, 0.5, 0.37)[len(lags) - 1] * offset,
    )
    assert len(lags) == 2 and planner._diag["route_relax_undithered"] == 1
