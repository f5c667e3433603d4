"""The published benchmark sets are what the generator makes: a sample of each set regenerated
from its seed, byte for byte (the whole set takes about 30 s to make; see benchmarks/README.md)."""

from __future__ import annotations

import pytest
from conftest import REPO

from mjcable import benchgen
from mjcable.task import find_tasks, task_to_toml

SETS = {"reconfig-mass-spring": ("mass-spring", 1), "reconfig-chain": ("mujoco", 2)}
COUNT = 208
SAMPLE = (0, 4, 13, 57, 120, 207)


@pytest.mark.parametrize("name", SETS)
def test_a_published_set_is_its_generator_output(name):
    model, seed = SETS[name]
    folder = REPO / "benchmarks" / name / "tasks"
    assert len(find_tasks(folder)) == COUNT
    pairs = benchgen.combos(benchgen.SETUPS, benchgen.FAMILIES)
    for index in SAMPLE:
        setup, family = pairs[index % len(pairs)]
        task_name = f"bench-{setup.lower()}-{family}-{index:03d}"
        made = benchgen.make_task(task_name, setup, family, model, benchgen.task_seed(seed, index))
        expected = "# Made by `mjcable make-benchmark` (mjcable/benchgen.py).\n" + task_to_toml(
            made.task
        )
        assert (folder / f"{task_name}.toml").read_text() == expected
