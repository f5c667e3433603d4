"""The `mujoco-iiwa` plant: the MuJoCo cable chain held by two KUKA iiwa 14 arms.

Scene (``models/scene.xml``; layout and reasons in ``models/README.md``). The two arms hang
upside down from an overhead gantry above a table: bases 1.806 m above the floor at
(0.2, 0) (arm 1, holds cable end 1) and (0.5, 0) (arm 2, end 2); the task plane is z = 0.76 m
and task (x, y) = world (x, y). A hanging arm reaches a full disc of radius ~0.65 m in the
plane with its tool pointing down, so both arms reach all of :data:`mjcable.core.workspace.BOX`
(an upright arm's tool-down reach is an annulus around its base, and two annuli cannot both
cover a box the tasks fit in). Each flange carries our gripper (``models/gripper.xml``) with
the cable end clamped at its ``tcp`` site (x along the cable, z along the tool axis); the
chain (:mod:`mjcable.cables.mjchain`) is rigid in arm 1's gripper and welded to arm 2's.

Control. Every ``1 / ik_rate`` s, mink differential IK integrates a 14-joint configuration
towards the commanded planar poses (x, y, phi), each mapped to the tcp pose "tool axis down,
cable along phi": one :class:`mink.FrameTask` per tcp, a :class:`mink.PostureTask` (towards
the start configuration, resolving each arm's redundancy), :class:`mink.ConfigurationLimit`,
:class:`mink.VelocityLimit` (the iiwa 14's joint speeds) and a
:class:`mink.CollisionAvoidanceLimit` between the two arms (capsules covering the Menagerie's
collision spheres, see :func:`add_collision_proxies`), QP solver daqp. The IK target is the
commanded pose at the end of the IK step; the configuration, ramped linearly over the physics
steps in between plus the velocity feed-forward (kv/kp) qdot that cancels the servo's damping
lag, is the set point of the Menagerie's position actuators (kp 2000, kv 200); the arms'
gravity is compensated. A target the IK cannot reach within ``unreachable_mm`` /
``unreachable_deg`` for longer than ``grace_s`` raises :class:`~mjcable.errors.PlantFailure`
("unreachable: ...").

The IK runs on its own model (the arms and grippers without the cable), so the chain's
3 (M - 1) ball-joint dofs never enter the QP, and starts from an analytic solution
(:meth:`DualArmIK.seed`: planar arm, elbow raised on the target's side, so the two elbows point
away from each other). Physics contacts: only the cable with the table, and only with
``on_table=True`` (then the cable feels gravity and friction); otherwise the cable floats,
gravity compensated, in the plane (its axis at the table top + radius) without contacts. The
arms' physics contacts are off: the IK keeps them apart.

Planarity. By default (``planar=True``) the chain's M - 1 ball joints are turned into hinges
about the plane normal (same stiffness, damping and armature): the cable stays in its plane, as
in the paper, and the physics is ~1.5x cheaper. The two end capsules also get a pitch hinge
(:func:`mjcable.cables.mjchain.make_planar`), so that the arms' sub-millimetre tracking errors out
of the plane tilt the chain instead of opening the weld (without them: 1.02 mm out of the plane on
bmdeform-tc1; with them 0.12 mm). With ``planar=False`` (mjchain's ball joints) a floating cable
pushed together buckles out of the plane as readily as in it: the planar equilibrium is out-of-plane
unstable (with ideal grippers, 5 of the 12 BIDeform/BMDeform tasks left the plane by 20-105 mm under
the planner; see the README). ``on_table=True`` supports such a cable physically, at ~3-7x the cost
per step (contacts). ``max_plane_deviation_m`` in :meth:`diagnostics` reports the excursion.
"""

from __future__ import annotations

import math
import time as _time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import mink
import mujoco
import numpy as np

from mjcable import menagerie, resources
from mjcable.cables import mjchain
from mjcable.core.geometry import wrap_angle
from mjcable.core.task import Task
from mjcable.errors import ConfigError, PlantFailure
from mjcable.plants import SEGMENTS, Option, checked_target
from mjcable.plants.base import Plant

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

_BAD_WARNINGS = tuple(
    int(w)
    for w in (
        mujoco.mjtWarning.mjWARN_BADQACC,
        mujoco.mjtWarning.mjWARN_BADQVEL,
        mujoco.mjtWarning.mjWARN_BADQPOS,
    )
)

#: The keyword options of :class:`MujocoIiwaPlant`.
PLANT_OPTIONS = (
    "segments",
    "ik_rate",
    "timestep",
    "on_table",
    "planar",
    "friction",
    "bending_law",
    "end_treatment",
    "unreachable_mm",
    "unreachable_deg",
    "grace_s",
    "max_gap_mm",
    "camera",
    "ik",
)

#: The cable's colour: red (as in the paper's figures), unlike the arms' orange and grey.
CABLE_RGBA = (0.8, 0.08, 0.08, 1.0)

#: A typical pair of grasp poses (a straight 0.7 m cable along x): its IK configuration
#: decides which of the two mirror branches an arm starts in.
NOMINAL_POSES = np.array([[0.0, 0.0, 0.0], [0.7, 0.0, 0.0]])

#: KUKA LBR iiwa 14 R820 maximum joint speeds (deg/s), axes 1..7.
IIWA14_MAX_SPEED_DEG = (85.0, 85.0, 100.0, 75.0, 130.0, 135.0, 135.0)

#: Link lengths of the iiwa 14 (m): base to shoulder (joint 2), shoulder to elbow (joint 4),
#: elbow to wrist (joint 6), wrist to flange (attachment_site).
_SHOULDER, _UPPER, _FORE, _WRIST = 0.36, 0.42, 0.40, 0.126
#: Flange to tcp along the tool axis (models/gripper.xml).
_TCP = 0.1


# ---------------------------------------------------------------------------------------------
# Scene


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
        body.quat = _quat_z(GRIPPER_YAW[arm]).tolist()
    for body in spec.bodies:
        if body.name.split("/")[0] in ARMS:
            body.gravcomp = 1.0
    return spec


def _quat_z(angle: float) -> np.ndarray:
    return np.array([math.cos(0.5 * angle), 0.0, 0.0, math.sin(0.5 * angle)])


#: Collision bit of the IK's arm-arm avoidance geoms (proxies and gripper spheres; only the IK
#: model has them set).
IK_COLLISION_BIT = 4
#: Collision bit of the table top (its conaffinity in scene.xml) and of the cable on it.
TABLE_BIT = 2


