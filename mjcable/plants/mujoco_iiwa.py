"""The `mujoco-iiwa` plant: the MuJoCo cable chain held by two KUKA iiwa 14 arms.

Scene (:mod:`mjcable.plants.iiwa.scene`, ``models/scene.xml``; layout and reasons in
``models/README.md``): the two arms hang upside down from an overhead gantry above a table,
arm 1 holding cable end 1 and arm 2 end 2; the task plane is z = 0.76 m and task (x, y) =
world (x, y). Each flange carries our gripper with the cable end clamped at its ``tcp`` site;
the chain (:mod:`mjcable.cables.mjchain`) is rigid in arm 1's gripper and welded to arm 2's.

Control. Every ``1 / ik_rate`` s, mink differential IK (:class:`~mjcable.plants.iiwa.ik.
DualArmIK`: a frame task per tcp, a posture task, the joint ranges and speeds, collision
avoidance between the two arms) integrates a 14-joint configuration towards the commanded
planar poses (x, y, phi), each mapped to the tcp pose "tool axis down, cable along phi". The
IK target is the commanded pose at the end of the IK step; the configuration, ramped linearly
over the physics steps in between plus the velocity feed-forward (kv/kp) qdot that cancels the
servo's damping lag, is the set point of the Menagerie's position actuators (kp 2000, kv 200);
the arms' gravity is compensated. A target the IK cannot reach within ``unreachable_mm`` /
``unreachable_deg`` for longer than ``grace_s`` raises :class:`~mjcable.errors.PlantFailure`
("unreachable: ...").

The IK runs on its own model (the arms and grippers without the cable), so the chain's
3 (M - 1) ball-joint dofs never enter the QP, and starts from an analytic solution
(:mod:`mjcable.plants.iiwa.seed`: planar arm, elbow raised on the target's side, so the two
elbows point away from each other). Physics contacts (:mod:`mjcable.plants.iiwa.physics`):
only the cable with the table. The arms' physics contacts are off: the IK keeps them apart.

The default cable is the one of :mod:`mjcable.plants.mujoco_cable`: ball joints (bending EI/l_s
about both axes, twist GJ/l_s through :func:`~mjcable.cables.twist.add_twist_springs`), lying on
the table under gravity with sliding friction ``friction``, node contacts, second-order
("corrected") ends; the arms hold the ends at the table. ``planar=True, on_table=False`` is
the fast hinge idealisation: the M - 1 ball joints become hinges about the plane normal and
the cable floats, gravity compensated, in its plane without contacts; the two end capsules then
also get a pitch hinge (:func:`mjcable.cables.mjchain.make_planar`), so that the arms'
sub-millimetre tracking errors out of the plane tilt the chain instead of opening the weld.
A floating ball-joint chain has nothing that keeps it in its plane.
``max_plane_deviation_m`` in :meth:`diagnostics` reports the excursion. Physics steps are 2 ms
(:data:`ARM_TIMESTEP`, not the ideal grippers' 1/300 s on the table).

``python -m mjcable.plants.mujoco_iiwa`` rewrites the viewer demo, ``models/demo.xml``
(:mod:`mjcable.plants.iiwa.demo`).
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import replace
from typing import Any

import mujoco
import numpy as np

from mjcable import menagerie
from mjcable.cables import mjchain
from mjcable.cables.chain_layout import imperfection
from mjcable.cables.chain_params import DEFAULT_FRICTION
from mjcable.cables.shape_model import ElasticaModel
from mjcable.cables.statics import held_chain_statics
from mjcable.cables.twist import add_twist_springs
from mjcable.core import workspace
from mjcable.core.geometry import wrap_angle
from mjcable.core.task import Task
from mjcable.errors import ConfigError, PlantFailure
from mjcable.plants import checked_target
from mjcable.plants.base import Plant
from mjcable.plants.iiwa import physics
from mjcable.plants.iiwa.distance import ArmDistance
from mjcable.plants.iiwa.ik import DualArmIK, IKSettings
from mjcable.plants.iiwa.options import OPTIONS as IIWA_OPTIONS
from mjcable.plants.iiwa.options import check_options
from mjcable.plants.iiwa.proxies import add_collision_proxies
from mjcable.plants.iiwa.scene import ACTUATORS, ARMS, DEMO_XML, JOINTS

_BAD_WARNINGS = tuple(
    int(w)
    for w in (
        mujoco.mjtWarning.mjWARN_BADQACC,
        mujoco.mjtWarning.mjWARN_BADQVEL,
        mujoco.mjtWarning.mjWARN_BADQPOS,
    )
)


#: The physics step, on the table or not. 2 ms: the chain's end-2 weld is a soft constraint
#: whose time constant MuJoCo keeps at >= 2 steps, and an arm's gripper jolts where the
#: commanded velocity turns; at 5 ms (10 ms weld) the weld opened 4.5-9 mm at such turns and
#: the cable lifted 1-6 mm off the table (route on bideform-tc2 and bmdeform-tc4), at 2 ms 0.5 mm.
ARM_TIMESTEP = 0.002


class MujocoIiwaPlant(Plant):
    """The task's cable as a MuJoCo chain of `segments` capsules held by two iiwa 14 arms.

    Options: `segments` (capsules), `ik_rate` (Hz, >= 100, a whole number of physics steps per
    IK step), `timestep` (s), `on_table` (default: the cable lies on the table with gravity
    and `friction`; False floats it in the plane), `planar` (True: the chain's ball joints
    become hinges about the plane normal, the fast idealisation; see the module docstring),
    `poisson_ratio` and `table_contacts` (see :mod:`mjcable.plants.mujoco_cable`), `bending_law` /
    `end_treatment` (see :mod:`mjcable.cables.mjchain`), `unreachable_mm` / `unreachable_deg` /
    `grace_s` (the unreachable-target test), `max_gap_mm` (largest opening of the end-2 weld
    before the run fails), `camera` (for :meth:`render`), `ik` (:class:`IKSettings`).
    """

    #: The keywords of the constructor, checked before it runs (:func:`check_plant_options`).
    OPTIONS = IIWA_OPTIONS

    @classmethod
    def time_step(cls, options: dict[str, Any]) -> float:
        """Every move lasts a whole number of physics steps (the rest carries over)."""
        return float(options.get("timestep", ARM_TIMESTEP))

    @classmethod
    def check_task(cls, task: Task) -> None:
        """Every cable point of the initial and desired shapes within the arms' workspace."""
        workspace.check_task_inside(task, "mujoco-iiwa")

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
        timestep: float | None = None,
        on_table: bool = True,
        planar: bool = False,
        friction: float = DEFAULT_FRICTION,
        bending_law: str = "continuum",
        end_treatment: str = "corrected",
        poisson_ratio: float = 0.3,
        table_contacts: str = "nodes",
        unreachable_mm: float = 5.0,
        unreachable_deg: float = 3.0,
        grace_s: float = 0.25,
        max_gap_mm: float = 5.0,
        camera: str = "front",
        ik: IKSettings | None = None,
        **unknown: Any,
    ):
        if timestep is None:
            timestep = ARM_TIMESTEP
        check_options(
            unknown,
            segments=segments,
            ik_rate=ik_rate,
            timestep=timestep,
            on_table=on_table,
            planar=planar,
            friction=friction,
            unreachable_mm=unreachable_mm,
            grace_s=grace_s,
        )
        self.task = task
        self.n = task.cable.points
        self.time = 0.0
        self.timestep = float(timestep)
        self.substeps = int(round(1.0 / (ik_rate * timestep)))
        self.on_table = on_table
        self.planar = planar
        self.friction = float(friction)
        self.unreachable_m = unreachable_mm * 1e-3
        self.unreachable_rad = math.radians(unreachable_deg)
        self.grace_s = float(grace_s)
        self.max_gap_m = max_gap_mm * 1e-3
        self.camera = camera

        # One spec: first the IK's model (arms, grippers, collision proxies, no cable), then,
        # changed in place, the physics model.
        spec = physics.scene_spec(self.timestep)
        proxies = add_collision_proxies(spec)
        ik_model = spec.compile()
        self.ik = DualArmIK(ik_model, replace(ik or IKSettings(), rate=float(ik_rate)))
        self._build_physics(
            spec,
            proxies,
            segments=segments,
            bending_law=bending_law,
            end_treatment=end_treatment,
            poisson_ratio=poisson_ratio,
            table_contacts=table_contacts,
        )
        self._index(ik_model, proxies)
        q_arm = self._hold_initial_shape()
        self._start(q_arm)
        self._record()

    def _build_physics(
        self,
        spec: mujoco.MjSpec,
        proxies: dict[str, list[str]],
        *,
        segments: int,
        bending_law: str,
        end_treatment: str,
        poisson_ratio: float,
        table_contacts: str,
    ) -> None:
        """The physics model (``spec``, ``model``, ``data``) from the scene `spec` the IK model
        was compiled from: no arm contacts, the table at plane - cable radius, the chain."""
        radius = 0.5 * self.task.cable.diameter
        table = physics.set_contacts(
            spec, proxies, self.ik.plane_z, radius, self.friction, self.on_table
        )
        self.params = physics.chain_params(
            self.task,
            segments=segments,
            bending_law=bending_law,
            end_treatment=end_treatment,
            on_table=self.on_table,
            friction=self.friction,
            poisson_ratio=poisson_ratio,
            table_contacts=table_contacts,
        )
        self.handles = physics.add_cable(spec, self.task, self.params)
        if self.planar:  # hinges about the plane normal, pitch hinges at the ends
            mjchain.make_planar(spec, self.handles, end_pitch=not self.on_table)
        else:
            p = self.params
            add_twist_springs(spec, self.handles.joints, p.joint_stiffness, p.twist_stiffness)
        if self.on_table and self.friction == 0:
            physics.frictionless_support(spec, table, self.handles)
        self.spec = spec
        self.model = m = spec.compile()
        self.data = mujoco.MjData(m)
        if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, self.camera) < 0:
            cams = ", ".join(m.camera(i).name for i in range(m.ncam))
            raise ConfigError(f"camera: expected one of {cams}, got {self.camera!r}")

    def _index(self, ik_model: mujoco.MjModel, proxies: dict[str, list[str]]) -> None:
        """Addresses and ids of the arms' joints, actuators and tcps, and of the chain's sites,
        in the physics model (joint dofs also in the IK model), and the arm distance."""
        m = self.model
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

    def _hold_initial_shape(self) -> np.ndarray:
        """The initial state: IK for the poses the initial shape implies (raises PlantFailure
        "unreachable: ..." when it cannot take them), the chain laid along the shape. Returns
        the arms' joints (14,)."""
        m, d = self.model, self.data
        self._commanded = self.task.grasp_poses()
        self._cmd_now = self._commanded.copy()
        self.ik.reset(self.ik.seed(self._commanded, near=self.ik.nominal))
        self._bad_since: float | None = None
        self._check_reachable(self.ik.converge(self._commanded), self._commanded, initial=True)
        self.ik.reset(self.ik.q)  # the posture task keeps this configuration's elbows
        q_arm = self.ik.q[self.ik.qadr]
        d.qpos[self._qadr] = q_arm
        d.ctrl[self._act] = q_arm
        rest = self.params.rest_angle_array
        angles = imperfection(self.params, np.asarray(self.handles.initial_angles) - rest)
        if self.planar:
            for name, angle in zip(self.handles.joints, angles, strict=True):
                d.qpos[m.joint(name).qposadr[0]] = angle
        else:
            mjchain.set_shape(m, d, self.handles, angles=angles + rest)
        mujoco.mj_forward(m, d)
        return q_arm

    def _start(self, q_arm: np.ndarray) -> None:
        """The control ramp holding `q_arm`, the step and time counters, the diagnostics."""
        self._q_prev = q_arm.copy()
        self._q_next = q_arm.copy()
        self._v = np.zeros(len(self._joint_names))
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

    def statics(self) -> ElasticaModel | None:
        """The chain's quasi-static model, where it has one
        (:func:`mjcable.cables.statics.held_chain_statics`)."""
        return held_chain_statics(
            self.task,
            self.params,
            planar=self.planar,
            on_table=self.on_table,
            friction=self.friction,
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
        v_prev, self._v = self._v, v[self._ik_dadr]
        # ctrl over the next IK interval, s in (0, 1]: q_prev + s (q_next - q_prev) plus the
        # feed-forward (kv/kp) qdot with qdot ramped from the last interval's to this one's, so
        # the servo torque has no step where the commanded velocity turns (a step of kv dqdot
        # jolts the grippers, lifting a cable on the table off it and opening the end-2 weld)
        s = self._fracs[:, None]
        self._ramp = self._q_prev + s * (self._q_next - self._q_prev)
        self._ramp += self._ff * (v_prev + s * (self._v - v_prev))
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


def main(argv: list[str] | None = None) -> int:
    """Rewrite models/demo.xml (needs the Menagerie, see mjcable.menagerie)."""
    from mjcable.plants.iiwa.demo import demo_xml  # it builds this module's plant

    DEMO_XML.write_text(demo_xml())
    print(f"wrote {DEMO_XML}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
