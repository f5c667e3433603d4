"""The default cable rests on the table: friction holds a shape the cable would not take alone,
and held still it stays put (creep <= 0.05 mm/s), through the plant API only."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import TASKS, require_menagerie

from mjcable.core.geometry import poses_from_shape
from mjcable.core.task import load_task
from mjcable.plants import make_plant

MAX_CREEP_MM_PER_S = 0.05


def _bend_then_hold(plant, task, hold_s: int = 35):
    """Move the grippers halfway to the desired poses in 3 s, then hold them still: the shape
    at the end of the move, 5 s later and `hold_s` s later."""
    start, goal = plant.poses().copy(), poses_from_shape(task.desired)
    mid = start + 0.5 * (goal - start)
    for k in range(1, 31):
        plant.move(start + (mid - start) * k / 30, 0.1)
    shapes = [plant.measure().copy()]
    for second in range(1, hold_s + 1):
        plant.move(mid, 1.0)
        if second in (5, hold_s):
            shapes.append(plant.measure().copy())
    return shapes


def _largest_mm(a, b) -> float:
    return 1e3 * float(np.linalg.norm(a - b, axis=1).max())


@pytest.fixture(scope="module")
def task():
    return load_task(TASKS / "bideform-tc3.toml")


@pytest.mark.parametrize("plant_name", ["mujoco", "mujoco-iiwa"])
def test_a_cable_on_the_table_stays_where_it_was_put(plant_name, task):
    """After a bending move and 5 s to settle, 30 s of holding still move no point of the
    cable more than 0.05 mm/s on average; without friction the same move leaves the cable in
    another shape (friction holds it out of elastic equilibrium)."""
    if plant_name == "mujoco-iiwa":
        require_menagerie()
    held = _bend_then_hold(make_plant(plant_name, task), task)
    creep = _largest_mm(held[2], held[1]) / 30.0
    assert creep <= MAX_CREEP_MM_PER_S, f"creep {creep:.4f} mm/s"
    free = _bend_then_hold(make_plant(plant_name, task, friction=0.0), task, hold_s=5)
    assert _largest_mm(free[1], held[1]) > 1.0
    # and without friction the cable does not creep either: it settles into equilibrium
    assert _largest_mm(free[1], free[0]) < 5.0