def add_collision_proxies(spec: mujoco.MjSpec) -> dict[str, list[str]]:
    """Cover every arm link's Menagerie collision spheres with one to three capsules (group 5,
    named ``<body>_proxy<k>``); the grippers keep their two spheres. Returns, per arm, the
    names of these geoms, on which the IK's collision avoidance acts (~14 per arm instead of
    ~46 spheres: ~200 pairs instead of ~2200 keep the QP small). Sets their collision bits to
    :data:`IK_COLLISION_BIT` and clears the Menagerie spheres' bits."""
    out: dict[str, list[str]] = {arm: [] for arm in ARMS}
    for body in spec.bodies:
        arm = body.name.split("/")[0]
        if arm not in ARMS:
            continue
        spheres = [g for g in body.geoms if g.type == mujoco.mjtGeom.mjGEOM_SPHERE and g.group == 3]
        if not spheres:
            continue
        if body.name == f"{arm}/gripper":
            for g in spheres:
                g.contype = g.conaffinity = IK_COLLISION_BIT
                out[arm].append(g.name)
            continue
        for g in spheres:
            g.contype = g.conaffinity = 0
        centers = np.array([g.pos for g in spheres], dtype=float)
        radii = np.array([g.size[0] for g in spheres], dtype=float)
        for k, (pos, quat, radius, half) in enumerate(_capsule_cover(centers, radii)):
            name = f"{body.name}_proxy{k}"
            body.add_geom(
                name=name,
                type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                pos=list(pos),
                quat=list(quat),
                size=[radius, half, 0.0],
                contype=IK_COLLISION_BIT,
                conaffinity=IK_COLLISION_BIT,
                group=5,
                rgba=[0.2, 0.6, 1.0, 0.3],
            )
            out[arm].append(name)
    return out


def _capsule_cover(
    centers: np.ndarray, radii: np.ndarray, depth: int = 0
) -> list[tuple[np.ndarray, np.ndarray, float, float]]:
    """Capsules that together contain all the spheres: one enclosing capsule, split in two
    along the centres' principal direction (up to twice) while it is more than 20 % fatter than
    the largest sphere."""
    capsule = _enclosing_capsule(centers, radii)
    if capsule[2] <= 1.2 * radii.max() or len(centers) <= 2 or depth >= 2:
        return [capsule]
    mean = centers.mean(axis=0)
    _, _, vt = np.linalg.svd(centers - mean)
    order = np.argsort((centers - mean) @ vt[0])
    k = len(centers) // 2
    low, high = order[: k + 1], order[k:]
    return _capsule_cover(centers[low], radii[low], depth + 1) + _capsule_cover(
        centers[high], radii[high], depth + 1
    )


def _enclosing_capsule(
    centers: np.ndarray, radii: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float, float]:
    """A capsule (pos, quat of its z axis, radius, half length) containing all the spheres:
    axis along the centres' principal direction, spanning their projections."""
    mean = centers.mean(axis=0)
    if len(centers) == 1:
        return mean, np.array([1.0, 0.0, 0.0, 0.0]), float(radii[0]), 1e-4
    _, _, vt = np.linalg.svd(centers - mean)
    axis = vt[0]
    t = (centers - mean) @ axis
    off = centers - mean - np.outer(t, axis)
    radius = float(np.max(np.linalg.norm(off, axis=1) + radii))
    lo, hi = float(t.min()), float(t.max())
    pos = mean + 0.5 * (lo + hi) * axis
    quat = np.zeros(4)
    mujoco.mju_quatZ2Vec(quat, axis)
    return pos, quat, radius, max(0.5 * (hi - lo), 1e-4)


#: Links left out of the IK's arm-arm collision pairs: the bases are fixed and each link 1
#: only turns about its own base axis, within 0.14 m of it, and the bases are 0.3 m apart.
IK_COLLISION_SKIP = ("base", "link1")


def arm_collision_geoms(
    model: mujoco.MjModel, arm: str, skip: tuple = IK_COLLISION_SKIP
) -> list[int]:
    """Ids of one arm's IK collision geoms (see :func:`add_collision_proxies`), without those
    of the links in `skip`."""
    out = []
    for g in range(model.ngeom):
        body = model.body(model.geom_bodyid[g]).name
        if (
            body.split("/")[0] == arm
            and body.split("/")[-1] not in skip
            and model.geom_contype[g] == IK_COLLISION_BIT
        ):
            out.append(g)
    return out


def tcp_rotation(phi: float) -> np.ndarray:
    """World rotation of a gripper's ``tcp`` site holding the cable along phi: x = e(phi),
    z = down (tool axis into the plane), y = z x x."""
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])


#: The gripper frame of :mod:`mjcable.cables.mjchain` (x along the cable, z up, normal to the plane)
#: in the gripper body: at the tcp, turned half a turn about x.
_CHAIN_FRAME = (np.array([0.0, 0.0, 0.1]), np.array([0.0, 1.0, 0.0, 0.0]))


# ---------------------------------------------------------------------------------------------
# Differential IK for both arms


def build_ik_model() -> mujoco.MjModel:
    """The IK's model: the scene with the two arms, their grippers and collision proxies, no
    cable (raises MenagerieNotFound without the Menagerie)."""
    spec = load_scene_spec()
    add_collision_proxies(spec)
    return spec.compile()


@dataclass
class IKSettings:
    """Costs, limits and solver of :class:`DualArmIK` (mink units: costs per m and per rad)."""

    rate: float = 100.0  # Hz
    position_cost: float = 1.0
    orientation_cost: float = 0.5
    posture_cost: float = 1e-3
    lm_damping: float = 1e-3
    damping: float = 1e-4
    limit_margin: float = 0.03  # rad kept from every joint limit
    limit_gain: float = 0.95
    speed_scale: float = 1.0  # times the iiwa 14 maximum joint speeds
    collision_min: float = 0.02  # m, closest the arms may get
    collision_detect: float = 0.05  # m, distance at which the limit engages
    collision_gain: float = 0.85
    solver: str = "daqp"


