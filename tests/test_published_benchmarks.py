"""The published benchmark sets are what the generator makes: a sample of each set regenerated
from its seed, the same to rounding (the whole set takes about 30 s to make; see
benchmarks/README.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import REPO

from mjcable.core.task import SETUPS, find_tasks, task_to_toml, tomllib
from mjcable.experiments import benchgen

SETS = {
    "reconfig-mass-spring": ("mass-spring", 1),
    "reconfig-chain": ("mujoco-paper-ends", 2),
    "reconfig-table-chain": ("mujoco", 3),
}
COUNT = 208
SAMPLE = (0, 4, 13, 57, 120, 207)


@pytest.mark.parametrize("name", SETS)
def test_a_published_set_is_its_generator_output(name):
    model, seed = SETS[name]
    folder = REPO / "benchmarks" / name / "tasks"
    assert len(find_tasks(folder)) == COUNT
    pairs = benchgen.combos(SETUPS, benchgen.FAMILIES)
    for index in SAMPLE:
        setup, family = pairs[index % len(pairs)]
        task_name = f"bench-{setup.lower()}-{family}-{index:03d}"
        made = benchgen.make_task(task_name, setup, family, model, benchgen.task_seed(seed, index))
        expected = (
            "# Made by `mjcable make-benchmark` (mjcable/experiments/benchgen/).\n"
            + task_to_toml(made.task)
        )
        _assert_same_toml((folder / f"{task_name}.toml").read_text(), expected)


def _assert_same_toml(published: str, made: str) -> None:
    """The same header, keys, strings and whole numbers, and floats equal to 1e-9 relative:
    OpenBLAS picks its kernels by CPU, so the last bits of a regenerated shape vary by machine."""
    assert published.splitlines()[0] == made.splitlines()[0]

    def same(a, b, where):
        assert type(a) is type(b), where
        if isinstance(a, dict):
            assert a.keys() == b.keys(), where
            for k in a:
                same(a[k], b[k], f"{where}.{k}")
        elif isinstance(a, list):
            assert len(a) == len(b), where
            for i, (x, y) in enumerate(zip(a, b, strict=True)):
                same(x, y, f"{where}[{i}]")
        elif isinstance(a, float):
            assert math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12), f"{where}: {a} != {b}"
        else:
            assert a == b, where

    same(tomllib.loads(published), tomllib.loads(made), "task")


def test_a_chain_task_starts_where_its_file_says_on_the_mujoco_plant():
    """Chain-made tasks hold their ends at `initial_poses`, not along the end chords: the plant
    lays its chain with the end capsules at those angles and starts on the task's shape."""
    from mjcable.core.task import load_task
    from mjcable.plants import make_plant

    task = load_task(REPO / "benchmarks/reconfig-chain/tasks/bench-bideform-gentle-003.toml")
    chord = task.initial[1] - task.initial[0]
    assert abs(task.grasp_poses()[0, 2] - math.atan2(chord[1], chord[0])) > 0.1  # they differ
    # the chain the set was made on: hinges in the plane, the paper's ends, no table
    plant = make_plant("mujoco", task, planar=True, on_table=False, end_treatment="paper")
    np.testing.assert_allclose(plant.poses(), task.grasp_poses(), atol=1e-9)
    assert np.abs(plant.measure() - task.initial).max() < 3e-3  # laid out, not yet at rest
    plant.move(task.grasp_poses(), 2.0)  # at rest it is the chain's equilibrium: the task's
    assert np.linalg.norm(plant.measure() - task.initial, axis=1).max() < 1e-4
