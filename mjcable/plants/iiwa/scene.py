"""The scene of the `mujoco-iiwa` plant: its files, the arms' names and frames, and loading it.

``models/scene.xml`` (layout and reasons in ``models/README.md``): the two arms hang upside
down from an overhead gantry above a table: bases 1.806 m above the floor at (0.2, 0) (arm 1,
holds cable end 1) and (0.5, 0) (arm 2, end 2); the task plane is z = 0.76 m and task (x, y) =
world (x, y). A hanging arm reaches a full disc of radius ~0.65 m in the plane with its tool
pointing down, so both arms reach all of :data:`mjcable.core.workspace.BOX` (an upright arm's
tool-down reach is an annulus around its base, and two annuli cannot both cover a box the tasks
fit in). Each flange carries our gripper (``models/gripper.xml``) with the cable end clamped at
its ``tcp`` site (x along the cable, z along the tool axis).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np

from mjcable import menagerie, resources
from mjcable.core.geometry import quat_z

#: The packaged MJCF folder (our own models; the iiwa comes from the Menagerie).
MODELS = resources.models_dir()
SCENE_XML = MODELS / "scene.xml"
GRIPPER_XML = MODELS / "gripper.xml"
DEMO_XML = MODELS / "demo.xml"

ARMS = ("arm1", "arm2")
JOINTS = tuple(f"joint{i}" for i in range(1, 8))
ACTUATORS = tuple(f"actuator{i}" for i in range(1, 8))

#: Rotation of each gripper about its flange axis (rad), chosen so that the cable direction
#: phi = 0 needs joint 7 near 0 in the arms' usual postures (arm 1 faces -x, arm 2 faces +x).
GRIPPER_YAW = {"arm1": math.pi, "arm2": 0.0}

#: The cable's colour: red (as in the paper's figures), unlike the arms' orange and grey.
CABLE_RGBA = (0.8, 0.08, 0.08, 1.0)

#: Collision bit of the table top (its conaffinity in scene.xml) and of the cable on it.
TABLE_BIT = 2

#: The gripper frame of :mod:`mjcable.cables.mjchain` (x along the cable, z up, normal to the
#: plane) in the gripper body: at the tcp, turned half a turn about x.
CHAIN_FRAME = (np.array([0.0, 0.0, 0.1]), np.array([0.0, 1.0, 0.0, 0.0]))


def scene_xml(demo: bool = False) -> str:
    """The text of ``models/scene.xml`` with every file reference made absolute, the iiwa
    model's pointing at :func:`mjcable.menagerie.iiwa14_xml` (raises MenagerieNotFound), and
    the viewer demo (``demo.xml``) spliced in (`demo`) or left out."""
    iiwa = menagerie.iiwa14_xml()
    root = ET.parse(SCENE_XML).getroot()
    for parent in list(root.iter()):
        for child in list(parent):
            if child.tag == "include" and child.get("file") == DEMO_XML.name:
                parent.remove(child)
    if demo:
        root.extend(list(ET.parse(DEMO_XML).getroot()))
    for elem in root.iter():
        file = elem.get("file")
        if file is None:
            continue
        if elem.tag == "model" and elem.get("name") == "iiwa14":
            elem.set("file", str(iiwa))
        elif not Path(file).is_absolute():
            elem.set("file", str((MODELS / file).resolve()))
    return ET.tostring(root, encoding="unicode")


def load_scene_spec() -> mujoco.MjSpec:
    """``models/scene.xml`` as an :class:`mujoco.MjSpec`: the iiwa model taken from
    :func:`mjcable.menagerie.iiwa14_xml` (raises MenagerieNotFound), without the viewer demo
    (``demo.xml``), with :data:`GRIPPER_XML` attached rigidly at each arm's
    ``attachment_site`` (names ``arm1/gripper``, ``arm1/tcp``, ...), the arms' and grippers'
    gravity compensated, gravity on, and no keyframes. Collision bits are as in the files."""
    spec = mujoco.MjSpec.from_string(scene_xml())
    spec.option.gravity = [0.0, 0.0, -9.81]  # off in the viewer scene, see there
    for key in list(spec.keys):
        spec.delete(key)
    for arm in ARMS:
        gripper = mujoco.MjSpec.from_file(str(GRIPPER_XML))
        body = spec.site(f"{arm}/attachment_site").attach_body(
            gripper.body("gripper"), f"{arm}/", ""
        )
        body.quat = quat_z(GRIPPER_YAW[arm]).tolist()
    for body in spec.bodies:
        if body.name.split("/")[0] in ARMS:
            body.gravcomp = 1.0
    return spec


def tcp_rotation(phi: float) -> np.ndarray:
    """World rotation of a gripper's ``tcp`` site holding the cable along phi: x = e(phi),
    z = down (tool axis into the plane), y = z x x."""
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])


def site_pos(model: mujoco.MjModel, name: str) -> np.ndarray:
    """World position of site `name` at the model's reference configuration (qpos0)."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    return data.site_xpos[model.site(name).id].copy()