class DualArmIK:
    """mink differential IK of the two arms (the IK model: arms and grippers, no cable)."""

    def __init__(self, model: mujoco.MjModel, settings: IKSettings | None = None):
        self.model = model
        self.settings = s = settings or IKSettings()
        self.dt = 1.0 / s.rate
        self.configuration = mink.Configuration(model)
        self.frame_tasks = [
            mink.FrameTask(
                f"{arm}/tcp",
                "site",
                position_cost=s.position_cost,
                orientation_cost=s.orientation_cost,
                lm_damping=s.lm_damping,
            )
            for arm in ARMS
        ]
        self.posture_task = mink.PostureTask(model, cost=s.posture_cost)
        speeds = np.radians(IIWA14_MAX_SPEED_DEG) * s.speed_scale
        self.collision = mink.CollisionAvoidanceLimit(
            model,
            [(arm_collision_geoms(model, "arm1"), arm_collision_geoms(model, "arm2"))],
            gain=s.collision_gain,
            minimum_distance_from_collisions=s.collision_min,
            collision_detection_distance=s.collision_detect,
        )
        self.limits = [
            mink.ConfigurationLimit(
                model, gain=s.limit_gain, min_distance_from_limits=s.limit_margin
            ),
            mink.VelocityLimit(
                model,
                {
                    f"{arm}/{j}": float(v)
                    for arm in ARMS
                    for j, v in zip(JOINTS, speeds, strict=True)
                },
            ),
        ]
        # The collision limit only adds rows for pairs whose bounding spheres are within its
        # detection distance (mink's broadphase); when none is, leaving it out of the QP gives
        # the same solution for less work (arms apart: ~0.12 instead of ~0.23 ms per step).
        pairs = np.array(self.collision.geom_id_pairs, dtype=int).reshape(-1, 2)
        self._pair_a, self._pair_b = pairs[:, 0], pairs[:, 1]
        self._pair_reach = model.geom_rbound[pairs[:, 0]] + model.geom_rbound[pairs[:, 1]]
        self._pair_reach += s.collision_detect
        self._fromto = np.zeros(6)
        self._quat = np.zeros(4)
        self.qadr = np.array(
            [model.joint(f"{arm}/{j}").qposadr[0] for arm in ARMS for j in JOINTS], dtype=int
        )
        self.jid = np.array([model.joint(f"{arm}/{j}").id for arm in ARMS for j in JOINTS])
        self.tcp = [model.site(f"{arm}/tcp").id for arm in ARMS]
        self.base = [model.body(f"{arm}/base").id for arm in ARMS]
        self.plane_z = float(_site_pos(model, "task_plane")[2])
        self._targets = np.zeros((2, 3))
        self._yaw_model = self._fit_yaw_model()
        #: Configuration for :data:`NOMINAL_POSES`: the branch choice of :meth:`seed`.
        self.nominal = self.seed(NOMINAL_POSES, near=np.zeros(model.nq))
        self.solve_time = 0.0
        self.calls = 0

    # -- targets -------------------------------------------------------------------------------

    def se3(self, pose: np.ndarray) -> mink.SE3:
        """The tcp target for a planar pose: :func:`tcp_rotation` is the half turn about the
        horizontal axis at phi / 2, i.e. the quaternion (0, cos phi/2, sin phi/2, 0)."""
        x, y, phi = (float(v) for v in pose)
        half = 0.5 * phi
        wxyz_xyz = np.array([0.0, math.cos(half), math.sin(half), 0.0, x, y, self.plane_z])
        return mink.SE3(wxyz_xyz=wxyz_xyz)

    def set_targets(self, poses: np.ndarray) -> None:
        self._targets = np.array(poses, dtype=float).reshape(2, 3)
        for task, pose in zip(self.frame_tasks, self._targets, strict=True):
            task.set_target(self.se3(pose))

    @property
    def q(self) -> np.ndarray:
        return self.configuration.q

    def reset(self, q: np.ndarray, posture: np.ndarray | None = None) -> None:
        self.configuration.update(np.array(q, dtype=float))
        self.posture_task.set_target(np.array(q if posture is None else posture, dtype=float))

    # -- one step ------------------------------------------------------------------------------

    def step(self) -> np.ndarray:
        """Solve and integrate one IK step of ``dt`` towards the targets; returns the joint
        velocity (nv,). A QP without solution (conflicting limits) holds still."""
        t0 = _time.perf_counter()
        tasks = [*self.frame_tasks, self.posture_task]
        limits = self.limits
        if self._collision_active():
            limits = [*limits, self.collision]
        try:
            v = mink.solve_ik(
                self.configuration,
                tasks,
                self.dt,
                self.settings.solver,
                damping=self.settings.damping,
                limits=limits,
            )
        except mink.exceptions.NoSolutionFound:
            v = np.zeros(self.model.nv)
        self.configuration.integrate_inplace(v, self.dt)
        self.solve_time += _time.perf_counter() - t0
        self.calls += 1
        return v

    def _collision_active(self) -> bool:
        """Whether any pair is within the collision limit's detection distance (bounding
        spheres first, then the exact distance of the few pairs they leave)."""
        data = self.configuration.data
        diff = data.geom_xpos[self._pair_a] - data.geom_xpos[self._pair_b]
        near = np.flatnonzero(np.einsum("ij,ij->i", diff, diff) <= self._pair_reach**2)
        detect = self.settings.collision_detect
        for k in near:
            a, b = int(self._pair_a[k]), int(self._pair_b[k])
            if mujoco.mj_geomDistance(self.model, data, a, b, detect, self._fromto) < detect:
                return True
        return False

    def residuals(self) -> np.ndarray:
        """(2, 2): per end, position error (m) and orientation error (rad) of the IK
        configuration against the targets."""
        data = self.configuration.data
        out = np.zeros((2, 2))
        quat = self._quat
        for i, (site, pose) in enumerate(zip(self.tcp, self._targets, strict=True)):
            dx = data.site_xpos[site] - (pose[0], pose[1], self.plane_z)
            out[i, 0] = math.sqrt(float(dx @ dx))
            mujoco.mju_mat2Quat(quat, data.site_xmat[site])
            half = 0.5 * pose[2]
            dot = abs(quat[1] * math.cos(half) + quat[2] * math.sin(half))
            out[i, 1] = 2.0 * math.acos(min(1.0, dot))
        return out

    def converge(self, poses: np.ndarray, iterations: int = 400, tol: float = 1e-7) -> np.ndarray:
        """Iterate :meth:`step` towards fixed poses until the residual is below `tol`
        (m / rad) or `iterations` are spent; returns the residuals."""
        self.set_targets(poses)
        res = self.residuals()
        for _ in range(iterations):
            if res.max() < tol:
                break
            self.step()
            res = self.residuals()
        return res

    def limit_margin(self, q: np.ndarray | None = None) -> float:
        """Smallest distance (rad) of an arm joint of `q` (default: the current
        configuration) from its limits; negative when a limit is exceeded."""
        q = self.q if q is None else np.asarray(q, dtype=float)
        lo, hi = self.model.jnt_range[self.jid, 0], self.model.jnt_range[self.jid, 1]
        qj = q[self.qadr]
        return float(np.min(np.minimum(qj - lo, hi - qj)))

    # -- analytic seed -------------------------------------------------------------------------

    def seed(
        self, poses: np.ndarray, near: np.ndarray | None = None, elbow: tuple = (1.0, 1.0)
    ) -> np.ndarray:
        """A joint configuration (nq,) that reaches `poses` exactly when they are reachable:
        per arm, the planar solution (joints 3 and 5 at zero) with the elbow raised on the
        target's side (so the two arms' elbows point away from each other), joint 7 setting the
        yaw. Of the two mirror branches (joint 1 half a turn apart), the one within the joint
        limits and closest to `near` (default: the current configuration) is taken."""
        near = self.q if near is None else np.asarray(near, dtype=float)
        q = near.copy()
        data = self.configuration.data
        lo, hi = self.model.jnt_range[:, 0], self.model.jnt_range[:, 1]
        margin = self.settings.limit_margin
        for i, pose in enumerate(np.asarray(poses, dtype=float).reshape(2, 3)):
            adr = self.qadr[7 * i : 7 * i + 7]
            jid = self.jid[7 * i : 7 * i + 7]
            pb = data.xpos[self.base[i]]
            rb = data.xmat[self.base[i]].reshape(3, 3)
            wrist = np.array([pose[0], pose[1], self.plane_z + _WRIST + _TCP])
            w = rb.T @ (wrist - pb)
            theta = math.atan2(w[1], w[0])
            r, z = math.hypot(w[0], w[1]), w[2] - _SHOULDER
            d = min(math.hypot(r, z), _UPPER + _FORE - 1e-6)
            alpha = math.atan2(r, z)
            cos_b = (_UPPER**2 + d**2 - _FORE**2) / (2.0 * _UPPER * d)
            q2 = alpha + elbow[i] * math.acos(min(1.0, max(-1.0, cos_b)))
            fore = math.atan2(r - _UPPER * math.sin(q2), z - _UPPER * math.cos(q2))
            best, best_cost = None, math.inf
            for b, (a0, s1, s7) in zip((1.0, -1.0), self._yaw_model[i], strict=True):
                q1 = float(wrap_angle(theta if b > 0 else theta + math.pi))
                q7 = float(wrap_angle(s7 * (pose[2] - a0 - s1 * q1)))
                joints = np.array([q1, b * q2, 0.0, -b * (fore - q2), 0.0, -b * fore, q7])
                inside = np.all(joints >= lo[jid] + margin) and np.all(joints <= hi[jid] - margin)
                cost = abs(float(wrap_angle(q1 - near[adr[0]]))) + abs(q7 - near[adr[6]])
                cost += 0.0 if inside else 100.0
                if cost < best_cost:
                    best, best_cost = joints, cost
            q[adr] = best
        return q

    def _fit_yaw_model(self) -> list[list[tuple[float, float, float]]]:
        """Per arm and mirror branch (+1, -1), the tool yaw of the planar posture as
        a0 + s1 * q1 + s7 * q7 (found by forward kinematics; exact because joints 2, 4 and 6
        then bend about parallel axes and the tool axis is along joint 1's)."""
        data = mujoco.MjData(self.model)
        out = []
        for i in range(2):
            adr = self.qadr[7 * i : 7 * i + 7]
            branches = []
            for b in (1.0, -1.0):

                def yaw(q1: float, q7: float, adr=adr, i=i, b=b) -> float:
                    data.qpos[:] = 0.0
                    # A planar posture as seed() builds it (q2 = 0.5, forearm at 0.2 rad).
                    data.qpos[adr] = (q1, b * 0.5, 0.0, b * 0.3, 0.0, -b * 0.2, q7)
                    mujoco.mj_kinematics(self.model, data)
                    rot = data.site_xmat[self.tcp[i]].reshape(3, 3)
                    return math.atan2(rot[1, 0], rot[0, 0])

                a0 = yaw(0.0, 0.0)
                s1 = float(np.sign(wrap_angle(yaw(0.1, 0.0) - a0)))
                s7 = float(np.sign(wrap_angle(yaw(0.0, 0.1) - a0)))
                branches.append((a0, s1, s7))
            out.append(branches)
        return out


