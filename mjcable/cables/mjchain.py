"""A planar cable as a MuJoCo multi-body chain: capsules joined by stiff, damped ball joints.

MuJoCo 4 dropped ``<composite type="cable">`` and the ``mujoco.elasticity.cable`` plugin, so the
chain is built here with :class:`mujoco.MjSpec` (works on MuJoCo 3.2+ and 4).

Structure (``prefix`` = "cable", M = ``segments``)::

    parent ── cable_b0 ── cable_b1 ── ... ── cable_b{M-1} ═weld═ holder
              (no joint)  ball j1           ball j{M-1}

* ``cable_b0`` (the root capsule) is a child of ``parent`` with no joint: it is rigid in the
  gripper that holds end 1 (exactly: it moves with ``parent``), as in the paper's eq. 6.
* ``cable_bk`` (k >= 1) hangs from ``cable_b{k-1}`` by the ball joint ``cable_jk`` at node k.
* The last capsule is tied to ``holder`` (the body holding end 2) by the weld equality
  ``cable_weld`` (mjEQ_WELD; relpose = the holder frame seen from the last capsule, fixed by
  the geometry, so it does not depend on the layout). A MuJoCo weld is a soft constraint whose
  stiffness is normalised by the (tiny) effective inertia of the cable's end, so it is made as
  hard as MuJoCo allows: time constant clamped to 2 timesteps (``refsafe``), impedance
  solimp = (0.9999, 0.9999): at rest its residual is ~1e-8 m and ~1e-5 rad for the paper's
  cable. It must see the holder's velocity (a body driven through joints or an arm, not a mocap
  body, which has none in MuJoCo and makes the weld lag ~2 timesteps x speed).
  :func:`end_gap` measures the residual; the plants turn a large one into a strain failure.
* Sites: ``cable_n0`` .. ``cable_n{M}`` at the M+1 nodes (``cable_n{M}`` is the tip, the end of
  the last capsule) and ``cable_hold`` on ``holder`` where the tip should be.

Frames. The *gripper frame* of an end has its origin at the cable end, x along the cable
(leaving end 1, arriving at end 2) and z normal to the cable plane. By default ``parent``'s and
``holder``'s body frames *are* the gripper frames; otherwise pass ``root_pose`` / ``tip_pose``
(the gripper frame expressed in that body). Each capsule body's frame has its origin at its
first node and x along the capsule, so body k+1 sits at (l_k, 0, 0) in body k.

Rest shape. ``rest_angles`` (rad, one per joint, about +z) are built into the body frames: body
k is rotated by its rest angle in body k-1, so the ball joints' spring reference
(``qpos_spring`` = identity quaternion) *is* the rest shape. The initial shape is then a joint
configuration: :func:`set_shape` writes it into ``data.qpos`` (joints found by name).

Parameters (bending stiffness, end treatments, damping and armature):
:mod:`mjcable.cables.chain_params`; laying the chain along a polyline:
:mod:`mjcable.cables.chain_layout`. Both are re-exported here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from mjcable.cables.chain_layout import joint_angles, layout_angles
from mjcable.cables.chain_params import ChainParams
from mjcable.core.geometry import quat_z, resample_by_arclength

__all__ = [
    "ChainHandles",
    "add_chain",
    "chain_points",
    "end_gap",
    "find_body",
    "make_planar",
    "measure",
    "node_site_ids",
    "plane_deviation",
    "pose_inverse",
    "set_shape",
]


@dataclass(frozen=True)
class ChainHandles:
    """Names of what :func:`add_chain` created (valid in any model compiled from the spec)."""

    prefix: str
    params: ChainParams
    bodies: tuple[str, ...]  # M capsule bodies, root first
    joints: tuple[str, ...]  # M - 1 ball joints; joints[j] sits at node j + 1
    node_sites: tuple[str, ...]  # M + 1 node sites, node 0 (end 1) .. node M (tip, end 2)
    hold_site: str | None  # site on the holder where the tip must be (None: free tip)
    weld: str | None  # the weld equality (None: free tip)
    #: Initial joint angles (rad, relative to straight) from the `points` given to add_chain.
    initial_angles: tuple[float, ...] = field(default=(), repr=False)

    @property
    def root_body(self) -> str:
        return self.bodies[0]

    @property
    def tip_site(self) -> str:
        return self.node_sites[-1]


# ---------------------------------------------------------------------------------------------
# Building


def pose_inverse(pos: np.ndarray, quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The inverse (position, quaternion) of a rigid transform."""
    inv = np.zeros(4)
    mujoco.mju_negQuat(inv, np.asarray(quat, dtype=float))
    p = np.zeros(3)
    mujoco.mju_rotVecQuat(p, -np.asarray(pos, dtype=float), inv)
    return p, inv


