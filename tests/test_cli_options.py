"""Plant options and capabilities on the command line come from what each plant declares, not
from model names: an option reaches the plants that take it, and a flag no named plant takes is
one line naming it (exit 2)."""

from __future__ import annotations

import contextlib
import io

import pytest
from conftest import REPO

from mjcable.cli import main
from mjcable.errors import ConfigError
from mjcable.plants import check_options_for_plants, plant_options_for, plant_renders

TASK = str(REPO / "tasks" / "bideform-tc1.toml")


def _main(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(argv)
    return rc, err.getvalue()


def test_each_plant_gets_the_options_it_declares():
    options = {"segments": 12, "solver": "cg"}
    assert plant_options_for("mass-spring", options) == {"solver": "cg"}
    assert plant_options_for("mujoco", options) == {"segments": 12}
    check_options_for_plants(["mass-spring", "mujoco"], options)  # each option has a taker


def test_an_option_no_named_plant_takes_is_refused_by_name():
    with pytest.raises(ConfigError, match="--solver: none of these models"):
        check_options_for_plants(["mujoco", "mujoco-iiwa"], {"solver": "cg"})
    with pytest.raises(ConfigError, match="--segments: the mass-spring model has no option"):
        check_options_for_plants(["mass-spring"], {"segments": 12})
    with pytest.raises(ConfigError, match="--segments: expected a whole number in"):
        check_options_for_plants(["mass-spring", "mujoco"], {"segments": 2})


def test_only_plants_that_render_are_offered_for_video(tmp_path):
    assert plant_renders("mujoco") and plant_renders("mujoco-iiwa")
    assert not plant_renders("mass-spring") and not plant_renders("mujoco-flex")
    for model in ("mass-spring", "mujoco-flex"):
        rc, err = _main(
            ["run", TASK, "--model", model, "--video", str(tmp_path / "v.mp4"), "--out",
             str(tmp_path / model)]
        )  # fmt: skip
        assert rc == 2 and err.count("\n") == 1
        assert f"--video: the {model} model cannot render (these can: mujoco, mujoco-iiwa" in err
        assert not (tmp_path / model).exists() and not (tmp_path / "v.mp4").exists()


def test_a_batch_refuses_a_flag_none_of_its_models_takes(tmp_path):
    rc, err = _main(
        ["compare", "--models", "mujoco,mujoco-flex", "--solver", "cg", "--out", str(tmp_path)]
    )
    assert rc == 2 and "--solver: none of these models has the option 'solver'" in err


@pytest.mark.parametrize(
    "planner, option, message",
    [
        ("route", "foo=1", "--planner-option foo: the route planner has no such option"),
        ("route", "refine_iterations=-1", "planner option refine_iterations: expected a whole"),
        ("equilibrium", "refine_iterations=2", "the equilibrium planner has no such option"),
        ("route", "context=1", "--planner-option context: the route planner has no such option"),
    ],
)
def test_a_bad_planner_option_is_one_line_naming_it(tmp_path, planner, option, message):
    argv = ["run", TASK, "--planner", planner, "--planner-option", option]
    rc, err = _main([*argv, "--out", str(tmp_path / "out"), "--quiet"])
    assert rc == 2 and message in err and err.count("\n") == 1, err
    assert not (tmp_path / "out").exists()


def test_a_planner_option_reaches_the_planner(tmp_path):
    """gain=0.05 (the far gain's default) makes `equilibrium` correct 5 % per step from the start:
    the run records the option and ends differently from the default."""
    import json

    results = {}
    for name, extra in (("default", []), ("gain", ["--planner-option", "gain=0.05"])):
        argv = ["run", TASK, "--planner", "equilibrium", "--out", str(tmp_path / name), "--quiet"]
        assert _main([*argv, *extra])[0] == 0
        results[name] = json.loads((tmp_path / name / "result.json").read_text())
    assert results["gain"]["config"]["planner_options"] == {"gain": 0.05}
    assert results["default"]["config"]["planner_options"] == {}
    assert results["gain"]["sim_time_s"] != results["default"]["sim_time_s"]


@pytest.mark.parametrize("flag", ["--planner-option", "--plant-option"])
def test_an_option_without_a_key_is_one_line(tmp_path, flag):
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, "-m", "mjcable", "run", TASK, flag, "=3", "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        f"mjcable run: error: argument {flag}: expected KEY=VALUE, got '=3'"
    ]
    assert not (tmp_path / "o").exists()
