"""MuJoCo's own 1-D flex rod held by two ideal grippers: :class:`MujocoFlexPlant`.

MuJoCo 4 removed ``<composite type="cable">`` and the ``elasticity.cable`` plugin; their
successor is a 1-D flex with ``<elasticity young=...>``: a *discrete elastic rod*, built from
the task's cable by :mod:`mjcable.cables.flex_rod` (the rod's physics and its end treatments are
documented there), and held here the way the ``mujoco`` plant holds its capsule chain.

Choices made here (as the ``mujoco`` plant, :mod:`mjcable.plants.mujoco_cable`)
------------------------------------------------------------------------------
- Ideal grippers (:mod:`mjcable.plants.ideal_grippers`): bodies with slide x, slide y and
  hinge z joints and 100 kg, driven kinematically (qpos set to the interpolated pose and qvel to
  the commanded velocity before every step); the clamped vertices are fixed in them (pinned,
  exact: no weld).
- Planar: task (x, y) = world (x, y) in the plane z = 0; the vertices keep their z slide
  (without it MuJoCo's flex solve warns of ill-conditioning from 40 elements on) and stay in
  the plane because every force is in it (measured deviation: exactly 0); the largest
  out-of-plane deviation is measured after every move. No gravity (the floating cable of the
  ``mujoco`` plant, gravity compensated there) and no contacts.
- Steps of 2 ms (``timestep``), as the ``mujoco`` plant. Measured, 6 s of slow motion through
  :meth:`move` in 10 ms moves, one core: 21x real time at 20 elements (the capsule chain: 42x),
  34x at 10, 11x at 40; 5 ms steps run about twice as fast and strain the edges up to 10
  times more (6 shipped tasks under the equilibrium planner: largest strain 2.4e-6 to 6e-5
  with 2 ms, 2.2e-5 to 2.3e-4 with 5 ms, besides a 1e-3 transient on bmdeform-tc1 with both,
  where the straight rod starts to bow).
- Measurement: the task's N points evenly spaced by arc length along v_0 .. v_n.
- Plant mismatch (the task's ``[plant]`` table): ``bending_scale`` and ``stiffness_scatter``
  multiply the compiled stiffness k of each bending vertex in ``mjModel.flex_bending`` (one
  draw per vertex, the task's seed); a nonzero ``natural_curvature`` is refused (TaskError,
  see the rest shape in :mod:`mjcable.cables.flex_rod`).
- Health after every move: a MuJoCo warning or a non-finite state raises
  ``PlantFailure("diverged: ...")``; an edge longer or shorter than its rest length by more than
  ``max_strain`` raises ``PlantFailure("overstretched: ...")``. After a failure, moves are
  refused with the same reason.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from mjcable.cables.flex_rod import (
    END_TREATMENTS,
    RodParams,
    add_rod,
    imperfection,
    layout,
    rod_vertices,
    scale_bending,
)
from mjcable.core.geometry import resample_by_arclength
from mjcable.core.task import Task
from mjcable.errors import ConfigError, PlantFailure
from mjcable.plants import Option
from mjcable.plants.ideal_grippers import (
    DAMPING,
    MAX_STRAIN,
    TIMESTEP,
    IdealGripperPlant,
    add_gripper,
    choice,
    count,
    disable_autoreset,
    number,
)

#: The rod's builders, named here too for the callers that know the plant's module.
__all__ = ["MujocoFlexPlant"]


class MujocoFlexPlant(IdealGripperPlant):
    """MuJoCo's 1-D flex rod with ideal grippers (see the module docstring)."""

    EXPLAIN_WARNINGS = False

    #: The keywords of the constructor, checked before it runs (:func:`check_plant_options`).
    OPTIONS = {
        "elements": Option(int, 3, 400),
        "timestep": TIMESTEP,
        "end_treatment": Option(str, choices=END_TREATMENTS),
        "damping": DAMPING,
        "edge_timeconst": Option(float, 0.0, low_open=True, optional=True),
        "max_strain": MAX_STRAIN,
    }

    def __init__(
        self,
        task: Task,
        *,
        elements: int = 20,
        timestep: float = 0.002,
        end_treatment: str = "corrected",
        damping: float | None = None,
        edge_timeconst: float | None = None,
        max_strain: float = 0.05,
    ):
        count("elements", elements)
        choice("end_treatment", end_treatment, END_TREATMENTS)
        super().__init__(task, timestep=timestep, max_strain=max_strain)
        if damping is not None:
            damping = number("damping", damping, strict=False)
        timeconst = 0.1 * self.timestep
        if edge_timeconst is not None:
            timeconst = number("edge_timeconst", edge_timeconst)
        try:
            self.params = RodParams.from_task(
                task,
                elements=elements,
                end_treatment=end_treatment,
                damping=damping,
                edge_timeconst=timeconst,
            )
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        self._poses = task.grasp_poses()  # initial_poses where the file gives them
        self._drive = self._poses.copy()  # driven poses (angles continuous)
        # gripper qpos = pose - its qpos0 pose
        self._offset = np.array([[0.0, 0.0, 0.0], [self.params.length, 0.0, 0.0]])
        self._build()
        self._lay_initial_shape()
        self._check()

    def _build(self) -> None:
        """The scene with the rod in it, compiled (the task's stiffness mismatch applied); the
        addresses the plant reads."""
        p = self.params
        spec = self._build_spec()
        self.handles = add_rod(spec, p, "grip1", "grip2")
        self.model = spec.compile()
        m = self.model
        if p.bending_factors is not None:
            scale_bending(m, np.asarray(p.bending_factors))
        self.data = mujoco.MjData(m)
        self._bind_grippers()
        self._flex_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_FLEX, self.handles.flex)
        self._edge_adr = int(m.flex_edgeadr[self._flex_id])
        self._edge_num = int(m.flex_edgenum[self._flex_id])
        self._length0 = m.flexedge_length0[self._edge_adr : self._edge_adr + self._edge_num].copy()
        # ghost edges are rigid in the grippers: no strain to report
        self._edges = np.arange(self._edge_num)
        if p.ghost:
            self._edges = self._edges[1:-1]

    def _lay_initial_shape(self) -> None:
        """The rod's free vertices along the task's initial shape, the grippers at their initial
        poses."""
        m, d = self.model, self.data
        ref = self.params.reference()
        try:
            start = imperfection(layout(self.params, self.task.initial))
        except ValueError as exc:
            raise PlantFailure(f"cannot lay the rod along the initial shape: {exc}") from None
        for i, body in enumerate(self.handles.vertex_bodies):
            if body.startswith("grip"):
                continue
            adr = m.joint(f"{body}_x").qposadr[0]
            d.qpos[adr : adr + 2] = start[i] - ref[i]
        self._set_grippers(self._drive, np.zeros((2, 3)))
        mujoco.mj_forward(m, d)

    # -- scene ---------------------------------------------------------------------------------

    def _build_spec(self) -> mujoco.MjSpec:
        p = self.params
        spec = mujoco.MjSpec()
        spec.modelname = "mjcable_mujoco_flex"
        opt = spec.option
        opt.timestep = self.timestep
        opt.integrator = mujoco.mjtIntegrator.mjINT_DISCRETE
        opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
        opt.gravity = [0.0, 0.0, 0.0]
        disable_autoreset(opt)
        for e, pos in ((1, [0.0, 0.0, 0.0]), (2, [p.length, 0.0, 0.0])):
            add_gripper(spec, e, pos)
        return spec

    # -- protocol ------------------------------------------------------------------------------

    def vertices(self) -> np.ndarray:
        """(n + 1, 2) positions of the rod's vertices v_0 .. v_n in the task plane."""
        return rod_vertices(self.model, self.data, self.handles)[:, :2]

    def measure(self) -> np.ndarray:
        """The task's N points, resampled by arc length along the rod's vertices."""
        return resample_by_arclength(self.vertices(), self.task.cable.points)

    def _update_positions(self) -> None:
        super()._update_positions()
        mujoco.mj_flex(self.model, self.data)

    def diagnostics(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "model": "mujoco-flex",
            "mujoco_version": mujoco.__version__,
            "segments": self.params.elements,
            "timestep": self.timestep,
            "integrator": "discrete",
            "steps": self._steps,
            "time": self.time,
            "max_plane_deviation_m": self._max_plane,
            "max_strain": self._max_strain,
            "strain_limit": self.max_strain_limit,
            "failure": self._failure,
        }
        out.update(self.params.describe())
        return out

    # -- health --------------------------------------------------------------------------------

    def _check(self) -> None:
        self._check_state()
        d = self.data
        when = self._when()
        v = rod_vertices(self.model, d, self.handles)
        self._max_plane = max(self._max_plane, float(np.max(np.abs(v[:, 2]))))
        lengths = d.flexedge_length[self._edge_adr : self._edge_adr + self._edge_num]
        strain = np.abs(lengths[self._edges] / self._length0[self._edges] - 1.0)
        j = int(np.argmax(strain))
        self._max_strain = max(self._max_strain, float(strain[j]))
        if not strain[j] <= self.max_strain_limit:
            self._fail(
                f"overstretched: strain {strain[j]:.3g} (limit {self.max_strain_limit:g}) at "
                f"edge {j} of {self.params.elements} {when}"
            )
