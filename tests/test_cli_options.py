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
