"""Planners and plants from outside the package: the README's example, run from a module in a
temporary folder, and the errors for bad plugin paths."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO, TASKS

from mjcable.errors import ConfigError
from mjcable.plugins import resolve


def _readme_example() -> str:
    text = (REPO / "README.md").read_text()
    section = text.split("### Bring your own planner", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_the_readme_planner_runs_from_outside_the_package(tmp_path):
    code = _readme_example()
    assert len(code.strip().splitlines()) < 30
    (tmp_path / "my_planner.py").write_text(code)
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    out = tmp_path / "out"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "mjcable",
            "run",
            str(TASKS / "bideform-tc1.toml"),
            "--planner",
            "my_planner:Straight",
            "--out",
            str(out),
            "--quiet",
        ],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    result = json.loads((out / "result.json").read_text())
    # Holding the grippers at the desired shape's end poses reaches an equilibrium shape.
    assert result["planner"] == "my_planner:Straight" and result["e_mean_mm"] < 0.2


@pytest.mark.parametrize(
    "spec, message",
    [
        ("nosuchname", "unknown name 'nosuchname'"),
        ("no_such_module_xyz:Cls", "cannot import 'no_such_module_xyz'"),
        ("json:NoSuchClass", "'json' has no class 'NoSuchClass'"),
        ("json:JSONDecoder", "is not a mjcable.planners.base.Planner subclass"),
        (":Cls", "expected package.module:Class"),
    ],
)
def test_bad_plugin_paths_get_one_line_naming_what_was_expected(spec, message):
    from mjcable.planners import PLANNERS
    from mjcable.planners.base import Planner

    with pytest.raises(ConfigError, match=re.escape(message)):
        resolve(spec, PLANNERS, "mjcable.planners", "--planner", Planner)


def test_a_bad_plugin_on_the_command_line_exits_2(tmp_path, capsys):
    from mjcable.cli import main

    code = main(
        [
            "run",
            str(TASKS / "bideform-tc1.toml"),
            "--planner",
            "json:JSONDecoder",
            "--out",
            str(tmp_path / "o"),
        ]
    )
    err = capsys.readouterr().err
    assert code == 2 and "--planner" in err and "Traceback" not in err
    assert not Path(tmp_path / "o" / "result.json").exists()


def test_an_entry_point_names_a_planner_from_an_installed_package(tmp_path, monkeypatch):
    """A package that declares ``[project.entry-points."mjcable.planners"]`` is found by name:
    a minimal installed distribution (a dist-info folder with entry_points.txt) on sys.path."""
    (tmp_path / "my_planner.py").write_text(_readme_example())
    info = tmp_path / "my_planner_pkg-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: my-planner-pkg\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[mjcable.planners]\nstraight = my_planner:Straight\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    from mjcable.core.task import load_task
    from mjcable.planners import PlannerContext, make_planner

    task = load_task(TASKS / "bideform-tc1.toml")
    planner = make_planner("straight", PlannerContext.from_task(task))
    assert type(planner).__name__ == "Straight" and type(planner).__module__ == "my_planner"
    from mjcable.runner import RunConfig, run_task

    result = run_task(task, RunConfig(model="mass-spring", planner="straight"))
    assert result.summary["success"] and result.summary["planner"] == "straight"


def test_the_readme_planner_drives_the_gymnasium_environment(tmp_path, monkeypatch):
    """The same external planner, through the environment: its pose changes as actions."""
    pytest.importorskip("gymnasium")
    (tmp_path / "my_planner.py").write_text(_readme_example())
    monkeypatch.syspath_prepend(str(tmp_path))
    import importlib

    straight = importlib.import_module("my_planner").Straight
    from mjcable.core.task import load_task
    from mjcable.envs import CableShapeEnv
    from mjcable.planners import PlannerContext

    task = load_task(TASKS / "bideform-tc1.toml")
    env = CableShapeEnv(task, "mass-spring")
    planner = straight(PlannerContext.from_task(task))
    obs, _ = env.reset(seed=0)
    free = task.dof.ravel()
    done = False
    while not done:
        action = (planner.plan(obs["points"], obs["poses"], obs["target"]) - obs["poses"]).ravel()
        obs, _, terminated, truncated, info = env.step(action[free])
        done = terminated or truncated
    assert terminated and info["success"] and info["summary"]["e_mean_mm"] < 0.2