def _site_pos(model: mujoco.MjModel, name: str) -> np.ndarray:
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    return data.site_xpos[model.site(name).id].copy()


class ArmDistance:
    """Smallest distance (m) between two sets of geoms (the arms' collision proxies): bounding
    spheres prune the pairs, :func:`mujoco.mj_geomDistance` measures the closest few exactly.
    Conservative for the arms, since the proxies enclose the Menagerie's collision spheres."""

    def __init__(self, model: mujoco.MjModel, groups: list[list[int]], exact: int = 2):
        self.model = model
        a, b = np.array(groups[0]), np.array(groups[1])
        pa, pb = np.repeat(a, len(b)), np.tile(b, len(a))
        static = (
            model.body_weldid[model.geom_bodyid[pa]] == model.body_weldid[model.geom_bodyid[pb]]
        )
        self.a, self.b = pa[~static], pb[~static]
        self.rsum = model.geom_rbound[self.a] + model.geom_rbound[self.b]
        self.exact = exact
        self._fromto = np.zeros(6)

    def __call__(self, data: mujoco.MjData, below: float = math.inf) -> float:
        """The smallest distance, or `below` if no pair can be closer than that (a running
        minimum then costs one vectorised bound)."""
        diff = data.geom_xpos[self.a] - data.geom_xpos[self.b]
        lower = np.sqrt(np.einsum("ij,ij->i", diff, diff)) - self.rsum
        best = below
        if lower.min() >= best:
            return best
        for k in np.argsort(lower)[: self.exact]:
            if lower[k] >= best:
                break
            dist = mujoco.mj_geomDistance(
                self.model, data, int(self.a[k]), int(self.b[k]), 10.0, self._fromto
            )
            best = min(best, float(dist))
        return best


# ---------------------------------------------------------------------------------------------
# The plant


