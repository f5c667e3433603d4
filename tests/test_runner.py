"""The runner: stages, settle, metrics and every way a run can fail (reported, never raised)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import TASKS

from mjcable import planners, plants
from mjcable.core.metrics import shape_metrics
from mjcable.core.task import load_task
from mjcable.errors import ConfigError, PlantFailure
from mjcable.planners.base import Planner
from mjcable.runner import RunConfig, run_task

plants.PLANTS.setdefault("quasi-static", "qs_plant:QuasiStaticPlant")
plants.PLANTS.setdefault("nan-plant", "test_runner:NanPlant")
plants.PLANTS.setdefault("breaking-plant", "test_runner:BreakingPlant")
plants.PLANTS.setdefault("jumping-plant", "test_runner:JumpingPlant")
planners.PLANNERS.setdefault("nan-planner", "test_runner:NanPlanner")
planners.PLANNERS.setdefault("greedy-planner", "test_runner:GreedyPlanner")

from qs_plant import QuasiStaticPlant  # noqa: E402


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
    result = run_task(task, RunConfig(model="quasi-static"))
    s = result.summary
    assert s["success"] and s["reason"] is None
    assert s["stages"] == len(result.profiles) == s["stages_completed"]
    assert s["e_mean_mm"] == shape_metrics(result.final_shape, task.desired)["e_mean_mm"]
    assert s["sim_time_s"] >= 0.5 + 1.0  # initial settle + settle phase
    assert result.log.t and result.log.t == sorted(result.log.t)
    json.dumps(s)  # plain data


@pytest.mark.parametrize(
    ("model", "planner", "config", "reason"),
    [
        ("nan-plant", "equilibrium", {}, "diverged"),
        ("jumping-plant", "equilibrium", {}, "diverged: a cable point moved at"),
        ("breaking-plant", "equilibrium", {}, "unreachable"),
        ("quasi-static", "nan-planner", {}, "planner returned invalid poses"),
        ("quasi-static", "greedy-planner", {}, "broke the velocity bound"),
        ("quasi-static", "equilibrium", {"max_sim_s": 1.0}, "time limit"),
        ("quasi-static", "equilibrium", {"max_wall_s": 1e-6}, "time limit"),
        ("quasi-static", "equilibrium", {"stage_timeout_s": 0.05}, "did not converge"),
    ],
)
def test_failures_end_the_run_with_a_reason(task, model, planner, config, reason):
    s = run_task(task, RunConfig(model=model, planner=planner, **config)).summary
    assert s["success"] is False
    assert reason in s["reason"]


def test_bad_configuration_is_a_config_error(task):
    with pytest.raises(ConfigError, match="--dt"):
        run_task(task, RunConfig(model="quasi-static", dt=-1.0))
    with pytest.raises(ConfigError, match="--eta"):
        run_task(task, RunConfig(model="quasi-static", eta=(1.0,)))
    with pytest.raises(ConfigError, match="--model"):
        run_task(task, RunConfig(model="no-such-model"))
    with pytest.raises(ConfigError, match="--planner"):
        run_task(task, RunConfig(model="quasi-static", planner="no-such-planner"))
