"""The paper's mass-spring cable (Section 4) as a plant: :class:`MassSpringPlant`.

The physics is :class:`mjcable.cables.mass_spring.MassSpringCable`; this module adds the plant
protocol: building the cable from a task (with the task's plant mismatch), interpolating the
commanded poses per time step, and health checks that turn a bad simulation into a
:class:`~mjcable.errors.PlantFailure` with a precise reason.

Choices made here
-----------------
- ``move(target, duration)`` runs ``max(1, round(duration / h))`` steps, so the simulated time
  advances by a whole number of steps (``time`` counts them exactly). The poses are interpolated
  linearly per step from the current commanded poses to ``target``; the angles along the short
  way round (their difference is wrapped to (-pi, pi]), so a target angle that differs from the
  current one by about 2 pi does not whirl the gripper round. After the move the commanded poses
  are exactly ``target``.
- Plant mismatch (the task's ``[plant]``): per-joint stiffness factors
  ``task.mismatch.joint_factors(N - 2)`` multiply k_b; ``natural_curvature`` is the rest angle of
  every joint. The clamp springs of ``clamp="corrected"`` take the adjacent joint's factor and
  half the rest angle (see :mod:`mjcable.cables.mass_spring`).
- The cable starts at rest at ``task.initial``, held at ``task.grasp_poses()`` (the end chords'
  poses for the N-point model); it is not relaxed first, so a mismatched plant starts moving on
  the first step.
- Steps whose linearisation fails visibly are split by the model (``split_steps`` and
  ``max_split_depth`` in the diagnostics; see deviation 10 in :mod:`mjcable.cables.mass_spring`).
- Health after every step: a non-finite state raises ``PlantFailure("diverged: ...")``, a strain
  |l_i / l_s - 1| above ``max_strain`` raises ``PlantFailure("overstretched: ...")``, a failed
  linear solve (CG breakdown or no convergence, singular LU) raises
  ``PlantFailure("solver failed: ...")``. After a failure the plant refuses further moves with
  the same reason.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mjcable.cables.mass_spring import BENDING_LAWS, CLAMPS, SOLVERS, MassSpringCable, SolveFailure
from mjcable.core.task import Task
from mjcable.errors import ConfigError, PlantFailure
from mjcable.plants import Option, checked_target
from mjcable.plants.base import Plant

_TWO_PI = 2.0 * math.pi


class MassSpringPlant(Plant):
    """A mass-spring cable held by two end-effectors (see the module docstring)."""

    #: The keywords of the constructor, checked before it runs (:func:`check_plant_options`).
    OPTIONS = {
        "h": Option(float, 0.0, 0.1, low_open=True),
        "solver": Option(str, choices=tuple(SOLVERS)),
        "bending_law": Option(str, choices=tuple(BENDING_LAWS)),
        "clamp": Option(str, choices=tuple(CLAMPS)),
        "max_strain": Option(float, 0.0, low_open=True),
    }

    @classmethod
    def time_step(cls, options: dict[str, Any]) -> float:
        """Every move lasts a whole number of integrator steps `h`."""
        return float(options.get("h", 0.01))

    def __init__(
        self,
        task: Task,
        *,
        h: float = 0.01,
        solver: str = "banded",
        bending_law: str = "continuum",
        clamp: str = "paper",
        max_strain: float = 0.05,
    ):
        if solver not in SOLVERS:
            raise ConfigError(f"solver: expected one of {', '.join(SOLVERS)}, got {solver!r}")
        if bending_law not in BENDING_LAWS:
            raise ConfigError(
                f"bending_law: expected one of {', '.join(BENDING_LAWS)}, got {bending_law!r}"
            )
        if clamp not in CLAMPS:
            raise ConfigError(f"clamp: expected one of {', '.join(CLAMPS)}, got {clamp!r}")
        if isinstance(h, bool) or not isinstance(h, (int, float)) or not (0 < h < math.inf):
            raise ConfigError(f"h: expected a time step > 0 s, got {h!r}")
        if (
            isinstance(max_strain, bool)
            or not isinstance(max_strain, (int, float))
            or not (0 < max_strain < math.inf)
        ):
            raise ConfigError(f"max_strain: expected a number > 0, got {max_strain!r}")
        self.task = task
        self.bending_law = bending_law
        self.h = float(h)
        self.max_strain_limit = float(max_strain)
        cable = task.cable
        n = cable.points
        self.model = MassSpringCable.from_cable(
            cable,
            bending_law=bending_law,
            clamp=clamp,
            solver=solver,
            h=self.h,
            joint_factors=task.mismatch.joint_factors(n - 2),
            rest_angle=task.mismatch.natural_curvature,
        )
        self._poses = task.grasp_poses()
        self.model.set_state(task.initial, None, self._poses)
        self.time = 0.0
        self._steps = 0
        self._max_strain = self.model.max_abs_strain()
        self._failure: str | None = None

    # ---------------------------------------------------------------------------------------
    def measure(self) -> np.ndarray:
        return self.model.points

    def statics(self):
        """The cable's quasi-static shape model, scatter and rest angles included (the limit of
        stiff stretch springs); None for clamp "corrected", which that model does not have."""
        from mjcable.cables.statics import plant_statics

        return plant_statics(self.task) if self.model.clamp == "paper" else None

    def poses(self) -> np.ndarray:
        return self._poses.copy()

    def move(self, target: np.ndarray, duration: float) -> None:
        if self._failure is not None:
            raise PlantFailure(self._failure)
        target = checked_target(target, duration)
        steps = max(1, round(duration / self.h))
        p0 = self._poses
        # the angle changes as floats (the same subtraction); the whole difference only where
        # it is used (more than one step, or a wrapped angle)
        d1 = float(target[0, 2]) - float(p0[0, 2])
        d2 = float(target[1, 2]) - float(p0[1, 2])
        wrapped = abs(d1) > math.pi or abs(d2) > math.pi
        if steps > 1 or wrapped:
            delta = target - p0
        if wrapped:  # the short way round
            delta[0, 2] = d1 - _TWO_PI * round(d1 / _TWO_PI)
            delta[1, 2] = d2 - _TWO_PI * round(d2 / _TWO_PI)
        model = self.model
        step = model.step
        limit = self.max_strain_limit
        for k in range(1, steps + 1):
            pose = target if k == steps and not wrapped else p0 + delta * (k / steps)
            try:
                step(pose)
            except SolveFailure as exc:
                self._fail(f"solver failed: {exc} at t = {self.time + self.h:.3f} s")
            self._steps += 1
            self.time = self._steps * self.h
            strain = model.max_abs_strain()
            if not strain <= limit:  # also NaN
                self._check_health(strain)
            elif strain > self._max_strain:
                self._max_strain = strain
        # the commanded angles are the target's own values (with a wrapped move they differ
        # from the driven directions by a multiple of 2 pi)
        self._poses = target

    def _check_health(self, strain: float) -> None:
        model = self.model
        c, v = model.points, model.velocities
        if not (np.isfinite(c).all() and np.isfinite(v).all()):
            bad = np.flatnonzero(~(np.isfinite(c).all(axis=1) & np.isfinite(v).all(axis=1)))
            self._fail(
                f"diverged: non-finite cable state at t = {self.time:.3f} s (step {self._steps}, "
                f"first bad point {int(bad[0])})"
            )
        s = model.strain()
        i = int(np.argmax(np.abs(s)))
        self._max_strain = max(self._max_strain, abs(float(s[i])))
        kind = "overstretched" if s[i] > 0 else "overcompressed"
        self._fail(
            f"{kind}: strain {s[i]:+.3g} at segment {i} (points {i}-{i + 1}; limit "
            f"{self.max_strain_limit:g}) at t = {self.time:.3f} s (step {self._steps})"
        )

    def _fail(self, reason: str) -> None:
        self._failure = reason
        raise PlantFailure(reason)

    def diagnostics(self) -> dict[str, Any]:
        m = self.model
        out: dict[str, Any] = {
            "model": "mass-spring",
            "solver": m.solver,
            "clamp": m.clamp,
            "bending_law": self.bending_law,
            "h": self.h,
            "steps": self._steps,
            "time": self.time,
            "max_strain": float(self._max_strain),
            "strain_limit": self.max_strain_limit,
            "failure": self._failure,
            "split_steps": int(m.substeps),
            "max_split_depth": int(m.max_depth_seen),
        }
        if m.solver == "cg":
            out["cg_iterations_mean"] = m.cg_iterations / m.cg_solves if m.cg_solves else 0.0
            out["cg_iterations_max"] = int(m.cg_max_iterations_seen)
        return out