class MujocoIiwaPlant(Plant):
    """The task's cable as a MuJoCo chain of `segments` capsules held by two iiwa 14 arms.

    Options: `segments` (capsules), `ik_rate` (Hz, >= 100, a whole number of physics steps per
    IK step), `timestep` (s), `on_table` (the cable lies on the table with gravity and
    `friction` instead of floating in the plane), `planar` (default: the chain's ball joints
    become hinges about the plane normal, so the cable cannot leave the plane, as in the
    paper; False keeps mjchain's ball joints, see the module docstring), `bending_law` /
    `end_treatment` (see :mod:`mjcable.cables.mjchain`), `unreachable_mm` / `unreachable_deg` /
    `grace_s` (the unreachable-target test), `max_gap_mm` (largest opening of the end-2 weld
    before the run fails), `camera` (for :meth:`render`), `ik` (:class:`IKSettings`).
    """

    #: The keywords of the constructor, checked before it runs (:func:`check_plant_options`).
    OPTIONS = {
        "segments": SEGMENTS,
        "ik_rate": Option(float, 100.0, 10000.0),
        "timestep": Option(float, 0.0, 0.01, low_open=True),
        "on_table": Option(bool),
        "planar": Option(bool),
        "friction": Option(float, 0.0),
        "bending_law": Option(str, choices=tuple(mjchain.BENDING_LAWS)),
        "end_treatment": Option(str, choices=tuple(mjchain.END_TREATMENTS)),
        "unreachable_mm": Option(float, 0.0, low_open=True),
        "unreachable_deg": Option(float, 0.0, low_open=True),
        "grace_s": Option(float, 0.0),
        "max_gap_mm": Option(float, 0.0, low_open=True),
        "camera": Option(str),
        "ik": Option(None, optional=True),
    }

    @classmethod
    def time_step(cls, options: dict[str, Any]) -> float:
        """Every move lasts a whole number of physics steps (the rest carries over)."""
        return float(options.get("timestep", 0.002))

    @classmethod
    def check_resources(cls) -> None:
        """The Menagerie model must load (raises MenagerieNotFound): checked before a batch
        starts, not in every worker."""
        menagerie.iiwa14_xml()

    def __init__(
        self,
        task: Task,
        *,
        segments: int = 20,
        ik_rate: float = 100.0,
        timestep: float = 0.002,
        on_table: bool = False,
        planar: bool = True,
        friction: float = 0.3,
        bending_law: str = "continuum",
        end_treatment: str = "paper",
        unreachable_mm: float = 5.0,
        unreachable_deg: float = 3.0,
        grace_s: float = 0.25,
        max_gap_mm: float = 5.0,
        camera: str = "front",
        ik: IKSettings | None = None,
        **unknown: Any,
    ):
        if unknown:
            raise ConfigError(
                f"mujoco-iiwa: unknown option(s) {', '.join(sorted(unknown))} (allowed: "
                f"{', '.join(PLANT_OPTIONS)})"
            )
        _check_options(segments, ik_rate, timestep, on_table, unreachable_mm, grace_s)
        if not isinstance(planar, bool):
            raise ConfigError(f"planar: expected true or false, got {planar!r}")
        if isinstance(friction, bool) or not (
            isinstance(friction, (int, float)) and math.isfinite(friction) and friction >= 0
        ):
            raise ConfigError(f"friction: expected a number >= 0, got {friction!r}")
        self.task = task
        self.n = task.cable.points
        self.time = 0.0
        self.timestep = float(timestep)
        self.substeps = int(round(1.0 / (ik_rate * timestep)))
        self.on_table = on_table
        self.unreachable_m = unreachable_mm * 1e-3
        self.unreachable_rad = math.radians(unreachable_deg)
        self.grace_s = float(grace_s)
        self.max_gap_m = max_gap_mm * 1e-3
        self.camera = camera

        # IK model: the arms and grippers (with collision proxies), no cable.
        spec = load_scene_spec()
        spec.option.timestep = self.timestep
        # PGS in the (6-row) constraint space is ~1.6x faster here than Newton in the 71-dof
        # joint space, with the same weld residual; dense Jacobians suit this small problem.
        spec.option.solver = mujoco.mjtSolver.mjSOL_PGS
        spec.option.jacobian = mujoco.mjtJacobian.mjJAC_DENSE
        autoreset = getattr(mujoco.mjtDisableBit, "mjDSBL_AUTORESET", None)
        if autoreset is not None:  # report a divergence instead of silently resetting
            spec.option.disableflags |= int(autoreset)
        proxies = add_collision_proxies(spec)
        ik_model = spec.compile()
        settings = replace(ik or IKSettings(), rate=float(ik_rate))
        self.ik = DualArmIK(ik_model, settings)

        # Physics model: no arm contacts, the table at plane - cable radius, the chain.
        for names in proxies.values():
            for name in names:
                spec.geom(name).contype = spec.geom(name).conaffinity = 0
        radius = 0.5 * task.cable.diameter
        table = spec.geom("table")
        table.pos = [table.pos[0], table.pos[1], self.ik.plane_z - radius - table.size[2]]
        self.friction = float(friction)
        table.friction = [self.friction, 0.005, 0.0001]
        if on_table and self.friction > 0:  # Newton, elliptic cones (as the mujoco plant)
            spec.option.solver = mujoco.mjtSolver.mjSOL_NEWTON
            spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        elif not on_table:
            spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
        try:
            self.params = mjchain.ChainParams.from_task(
                task,
                segments=segments,
                bending_law=bending_law,
                end_treatment=end_treatment,
                gravcomp=0.0 if on_table else 1.0,
                contype=TABLE_BIT if on_table else 0,
                conaffinity=0,
                friction=self.friction,
            )
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        grasp = task.grasp_poses()
        try:
            self.handles = mjchain.add_chain(
                spec,
                spec.body("arm1/gripper"),
                self.params,
                task.initial,
                end_angles=(float(grasp[0, 2]), float(grasp[1, 2])),
                holder="arm2/gripper",
                prefix="cable",
                rgba=CABLE_RGBA,
                root_pose=_CHAIN_FRAME,
                tip_pose=_CHAIN_FRAME,
            )
        except ValueError as exc:
            raise PlantFailure(f"cannot lay the chain along the initial shape: {exc}") from None
        self.planar = planar
        if planar:  # hinges about the plane normal, pitch hinges at the ends
            mjchain.make_planar(spec, self.handles, end_pitch=not on_table)
        if on_table and self.friction == 0:  # frictionless support: one row per contact
            table.condim = 1
            for name in self.handles.bodies:
                for geom in spec.body(name).geoms:
                    geom.condim = 1
        self.spec = spec
        self.model = m = spec.compile()
        self.data = d = mujoco.MjData(m)
        if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
            cams = ", ".join(m.camera(i).name for i in range(m.ncam))
            raise ConfigError(f"camera: expected one of {cams}, got {camera!r}")

        names = [f"{arm}/{j}" for arm in ARMS for j in JOINTS]
        self._qadr = np.array([m.joint(n).qposadr[0] for n in names])
        self._jid = np.array([m.joint(n).id for n in names])
        self._lo, self._hi = m.jnt_range[self._jid, 0].copy(), m.jnt_range[self._jid, 1].copy()
        self._act = np.array([m.actuator(f"{arm}/{a}").id for arm in ARMS for a in ACTUATORS])
        kp = m.actuator_gainprm[self._act, 0]
        kv = -m.actuator_biasprm[self._act, 2]
        self._ff = kv / kp  # ctrl = q + (kv/kp) qdot cancels the servo's damping lag
        self._ik_dadr = np.array([ik_model.joint(n).dofadr[0] for n in names])
        self._tcp = [m.site(f"{arm}/tcp").id for arm in ARMS]
        self._node_ids = mjchain.node_site_ids(m, self.handles)
        self._tip = m.site(self.handles.tip_site).id
        self._hold = m.site(self.handles.hold_site).id
        self._joint_names = names
        self._distance = ArmDistance(m, [[m.geom(n).id for n in proxies[arm]] for arm in ARMS])

        # Initial state: IK for the poses the initial shape implies, the chain laid along it.
        self._commanded = task.grasp_poses()
        self._cmd_now = self._commanded.copy()
        self.ik.reset(self.ik.seed(self._commanded, near=self.ik.nominal))
        self._bad_since: float | None = None
        self._check_reachable(self.ik.converge(self._commanded), self._commanded, initial=True)
        self.ik.reset(self.ik.q)  # the posture task keeps this configuration's elbows
        q_arm = self.ik.q[self.ik.qadr]
        d.qpos[self._qadr] = q_arm
        d.ctrl[self._act] = q_arm
        if planar:
            angles = np.asarray(self.handles.initial_angles) - self.params.rest_angle_array
            angles = mjchain.imperfection(self.params, angles)
            for name, angle in zip(self.handles.joints, angles, strict=True):
                d.qpos[m.joint(name).qposadr[0]] = angle
        else:
            mjchain.set_shape(m, d, self.handles)
        mujoco.mj_forward(m, d)
        self._q_prev = q_arm.copy()
        self._q_next = q_arm.copy()
        self._v = np.zeros(len(names))
        self._fracs = np.arange(1, self.substeps + 1) / self.substeps
        self._ramp = np.tile(q_arm, (self.substeps, 1))
        self._phase = 0
        self._step_debt = 0.0
        self.steps = 0
        self._wall = 0.0
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}
        self._records = 0
        self._diag: dict[str, Any] = {
            "plane_dev": 0.0,
            "margin": math.inf,
            "margin_joint": "",
            "arm_dist": math.inf,
            "ik_res": 0.0,
            "track": 0.0,
            "gap": 0.0,
        }
        self._record()

    # -- Plant protocol ------------------------------------------------------------------------

    def measure(self) -> np.ndarray:
        """The cable's N points from the chain's nodes (arc-length resampled), task plane."""
        return mjchain.measure(self.model, self.data, self.handles, self.n, self._node_ids)

    def poses(self) -> np.ndarray:
        """(2, 3) actual gripper tcp poses projected to the plane: x, y, and the yaw of the
        tcp's x axis (the cable direction)."""
        out = np.zeros((2, 3))
        for i, site in enumerate(self._tcp):
            rot = self.data.site_xmat[site]
            out[i, :2] = self.data.site_xpos[site, :2]
            out[i, 2] = math.atan2(rot[3], rot[0])
        return out

    def commanded(self) -> np.ndarray:
        """(2, 3) the poses the last :meth:`move` ended at (phi unwrapped along the path)."""
        return self._commanded.copy()

    def move(self, target: np.ndarray, duration: float) -> None:
        """Drive both tcps linearly (phi the short way round) from the commanded poses to
        `target` over `duration` s: whole physics steps, the remainder carried to the next move,
        so ``time`` is always ``steps * timestep``."""
        target = checked_target(target, duration)
        start = self._commanded.copy()
        target[:, 2] = start[:, 2] + wrap_angle(target[:, 2] - start[:, 2])
        self._step_debt += float(duration) / self.timestep
        steps = int(math.floor(self._step_debt + 1e-9))
        self._step_debt -= steps
        h, n_sub, k0 = self.timestep, self.substeps, self.steps
        m, d = self.model, self.data
        a0 = int(self._act[0])
        act = slice(a0, a0 + 14) if np.all(self._act == np.arange(a0, a0 + 14)) else self._act
        wall0 = _time.perf_counter()

        def commanded_at(k: int) -> np.ndarray:  # after k of this move's steps
            s = 1.0 if steps == 0 else min(k / steps, 1.0)
            return start + s * (target - start)

        for k in range(steps):
            if self._phase == 0:
                self.time = (k0 + k) * h
                self._ik_tick(commanded_at(k + n_sub))
            d.ctrl[act] = self._ramp[self._phase]
            self._phase += 1
            mujoco.mj_step(m, d)
            if self._phase == n_sub:
                self._phase = 0
                self.time = (k0 + k + 1) * h
                self._cmd_now = commanded_at(k + 1)
                self._record()
        self.steps = k0 + steps
        self.time = self.steps * h
        self._commanded = target
        self._cmd_now = target
        self._wall += _time.perf_counter() - wall0
        self._check_health()

    def statics(self):
        """The chain's quasi-static model, where it has one (:func:`mjcable.experiments.oracle.
        held_chain_statics`)."""
        from mjcable.experiments.oracle import held_chain_statics

        return held_chain_statics(
            self.task, self.params, planar=self.planar, on_table=self.on_table
        )

    def diagnostics(self) -> dict[str, Any]:
        """Plain-data health figures, sampled after every IK step: the largest out-of-plane
        excursion of a chain node (from the plane z = task plane), the closest any arm joint
        came to a limit (rad, and which joint; negative would mean exceeded), the smallest
        distance between the two arms (their collision capsules, which enclose the
        Menagerie's spheres; sampled at 25 Hz), the mean wall time per IK step (solve and
        integrate), the largest IK residual and physical tracking error (tcp vs the ramped
        command, in the plane), the end-2 weld's largest opening, step counts and the
        real-time factor of the moves so far, plus the chain's parameters."""
        dg = self._diag
        out: dict[str, Any] = {
            "model": "mujoco-iiwa",
            "mujoco_version": mujoco.__version__,
            "segments": self.params.segments,
            "timestep": self.timestep,
            "ik_rate_hz": self.ik.settings.rate,
            "on_table": self.on_table,
            "planar": self.planar,
            "friction": self.friction if self.on_table else None,
            "steps": self.steps,
            "time": self.time,
            "ik_steps": self.ik.calls,
            "ik_solve_ms_mean": 1e3 * self.ik.solve_time / max(self.ik.calls, 1),
            "max_ik_residual_m": dg["ik_res"],
            "max_tracking_error_m": dg["track"],
            "max_plane_deviation_m": dg["plane_dev"],
            "min_joint_limit_margin_rad": dg["margin"],
            "min_joint_limit_margin_joint": dg["margin_joint"],
            "min_arm_distance_m": dg["arm_dist"],
            "max_end_gap_m": dg["gap"],
            "realtime_factor": self.time / self._wall if self._wall > 0 else None,
        }
        out.update(self.params.describe())
        return out

    # -- rendering -----------------------------------------------------------------------------

    def render(
        self, width: int = 640, height: int = 480, markers: dict[str, np.ndarray] | None = None
    ) -> np.ndarray:
        """An RGB frame (height, width, 3) uint8 from the scene camera `camera`, with `markers`
        (name -> (K, 2) task-plane points; "desired" green, "profile" cyan, see
        :func:`mjcable.tools.video.add_markers`) drawn into the scene. Needs an OpenGL context: set
        MUJOCO_GL=egl (or osmesa) before mujoco is imported to render off-screen."""
        from mjcable.tools.video import add_markers

        key = (int(width), int(height))
        renderer = self._renderers.get(key)
        if renderer is None:
            renderer = mujoco.Renderer(self.model, key[1], key[0], max_geom=20000)
            self._renderers[key] = renderer
        renderer.update_scene(self.data, camera=self.camera)
        # No shadows: with software OpenGL (llvmpipe) they triple the time per frame.
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        if markers:
            radius = max(0.005, self.task.cable.diameter)
            add_markers(renderer.scene, markers, z=self.ik.plane_z, radius=radius)
        return renderer.render()

    def close(self) -> None:
        """Free the renderers (their GL contexts)."""
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()

    # -- internals -----------------------------------------------------------------------------

    def _ik_tick(self, poses: np.ndarray) -> None:
        ik = self.ik
        ik.set_targets(poses)
        self._q_prev = self._q_next
        v = ik.step()
        self._q_next = ik.q[ik.qadr].copy()
        self._v = v[self._ik_dadr]
        # ctrl over the next IK interval: q_prev + s (q_next - q_prev) + (kv/kp) v, s in (0, 1]
        self._ramp = self._q_prev + np.outer(self._fracs, self._q_next - self._q_prev)
        self._ramp += self._ff * self._v
        res = ik.residuals()
        self._diag["ik_res"] = max(self._diag["ik_res"], float(res[:, 0].max()))
        self._check_reachable(res, poses)

    def _check_reachable(self, res: np.ndarray, poses: np.ndarray, initial: bool = False) -> None:
        bad = (res[:, 0] > self.unreachable_m) | (res[:, 1] > self.unreachable_rad)
        if not bad.any():
            self._bad_since = None
            return
        if not initial:
            if self._bad_since is None:
                self._bad_since = self.time
            if self.time - self._bad_since < self.grace_s:
                return
        i = int(np.flatnonzero(bad)[0])
        x, y, phi = poses[i]
        when = "at the start" if initial else f"for {self.grace_s:g} s"
        raise PlantFailure(
            f"unreachable: end {i + 1} target (x {x:.3f} m, y {y:.3f} m, phi {phi:.3f} rad): "
            f"IK residual {res[i, 0] * 1e3:.1f} mm, {math.degrees(res[i, 1]):.1f} deg {when} "
            f"(tolerance {self.unreachable_m * 1e3:g} mm, {math.degrees(self.unreachable_rad):g} "
            "deg): out of the arm's reach, or commanded faster than it can follow"
        )

    def _record(self) -> None:
        """Update the running diagnostics from the physics state (after every IK step)."""
        d, dg = self.data, self._diag
        pos = d.site_xpos
        dg["plane_dev"] = max(
            dg["plane_dev"], float(np.max(np.abs(pos[self._node_ids, 2] - self.ik.plane_z)))
        )
        q = d.qpos[self._qadr]
        margins = np.minimum(q - self._lo, self._hi - q)
        k = int(np.argmin(margins))
        if not margins[k] >= dg["margin"]:  # also catches NaN
            dg["margin"] = float(margins[k])
            dg["margin_joint"] = self._joint_names[k]
            if not math.isfinite(dg["margin"]):
                self._check_health()
        self._records += 1
        if self._records % 4 == 1:  # 25 Hz at 100 Hz IK: the arms move < 1 cm in between
            dg["arm_dist"] = self._distance(d, below=dg["arm_dist"])
        track = np.hypot(*(pos[self._tcp, :2] - self._cmd_now[:, :2]).T)
        dg["track"] = max(dg["track"], float(track.max()))
        gap = float(np.linalg.norm(pos[self._tip] - pos[self._hold]))
        dg["gap"] = max(dg["gap"], gap)
        if not gap <= self.max_gap_m:
            self._check_health()
            raise PlantFailure(
                f"overstretched: the cable's end-2 weld opened {gap * 1e3:.1f} mm at "
                f"t = {self.time:.3f} s (limit {self.max_gap_m * 1e3:g} mm)"
            )

    def _check_health(self) -> None:
        """Raise PlantFailure("diverged: ...") on a MuJoCo instability warning or a
        non-finite state (after every move, and whenever a diagnostic turns non-finite)."""
        d = self.data
        for w in _BAD_WARNINGS:
            if d.warning[w].number > 0:
                raise PlantFailure(
                    f"diverged: MuJoCo {mujoco.mjtWarning(w).name} at t = {self.time:.3f} s"
                )
        if not (np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()):
            raise PlantFailure(f"diverged: non-finite MuJoCo state at t = {self.time:.3f} s")


