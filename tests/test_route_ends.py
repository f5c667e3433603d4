"""The route planner's shape-model clamp: "auto" picks the clamp that predicts the measured
initial shape, and the planner steers a rod-clamped cable with it."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import QUASI_STATIC, task_dict

from mjcable.cables.shape_model import ElasticaModel
from mjcable.core.task import task_from_dict
from mjcable.errors import ConfigError
from mjcable.planners import PlannerContext, make_planner
from mjcable.runner import RunConfig, run_task

N, L = 10, 0.7
ROD_PLANT = "qs_plant:RodStaticPlant"
START = np.array([[0.05, 0.0, 0.5], [0.6, 0.02, -0.4]])
GOAL = np.array([[0.05, 0.0, -0.2], [0.58, 0.08, 0.5]])  # the ends turned: an S


def _task(ends: str):
    """A BIDeform task made on the `ends` clamp: the equilibrium at START, continued to GOAL."""
    model = ElasticaModel(N, L / (N - 1), ends=ends)
    guess = np.c_[np.linspace(0.05, 0.6, N), 0.08 * np.sin(np.linspace(0, np.pi, N))]
    start = model.solve_from_points(START, guess)
    goal = model.continue_to(start, GOAL)
    data = task_dict(name=f"s-{ends}", setup="BIDeform")
    data["shape"] = {
        "initial": start.points.tolist(),
        "desired": goal.points.tolist(),
        "initial_poses": START.tolist(),
    }
    return task_from_dict(data, f"<s-{ends}>")


@pytest.mark.parametrize("ends", ["rod", "paper"])
def test_auto_takes_the_clamp_that_predicts_the_initial_shape(ends):
    task = _task(ends)
    # The task is made on the 10-point clamps: the rod model at one segment per measured one.
    context = PlannerContext.from_task(task)
    planner = make_planner("route", context, model_ends="auto", model_resolution=1)
    planner.reset(task.initial, task.grasp_poses())
    diag = planner.diagnostics()
    assert diag["route_model_ends"] == ends
    errors = diag["route_model_ends_mm"]
    assert errors[ends] < 1e-3 and errors["rod" if ends == "paper" else "paper"] > 1.0


def test_a_straight_cable_is_taken_for_a_rod():
    task = task_from_dict(task_dict(), "<straight>")
    planner = make_planner("route", PlannerContext.from_task(task), model_ends="auto")
    planner.reset(task.initial, task.grasp_poses())
    diag = planner.diagnostics()
    assert diag["route_model_ends"] == "rod"
    assert max(diag["route_model_ends_mm"].values()) < 1e-6  # neither clamp is told apart


def _planned_goal(task, **options):
    planner = make_planner("route", PlannerContext.from_task(task), **options)
    planner.reset(task.initial, task.grasp_poses())
    planner.profiles(task.initial, task.desired, task.cable.segment_length, None)
    return planner.planned()[-1][1]


def test_route_plans_a_rod_clamped_cable_to_its_own_goal_poses_with_the_rod_clamp():
    """On a cable that is the rod model (quasi-static), "auto" plans on the rod clamp to the
    poses the task was made at (GOAL), where the paper's clamp plans to others; the run ends
    where the desired shape is, also with a model twice as fine as the cable."""
    task = _task("rod")
    assert np.abs(_planned_goal(task, model_ends="auto", model_resolution=1) - GOAL).max() < 1e-6
    assert np.abs(_planned_goal(task, model_ends="paper") - GOAL).max() > 5e-3
    for resolution in (1, 2):
        options = {"model_ends": "auto", "model_resolution": resolution}
        summary = run_task(
            task, RunConfig(model=ROD_PLANT, planner="route", planner_options=options)
        ).summary
        assert summary["success"], summary["reason"]
        assert summary["route_model_ends"] == "rod" and summary["route_method"] != "fallback"
        assert summary["e_mean_mm"] < 0.05


def test_route_on_the_papers_plant_is_unchanged_by_auto():
    task = _task("paper")
    auto = run_task(
        task, RunConfig(model=QUASI_STATIC, planner="route", planner_options={"model_ends": "auto"})
    ).summary
    fixed = run_task(
        task,
        RunConfig(model=QUASI_STATIC, planner="route", planner_options={"model_ends": "paper"}),
    ).summary
    assert auto["route_model_ends"] == "paper" and auto["success"]
    assert auto["final_shape"] == fixed["final_shape"]


@pytest.mark.parametrize(
    "option, value",
    [("model_ends", "tangent"), ("model_resolution", 0), ("model_resolution", 11)],
)
def test_bad_model_options_name_the_option(option, value):
    task = _task("paper")
    with pytest.raises(ConfigError, match=option):
        options = {"model_ends": "rod", option: value}
        make_planner("route", PlannerContext.from_task(task), **options)


def test_a_resolution_for_the_papers_clamp_is_refused():
    task = _task("paper")
    with pytest.raises(ConfigError, match="model_resolution"):
        make_planner(
            "route", PlannerContext.from_task(task), model_ends="paper", model_resolution=2
        )


def test_auto_switches_to_the_rod_clamp_where_the_rest_shapes_say_so():
    """A rod-clamped cable laid in a shape made on the paper's clamp (as friction holds one
    on a table) fools "auto" at the start; at the first stall the rod's clamp predicts the rest
    shapes (the laid one and the stalled one) better than the paper's model and its fit, and
    steers from there: the run ends where the rod's clamp from the start ends it, not where the
    paper's does."""
    task = _task("paper")
    runs = {}
    for ends in ("auto", "rod", "paper"):
        config = RunConfig(
            model="qs_plant:LaidRodPlant", planner="route", planner_options={"model_ends": ends}
        )
        runs[ends] = run_task(task, config).summary
    auto = runs["auto"]
    assert auto["route_model_ends_mm"]["paper"] < auto["route_model_ends_mm"]["rod"]
    first = auto["route_identified"][0]
    assert first["switched_to"] == "rod" and auto["route_model_ends"] == "rod"
    assert first["rod_mm"] < min(first["nominal_mm"], first["fitted_mm"])
    assert auto["e_mean_mm"] == pytest.approx(runs["rod"]["e_mean_mm"], abs=1e-3)
    assert abs(auto["e_mean_mm"] - runs["paper"]["e_mean_mm"]) > 0.02
    assert "switched_to" not in str(runs["paper"]["route_identified"])
