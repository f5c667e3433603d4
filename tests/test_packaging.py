"""The package's own data (models, tasks, benchmarks) and the scene commands, as an installed
package sees them: found through the package whatever the working folder, the exported scene
loading from any folder, the viewer refusing cleanly without a display. The wheel itself is
built and run by scripts/check_wheel.sh (CI)."""

from __future__ import annotations

import os
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pytest
from conftest import require_menagerie

import mjcable
from mjcable import cli, menagerie, resources
from mjcable.core.task import load_task
from mjcable.errors import ConfigError

REPO = Path(__file__).resolve().parents[1]
PACKAGE = Path(mjcable.__file__).resolve().parent


def test_packaged_data_is_found_through_the_package_not_the_cwd(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # an empty folder: nothing here to find by accident
    assert resources.data_dir() == PACKAGE / "data"
    assert len(list(resources.tasks_dir().glob("*.toml"))) == 18
    assert {p.name for p in resources.models_dir().iterdir()} >= {
        "scene.xml",
        "gripper.xml",
        "demo.xml",
    }
    sets = {p.name for p in resources.benchmarks_dir().iterdir() if p.is_dir()}
    assert {"reconfig-chain", "reconfig-mass-spring", "reconfig-table-chain"} <= sets
    path = resources.shipped_task("bideform-tc2")
    assert path == PACKAGE / "data" / "tasks" / "bideform-tc2.toml"
    assert load_task(path).name == "bideform-tc2"
    assert resources.default_tasks() == resources.tasks_dir()
    (tmp_path / "tasks").mkdir()  # a user's own set in the working folder wins
    assert resources.default_tasks() == Path("tasks")


def test_unknown_shipped_task_is_one_clear_error():
    with pytest.raises(ConfigError, match="no shipped task 'nope'.*bideform-tc1"):
        resources.shipped_task("nope")


def test_repository_paths_are_links_to_the_package_data():
    for name in ("tasks", "models", "benchmarks"):
        assert (REPO / name).resolve() == PACKAGE / "data" / name


def test_plant_and_task_tools_use_the_package_folders():
    from mjcable.plants.iiwa import scene

    assert scene.SCENE_XML == PACKAGE / "data" / "models" / "scene.xml"
    parser = cli.build_parser()
    assert parser.parse_args(["make-tasks"]).out == PACKAGE / "data" / "tasks"
    args = parser.parse_args(["reproduce", "--out", "x"])
    assert args.tasks is None  # resolved when the command runs (resources.default_tasks)


def test_shipped_scene_names_the_iiwa_relative_to_a_menagerie_root():
    root = ET.parse(resources.models_dir() / "scene.xml").getroot()
    (model,) = [m for m in root.iter("model") if m.get("name") == "iiwa14"]
    assert model.get("file") == menagerie.IIWA14_RELPATH.as_posix()


def test_view_without_a_display_exits_2_with_one_line(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    for argv in (["view"], ["view", "bideform-tc1"]):
        assert cli.main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "no display" in err


def test_export_scene_of_an_unknown_task_exits_2(tmp_path, capsys):
    assert cli.main(["export-scene", "no-such-task", "--out", str(tmp_path / "o")]) == 2
    assert "no shipped task 'no-such-task'" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_export_scene_of_a_task_the_arms_cannot_hold_exits_2(tmp_path, monkeypatch, capsys):
    from mjcable.errors import PlantFailure
    from mjcable.plants import mujoco_iiwa

    def unreachable(task):
        raise PlantFailure("arm 1: 0.2 m out of reach")

    monkeypatch.setattr(mujoco_iiwa, "MujocoIiwaPlant", unreachable)
    assert cli.main(["export-scene", "bideform-tc1", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot hold its initial shape: arm 1: 0.2 m" in err


@pytest.fixture(scope="module")
def iiwa_plant_module():
    require_menagerie()
    from mjcable.plants import mujoco_iiwa

    return mujoco_iiwa


@pytest.mark.iiwa
def test_exported_scene_is_the_plants_scene_from_any_folder(iiwa_plant_module, tmp_path):
    """Export, move the folder elsewhere, load it from a third working folder: the model is
    the plant's (same structure and parameters), its keyframe the plant's initial state."""
    out = tmp_path / "export"
    assert cli.main(["export-scene", "bideform-tc1", "--out", str(out)]) == 0
    text = (out / "scene.xml").read_text()
    assert "menagerie" not in text.split("-->", 1)[1].lower()  # no path into a Menagerie
    moved = tmp_path / "moved" / "cell"
    shutil.move(str(out), moved)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    cwd = os.getcwd()
    try:
        os.chdir(elsewhere)
        model = mujoco.MjModel.from_xml_path(os.path.relpath(moved / "scene.xml"))
    finally:
        os.chdir(cwd)

    plant = iiwa_plant_module.MujocoIiwaPlant(load_task(resources.shipped_task("bideform-tc1")))
    ref, rd = plant.model, plant.data
    for field in ("nq", "nv", "nu", "nbody", "ngeom", "nsite", "neq", "nmesh", "nmeshvert"):
        assert getattr(model, field) == getattr(ref, field), field
    for field in ("geom_type", "geom_contype", "geom_conaffinity", "geom_group", "jnt_type"):
        assert np.array_equal(getattr(model, field), getattr(ref, field)), field
    for field in ("body_mass", "body_gravcomp", "geom_size", "jnt_range", "actuator_gainprm"):
        assert np.allclose(getattr(model, field), getattr(ref, field), rtol=1e-5, atol=1e-6), field
    assert np.allclose(model.opt.gravity, [0, 0, -9.81])
    assert model.opt.disableflags == ref.opt.disableflags
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("initial").id)
    mujoco.mj_forward(model, data)
    assert np.array_equal(data.qpos, rd.qpos) and np.array_equal(data.ctrl, rd.ctrl)
    # XML keeps 6 significant digits of the frames: positions agree to a few micrometres.
    assert np.abs(data.site_xpos - rd.site_xpos).max() < 2e-5
    plant.close()
