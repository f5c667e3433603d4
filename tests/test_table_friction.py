"""The default cable rests on the table: friction holds a shape the cable would not take alone,
and held still it stays put (creep <= 0.05 mm/s), through the plant API only."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import TASKS, require_menagerie

from mjcable.core.geometry import poses_from_shape
from mjcable.core.task import load_task
from mjcable.experiments import benchgen
from mjcable.experiments.friction_study import creep_mm_per_s, settle_at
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


def _shipped_and_made_tasks():
    """The shipped BIDeform/BMDeform tasks and 13 made for the default chain (a seed no
    measurement of the contact settings used), one of each setup x family."""
    shipped = [load_task(path) for path in sorted(TASKS.glob("b[im]deform-*.toml"))]
    made, _ = benchgen.make_benchmark(13, 29, model="mujoco")
    return shipped + made


@pytest.mark.slow
def test_every_task_held_at_its_goal_poses_stays_put():
    """The friction study's creep measurement (its method, on other tasks) at the default
    friction: the grippers driven at bounded speed to the desired shape's end poses, held 5 s,
    then 30 s more, during which no point moves more than 0.05 mm/s on average. (With MuJoCo's
    default contact time constant and solver tolerance five of these 25 tasks crept 0.062-0.094
    mm/s.)"""
    creeps = {}
    for task in _shipped_and_made_tasks():
        plant = make_plant("mujoco", task)
        settled = settle_at(plant, poses_from_shape(task.desired))
        creeps[task.name] = creep_mm_per_s(plant, settled)
    worst = max(creeps, key=creeps.get)
    assert creeps[worst] <= MAX_CREEP_MM_PER_S, f"{worst}: creep {creeps[worst]:.4f} mm/s"
