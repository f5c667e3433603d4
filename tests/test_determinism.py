"""Determinism: the same task and options give bit-identical numbers, on every model.

Every shipped task runs twice per model, cut short at 1.5 s of simulated time (the run then
ends with a "time limit" reason, which is compared too) to keep the suite fast."""

from __future__ import annotations

import json

import pytest
from conftest import TASKS

from mjcable.core.task import find_tasks, load_task
from mjcable.runner import RunConfig, run_task

VARYING = {"wall_time_s"}


def _numbers(task, model):
    s = run_task(task, RunConfig(model=model, max_sim_s=1.5)).summary
    diagnostics = {
        k: v
        for k, v in s["diagnostics"].items()
        if "ms" not in k and "realtime" not in k and "wall" not in k
    }
    s = {k: v for k, v in s.items() if k not in VARYING}
    s["diagnostics"] = diagnostics
    return json.dumps(s, sort_keys=True)


@pytest.mark.parametrize(
    "model",
    [
        "mass-spring",
        "mujoco",
        pytest.param("mujoco-iiwa", marks=pytest.mark.slow),
    ],
)
def test_every_task_twice_bit_identical(model):
    for path in find_tasks(TASKS):
        task = load_task(path)
        first, second = _numbers(task, model), _numbers(task, model)
        assert first == second, f"{path.stem} on {model} differs between two runs"