def add_chain(
    spec: mujoco.MjSpec,
    parent: Any,
    params: ChainParams,
    points: np.ndarray | None = None,
    *,
    end_angles: tuple[float, float] | None = None,
    holder: str | None = None,
    prefix: str = "cable",
    rgba: tuple[float, float, float, float] = (0.85, 0.45, 0.1, 1.0),
    root_pose: tuple[np.ndarray, np.ndarray] | None = None,
    tip_pose: tuple[np.ndarray, np.ndarray] | None = None,
) -> ChainHandles:
    """Add the cable chain to `spec` under `parent` (an ``MjsBody``) and return its names.

    `points` (K, 2), optional: a planar polyline (any frame, e.g. the task's initial N points)
    whose shape becomes :attr:`ChainHandles.initial_angles` (see :func:`layout_angles`; the end
    capsules along `end_angles`, the grippers' phi, default the polyline's end chords);
    call :func:`set_shape` after compiling to put the chain in it (until then, after
    ``mj_resetData``, the chain is in its rest shape). `holder`: name of the body that holds
    end 2; the last capsule is welded to it. None leaves the tip free (a cantilever).
    `root_pose` / `tip_pose`: (pos, quat) of end 1's / end 2's gripper frame in `parent` /
    `holder` (default: identity). The chain lies in the z = 0 plane of end 1's gripper frame;
    that frame's z must point *up* out of the task plane (world +z when task (x, y) = world
    (x, y)), otherwise turning angles change sign and the shape is mirrored. E.g. for a flange
    whose z points down into the table, 5 cm above the grip point:
    ``root_pose = ([0, 0, 0.05], [0, 1, 0, 0])`` (half a turn about x).

    The holder's velocity must be part of the dynamics (a body moved through joints, e.g. an arm,
    or driven by qpos *and* qvel); with a mocap holder the weld lags ~2 timesteps x speed.
    """
    bodies, joints, sites = _add_capsules(parent, params, prefix, rgba, root_pose)
    hold_site = weld = None
    if holder is not None:
        hold_site, weld = _add_weld(spec, params, bodies[-1], holder, prefix, tip_pose)
    initial = (
        ()
        if points is None
        else tuple(float(a) for a in joint_angles(layout_angles(params, points, end_angles)))
    )
    return ChainHandles(
        prefix=prefix,
        params=params,
        bodies=tuple(bodies),
        joints=tuple(joints),
        node_sites=tuple(sites),
        hold_site=hold_site,
        weld=weld,
        initial_angles=initial,
    )


def _add_capsules(
    parent: Any,
    p: ChainParams,
    prefix: str,
    rgba: tuple[float, float, float, float],
    root_pose: tuple[np.ndarray, np.ndarray] | None,
) -> tuple[list[str], list[str], list[str]]:
    """The M capsule bodies under `parent`, each hanging from the previous one by its ball joint,
    with a node site at each capsule's start and the tip site at the last one's end. Returns the
    names of the bodies, joints and node sites."""
    lengths = p.segment_lengths
    radius = 0.5 * p.diameter
    rest = p.rest_angle_array
    stiffness = p.joint_stiffness
    damping, armature = p.joint_damping, p.joint_armature
    bodies, joints, sites = [], [], []
    body = parent
    for k in range(p.segments):
        name = f"{prefix}_b{k}"
        if k == 0:
            pos, quat = (np.zeros(3), np.array([1.0, 0, 0, 0])) if root_pose is None else root_pose
        else:
            pos, quat = np.array([lengths[k - 1], 0.0, 0.0]), quat_z(rest[k - 1])
        body = body.add_body(name=name, pos=list(pos), quat=list(quat))
        body.gravcomp = p.gravcomp
        _set_inertia(body, p.linear_density * lengths[k], lengths[k], radius)
        if k > 0:
            jname = f"{prefix}_j{k}"
            body.add_joint(
                name=jname,
                type=mujoco.mjtJoint.mjJNT_BALL,
                stiffness=float(stiffness[k - 1]),
                damping=float(damping[k - 1]),
                armature=armature,
            )
            joints.append(jname)
        capsule_touches = p.table_contacts == "capsules"
        body.add_geom(
            name=f"{prefix}_g{k}",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[0.0, 0.0, 0.0, float(lengths[k]), 0.0, 0.0],
            size=[radius, 0.0, 0.0],
            mass=p.linear_density * lengths[k],
            contype=p.contype if capsule_touches else 0,
            conaffinity=p.conaffinity if capsule_touches else 0,
            friction=[p.friction, 0.005, 0.0001],
            solimp=list(p.contact_solimp),
            solref=list(p.contact_solref),
            rgba=list(rgba),
        )
        # Nodes 1 and M - 1 are fixed in the held end capsules: the grippers place them, and a
        # contact there would push on a gripper (on an arm: jolts of 16 N, measured).
        if 2 <= k <= p.segments - 2 and not capsule_touches and (p.contype or p.conaffinity):
            body.add_geom(  # the node's contact with the table (its mass is the capsule's)
                name=f"{prefix}_c{k}",
                type=mujoco.mjtGeom.mjGEOM_SPHERE,
                size=[radius, 0.0, 0.0],
                mass=0.0,
                contype=p.contype,
                conaffinity=p.conaffinity,
                friction=[p.friction, 0.005, 0.0001],
                solimp=list(p.contact_solimp),
                solref=list(p.contact_solref),
                group=3,
                rgba=list(rgba),
            )
        sname = f"{prefix}_n{k}"
        body.add_site(name=sname, pos=[0.0, 0.0, 0.0], size=[0.6 * radius, 0, 0], group=4)
        sites.append(sname)
        bodies.append(name)
    tip = f"{prefix}_n{p.segments}"
    body.add_site(name=tip, pos=[float(lengths[-1]), 0.0, 0.0], size=[0.6 * radius, 0, 0], group=4)
    sites.append(tip)
    return bodies, joints, sites