def _check_options(segments, ik_rate, timestep, on_table, unreachable_mm, grace_s) -> None:
    if isinstance(segments, bool) or not isinstance(segments, int) or segments < 3:
        raise ConfigError(f"segments: expected an integer >= 3, got {segments!r}")
    if not isinstance(timestep, (int, float)) or not (0.0 < timestep <= 0.01):
        raise ConfigError(f"timestep: expected a number in (0, 0.01] s, got {timestep!r}")
    if not isinstance(ik_rate, (int, float)) or not ik_rate >= 100.0:
        raise ConfigError(f"ik_rate: expected a number >= 100 Hz, got {ik_rate!r}")
    ratio = 1.0 / (ik_rate * timestep)
    if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
        raise ConfigError(
            f"ik_rate: 1/(ik_rate * timestep) must be a whole number of physics steps, got "
            f"{ratio:.4g} (ik_rate {ik_rate:g} Hz, timestep {timestep:g} s)"
        )
    if not isinstance(on_table, bool):
        raise ConfigError(f"on_table: expected true or false, got {on_table!r}")
    if not isinstance(unreachable_mm, (int, float)) or unreachable_mm <= 0:
        raise ConfigError(f"unreachable_mm: expected a number > 0, got {unreachable_mm!r}")
    if not isinstance(grace_s, (int, float)) or grace_s < 0:
        raise ConfigError(f"grace_s: expected a number >= 0, got {grace_s!r}")


