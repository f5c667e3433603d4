"""The MuJoCo multi-body cable held by two ideal grippers: :class:`MujocoCablePlant`.

The cable is :mod:`mjcable.cables.mjchain`'s capsule chain (M capsules, M - 1 stiff, damped ball
joints) built from the task (its ``[plant]`` mismatch included, see
:meth:`~mjcable.cables.chain_params.ChainParams.from_task`). Task coordinates are world (x, y); the
cable's axis lies in the plane z = d/2, just touching a table whose top is z = 0.

Choices made here
-----------------
- Ideal grippers (:mod:`mjcable.plants.ideal_grippers`). Each gripper is a body with three
  joints (slide x, slide y, hinge z: its qpos *is* the pose g = (x, y, phi)) and a large mass
  (100 kg), driven kinematically: before every physics step its qpos is set to the linearly
  interpolated commanded pose and its qvel to the commanded velocity, so the simulated cable
  sees the grippers' true motion. (Mocap bodies have
  no velocity in MuJoCo, so a weld to one lags behind a moving gripper by about
  2 * timeconst * speed: 1 mm at 0.2 m/s. With the velocity fed forward the weld residual is
  micrometres except for a step or two after a sudden change of velocity.) End 1's capsule is a
  child of gripper 1 (exact); end 2's capsule is welded to gripper 2 (mjchain's near-hard weld).
- ``move(target, duration)`` runs ``max(1, round(duration / timestep))`` steps, so ``time``
  counts whole steps. Angles are interpolated the short way round (their difference wrapped to
  (-pi, pi]); afterwards :meth:`poses` returns ``target`` itself.
- The default cable: ball joints on the table. Each joint bends about both bending axes with
  EI / l_s and twists with GJ / l_s, GJ = EI / (1 + nu) for a round section (``poisson_ratio``
  nu, default 0.3; MuJoCo's ball-joint spring is isotropic, so
  :func:`~mjcable.cables.twist.add_twist_springs` adds the difference about the cable's axis). The
  cable feels gravity and lies on the table; the arms' or grippers' ends hold it at the table.
  Sliding friction ``friction`` (default 0.3,
  :data:`~mjcable.cables.chain_params.DEFAULT_FRICTION`).
  Ends: the second-order ("corrected") treatment by default, the paper's as
  ``end_treatment="paper"``.
- Table physics (``on_table=True``), measured on 20 segments (``mjcable bench mujoco`` prints
  each variant's real-time factor). Contacts: one sphere of the cable's radius at each inner
  node, nodes 2 .. M - 2 (``table_contacts="nodes"``); the nodes on the two held end capsules
  have none (a contact there, under a gripper that holds the end against the table, jolted an
  arm with 16 N). Capsule-table contacts (``table_contacts="capsules"``) cost about a third of
  the speed for no gain in shape. Contact softness ``solimp = (0.99, 0.99, 0.001)`` and
  ``solref`` at MuJoCo's two-step floor, Newton's tolerance 1e-12: with MuJoCo's default
  solref and tolerance a resting cable creeps through its soft friction cone (up to 0.09 mm/s
  held at a task's goal poses; at most 0.038 mm/s with these, see
  :data:`~mjcable.cables.chain_params.CONTACT_SOLREF`). Elliptic cones and Newton (the
  fastest that holds, measured); noslip halves the speed for no measured gain; 1/300 s steps
  (``timestep``; 2 ms floating).
- The hinge idealisation (``planar=True``, with ``on_table=False``: the fast chain, 2-3x the
  table's speed): the ball joints become hinges about the plane normal, so the cable cannot
  leave its plane, as in the paper's planar model (plus a pitch hinge in each end capsule when
  floating, see :func:`mjcable.cables.mjchain.make_planar`). The capsules then have gravity
  compensation (``gravcomp = 1``) and no contacts. A floating ball-joint chain
  (``planar=False, on_table=False``) has nothing that keeps it in its plane (measured: up to
  105 mm out of it on bideform-tc2 under the planner). The largest out-of-plane node deviation
  is measured after every move.
- Integration: ``implicitfast`` (joint damping implicit); dense Jacobians (faster than sparse
  for one chain); PGS for the floating cable; MuJoCo's auto-reset on bad accelerations is
  disabled so that a divergence is reported, not hidden.
- The cable starts at rest in ``task.initial`` (laid by
:func:`mjcable.cables.chain_layout.layout_angles`)
  and is not relaxed first. Task shapes are equilibria of the paper's N-point model; the chain
  holds them to micrometres only when it *is* that model (``segments = N - 1``, "paper" ends,
  any law). A finer chain is a better rod: with 20 segments it settles 1.8-11 mm from the
  10-point shapes at the same poses (their discretisation error; ``mjcable validate``, case
  8), so it starts moving on the first step; with other poses it can take every BIDeform and
  BMDeform desired shape to within 0.7 mm (:mod:`mjcable.experiments.taskgen` checks it).
- Plant mismatch: ``joint_factors`` and ``natural_curvature`` of the task's ``[plant]`` act per
  chain joint (see :meth:`~mjcable.cables.chain_params.ChainParams.from_task`). A uniform rest
  curvature or stiffness scale changes the clamps' moments but no clamped equilibrium shape; only
  the scatter (and dynamics, friction) changes shapes.
- Health after every move: a non-finite state or any MuJoCo warning raises
  ``PlantFailure("diverged: ...")``; a stretch beyond ``max_strain`` raises
  ``PlantFailure("overstretched: ...")``. The capsules are rigid, so the only stretch is the gap
  the weld leaves between the cable's tip and gripper 2; the strain is that gap over l_s (how the
  planner's last segment c_{N-1}-c_N sees it). A ball joint bent past 170 degrees raises
  ``PlantFailure("overbent: ...")`` (its spring flips at 180). After a failure, moves are refused
  with the same reason.
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np

from mjcable.cables import mjchain
from mjcable.cables.chain_layout import imperfection
from mjcable.cables.chain_params import (
    BENDING_LAWS,
    CONTACT_SOLIMP,
    CONTACT_SOLREF,
    DEFAULT_FRICTION,
    END_TREATMENTS,
    SOLVER_TOLERANCE,
    TABLE_CONTACTS,
    ChainParams,
    default_timestep,
)
from mjcable.cables.statics import held_chain_statics
from mjcable.cables.twist import add_twist_springs
from mjcable.core.task import Task
from mjcable.errors import ConfigError, PlantFailure
from mjcable.plants import SEGMENTS, Option
from mjcable.plants.ideal_grippers import (
    DAMPING,
    GRIPPER_MASS,
    MAX_STRAIN,
    TIMESTEP,
    IdealGripperPlant,
    add_gripper,
    choice,
    count,
    disable_autoreset,
    flag,
    number,
)

_MAX_BEND = math.radians(170.0)


class MujocoCablePlant(IdealGripperPlant):
    """The MuJoCo capsule chain with ideal grippers (see the module docstring)."""

    #: The keywords of the constructor, checked before it runs (:func:`check_plant_options`).
    OPTIONS = {
        "segments": SEGMENTS,
        "timestep": TIMESTEP,
        "bending_law": Option(str, choices=tuple(BENDING_LAWS)),
        "end_treatment": Option(str, choices=tuple(END_TREATMENTS)),
        "on_table": Option(bool),
        "friction": Option(float, 0.0),
        "max_strain": MAX_STRAIN,
        "damping": DAMPING,
        "armature": Option(float, 0.0, optional=True),
        "planar": Option(bool),
        "poisson_ratio": Option(float, -1.0, 0.5, low_open=True),
        "table_contacts": Option(str, choices=tuple(TABLE_CONTACTS)),
    }

    @classmethod
    def time_step(cls, options: dict[str, Any]) -> float:
        """The physics step: `timestep`, else 1/300 s on the table and 2 ms floating."""
        if "timestep" in options:
            return float(options["timestep"])
        return default_timestep(bool(options.get("on_table", True)))

    def __init__(
        self,
        task: Task,
        *,
        segments: int = 20,
        timestep: float | None = None,
        bending_law: str = "continuum",
        end_treatment: str = "corrected",
        on_table: bool = True,
        friction: float = DEFAULT_FRICTION,
        max_strain: float = 0.05,
        damping: float | None = None,
        armature: float | None = None,
        planar: bool = False,
        poisson_ratio: float = 0.3,
        table_contacts: str = "nodes",
    ):
        count("segments", segments)
        choice("bending_law", bending_law, BENDING_LAWS)
        choice("end_treatment", end_treatment, END_TREATMENTS)
        flag("on_table", on_table)
        flag("planar", planar)
        choice("table_contacts", table_contacts, TABLE_CONTACTS)
        poisson_ratio = number("poisson_ratio", poisson_ratio, -1.0)
        if poisson_ratio > 0.5:
            raise ConfigError(f"poisson_ratio: expected a number <= 0.5, got {poisson_ratio!r}")
        if timestep is None:
            timestep = default_timestep(on_table)
        super().__init__(task, timestep=timestep, max_strain=max_strain)
        self.friction = number("friction", friction, strict=False)
        if damping is not None:
            damping = number("damping", damping, strict=False)
        if armature is not None:
            armature = number("armature", armature, strict=False)
        self.planar = planar
        self.on_table = on_table
        self.params = ChainParams.from_task(
            task,
            segments=segments,
            bending_law=bending_law,
            end_treatment=end_treatment,
            grasp_length=task.cable.segment_length,
            damping=damping,
            armature=armature,
            gravcomp=0.0 if on_table else 1.0,
            contype=1 if on_table else 0,
            conaffinity=0,
            friction=self.friction,
            table_contacts=table_contacts,
            poisson_ratio=poisson_ratio,
        )
        self.z = 0.5 * task.cable.diameter  # the cable's plane
        self._poses = task.grasp_poses()
        self._drive = self._poses.copy()  # driven poses (angles continuous)
        self._build()
        self._lay_initial_shape()
        self._max_gap = 0.0
        self._max_angle_gap = 0.0
        self._max_bend = 0.0
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}
        self._check()

    def _build(self) -> None:
        """The scene with the chain in it, compiled; the addresses the plant reads."""
        spec = self._build_spec()
        try:
            self.handles = mjchain.add_chain(
                spec,
                mjchain.find_body(spec, "grip1"),
                self.params,
                self.task.initial,
                end_angles=(float(self._poses[0, 2]), float(self._poses[1, 2])),
                holder="grip2",
            )
        except ValueError as exc:
            raise PlantFailure(f"cannot lay the chain along the initial shape: {exc}") from None
        if self.planar:  # hinges about the plane normal, pitch hinges at the ends
            mjchain.make_planar(spec, self.handles, end_pitch=not self.on_table)
        else:
            p = self.params
            add_twist_springs(spec, self.handles.joints, p.joint_stiffness, p.twist_stiffness)
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._bind_grippers()
        self._ball_w = np.array([m.joint(j).qposadr[0] for j in self.handles.joints])
        dofs = 1 if self.planar else 3
        self._ball_dofs = np.concatenate(
            [m.joint(j).dofadr[0] + np.arange(dofs) for j in self.handles.joints]
        )
        self._nodes = mjchain.node_site_ids(m, self.handles)
        self._tip = m.site(self.handles.tip_site).id
        self._hold = m.site(self.handles.hold_site).id

    def _lay_initial_shape(self) -> None:
        """The grippers at their initial poses, the chain at rest in the task's initial shape."""
        m, d = self.model, self.data
        self._set_grippers(self._drive, np.zeros((2, 3)))
        rest = self.params.rest_angle_array
        angles = imperfection(self.params, np.asarray(self.handles.initial_angles) - rest)
        if self.planar:
            d.qpos[self._ball_w] = angles
        else:
            mjchain.set_shape(m, d, self.handles, angles=angles + rest)
        mujoco.mj_forward(m, d)

    # -- scene ---------------------------------------------------------------------------------

    def _build_spec(self) -> mujoco.MjSpec:
        spec = mujoco.MjSpec()
        spec.modelname = "mjcable_mujoco_cable"
        opt = spec.option
        opt.timestep = self.timestep
        opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        opt.gravity = [0.0, 0.0, -9.81]
        opt.jacobian = mujoco.mjtJacobian.mjJAC_DENSE  # faster than sparse for one chain
        if self.on_table:  # Newton, elliptic cones: see the module docstring
            opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
            opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
            opt.tolerance = SOLVER_TOLERANCE
        else:  # ~0.05 ms per step (M = 20): one weld, no contacts
            opt.solver = mujoco.mjtSolver.mjSOL_PGS
        disable_autoreset(opt)
        visual = getattr(spec.visual, "global_", None) or getattr(
            spec.visual, "global"
        )  # 3.2: global
        visual.offwidth = 1920
        visual.offheight = 1088

        # Table (collides only in on_table mode; the capsules never collide with each other).
        x0, x1, y0, y1 = -0.45, 1.15, -0.6, 0.6
        spec.worldbody.add_geom(
            name="table",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.5 * (x1 - x0), 0.5 * (y1 - y0), 0.02],
            pos=[0.5 * (x0 + x1), 0.5 * (y0 + y1), -0.02],
            rgba=[0.78, 0.74, 0.68, 1.0],
            contype=0,
            conaffinity=1 if self.on_table else 0,
            friction=[self.friction, 0.005, 0.0001],
            solimp=list(CONTACT_SOLIMP),
            solref=list(CONTACT_SOLREF),
        )
        # Top-down camera over the workspace (image up = +y).
        spec.worldbody.add_camera(name="top", pos=[0.35, 0.0, 1.6], quat=[1.0, 0, 0, 0], fovy=45.0)

        for e in (1, 2):
            body = add_gripper(spec, e, [0.0, 0.0, self.z])
            # Visual only: a small block around the held end, along the cable direction.
            sign = -1.0 if e == 1 else 1.0
            body.add_geom(
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[0.012, 0.008, 0.008],
                pos=[sign * 0.012, 0.0, 0.008],
                rgba=[0.3, 0.3, 0.35, 1.0],
                contype=0,
                conaffinity=0,
                mass=GRIPPER_MASS,  # used where the compiler takes inertia from geoms
            )
        return spec

    # -- protocol ------------------------------------------------------------------------------

    def measure(self) -> np.ndarray:
        """The task's N points, resampled by arc length along the chain's nodes."""
        return mjchain.measure(
            self.model, self.data, self.handles, self.task.cable.points, self._nodes
        )

    def statics(self):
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
        p = self.params
        out: dict[str, Any] = {
            "model": "mujoco",
            "mujoco_version": mujoco.__version__,
            "segments": p.segments,
            "timestep": self.timestep,
            "steps": self._steps,
            "time": self.time,
            "on_table": self.on_table,
            "max_plane_deviation_m": self._max_plane,
            "max_strain": self._max_strain,
            "strain_limit": self.max_strain_limit,
            "max_end_gap_m": self._max_gap,
            "max_end_angle_gap_rad": self._max_angle_gap,
            "max_joint_bend_rad": self._max_bend,
            "failure": self._failure,
        }
        if self.on_table:
            out["friction"] = self.friction
        out.update(p.describe())
        return out

    # -- health --------------------------------------------------------------------------------

    def _check(self) -> None:
        self._check_state()
        d = self.data
        when = self._when()
        nodes = d.site_xpos[self._nodes]
        plane = float(np.max(np.abs(nodes[:, 2] - self.z)))
        self._max_plane = max(self._max_plane, plane)
        gap_vec = d.site_xpos[self._tip] - d.site_xpos[self._hold]
        gap = float(np.linalg.norm(gap_vec))
        r_rel = d.site_xmat[self._tip].reshape(3, 3).T @ d.site_xmat[self._hold].reshape(3, 3)
        angle = math.acos(min(1.0, max(-1.0, 0.5 * (float(np.trace(r_rel)) - 1.0))))
        strain = gap / self.task.cable.segment_length
        self._max_gap = max(self._max_gap, gap)
        self._max_angle_gap = max(self._max_angle_gap, angle)
        self._max_strain = max(self._max_strain, strain)
        if self.planar:
            bend = np.abs(d.qpos[self._ball_w])
        else:
            bend = 2.0 * np.arccos(np.minimum(1.0, np.abs(d.qpos[self._ball_w])))
        j = int(np.argmax(bend))
        self._max_bend = max(self._max_bend, float(bend[j]))
        if not strain <= self.max_strain_limit:
            ends = float(np.linalg.norm(self._drive[1, :2] - self._drive[0, :2]))
            speed = np.linalg.norm(d.qvel[self._vadr[:, :2]], axis=1)
            joint_speed = float(np.max(np.abs(d.qvel[self._ball_dofs])))
            self._fail(
                f"overstretched: strain {strain:.3g} (limit {self.max_strain_limit:g}): the "
                f"cable's tip is {gap * 1e3:.2f} mm from gripper 2 (l_s = "
                f"{self.task.cable.segment_length * 1e3:.1f} mm); the grippers are {ends:.4f} m "
                f"apart for a {self.task.cable.length:.4f} m cable, moving at {speed[0]:.3f} and "
                f"{speed[1]:.3f} m/s; sharpest joint bend {math.degrees(bend[j]):.0f} degrees, "
                f"fastest joint {joint_speed:.3g} rad/s, {when}"
            )
        if bend[j] > _MAX_BEND:
            self._fail(
                f"overbent: ball joint {self.handles.joints[j]} bent by "
                f"{math.degrees(bend[j]):.0f} degrees (limit {math.degrees(_MAX_BEND):.0f}): "
                f"the shape is too sharp for {self.params.segments} segments {when}"
            )

    # -- rendering -----------------------------------------------------------------------------

    def render(
        self,
        width: int = 640,
        height: int = 480,
        markers: dict[str, np.ndarray] | None = None,
        *,
        camera: str | int = "top",
    ) -> np.ndarray:
        """An RGB image (height, width, 3) uint8 of the scene from `camera` (default: top-down),
        with `markers` (name -> (K, 2) points in the task plane) drawn as visual-only spheres
        joined by capsules, coloured as :func:`mjcable.tools.video.add_markers` does. Needs an
        OpenGL context (headless: ``MUJOCO_GL=egl`` before importing mujoco)."""
        key = (int(width), int(height))
        renderer = self._renderers.get(key)
        if renderer is None:
            renderer = mujoco.Renderer(self.model, height=key[1], width=key[0], max_geom=2000)
            self._renderers[key] = renderer
        renderer.update_scene(self.data, camera=camera)
        from mjcable.tools.video import add_markers

        radius = max(0.006, self.task.cable.diameter)
        add_markers(renderer.scene, markers or {}, self.z, radius=radius)
        return renderer.render()

    def close(self) -> None:
        """Free the off-screen renderers (if any)."""
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()
