"""mink differential IK of the two arms.

Every ``1 / rate`` s, :meth:`DualArmIK.step` integrates a 14-joint configuration towards the
commanded planar poses (x, y, phi), each mapped to the tcp pose "tool axis down, cable along
phi" (:func:`mjcable.plants.iiwa.scene.tcp_rotation`): one :class:`mink.FrameTask` per tcp, a
:class:`mink.PostureTask` (towards the start configuration, resolving each arm's redundancy),
:class:`mink.ConfigurationLimit`, :class:`mink.VelocityLimit` (the iiwa 14's joint speeds) and a
:class:`mink.CollisionAvoidanceLimit` between the two arms (capsules covering the Menagerie's
collision spheres, see :func:`mjcable.plants.iiwa.proxies.add_collision_proxies`), QP solver
daqp.

The IK runs on its own model (the arms and grippers without the cable), so the chain's
3 (M - 1) ball-joint dofs never enter the QP, and starts from an analytic solution
(:meth:`DualArmIK.seed`, :mod:`mjcable.plants.iiwa.seed`).
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass

import mink
import mujoco
import numpy as np

from mjcable.plants.iiwa.proxies import add_collision_proxies, arm_collision_geoms
from mjcable.plants.iiwa.scene import ARMS, JOINTS, load_scene_spec, site_pos
from mjcable.plants.iiwa.seed import arm_seed, fit_yaw_model

#: A typical pair of grasp poses (a straight 0.7 m cable along x): its IK configuration
#: decides which of the two mirror branches an arm starts in.
NOMINAL_POSES = np.array([[0.0, 0.0, 0.0], [0.7, 0.0, 0.0]])

#: KUKA LBR iiwa 14 R820 maximum joint speeds (deg/s), axes 1..7.
IIWA14_MAX_SPEED_DEG = (85.0, 85.0, 100.0, 75.0, 130.0, 135.0, 135.0)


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
        self.collision = mink.CollisionAvoidanceLimit(
            model,
            [(arm_collision_geoms(model, "arm1"), arm_collision_geoms(model, "arm2"))],
            gain=s.collision_gain,
            minimum_distance_from_collisions=s.collision_min,
            collision_detection_distance=s.collision_detect,
        )
        self.limits = _joint_limits(model, s)
        self._index_collision_pairs()
        self.qadr = np.array(
            [model.joint(f"{arm}/{j}").qposadr[0] for arm in ARMS for j in JOINTS], dtype=int
        )
        self.jid = np.array([model.joint(f"{arm}/{j}").id for arm in ARMS for j in JOINTS])
        self.tcp = [model.site(f"{arm}/tcp").id for arm in ARMS]
        self.base = [model.body(f"{arm}/base").id for arm in ARMS]
        self.plane_z = float(site_pos(model, "task_plane")[2])
        self._targets = np.zeros((2, 3))
        self._yaw_model = fit_yaw_model(model, self.qadr, self.tcp)
        #: Configuration for :data:`NOMINAL_POSES`: the branch choice of :meth:`seed`.
        self.nominal = self.seed(NOMINAL_POSES, near=np.zeros(model.nq))
        self.solve_time = 0.0
        self.calls = 0

    def _index_collision_pairs(self) -> None:
        # The collision limit only adds rows for pairs whose bounding spheres are within its
        # detection distance (mink's broadphase); when none is, leaving it out of the QP gives
        # the same solution for less work (arms apart: ~0.12 instead of ~0.23 ms per step).
        model = self.model
        pairs = np.array(self.collision.geom_id_pairs, dtype=int).reshape(-1, 2)
        self._pair_a, self._pair_b = pairs[:, 0], pairs[:, 1]
        self._pair_reach = model.geom_rbound[pairs[:, 0]] + model.geom_rbound[pairs[:, 1]]
        self._pair_reach += self.settings.collision_detect
        self._fromto = np.zeros(6)
        self._quat = np.zeros(4)

    # -- targets -------------------------------------------------------------------------------

    def se3(self, pose: np.ndarray) -> mink.SE3:
        """The tcp target for a planar pose: :func:`~mjcable.plants.iiwa.scene.tcp_rotation` is
        the half turn about the horizontal axis at phi / 2, i.e. the quaternion
        (0, cos phi/2, sin phi/2, 0)."""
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
        for i, pose in enumerate(np.asarray(poses, dtype=float).reshape(2, 3)):
            adr = self.qadr[7 * i : 7 * i + 7]
            jid = self.jid[7 * i : 7 * i + 7]
            base = (data.xpos[self.base[i]], data.xmat[self.base[i]].reshape(3, 3))
            q[adr] = arm_seed(
                pose,
                base,
                self.plane_z,
                self._yaw_model[i],
                near[adr],
                (lo[jid], hi[jid]),
                self.settings.limit_margin,
                elbow[i],
            )
        return q


def _joint_limits(model: mujoco.MjModel, s: IKSettings) -> list[mink.Limit]:
    """The joint-range limit (kept `s.limit_margin` inside) and the iiwa 14's speed limits."""
    speeds = np.radians(IIWA14_MAX_SPEED_DEG) * s.speed_scale
    return [
        mink.ConfigurationLimit(model, gain=s.limit_gain, min_distance_from_limits=s.limit_margin),
        mink.VelocityLimit(
            model,
            {f"{arm}/{j}": float(v) for arm in ARMS for j, v in zip(JOINTS, speeds, strict=True)},
        ),
    ]