# ---------------------------------------------------------------------------------------------
# The viewer demo, models/demo.xml (regenerate: python -m mjcable.plants.mujoco_iiwa)


def demo_task() -> Task:
    """The demo's cable: the tasks' 0.70 m cable along a circular arc between (0.04, 0) and
    (0.66, 0), bulging towards +y."""
    from dataclasses import asdict

    from mjcable.core.task import task_from_dict
    from mjcable.experiments.taskgen import CABLE_70

    length, n, chord = CABLE_70.length, CABLE_70.points, 0.62
    # Arc of length L and chord c: c = 2 R sin(L / 2R); solve for R by bisection.
    lo, hi = chord / 2.0, 100.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if 2 * mid * math.sin(length / (2 * mid)) < chord else (lo, mid)
    radius = 0.5 * (lo + hi)
    half = length / (2 * radius)
    angles = np.linspace(math.pi / 2 + half, math.pi / 2 - half, n)
    centre = np.array([0.35, -radius * math.cos(half)])
    pts = centre + radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    pts = mjchain_resample(pts, n)
    rows = [[float(x), float(y)] for x, y in pts]
    return task_from_dict(
        {
            "name": "demo",
            "setup": "BMDeform",
            "cable": asdict(CABLE_70),
            "shape": {"initial": rows, "desired": rows},
        },
        "<demo>",
    )


def mjchain_resample(points: np.ndarray, n: int) -> np.ndarray:
    """`n` points of the polyline `points` with equal chords (the tasks' spacing rule)."""
    from mjcable.core.geometry import resample_by_arclength

    fine = resample_by_arclength(points, 2000)
    seg = np.linalg.norm(np.diff(fine, axis=0), axis=1).sum() / (n - 1)
    out = [fine[0]]
    for p in fine[1:]:
        if np.linalg.norm(p - out[-1]) >= seg:
            d = p - out[-1]
            out.append(out[-1] + seg * d / np.linalg.norm(d))
        if len(out) == n:
            break
    while len(out) < n:
        out.append(fine[-1])
    return np.array(out)


def _fmt(values: Any) -> str:
    return " ".join(f"{float(v):.9g}" for v in np.ravel(values))