def _add_weld(
    spec: mujoco.MjSpec,
    p: ChainParams,
    last_body: str,
    holder: str,
    prefix: str,
    tip_pose: tuple[np.ndarray, np.ndarray] | None,
) -> tuple[str, str]:
    """The hold site on `holder` where the tip belongs, and the weld of the last capsule to it.
    Returns their names."""
    hold_body = find_body(spec, holder)
    if hold_body is None:
        raise ValueError(f"add_chain: no body named {holder!r} to hold end 2")
    tpos, tquat = (np.zeros(3), np.array([1.0, 0, 0, 0])) if tip_pose is None else tip_pose
    hold_site = f"{prefix}_hold"
    hold_body.add_site(
        name=hold_site, pos=list(tpos), quat=list(tquat), size=[0.5 * p.diameter, 0, 0], group=4
    )
    # relpose = holder frame seen from the last capsule's frame:
    # capsule -> tip node (l_last, 0, 0) -> inverse(tip frame in holder).
    ipos, iquat = pose_inverse(np.asarray(tpos, float), np.asarray(tquat, float))
    rel_pos = ipos + np.array([p.segment_lengths[-1], 0.0, 0.0])
    weld = f"{prefix}_weld"
    eq = spec.add_equality(name=weld)
    eq.type = mujoco.mjtEq.mjEQ_WELD
    eq.objtype = mujoco.mjtObj.mjOBJ_BODY
    eq.name1 = last_body
    eq.name2 = holder
    data = np.zeros(len(eq.data))
    data[3:6] = rel_pos
    data[6:10] = iquat
    data[10] = 1.0  # torquescale
    eq.data = data
    eq.solref = [p.weld_timeconst, 1.0]
    eq.solimp = list(p.weld_solimp)
    return hold_site, weld


def make_planar(
    spec: mujoco.MjSpec, handles: ChainHandles, end_pitch: bool = True
) -> tuple[str, ...]:
    """Keep the chain in its plane: each ball joint becomes a hinge about the plane normal
    (body z; same stiffness, damping, armature), so the cable cannot buckle out of the plane.

    Out of the plane the chain is then rigid, and held at both ends (rigidly at end 1, by the
    weld at end 2) it closes a stiff loop between the grippers: a 0.3 mm height difference
    between two arms' tool points, or a 1.6 mrad pitch of one, has to go into the weld (seen on
    bmdeform-tc1 with the arms: the tip 1.02 mm out of the plane, the weld open by 1.3 mm). So
    the end capsules also get a pitch hinge each (about body y, the joint stiffness
    of the chain's first joint): the chain tilts as a near-rigid body to meet both grippers, a
    mechanism with no buckling mode (the chain between the two pitch hinges stays rigid out of
    the plane). With ideal grippers these hinges stay at zero. `end_pitch=False` leaves them
    out (a cable on a table: the table holds it in the plane and carries its weight, which the
    pitch hinges would otherwise have to). Returns the pitch joints' names. Call before
    compiling."""
    for name in handles.joints:
        joint = spec.joint(name)
        joint.type = mujoco.mjtJoint.mjJNT_HINGE
        joint.axis = [0.0, 0.0, 1.0]
    p = handles.params
    pitch: list[str] = []
    for body_name in (handles.bodies[0], handles.bodies[-1]) if end_pitch else ():
        name = f"{body_name}_pitch"
        find_body(spec, body_name).add_joint(
            name=name,
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[0.0, 1.0, 0.0],
            stiffness=float(p.joint_stiffness[0]),
            damping=float(p.joint_damping[0]),
            armature=p.joint_armature,
        )
        pitch.append(name)
    return tuple(pitch)


