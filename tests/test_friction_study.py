"""`mjcable friction-study`: its task sample, its two-sided approach and its refusals."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
from conftest import TASKS

from mjcable.experiments import friction_study as fs


def test_the_sample_is_evenly_spaced_and_deterministic():
    all_tasks = sorted(TASKS.glob("*.toml"))
    picked = fs.sample_tasks([TASKS], 4)
    assert picked == fs.sample_tasks([TASKS], 4)
    assert [p.name for p in picked] == [
        all_tasks[i].name for i in np.linspace(0, len(all_tasks) - 1, 4).round().astype(int)
    ]
    assert fs.sample_tasks([TASKS], None) == all_tasks


def test_the_overshoot_shrinks_rather_than_pull_the_cable_taut():
    start = np.array([[0.0, 0.0, 0.0], [0.4, 0.0, 0.0]])
    target = np.array([[0.0, 0.0, 0.0], [0.6, 0.0, 0.0]])
    beyond = fs.overshoot_poses(start, target, length=0.7)
    # 25 % past would put the grippers 0.65 m apart, more than 0.95 x 0.7 m
    assert np.linalg.norm(beyond[1, :2] - beyond[0, :2]) <= 0.95 * 0.7
    assert beyond[1, 0] > target[1, 0]  # still beyond the target, on the far side
    np.testing.assert_allclose(
        fs.overshoot_poses(target, start, length=0.7), start + 0.25 * (start - target)
    )


def test_a_frictionless_cable_settles_the_same_from_both_sides_and_stays_put():
    """At friction 0 the cable's equilibrium at the poses does not depend on the way there."""
    row = fs.hysteresis(str(TASKS / "bideform-tc3.toml"), "mujoco", 0.0)
    assert row["reason"] is None and row["overshoot_m"] > 0.001
    assert row["gap_mm"] < 0.01
    assert row["creep_mm_per_s"] < 1e-3


def test_a_plant_without_friction_is_refused_with_one_line(tmp_path):
    out = tmp_path / "out"
    done = subprocess.run(
        [sys.executable, "-m", "mjcable", "friction-study", "--out", str(out)]
        + ["--models", "mass-spring"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        "mjcable friction-study: --models: the mass-spring plant has no friction option"
    ]
    assert not out.exists()


def test_a_planner_option_the_planners_do_not_take_is_refused_with_one_line(tmp_path):
    out = tmp_path / "out"
    done = subprocess.run(
        [sys.executable, "-m", "mjcable", "friction-study", "--out", str(out)]
        + ["--planners", "route,equilibrium", "--planner-option", "refine_iterations=2"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        "mjcable friction-study: --planner-option refine_iterations: the equilibrium planner "
        "has no such option"
    ]
    assert not out.exists()


def test_the_report_tables_every_friction_and_counts_failures(tmp_path):
    runs = [
        {"model": "mujoco", "planner": "route", "friction": mu, "success": ok, "e_mean_mm": e}
        for mu, ok, e in ((0.0, True, 0.2), (0.0, False, 3.0), (0.3, False, 1.5))
    ]
    loops = [
        {"model": "mujoco", "friction": 0.0, "gap_mm": 0.0, "creep_mm_per_s": 0.0},
        {"model": "mujoco", "friction": 0.3, "gap_mm": 2.0, "creep_mm_per_s": 0.02},
        {"model": "mujoco", "friction": 0.3, "gap_mm": None, "creep_mm_per_s": None},
    ]
    figure = fs.plot_study(tmp_path / "f.png", runs, loops, [0.0, 0.3])
    text = fs.report_markdown(runs, loops, ["mujoco"], ["route"], [0.0, 0.3], 60.0, 1, figure)
    assert "| `mujoco` | `route` | 1/2; 1.60 mm | 0/1; 1.50 mm |" in text
    assert "| `mujoco` | 0.00 / 0.00 | 2.00 / 2.00 (1 failed) |" in text
    assert "| model: creep (mm/s) |" in text and "in 1.0 min wall" in text
    assert (tmp_path / "f.png").stat().st_size > 1000


def test_a_target_near_taut_keeps_a_sixty_fourth_of_the_path_past_it():
    start = np.array([[0.0, 0.0, 0.0], [0.4, 0.0, 0.0]])
    target = np.array([[0.0, 0.0, 0.0], [0.69, 0.0, 0.0]])  # 0.69 m apart, a 0.7 m cable
    beyond = fs.overshoot_poses(start, target, length=0.7)
    np.testing.assert_allclose(beyond, target + (target - start) / 64)


def test_a_plugin_plant_without_options_is_refused_with_one_line(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "mjcable", "friction-study", "--out", str(tmp_path / "o")]
        + ["--models", "mjcable.plants.base:Plant"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 2, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and "no friction option" in done.stderr


def test_a_generated_task_replayed_on_its_own_frictionless_statics_ends_on_its_shape(tmp_path):
    """A task made on the default chain's statics, its generating path driven on `mujoco`
    without friction, ends on the desired shape (the statics are the plant's); with friction
    the table holds the cable elsewhere. A shipped task has no path, and no replay."""
    from mjcable.experiments import benchgen

    [task], _ = benchgen.make_benchmark(1, 3, families=("gentle",), model="mujoco")
    [path] = benchgen.write_benchmark(tmp_path, [task])
    free = fs.hysteresis(str(path), "mujoco", 0.0)
    held = fs.hysteresis(str(path), "mujoco", 0.6)
    assert free["replay_mm"] < 0.05
    assert held["replay_mm"] > 5 * free["replay_mm"] + 0.05
    shipped = fs.hysteresis(str(TASKS / "bideform-tc3.toml"), "mujoco", 0.0)
    assert "replay_mm" not in shipped
    table = fs.replay_table([free, held, shipped], [0.0, 0.6])
    assert table.splitlines()[2].startswith(f"| `mujoco` | {free['replay_mm']:.2f} / ")
    assert fs.replay_table([shipped], [0.0]) == ""
