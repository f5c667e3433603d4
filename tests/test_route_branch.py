"""The route planner on a cable that a relaxation shows on another branch of the model, and
when it tells the runner it is busy (mjcable.planners.route.execution), on bmdeform-tc5: a
straight cable translated and bent slightly, whose plan passes shallow arches that the model
also holds bowed the other way (a bistable arch)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import TASKS

from mjcable.core.metrics import mean_point_distance
from mjcable.core.task import load_task
from mjcable.planners import PlannerContext, make_planner

#: A planned pose where the model allows the relaxation's dither (nearer the start, the arch is
#: too taut for any).
K = 4


def _planned():
    """The route planner on bmdeform-tc5 (60 s stage timeout), reset and planned, the tracked
    branch set at the start."""
    task = load_task(TASKS / "bmdeform-tc5.toml")
    planner = make_planner("route", PlannerContext.from_task(task, stage_timeout_s=60.0))
    planner.reset(task.initial, task.grasp_poses())
    planner.profiles(task.initial, task.desired, task.cable.segment_length, None)
    planner._track = planner._model_start(task.initial, task.grasp_poses())
    return planner


def _mirrored(points: np.ndarray) -> np.ndarray:
    """`points` reflected about the line through their first and last point."""
    a, b = points[0], points[-1]
    u = (b - a) / np.linalg.norm(b - a)
    normal = np.array([-u[1], u[0]])
    return points - 2.0 * np.outer((points - a) @ normal, normal)


def _relax(planner, k: int, relaxed: np.ndarray):
    """At planned pose `k`, the cable 2 mm beside `relaxed` lags the model; the relaxation
    that follows measures `relaxed` throughout (the cable slid 2 mm there). Returns the poses
    and the model's equilibrium there."""
    poses = planner._internal[k].poses
    planner._cursor = k
    before = relaxed + np.array([0.0, 2e-3])
    lag, here = planner._lag(before, poses)
    manoeuvre = planner._relaxation(before, poses, lag, here)
    next(manoeuvre)
    with pytest.raises(StopIteration):
        while True:
            manoeuvre.send(relaxed)
    return poses, here


def _model_at_k(planner):
    """Planned pose `K` and the model's equilibrium there, on the branch followed."""
    poses = planner._internal[K].poses
    here = planner.model.solve(planner._to_model(poses), planner._track.theta, planner._track.mu)
    return poses, here


def _relaxed_on_the_other_branch():
    """A planner whose relaxation at planned pose `K` left the cable bowed the other way:
    (planner, poses, the model's equilibrium there, the measured shape)."""
    planner = _planned()
    mirrored = _mirrored(_model_at_k(planner)[1].points)
    poses, here = _relax(planner, K, mirrored)
    assert planner._relaxed_elsewhere
    return planner, poses, here, mirrored


def test_the_other_branch_of_the_plans_arch_is_far_from_it():
    """The premise of the tests below, on the model: the plan's arch at planned pose `K`,
    mirrored about its chord, settles on the model's other branch there, more than
    `replan_mm` (10 mm) away, and that branch's shape is nearer the mirror than a fifth of
    that."""
    planner = _planned()
    poses, here = _model_at_k(planner)
    other = planner._model_start(_mirrored(here.points), poses)
    assert not planner.checks.same_branch(other, here)
    apart = mean_point_distance(other.points, here.points)
    assert apart > planner.replan
    assert mean_point_distance(other.points, _mirrored(here.points)) < 0.2 * apart


def test_a_relaxed_cable_on_the_other_branch_replans_at_the_next_test():
    """Relaxed at a planned pose and still bowed the other way (more than `replan_mm` from
    the model's shape, on its other branch), the cable is at rest: the next branch test says
    it left the branch at once, where a cable not relaxed needs two tests in a row."""
    planner, poses, here, mirrored = _relaxed_on_the_other_branch()
    planner._since_settle = 0  # the periodic test is not due: the relaxation's test decides
    assert planner._left_branch(mirrored, poses)
    assert not planner.checks.same_branch(planner._settled, here)
    # The same shape without a relaxation before: the first test does not replan.
    fresh = _planned()
    fresh._cursor = K
    fresh._track = here
    assert not fresh._left_branch(mirrored, poses)  # the periodic test, due: the first of two
    assert not any(fresh._left_branch(mirrored, poses) for _ in range(9))  # not due again


@pytest.mark.parametrize("offset_mm", [3.0, 0.0])
def test_a_relaxed_cable_on_the_planned_branch_does_not_replan(offset_mm):
    """Relaxed to the model's shape, or 3 mm beside it (within `replan_mm`): no replan."""
    planner = _planned()
    beside = _model_at_k(planner)[1].points + np.array([0.0, offset_mm * 1e-3])
    poses, here = _relax(planner, K, beside)
    assert not planner._relaxed_elsewhere
    assert not planner._left_branch(here.points, poses)


def test_the_planner_is_busy_on_its_way_in_the_last_stage_and_on_a_replanned_path():
    """On the way to its planned poses the planner is busy (the runner's stall rule waits) in
    the runner's last stage and on a replanned path, not on the way of an earlier stage, and
    not once its closed loop has taken over."""
    planner = _planned()
    last = len(planner._internal) - 1
    assert not planner.busy()  # an earlier stage, on the way
    planner._final_steps = 1  # in the last stage
    assert planner.busy()
    planner._cursor = last + 1  # handed over to the closed loop
    assert not planner.busy()
    planner._final_steps, planner._cursor, planner._replanned = 0, 0, True
    assert planner.busy()  # an earlier stage, on a replanned path
    planner._cursor = last + 1
    assert not planner.busy()


def test_with_no_replan_left_the_cable_counts_as_on_the_branch():
    """Once `max_replans` are spent the branch test decides nothing: a flag from a relaxation
    is dropped and the cable counts as on the branch, so the last leg's hand-over may go by
    its error (busy on the way, the runner's stall rule would not end that leg)."""
    planner, poses, _, mirrored = _relaxed_on_the_other_branch()
    planner._diag["route_replans"] = planner.max_replans
    planner._on_branch = False
    assert not planner._left_branch(mirrored, poses)
    assert planner._on_branch and not planner._relaxed_elsewhere and planner._settled is None
