"""The runner: stages, settle, metrics and every way a run can fail (reported, never raised)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import QUASI_STATIC, TASKS
from qs_plant import QuasiStaticPlant

from mjcable.core.task import load_task
from mjcable.errors import ConfigError, PlantFailure
from mjcable.planners.base import Planner
from mjcable.runner import RunConfig, run_task

# The test plants and planners below, named as module:Class (mjcable.plugins): nothing is
# registered in mjcable.plants.PLANTS or mjcable.planners.PLANNERS.
NAN_PLANT, JUMPING_PLANT, BREAKING_PLANT = (
    f"{__name__}:{cls}" for cls in ("NanPlant", "JumpingPlant", "BreakingPlant")
)
NAN_PLANNER, GREEDY_PLANNER = (f"{__name__}:{cls}" for cls in ("NanPlanner", "GreedyPlanner"))


class NanPlant(QuasiStaticPlant):
    def measure(self):
        points = super().measure()
        if self.time > 0.6:
            points[3] = np.nan
        return points


class JumpingPlant(QuasiStaticPlant):
    """Gains energy from nowhere: the cable jumps 10 cm after 0.7 s."""

    def measure(self):
        points = super().measure()
        if self.time > 0.7:
            points = points + [0.0, 0.1]
        return points


class BreakingPlant(QuasiStaticPlant):
    def move(self, target, duration):
        super().move(target, duration)
        if self.time > 0.7:
            raise PlantFailure("unreachable: end 2 target out of the arm's reach")


class NanPlanner(Planner):
    def __init__(self, context):
        pass

    def plan(self, measured, poses, profile):
        return np.full((2, 3), np.nan)


class GreedyPlanner(NanPlanner):
    def plan(self, measured, poses, profile):
        return poses + 0.1  # far beyond eta * dt and the setup's fixed coordinates


@pytest.fixture(scope="module")
def task():
    return load_task(TASKS / "bideform-tc1.toml")


def test_a_successful_run_reports_the_final_metrics(task):
    result = run_task(task, RunConfig(model=QUASI_STATIC))
    s = result.summary
    assert s["success"] and s["reason"] is None
    assert s["stages"] == len(result.profiles) == s["stages_completed"]
    # The final shape is the one the plant holds at the final poses: both ends in the grippers.
    final, poses = np.asarray(s["final_shape"]), np.asarray(s["final_poses"])
    assert np.array_equal(final, result.final_shape) and final.shape == task.desired.shape
    assert np.allclose(final[[0, -1]], poses[:, :2], rtol=0, atol=1e-6)
    # Eqs. 8-10 worked out point by point from that shape (mjcable.core.metrics not used).
    pairs = list(zip(final.tolist(), task.desired.tolist(), strict=True))
    d = [math.hypot(c[0] - t[0], c[1] - t[1]) for c, t in pairs]
    mean = sum(d) / len(d)
    std = math.sqrt(sum((x - mean) ** 2 for x in d) / len(d))
    coord = max(abs(c[i] - t[i]) for c, t in pairs for i in (0, 1))
    assert mean > 0.0  # not a vacuous comparison of zeros
    assert s["e_mean_mm"] == pytest.approx(1e3 * mean, rel=1e-9)
    assert s["e_std_mm"] == pytest.approx(1e3 * std, rel=1e-9)
    assert s["e_max_euclid_mm"] == pytest.approx(1e3 * max(d), rel=1e-9)
    assert s["e_max_mm"] == pytest.approx(1e3 * coord, rel=1e-9)
    assert s["point_errors_mm"] == pytest.approx([1e3 * x for x in d], rel=1e-9)
    assert 1e3 * mean <= 1.0 and 1e3 * max(d) <= 5.0  # so success is right
    assert s["sim_time_s"] >= 0.5 + 1.0  # initial settle + settle phase
    assert result.log.t and result.log.t == sorted(result.log.t)
    json.dumps(s)  # plain data


@pytest.mark.parametrize(
    ("model", "planner", "config", "reason"),
    [
        (NAN_PLANT, "equilibrium", {}, "diverged"),
        (JUMPING_PLANT, "equilibrium", {}, "diverged: a cable point moved at"),
        (BREAKING_PLANT, "equilibrium", {}, "unreachable"),
        (QUASI_STATIC, NAN_PLANNER, {}, "planner returned invalid poses"),
        (QUASI_STATIC, GREEDY_PLANNER, {}, "broke the velocity bound"),
        (QUASI_STATIC, "equilibrium", {"max_sim_s": 1.0}, "time limit"),
        (QUASI_STATIC, "equilibrium", {"max_wall_s": 1e-6}, "time limit"),
        (QUASI_STATIC, "equilibrium", {"stage_timeout_s": 0.05}, "did not converge"),
    ],
)
def test_failures_end_the_run_with_a_reason(task, model, planner, config, reason):
    s = run_task(task, RunConfig(model=model, planner=planner, **config)).summary
    assert s["success"] is False
    assert reason in s["reason"]


def test_bad_configuration_is_a_config_error(task):
    with pytest.raises(ConfigError, match="--dt"):
        run_task(task, RunConfig(model=QUASI_STATIC, dt=-1.0))
    with pytest.raises(ConfigError, match="--eta"):
        run_task(task, RunConfig(model=QUASI_STATIC, eta=(1.0,)))
    with pytest.raises(ConfigError, match="--model"):
        run_task(task, RunConfig(model="no-such-model"))
    with pytest.raises(ConfigError, match="--planner"):
        run_task(task, RunConfig(model=QUASI_STATIC, planner="no-such-planner"))


class BusyHolder(Planner):
    """Moves gripper 2 toward gripper 1 at full speed for 1.5 s, then holds still: busy() from
    1.5 s to 4.5 s (300 control steps), not busy afterwards."""

    def __init__(self, context):
        self.step = np.zeros((2, 3))
        self.step[1, 0] = -context.step_bound[1, 0]
        self.calls = 0

    def reset(self, measured, poses):
        self.calls = 0

    def plan(self, measured, poses, profile):
        self.calls += 1
        poses = np.asarray(poses, float)
        return poses + self.step if self.calls <= 150 else poses

    def busy(self):
        return 150 < self.calls <= 450


def test_a_busy_planner_suspends_the_stall_rule_but_not_the_timeout():
    """Held still from 1.5 s, the planner stalls 1 s after it stops being busy (5.5 s), not
    1 s after it stopped moving (2.5 s) nor at the first step after busy (4.5 s: the window
    starts again); a stage timeout shorter than its busy time still ends the stage."""
    task = load_task(TASKS / "bideform-tc1.toml")
    holder = f"{__name__}:BusyHolder"
    config = RunConfig(model=QUASI_STATIC, planner=holder, initial_settle_s=0.0, settle_s=0.0)
    first = run_task(task, config).summary["stage_ends"][0]
    assert first["end"] == "stalled" and abs(first["t"] - 5.5) < 0.02, first
    config.stage_timeout_s = 3.0
    first = run_task(task, config).summary["stage_ends"][0]
    assert first["end"] == "timeout" and abs(first["t"] - 3.0) < 0.02, first
