"""The work cell as a user sees it: written out as a self-contained MJCF, or opened in the viewer.

The shipped ``models/scene.xml`` names the KUKA iiwa 14 relative to a Menagerie root, which
MJCF cannot resolve by itself (it reads no environment variables). :func:`export_scene` builds
the ``mujoco-iiwa`` plant's own scene for a task (arms, grippers, the task's cable laid along
its initial shape, the physics options the plant runs with) and writes it as one
``scene.xml`` with the keyframe ``initial`` (the arms at the IK solution for the initial grasp
poses, the servos commanded there). The meshes it needs are copied next to it into
``assets/`` with the Menagerie's licence, so the folder loads from anywhere and can be moved
to another machine as it is. :func:`view` opens :mod:`mujoco.viewer` on the same scene (or,
without a task, on the cell's demo: a default cable, keyframe ``hold``).
"""

from __future__ import annotations

import os
import shutil
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from mjcable import menagerie
from mjcable.core.task import Task
from mjcable.errors import ConfigError, PlantFailure

#: The keyframe the exported scene starts from.
KEYFRAME = "initial"

#: The folder, beside the exported scene.xml, that takes the meshes.
ASSETS = "assets"


def _fmt(values: np.ndarray) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(values))


def _iiwa_asset_dirs() -> list[Path]:
    """Where the iiwa's mesh and texture files lie: its compiler's meshdir / texturedir."""
    iiwa = menagerie.iiwa14_xml()
    compiler = ET.parse(iiwa).getroot().find("compiler")
    names = [] if compiler is None else [compiler.get("meshdir"), compiler.get("texturedir")]
    dirs = [iiwa.parent / name for name in names if name]
    return list(dict.fromkeys(dirs + [iiwa.parent]))


def _merge_default_classes(root: ET.Element) -> None:
    """Merge the default classes MjSpec writes twice: each attached model brings its own top
    class, named ``<prefix>main``, so the iiwa and the gripper attached with the same prefix
    both give ``arm1/main``, which MJCF refuses. Merging is exact while neither sets anything
    itself (their nested classes carry every default), which is checked."""
    for parent in root.iter("default"):
        seen: dict[str, ET.Element] = {}
        for child in list(parent.findall("default")):
            name = child.get("class", "")
            if name not in seen:
                seen[name] = child
                continue
            first = seen[name]
            for elem in (first, child):
                if set(elem.attrib) != {"class"} or any(c.tag != "default" for c in elem):
                    raise RuntimeError(f"export-scene: default class {name!r} twice, not empty")
            first.extend(list(child))
            parent.remove(child)


def export_scene(task: Task, out: Path) -> Path:
    """Write the ``mujoco-iiwa`` plant's scene for `task` to ``out/scene.xml`` (meshes into
    ``out/assets``) and return its path. Raises MenagerieNotFound without the iiwa model and
    ConfigError when the arms cannot take the task's initial grasp."""
    from mjcable.plants.mujoco_iiwa import MujocoIiwaPlant

    try:
        plant = MujocoIiwaPlant(task)
    except PlantFailure as exc:
        raise ConfigError(
            f"task {task.name}: the arms cannot hold its initial shape: {exc}"
        ) from None
    try:
        root = ET.fromstring(plant.spec.to_xml())
        _merge_default_classes(root)
        qpos, ctrl = plant.data.qpos.copy(), plant.data.ctrl.copy()
    finally:
        plant.close()
    out = Path(out)
    (out / ASSETS).mkdir(parents=True, exist_ok=True)
    sources = _iiwa_asset_dirs()
    for elem in root.iter():
        name = elem.get("file")
        if name is None:
            continue
        found = next((d / name for d in sources if (d / name).is_file()), None)
        if found is None:
            raise ConfigError(f"export-scene: {elem.tag} file {name!r} not found in {sources}")
        shutil.copyfile(found, out / ASSETS / Path(name).name)
        elem.set("file", Path(name).name)
    licence = menagerie.iiwa14_xml().parent / "LICENSE"
    if licence.is_file():
        shutil.copyfile(licence, out / ASSETS / "LICENSE-mujoco-menagerie-kuka_iiwa_14")
    compiler = root.find("compiler")
    if compiler is None:
        compiler = ET.Element("compiler")
        root.insert(0, compiler)
    compiler.set("meshdir", ASSETS)
    compiler.set("texturedir", ASSETS)
    keyframe = ET.SubElement(root, "keyframe")
    ET.SubElement(keyframe, "key", name=KEYFRAME, qpos=_fmt(qpos), ctrl=_fmt(ctrl))
    ET.indent(root, space="  ")
    name = task.name.replace("--", "- -")  # "--" may not appear in an XML comment
    header = (
        f"<!-- mjcable export-scene: task {name!r} on the mujoco-iiwa plant, at keyframe "
        f"{KEYFRAME!r}.\n     The KUKA iiwa 14 meshes in {ASSETS}/ are the MuJoCo Menagerie's "
        "(BSD-3-Clause, licence beside them). -->\n"
    )
    path = out / "scene.xml"
    path.write_text(header + ET.tostring(root, encoding="unicode") + "\n")
    return path


def has_display() -> bool:
    """Whether a window can open: always on macOS and Windows, else with X11 or Wayland."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def view(task: Task | None) -> None:
    """Open the MuJoCo viewer (blocks until it is closed) on the plant's scene for `task` at its
    initial state, or on the cell's demo scene (keyframe ``hold``) without one. Raises
    ConfigError when there is no display."""
    if not has_display():
        raise ConfigError(
            "no display (DISPLAY and WAYLAND_DISPLAY are unset); the viewer needs one "
            "(`mjcable export-scene TASK --out DIR` writes the scene instead)"
        )
    import tempfile

    import mujoco.viewer

    if task is None:
        from mjcable.plants.iiwa.scene import scene_xml

        model = mujoco.MjModel.from_xml_string(scene_xml(demo=True))
        key = model.key("hold").id
    else:
        with tempfile.TemporaryDirectory() as folder:
            model = mujoco.MjModel.from_xml_path(str(export_scene(task, Path(folder))))
        key = model.key(KEYFRAME).id
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, key)
    mujoco.viewer.launch(model, data)