def demo_xml() -> str:
    """The text of ``models/demo.xml``: a 20-capsule cable (the mjchain chain written out),
    held by two floating copies of the gripper welded to the arms' flanges, and the keyframe
    "hold" (the arms' IK for the cable's end poses) that the viewer should load."""
    task = demo_task()
    plant = MujocoIiwaPlant(task)
    m, d, params = plant.model, plant.data, plant.params
    lengths, radius = params.segment_lengths, 0.5 * params.diameter
    stiffness = params.joint_stiffness
    damping = np.broadcast_to(np.asarray(params.joint_damping, dtype=float), stiffness.shape)
    armature = float(np.max(params.joint_armature))
    angles = np.asarray(plant.handles.initial_angles)
    lines = [
        "<!--",
        "  The viewer demo for models/scene.xml (which includes this file): a default cable of",
        "  20 capsules, hinges about the plane normal and a pitch hinge in each end capsule",
        "  (mjcable.cables.mjchain's chain for the tasks'",
        "  0.70 m, 4 mm cable, planar as the plant's default, written out), held by two floating",
        '  copies of models/gripper.xml welded to the arms\' flanges, and the keyframe "hold":',
        "  the arms' IK for the cable's end poses. (The",
        "  gripper model asset is declared in scene.xml: MuJoCo resolves a file named in an",
        "  included file against the wrong folder when the main file is given by a relative path.)",
        "  Generated by `python -m mjcable.plants.mujoco_iiwa` (do not edit by hand). The Python",
        "  plant does not use this file: it attaches the gripper rigidly and builds its own cable.",
        "-->",
        '<mujoco model="mjcable_demo">',
        "  <worldbody>",
    ]
    poses = {}
    for arm in ARMS:
        b = m.body(f"{arm}/gripper").id
        poses[arm] = (d.xpos[b].copy(), d.xquat[b].copy())
    rgba = _fmt(CABLE_RGBA)
    indent = "    "
    pos, quat = poses["arm1"]
    lines.append(
        f'{indent}<body name="demo_grip1" pos="{_fmt(pos)}" quat="{_fmt(quat)}" gravcomp="1">'
    )
    lines.append(f'{indent}  <freejoint name="demo_grip1"/>')
    lines.append(f'{indent}  <attach model="gripper" body="gripper" prefix="demo_grip1/"/>')
    depth = indent + "  "
    for k, length in enumerate(lengths):
        mass = params.linear_density * length
        axial = 0.5 * mass * radius**2
        transverse = mass * (length**2 / 12.0 + radius**2 / 4.0)
        if k == 0:
            where = f'pos="{_fmt(_CHAIN_FRAME[0])}" quat="{_fmt(_CHAIN_FRAME[1])}"'
        else:  # straight at rest (qpos0); the keyframe bends the ball joints
            where = f'pos="{_fmt([lengths[k - 1], 0, 0])}"'
        lines.append(f'{depth}<body name="cable_b{k}" {where} gravcomp="1">')
        lines.append(
            f'{depth}  <inertial pos="{_fmt([0.5 * length, 0, 0])}" mass="{mass:.9g}" '
            f'diaginertia="{_fmt([axial, transverse, transverse])}"/>'
        )
        if k > 0:
            lines.append(
                f'{depth}  <joint name="cable_j{k}" type="hinge" axis="0 0 1" '
                f'stiffness="{float(stiffness[k - 1]):.9g}" damping="{float(damping[k - 1]):.9g}" '
                f'armature="{armature:.9g}"/>'
            )
        if k in (0, len(lengths) - 1):  # mjchain.make_planar's end pitch hinges
            lines.append(
                f'{depth}  <joint name="cable_b{k}_pitch" type="hinge" axis="0 1 0" '
                f'stiffness="{float(stiffness[0]):.9g}" damping="{float(damping[0]):.9g}" '
                f'armature="{armature:.9g}"/>'
            )
        lines.append(
            f'{depth}  <geom type="capsule" fromto="0 0 0 {length:.9g} 0 0" size="{radius:.9g}" '
            f'rgba="{rgba}" contype="0" conaffinity="0"/>'
        )
        depth += "  "
    tip = lengths[-1]
    lines.append(f'{depth}<site name="cable_tip" pos="{tip:.9g} 0 0" size="0.002" group="4"/>')
    for _ in lengths:
        depth = depth[:-2]
        lines.append(f"{depth}</body>")
    lines.append(f"{indent}</body>")
    pos, quat = poses["arm2"]
    lines.append(
        f'{indent}<body name="demo_grip2" pos="{_fmt(pos)}" quat="{_fmt(quat)}" gravcomp="1">'
    )
    lines.append(f'{indent}  <freejoint name="demo_grip2"/>')
    lines.append(f'{indent}  <attach model="gripper" body="gripper" prefix="demo_grip2/"/>')
    lines.append(f"{indent}</body>")
    lines.append("  </worldbody>")
    lines.append("  <equality>")
    for e, arm in enumerate(ARMS, start=1):
        rel = np.concatenate([[0.0, 0.0, 0.045], _quat_z(GRIPPER_YAW[arm])])
        lines.append(
            f'    <weld name="demo_grip{e}" body1="{arm}/link7" body2="demo_grip{e}" '
            f'relpose="{_fmt(rel)}" solref="0.004 1"/>'
        )
    # The tip capsule to gripper 2's chain frame: anchor = the chain frame seen from the capsule.
    ipos, iquat = mjchain.pose_inverse(*_CHAIN_FRAME)
    anchor = ipos + np.array([tip, 0.0, 0.0])
    lines.append(
        f'    <weld name="cable_weld" body1="cable_b{len(lengths) - 1}" body2="demo_grip2" '
        f'relpose="{_fmt(np.concatenate([anchor, iquat]))}" solref="0.004 1"/>'
    )
    lines.append("  </equality>")
    lines.append("  <keyframe>")
    lines.append('    <key name="hold" qpos="KEY_QPOS" ctrl="KEY_CTRL"/>')
    lines.append("  </keyframe>")
    lines.append("</mujoco>")
    text = "\n".join(lines) + "\n"

    # The keyframe, by names, in the full viewer scene.
    original = DEMO_XML.read_text() if DEMO_XML.exists() else None
    try:
        DEMO_XML.write_text(text.replace("KEY_QPOS", "").replace(' ctrl="KEY_CTRL"', ""))
        full = mujoco.MjModel.from_xml_string(scene_xml(demo=True))
    finally:
        if original is None:
            DEMO_XML.unlink()
        else:
            DEMO_XML.write_text(original)
    fd = mujoco.MjData(full)
    q_arm = plant.data.qpos[plant._qadr]
    for name, value in zip(plant._joint_names, q_arm, strict=True):
        fd.qpos[full.joint(name).qposadr[0]] = value
    for e, arm in enumerate(ARMS, start=1):
        adr = full.joint(f"demo_grip{e}").qposadr[0]
        fd.qpos[adr : adr + 3], fd.qpos[adr + 3 : adr + 7] = poses[arm]
    for k, angle in enumerate(angles, start=1):
        fd.qpos[full.joint(f"cable_j{k}").qposadr[0]] = angle
    mujoco.mj_forward(full, fd)
    worst = max((abs(fd.efc_pos[i]) for i in range(fd.nefc) if fd.efc_type[i] == 0), default=0.0)
    if worst > 1e-6:
        raise RuntimeError(f"demo keyframe: an equality is violated by {worst:.3g}")
    ctrl = np.zeros(full.nu)
    for arm in ARMS:
        for j, a in zip(JOINTS, ACTUATORS, strict=True):
            ctrl[full.actuator(f"{arm}/{a}").id] = fd.qpos[full.joint(f"{arm}/{j}").qposadr[0]]
    text = text.replace("KEY_QPOS", _fmt(fd.qpos)).replace("KEY_CTRL", _fmt(ctrl))
    return text


def main(argv: list[str] | None = None) -> int:
    """Rewrite models/demo.xml (needs the Menagerie, see mjcable.menagerie)."""
    DEMO_XML.write_text(demo_xml())
    print(f"wrote {DEMO_XML}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