def find_body(spec: mujoco.MjSpec, name: str) -> Any:
    """The ``MjsBody`` called `name`, or None (``spec.body`` on MuJoCo 4, ``find_body`` on 3)."""
    finder = getattr(spec, "body", None)
    if not callable(finder):
        finder = spec.find_body
    return finder(name)


def _set_inertia(body: Any, mass: float, length: float, radius: float) -> None:
    """Solid-cylinder inertia of one capsule, about its centre (explicit, so the chain's mass is
    exactly rho * L whatever the scene's compiler settings)."""
    axial = 0.5 * mass * radius**2
    transverse = mass * (length**2 / 12.0 + radius**2 / 4.0)
    body.mass = mass
    body.ipos = [0.5 * length, 0.0, 0.0]
    body.inertia = [axial, transverse, transverse]
    body.iquat = [1.0, 0.0, 0.0, 0.0]  # MuJoCo 3.2 leaves it unset
    if hasattr(body, "explicitinertial"):
        body.explicitinertial = True


# ---------------------------------------------------------------------------------------------
# Runtime helpers (model/data level; joints and sites are found by name)


def set_shape(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    handles: ChainHandles,
    points: np.ndarray | None = None,
    *,
    angles: np.ndarray | None = None,
) -> None:
    """Put the chain in a shape: joint turning angles `angles` (M-1,), or those that lay it
    along `points`, or (neither given) :attr:`ChainHandles.initial_angles`. Writes the ball
    joints' qpos (relative to the rest angles built into the bodies), zeroes their qvel; call
    ``mj_forward`` afterwards."""
    if angles is None:
        if points is not None:
            angles = joint_angles(layout_angles(handles.params, points))
        elif handles.initial_angles:
            angles = np.asarray(handles.initial_angles)
        else:
            angles = handles.params.rest_angle_array
    angles = np.asarray(angles, dtype=float)
    rest = handles.params.rest_angle_array
    if angles.shape != rest.shape:
        raise ValueError(f"set_shape: expected {rest.size} joint angles, got {angles.shape}")
    for name, a, a0 in zip(handles.joints, angles, rest, strict=True):
        j = model.joint(name)
        data.qpos[j.qposadr[0] : j.qposadr[0] + 4] = quat_z(a - a0)
        data.qvel[j.dofadr[0] : j.dofadr[0] + 3] = 0.0


def node_site_ids(model: mujoco.MjModel, handles: ChainHandles) -> np.ndarray:
    """(M+1,) site ids of the nodes in `model` (resolve once, reuse for speed)."""
    return np.array([model.site(name).id for name in handles.node_sites])


def chain_points(
    model: mujoco.MjModel, data: mujoco.MjData, handles: ChainHandles, ids: np.ndarray | None = None
) -> np.ndarray:
    """(M+1, 2) world (x, y) of the chain's nodes, end 1 first (valid after mj_forward/mj_step).

    Task coordinates are world x, y: both MuJoCo plants put the task plane at a world z = const.
    """
    if ids is None:
        ids = node_site_ids(model, handles)
    return data.site_xpos[ids, :2].copy()


def measure(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    handles: ChainHandles,
    n: int,
    ids: np.ndarray | None = None,
) -> np.ndarray:
    """(n, 2) points evenly spaced by arc length along the chain's node polyline (the task's N
    measured points; node 0 and the tip are kept exactly)."""
    return resample_by_arclength(chain_points(model, data, handles, ids), n)


def plane_deviation(
    model: mujoco.MjModel, data: mujoco.MjData, handles: ChainHandles, ids: np.ndarray | None = None
) -> float:
    """Largest distance (m) of a node from the plane z = 0 of the root capsule's frame (end 1's
    gripper plane)."""
    if ids is None:
        ids = node_site_ids(model, handles)
    root = model.body(handles.root_body).id
    normal = data.xmat[root].reshape(3, 3)[:, 2]
    rel = data.site_xpos[ids] - data.xpos[root]
    return float(np.max(np.abs(rel @ normal)))


def end_gap(
    model: mujoco.MjModel, data: mujoco.MjData, handles: ChainHandles
) -> tuple[float, float]:
    """(distance m, angle rad) between the chain's tip frame and where its holder holds it: the
    weld's residual, 0 for an ideal grip. (0, 0) for a free tip."""
    if handles.hold_site is None:
        return 0.0, 0.0
    tip = model.site(handles.tip_site).id
    hold = model.site(handles.hold_site).id
    dist = float(np.linalg.norm(data.site_xpos[tip] - data.site_xpos[hold]))
    r_rel = data.site_xmat[tip].reshape(3, 3).T @ data.site_xmat[hold].reshape(3, 3)
    cos = np.clip(0.5 * (np.trace(r_rel) - 1.0), -1.0, 1.0)
    return dist, float(math.acos(cos))
