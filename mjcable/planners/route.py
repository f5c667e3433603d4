"""The `route` planner: plans a gripper path through the cable's stable equilibria, then follows it.

Algorithm 1's profiles interpolate the initial and desired shapes point by point; midway they are
often shapes the cable cannot take (an arch that must become a U passes through a straight,
full-length profile, the taut bifurcation). This planner searches instead, on its own shape model
(:class:`~mjcable.cables.shape_model.ElasticaModel`: shape only, no stiffness magnitudes, never the
plant), for a path of poses along which the cable's equilibrium can be followed by continuation:

1. **Goal.** The desired shape's own end poses
   (:func:`~mjcable.core.geometry.poses_from_shape`), its angles on the 2 pi sheet of the
   measured shape, the setup's fixed coordinates kept; the equilibrium there nearest the desired
   shape, then a Levenberg-Marquardt refinement over the free coordinates (on a finer or
   mismatched cable the exact poses differ).
2. **Edges** are checked by continuation in substeps (`substep` l_s, `substep_rad`) with the
   checks a task generator applies to its paths: no snap (a substep that moves some point more
   than `snap` l_s is split in four, up to three times; a move that stays that large over 1/64
   of a substep is a jump off the branch), stable with margin from folds (softest mode >=
   `min_mode`), slack (end distance <= `max_chord` L, pulled no more than `max_stretch` L),
   every point inside :data:`mjcable.core.workspace.BOX`, grippers >= `min_gap` apart and turned
   no more than :data:`mjcable.core.workspace.MAX_ABS_PHI`, no self-crossing. Limits the measured
   start or the goal itself breaks are relaxed to their own values. An edge reaches its goal
   only on the goal's branch: the shape continued to the goal poses must match the goal
   equilibrium within `branch_mm` (the same poses can hold an arch and a U).
3. **Search**, cheapest first: (a) the straight pose line; (b) fixed waypoint families (one end
   or one kind of coordinate first; pull the ends apart, turn one end after the other, come
   back; for inversions, nearly taut, the ends turned toward the start's bulge, then one after
   the other toward the goal's; push the ends together first), the waypoints the path does not
   need dropped afterwards; (c) RRT-Connect in the free pose coordinates with continuation as
   steering, a start tree and a goal tree (edges without snaps or folds are reversible; trees
   meet only where their shapes agree), goal-biased, seeded (`seed`), capped by
   `max_iterations`, then shortcut-smoothed. The path found is replayed forward from the start,
   which also makes the profiles. Every edge follows the branch with a fail-fast Newton
   (:class:`_Follower`), not :meth:`ElasticaModel.solve`, whose globalised fallback finds
   where a snapping cable lands but costs 10-30 ms a call. A wall-clock cap (`max_plan_s`) is
   only a safety net: the iteration cap ends a search first, so runs stay deterministic; hitting
   it is recorded. When nothing reaches the goal, the plan falls back to Algorithm 1's
   profiles, executed by the `equilibrium` planner, with the reason recorded.
4. **Profiles** are the equilibria along the path, one wherever some point has moved `lam`
   (None: 0.5 l_s) since the last and one at every waypoint; the last is the desired shape.
   Each keeps its planned poses (:meth:`RoutePlanner.planned`).

Execution (:meth:`RoutePlanner.plan`), closed loop on the measured shape:

- The runner passes the profiles it was given, in order; the stage is found by identity (by
  the nearest profile otherwise). The poses move along the planned path, straight from one
  planned pose to the next (the path is piecewise linear in the poses, so this is the checked
  path), all coordinates scaled together so that each stays within its step bound, never past
  the current stage's planned pose; the last leg ends in an exponential approach
  (`approach_s`). Once the stage's pose is reached (on the last leg: once the model's shape
  there is within `handover_mm` of the goal, or the measured error stops improving), the
  remaining error to the profile is closed by an inner
  :class:`~mjcable.planners.equilibrium.EquilibriumPlanner` (bounded least squares on the exact
  model Jacobian), which also closes the loop on the desired shape in the last stage.
- While moving along the path, the model's equilibrium is followed at the commanded poses.
  When the measured shape is more than `replan_mm` (mean) from it and settles, on the model,
  onto another branch (twice in a row, 10 control steps apart), the cable has left the planned
  branch: the planner searches again from there and the current poses (at most `max_replans`
  times). The runner cannot take new profiles, so after a replan the planner follows its own
  new path to its end whatever stage the runner is in, then closes the loop on the desired
  shape; the runner's remaining intermediate stages end by stalling once the poses stop
  moving, and its last stage (the desired shape) is the same in both. A replanned path that
  turns back on itself while the runner is in its last stage can trip the runner's stall test
  (no progress of the poses or of the error for 1 s) and end the run early.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.linalg import lapack

from mjcable.cables.shape_model import ElasticaModel, Equilibrium, EquilibriumNotFound
from mjcable.core import workspace
from mjcable.core.geometry import poses_from_shape, segment_angles
from mjcable.core.path import generate_path
from mjcable.errors import ConfigError
from mjcable.planners import PlannerContext
from mjcable.planners.base import Planner
from mjcable.planners.equilibrium import EquilibriumPlanner

#: How far the goal refinement may pull a taut cable beyond its length, as a fraction of L
#: (the `equilibrium` planner's own limit), and its penalty weight against the shape residual.
_MAX_STRETCH_FRACTION = 1e-5
_STRETCH_WEIGHT = 1e4
#: While the measured shape is far from the model's, test where it settles on the model at most
#: this often (control steps): one more equilibrium solve, not needed every step.
_SETTLE_EVERY = 10
#: On the path's last leg, this many control steps without a better measured error hand the
#: cable to the closed loop.
_HANDOVER_STEPS = 20
#: How often a substep with a large move is split in four before the move counts as a snap.
_REFINE_DEPTH = 3


@dataclass
class _Limits:
    """What every equilibrium along a path must satisfy."""

    mode: float  # least softest mode
    chord: float  # largest end distance, m
    stretch: float  # largest pull beyond the length (ElasticaModel.stretch), m
    gap: float  # least end distance, m
    phi: float  # largest |gripper angle| (wrapped), rad
    box: tuple[float, float, float, float]  # x_min, x_max, y_min, y_max
    crossing: bool  # check for self-crossing


@dataclass
class _Stage:
    profile: np.ndarray  # (N, 2), what the runner gets
    poses: np.ndarray  # (2, 3) planned poses, in the commanded angle sheet


@dataclass
class _Plan:
    nodes: list[Equilibrium]  # the path's corners, start first, goal last
    dense: list[list[Equilibrium]] = field(default_factory=list)  # per edge, its substeps


class RoutePlanner(Planner):
    """Plans through the model's stable equilibria before moving; see the module docstring.

    Options (keyword arguments; lengths in fractions of l_s unless they say m or mm):

    - `min_mode` (0.02): least softest mode (unit-free, as ``ElasticaModel.softest_mode``)
      along the path, the margin from folds.
    - `max_chord` (0.99): largest end distance along the path, fraction of the length L.
    - `max_stretch` (5e-6): largest pull beyond the length along the path
      (``ElasticaModel.stretch``), fraction of L: a cable with kinked ends can be taut with its
      ends well within L (seen: 0.92 L, pulled 4e-5 L, which the extensible mass-spring cable
      follows 3-4 mm off the model).
    - `min_gap` (:data:`mjcable.core.workspace.MIN_GRIPPER_GAP`, 0.30): least distance between the
      grippers, m (what the arms' collision avoidance needs). Gripper angles stay within
      :data:`mjcable.core.workspace.MAX_ABS_PHI` (wrapped).
    - `substep` (0.1, of l_s) and `substep_rad` (0.05): continuation substeps along an edge.
    - `snap` (0.1, of l_s): a substep moving some point further is refined; a snap if it still
      does at 1/64 of the substep.
    - `branch_mm` (1.0): largest point distance at which two equilibria at the same poses are
      the same branch.
    - `step` (0.3): RRT steering step in scaled pose units (1 = 1 rad, or L/2 of translation).
    - `max_iterations` (300): RRT iterations; `shortcuts` (40): shortcut attempts on a path.
    - `max_plan_s` (10.0): wall-clock safety cap of one search, s.
    - `seed` (0): the search's random generator.
    - `replan_mm` (10.0): mean distance between measured and predicted shapes that triggers a
      replan; `max_replans` (3).
    - `approach_s` (1.0): the path's last leg ends in an exponential approach with this time
      constant, s; `handover_mm` (1.0): the inner `equilibrium` planner takes over once the
      model's shape at the commanded poses is this close (mean) to the goal, or once the
      measured error has not improved for 20 control steps.
    - `final_options` (None): keyword options of the inner `equilibrium` planner.
    """

    def __init__(
        self,
        context: PlannerContext,
        *,
        min_mode: float = 0.02,
        max_chord: float = 0.99,
        max_stretch: float = 5e-6,
        min_gap: float = workspace.MIN_GRIPPER_GAP,
        substep: float = 0.1,
        substep_rad: float = 0.05,
        snap: float = 0.1,
        branch_mm: float = 1.0,
        step: float = 0.3,
        max_iterations: int = 300,
        shortcuts: int = 40,
        max_plan_s: float = 10.0,
        seed: int = 0,
        replan_mm: float = 10.0,
        max_replans: int = 3,
        approach_s: float = 1.0,
        handover_mm: float = 1.0,
        final_options: Mapping[str, Any] | None = None,
    ):
        _check("min_mode", min_mode, lower=0.0, strict=False)
        _check("max_chord", max_chord, lower=0.0, upper=1.0)
        _check("max_stretch", max_stretch, lower=0.0, strict=False)
        _check("min_gap", min_gap, lower=0.0, strict=False)
        for name, value in (
            ("substep", substep),
            ("substep_rad", substep_rad),
            ("snap", snap),
            ("branch_mm", branch_mm),
            ("step", step),
            ("max_plan_s", max_plan_s),
            ("replan_mm", replan_mm),
            ("approach_s", approach_s),
            ("handover_mm", handover_mm),
        ):
            _check(name, value, lower=0.0)
        for name, value in (
            ("max_iterations", max_iterations),
            ("shortcuts", shortcuts),
            ("seed", seed),
            ("max_replans", max_replans),
        ):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
                raise ConfigError(
                    f"planner option {name}: expected a whole number >= 0, got {value!r}"
                )
        if final_options is not None and not isinstance(final_options, Mapping):
            raise ConfigError(
                f"planner option final_options: expected a table of options, got {final_options!r}"
            )
        self.context = context
        self.model = ElasticaModel(context.n, context.l_s)
        self.length = context.l_s * (context.n - 1)
        self.min_mode, self.max_chord, self.min_gap = min_mode, max_chord, min_gap
        self.max_stretch = max_stretch
        self.substep_m, self.substep_rad = substep * context.l_s, substep_rad
        self.snap = snap * context.l_s
        self.branch = branch_mm * 1e-3
        self.step = step
        self.max_iterations, self.shortcuts = int(max_iterations), int(shortcuts)
        self.max_plan_s, self.seed = max_plan_s, int(seed)
        self.replan, self.max_replans = replan_mm * 1e-3, int(max_replans)
        self.handover = handover_mm * 1e-3
        self.approach = approach_s
        self.inner = EquilibriumPlanner(context, **dict(final_options or {}))
        self._follow = _Follower(self.model)
        self.free = np.asarray(context.dof, bool).ravel()
        # Scaled pose units for distances and steering: 1 rad weighs like L/2 of translation.
        self.scale = np.tile([2.0 / self.length, 2.0 / self.length, 1.0], 2)
        i, j = np.triu_indices(context.n - 1, k=2)
        self._pairs = (i, j)
        self._reset_state()

    # ------------------------------------------------------------------------------------------
    # Run state
    def _reset_state(self) -> None:
        self._measured: np.ndarray | None = None
        self._poses: np.ndarray | None = None
        self._offset = np.zeros(2)  # commanded phi - model phi, per end (multiples of 2 pi)
        self._stages: list[_Stage] = []
        self._internal: list[_Stage] = []  # the plan being followed (differs after a replan)
        self._cursor = 0  # next planned pose of `_internal` to reach
        self._closed_stage: int | None = None  # stage whose closed loop the inner planner runs
        self._delegate = False  # fallback: the inner planner follows the runner's profiles
        self._replanned = False
        self._track: Equilibrium | None = None  # the model along the commanded poses
        self._settled: Equilibrium | None = None  # where the measured shape settles, if elsewhere
        self._since_settle = _SETTLE_EVERY
        self._best_final, self._no_better = math.inf, 0  # the measured error on the last leg
        self._on_branch = True  # the measured shape is near the model's, or on its branch
        self._goal_eq: Equilibrium | None = None
        self._desired: np.ndarray | None = None
        self._lam = 0.5 * self.context.l_s
        self._diag: dict[str, Any] = {
            "route_plan_time_s": 0.0,
            "route_method": None,
            "route_waypoints": 0,
            "route_stages": 0,
            "route_replans": 0,
            "route_replan_methods": [],
            "route_edges_checked": 0,
            "route_failures": [],
        }

    def reset(self, measured: np.ndarray, poses: np.ndarray) -> None:
        self._reset_state()
        self._measured = np.asarray(measured, float).copy()
        self._poses = np.asarray(poses, float).copy()
        self.inner.reset(self._measured, self._poses)

    def planned(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """The plan handed to the runner: (profile (N, 2), planned poses (2, 3)) per stage, the
        poses in the commanded angle sheet; empty before :meth:`profiles` or after a fallback."""
        return [(s.profile, s.poses.copy()) for s in self._stages]

    def diagnostics(self) -> dict[str, Any]:
        return {**self._diag, **self.inner.diagnostics()}

    # ------------------------------------------------------------------------------------------
    # Model frame: the model's angles are on the measured shape's 2 pi sheet.
    def _model_start(self, measured: np.ndarray, poses: np.ndarray) -> Equilibrium:
        """The model's equilibrium that the measured cable settles to at `poses` (commanded)."""
        theta = segment_angles(measured)
        model_poses = self._to_model(poses)
        # Put the measured angles on the model's sheet (their own unwrapping starts at atan2).
        theta = theta + 2.0 * np.pi * np.round((model_poses[0, 2] - theta[0]) / (2.0 * np.pi))
        return self.model.solve(model_poses, theta)

    def _to_model(self, poses: np.ndarray) -> np.ndarray:
        out = np.array(poses, float)
        out[:, 2] -= self._offset
        return out

    def _to_command(self, poses: np.ndarray) -> np.ndarray:
        out = np.array(poses, float)
        out[:, 2] += self._offset
        fixed = ~np.asarray(self.context.dof, bool)
        out[fixed] = self._poses[fixed]  # exactly, whatever the round-off of the offset
        return out

    # ------------------------------------------------------------------------------------------
    def profiles(
        self, initial: np.ndarray, desired: np.ndarray, l_s: float, lam: float | None
    ) -> list[np.ndarray]:
        """Search a path from the measured shape (:meth:`reset`) to the desired one and return
        the equilibria along it (the last is `desired`); see the module docstring."""
        if self._measured is None:
            raise RuntimeError("RoutePlanner.profiles() needs reset() first")
        lam = 0.5 * l_s if lam is None else float(lam)
        self._lam = lam
        desired = np.asarray(desired, float)
        self._desired = desired
        t0 = time.perf_counter()
        theta_m = segment_angles(self._measured)
        for end, k in ((0, 0), (1, -1)):
            self._offset[end] = self._poses[end, 2] - (
                theta_m[k] + _wrap(self._poses[end, 2] - theta_m[k])
            )
        try:
            start = self._model_start(self._measured, self._poses)
            goal = self._goal(start, desired)
        except EquilibriumNotFound as exc:
            return self._fall_back(initial, desired, l_s, lam, f"no model equilibrium: {exc}", t0)
        self._goal_eq = goal
        plan, method = self._search(start, goal)
        if plan is None:
            return self._fall_back(initial, desired, l_s, lam, method, t0)
        self._stages = self._stages_from(plan, desired, lam)
        self._internal = list(self._stages)
        self._diag.update(
            route_method=method,
            route_waypoints=len(plan.nodes) - 2,
            route_stages=len(self._stages),
            route_plan_time_s=time.perf_counter() - t0,
        )
        return [s.profile for s in self._stages]

    def _fall_back(self, initial, desired, l_s, lam, reason: str, t0: float) -> list[np.ndarray]:
        self._delegate = True
        self._diag["route_failures"].append(reason)
        self._diag.update(route_method="fallback", route_plan_time_s=time.perf_counter() - t0)
        profiles = generate_path(initial, desired, l_s, lam)
        self._diag["route_stages"] = len(profiles)
        return profiles

    # ------------------------------------------------------------------------------------------
    # Goal
    def _goal(self, start: Equilibrium, desired: np.ndarray) -> Equilibrium:
        """The equilibrium at the desired shape's own poses nearest it, refined over the free
        coordinates (Levenberg-Marquardt, every trial reached by continuation)."""
        theta_d = segment_angles(desired)
        theta_d = theta_d + 2.0 * np.pi * np.round(
            float(np.mean(start.theta - theta_d)) / (2.0 * np.pi)
        )
        goal = poses_from_shape(desired)
        goal[0, 2], goal[1, 2] = theta_d[0], theta_d[-1]
        goal[~self.context.dof] = start.poses[~self.context.dof]
        eq = self.model.solve(goal, theta_d)
        return self._refine(eq, desired)

    def _refine(self, eq: Equilibrium, desired: np.ndarray, iterations: int = 60) -> Equilibrium:
        free = self.free
        limit = _MAX_STRETCH_FRACTION * self.length

        def residual(e: Equilibrium) -> np.ndarray:
            over = max(0.0, self.model.stretch(e) - limit)
            return np.append((e.points - desired).ravel(), _STRETCH_WEIGHT * over)

        r = residual(eq)
        err = float(r @ r)
        damping = 1e-3
        for _ in range(iterations):
            if err < 1e-16:
                break
            jac, dstretch = self.model.jacobian(eq, with_stretch=True)
            active = self.model.stretch(eq) > limit
            jac = np.vstack([jac, _STRETCH_WEIGHT * dstretch if active else np.zeros(6)])[:, free]
            h = jac.T @ jac
            step = np.linalg.solve(h + damping * np.diag(np.diag(h) + 1e-12), -jac.T @ r)
            biggest = float(np.abs(step).max())
            if biggest > 0.05:
                step *= 0.05 / biggest
            poses = eq.poses.ravel().copy()
            poses[free] += step
            try:
                trial = self.model.continue_to(eq, poses.reshape(2, 3))
            except EquilibriumNotFound:
                damping *= 10.0
                continue
            t_r = residual(trial)
            t_err = float(t_r @ t_r)
            if t_err < err:
                done = err - t_err < 1e-14
                eq, r, err, damping = trial, t_r, t_err, max(damping / 3.0, 1e-9)
                if done:
                    break
            else:
                damping *= 10.0
                if damping > 1e8:
                    break
        return eq

    # ------------------------------------------------------------------------------------------
    # Checks
    def _limits(self, start: Equilibrium, goal: Equilibrium) -> _Limits:
        """The generator's limits, relaxed where the start or the goal itself breaks them."""
        ends = [start, goal]
        chords = [_chord(e) for e in ends]
        stretches = [self.model.stretch(e) for e in ends]
        modes = [self.model.softest_mode(e) for e in ends]
        pts = np.vstack([e.points for e in ends])
        x0, x1, y0, y1 = workspace.BOX
        box = (
            min(x0, float(pts[:, 0].min())),
            max(x1, float(pts[:, 0].max())),
            min(y0, float(pts[:, 1].min())),
            max(y1, float(pts[:, 1].max())),
        )
        return _Limits(
            mode=min(self.min_mode, 0.5 * min(modes)),
            chord=max(self.max_chord * self.length, max(chords) + 1e-9),
            stretch=max(self.max_stretch * self.length, max(stretches) + 1e-12),
            gap=min(self.min_gap, min(chords) - 1e-9),
            phi=max(workspace.MAX_ABS_PHI, max(_largest_phi(e.poses) for e in ends) + 1e-9),
            box=box,
            crossing=not any(self._crosses(e.points) for e in ends),
        )

    def _crosses(self, points: np.ndarray, theta: np.ndarray | None = None) -> bool:
        """True when two non-adjacent segments of the polyline intersect. A polyline that turns
        by less than pi in all cannot (given `theta`, its segment angles, that is checked
        first: it spares the pairwise test almost always)."""
        if theta is not None and float(np.abs(np.diff(theta)).sum()) < np.pi:
            return False
        i, j = self._pairs
        a, b = points[i], points[i + 1]
        c, d = points[j], points[j + 1]

        def orient(p, q, r):
            return (q[:, 0] - p[:, 0]) * (r[:, 1] - p[:, 1]) - (q[:, 1] - p[:, 1]) * (
                r[:, 0] - p[:, 0]
            )

        o1, o2 = orient(a, b, c), orient(a, b, d)
        o3, o4 = orient(c, d, a), orient(c, d, b)
        return bool(np.any((o1 * o2 < 0) & (o3 * o4 < 0)))

    def _violation(self, eq: Equilibrium, lim: _Limits) -> str | None:
        """Why `eq` may not lie on a path (None: it may)."""
        if not self._follow.margin(eq, lim.mode):
            return "fold"
        chord = _chord(eq)
        if chord > lim.chord or self.model.stretch(eq) > lim.stretch:
            return "taut"
        if chord < lim.gap:
            return "gap"
        if _largest_phi(eq.poses) > lim.phi:
            return "gripper angle"
        x, y = eq.points[:, 0], eq.points[:, 1]
        x0, x1, y0, y1 = lim.box
        if x.min() < x0 or x.max() > x1 or y.min() < y0 or y.max() > y1:
            return "workspace"
        if lim.crossing and self._crosses(eq.points, eq.theta):
            return "self-crossing"
        return None

    def _edge(
        self, eq: Equilibrium, target: np.ndarray, lim: _Limits
    ) -> tuple[list[Equilibrium], str | None]:
        """Continue from `eq` toward the model poses `target` in substeps, checking each. Returns
        the equilibria reached (the last at `target` when the reason is None) and why it
        stopped."""
        self._diag["route_edges_checked"] += 1
        start = eq.poses
        change = np.asarray(target, float) - start
        count = int(
            math.ceil(
                max(
                    float(np.abs(change[:, :2]).max()) / self.substep_m,
                    float(np.abs(change[:, 2]).max()) / self.substep_rad,
                    1.0,
                )
            )
        )
        out: list[Equilibrium] = []
        for k in range(1, count + 1):
            poses = start + change * (k / count) if k < count else np.asarray(target, float)
            new = self._advance(eq, poses, _REFINE_DEPTH)
            if new is None:
                return out, "snap"
            why = self._violation(new, lim)
            if why is not None:
                return out, why
            out.append(new)
            eq = new
        return out, None

    def _advance(self, eq: Equilibrium, poses: np.ndarray, depth: int) -> Equilibrium | None:
        """The equilibrium at `poses` on the branch of `eq`, or None where the cable would snap:
        a move of more than `snap` (or no Newton convergence) is split in four, `depth` more
        times at most; a jump that does not shrink with the step is a snap, and so is a branch
        that ends (Newton finds no equilibrium near it)."""
        new = self._follow(eq, poses)
        if new is not None and not self._follow.margin(new, 0.0):
            # Newton stayed on an unstable branch (a straight cable pushed together): where the
            # cable really goes, the model's descent says; a jump is caught as below.
            try:
                new = self.model.solve(poses, eq.theta, eq.mu)
            except EquilibriumNotFound:
                new = None
        if new is not None and float(np.abs(new.points - eq.points).max()) <= self.snap:
            return new
        if depth == 0:
            return None
        start = eq.poses
        for j in range(1, 5):
            eq = self._advance(eq, start + (poses - start) * (j / 4) if j < 4 else poses, depth - 1)
            if eq is None:
                return None
        return eq

    def _same_branch(self, a: Equilibrium, b: Equilibrium) -> bool:
        return float(np.abs(a.points - b.points).max()) <= self.branch

    def _path_to(
        self, start: Equilibrium, waypoints: list[np.ndarray], goal: Equilibrium, lim: _Limits
    ) -> _Plan | None:
        """Follow start -> waypoints -> goal poses; a plan if every edge passes and the cable
        arrives on the goal's branch."""
        nodes, dense = [start], []
        eq = start
        for target in [*waypoints, goal.poses]:
            if np.array_equal(target, eq.poses):
                continue
            reached, why = self._edge(eq, target, lim)
            if why is not None:
                return None
            eq = reached[-1]
            nodes.append(eq)
            dense.append(reached)
        if not self._same_branch(eq, goal):
            return None
        nodes[-1] = goal if len(nodes) > 1 else nodes[-1]
        return _Plan(nodes, dense)

    # ------------------------------------------------------------------------------------------
    # Search
    def _search(self, start: Equilibrium, goal: Equilibrium) -> tuple[_Plan | None, str]:
        """A checked path from `start` to `goal`, and the method that found it (or why none)."""
        t0 = time.perf_counter()
        lim = self._limits(start, goal)
        if self._same_branch(start, goal) and np.allclose(start.poses, goal.poses, atol=1e-12):
            return _Plan([start, goal], [[goal]]), "none needed"
        plan = self._path_to(start, [], goal, lim)
        if plan is not None:
            return plan, "direct"
        for name, waypoints in self._waypoint_families(start, goal):
            plan = self._path_to(start, waypoints, goal, lim)
            if plan is not None:
                return self._shortcut_waypoints(plan, goal, lim), f"waypoints:{name}"
            if time.perf_counter() - t0 > self.max_plan_s:
                return None, "search: wall-clock cap reached in the waypoint families"
        poses, why = self._rrt(start, goal, lim, t0)
        if poses is None:
            return None, why
        plan = self._path_to(start, poses[1:-1], goal, lim)
        if plan is None:
            return None, "rrt: the path found did not replay forward"
        return self._smooth(plan, goal, lim), "rrt"

    def _waypoint_families(self, start: Equilibrium, goal: Equilibrium):
        """Named waypoint sequences from the start's model poses to the goal's (only free
        coordinates differ between them)."""
        dof = np.asarray(self.context.dof, bool)
        g0, g1, g0_eq = start.poses, goal.poses, start

        def take(base: np.ndarray, mask: np.ndarray) -> np.ndarray:
            out = base.copy()
            out[mask & dof] = g1[mask & dof]
            return out

        pos = np.array([[True, True, False]] * 2)
        ang = ~pos
        end1 = np.array([[True] * 3, [False] * 3])
        phi1 = ang & end1
        phi2 = ang & ~end1
        yield "angles first", [take(g0, ang)]
        yield "positions first", [take(g0, pos)]
        yield "end 1 first", [take(g0, end1)]
        yield "end 2 first", [take(g0, ~end1)]
        yield "phi1, phi2, positions", [take(g0, phi1), take(g0, ang)]
        yield "phi2, phi1, positions", [take(g0, phi2), take(g0, ang)]
        for fraction in (0.9, 0.93, 0.95, 0.97):
            apart = self._with_chord(g0, fraction * self.length)
            if apart is None:
                continue
            tag = f"apart to {fraction:g} L"
            yield f"{tag}, phi1, phi2, back", [apart, take(apart, phi1), take(apart, ang)]
            yield f"{tag}, phi2, phi1, back", [apart, take(apart, phi2), take(apart, ang)]
            yield f"{tag}, angles, back", [apart, take(apart, ang)]
        # Inversions: nearly taut, the ends turned toward the side the start bulges to, then
        # one after the other past the goal's angles toward the goal's side (both at once meets
        # the straight bifurcation), then to the goal.
        start_side, goal_side = _bulge_side(g0_eq), _bulge_side(goal)
        for fraction in (0.93, 0.95):
            apart = self._with_chord(g0, fraction * self.length)
            if apart is None or not dof[:, 2].all():
                continue
            d = apart[1, :2] - apart[0, :2]
            chord = float(np.arctan2(d[1], d[0]))
            chord += 2.0 * np.pi * round((float(g0[:, 2].mean()) - chord) / (2.0 * np.pi))
            for turn in (0.6, 0.9):
                pre = apart.copy()
                pre[:, 2] = chord + start_side * turn * np.array([1.0, -1.0])
                over = apart.copy()
                over[:, 2] = chord + goal_side * turn * np.array([1.0, -1.0])
                first1, first2 = pre.copy(), pre.copy()
                first1[0, 2], first2[1, 2] = over[0, 2], over[1, 2]
                tag = f"apart to {fraction:g} L, ends turned {turn:g} rad"
                yield f"{tag}, phi1 first, back", [apart, pre, first1, over]
                yield f"{tag}, phi2 first, back", [apart, pre, first2, over]
        chord0 = float(np.linalg.norm(g0[1, :2] - g0[0, :2]))
        for fraction in (0.85, 0.7):
            together = self._with_chord(g0, fraction * chord0)
            if together is None:
                continue
            tag = f"together to {fraction:g} chord"
            yield f"{tag}, angles, positions", [together, take(together, ang)]
            yield (
                f"{tag}, phi1, phi2, positions",
                [
                    together,
                    take(together, phi1),
                    take(together, ang),
                ],
            )

    def _with_chord(self, g: np.ndarray, chord: float) -> np.ndarray | None:
        """`g` with the end distance set to `chord` along the current chord, moving the free end
        positions symmetrically (or only the free one)."""
        dof = np.asarray(self.context.dof, bool)
        d = g[1, :2] - g[0, :2]
        now = float(np.linalg.norm(d))
        if now < 1e-9 or chord < self.min_gap:
            return None
        u = d / now
        move1, move2 = bool(dof[0, :2].all()), bool(dof[1, :2].all())
        if not (move1 or move2):
            return None
        out = g.copy()
        extra = chord - now
        share = 0.5 if (move1 and move2) else 1.0
        if move1:
            out[0, :2] -= share * extra * u
        if move2:
            out[1, :2] += share * extra * u
        return out

    def _shortcut_waypoints(self, plan: _Plan, goal: Equilibrium, lim: _Limits) -> _Plan:
        """Drop each waypoint that the path does not need (greedy, from the start)."""
        k = 1
        while k < len(plan.nodes) - 1:
            poses = [n.poses for n in plan.nodes[1:-1]]
            trial = self._path_to(plan.nodes[0], poses[: k - 1] + poses[k:], goal, lim)
            if trial is not None:
                plan = trial
            else:
                k += 1
        return plan

    def _smooth(self, plan: _Plan, goal: Equilibrium, lim: _Limits) -> _Plan:
        """Random shortcuts: replace the path between two corners by a straight edge where that
        edge passes and arrives on the same branch (seeded)."""
        rng = np.random.default_rng(self.seed + 1)
        for _ in range(self.shortcuts):
            count = len(plan.nodes)
            if count <= 2:
                break
            i, j = sorted(rng.choice(count, size=2, replace=False))
            if j - i < 2:
                continue
            reached, why = self._edge(plan.nodes[i], plan.nodes[j].poses, lim)
            if why is not None or not self._same_branch(reached[-1], plan.nodes[j]):
                continue
            poses = [n.poses for n in plan.nodes[1 : i + 1]] + [n.poses for n in plan.nodes[j:-1]]
            trial = self._path_to(plan.nodes[0], poses, goal, lim)
            if trial is not None:
                plan = trial
        return self._shortcut_waypoints(plan, goal, lim)

    def _rrt(
        self, start: Equilibrium, goal: Equilibrium, lim: _Limits, t0: float
    ) -> tuple[list[np.ndarray] | None, str]:
        """RRT-Connect in the free pose coordinates; continuation steers. Returns the model
        poses of the path's corners (start first, goal last) or None and why."""
        rng = np.random.default_rng(self.seed)
        free, scale = self.free, self.scale[self.free]
        q0, q1 = start.poses.ravel()[free], goal.poses.ravel()[free]
        lo, hi = np.minimum(q0, q1), np.maximum(q0, q1)
        angle = np.tile([False, False, True], 2)[free]
        margin = np.where(angle, 1.0, 0.3 * self.length)
        lo, hi = lo - margin, hi + margin
        x0, x1, y0, y1 = lim.box
        box_lo = np.tile([x0, y0, -np.inf], 2)[free]
        box_hi = np.tile([x1, y1, np.inf], 2)[free]
        lo, hi = np.maximum(lo, box_lo), np.minimum(hi, box_hi)
        template = start.poses.ravel().copy()

        def full(q: np.ndarray) -> np.ndarray:
            out = template.copy()
            out[free] = q
            return out.reshape(2, 3)

        trees = [_Tree(q0, start), _Tree(q1, goal)]
        for it in range(self.max_iterations):
            if time.perf_counter() - t0 > self.max_plan_s:
                return None, f"rrt: wall-clock cap of {self.max_plan_s:g} s after {it} iterations"
            a, b = trees[it % 2], trees[(it + 1) % 2]
            target = b.q[0] if rng.random() < 0.1 else lo + (hi - lo) * rng.random(lo.size)
            new = self._extend(a, target, full, scale, lim, connect=False)
            if new is None:
                continue
            reached = self._extend(b, a.q[new], full, scale, lim, connect=True)
            if reached is None or not np.array_equal(b.q[reached], a.q[new]):
                continue
            if not self._same_branch(a.eq[new], b.eq[reached]):
                continue
            path_a = a.path(new)
            path_b = b.path(reached)
            forward = path_a + path_b[::-1][1:] if a is trees[0] else path_b + path_a[::-1][1:]
            return [full(q) for q in forward], "rrt"
        return None, f"rrt: no path within {self.max_iterations} iterations"

    def _extend(self, tree, target, full, scale, lim, *, connect: bool) -> int | None:
        """Grow `tree` from its node nearest `target` by steps of `self.step` (scaled); one step,
        or (connect) until it arrives or is blocked. Returns the index of the last node added."""
        near = tree.nearest(target, scale)
        added = None
        while True:
            q = tree.q[near]
            delta = (target - q) * scale
            dist = float(np.linalg.norm(delta))
            if dist < 1e-12:
                return added if added is not None else near
            q_new = target if dist <= self.step else q + delta * (self.step / dist) / scale
            reached, why = self._edge(tree.eq[near], full(q_new), lim)
            if why is not None:
                return added
            near = tree.add(q_new, reached[-1], near)
            added = near
            if not connect:
                return added

    # ------------------------------------------------------------------------------------------
    # Profiles
    def _stages_from(self, plan: _Plan, desired: np.ndarray, lam: float) -> list[_Stage]:
        """One stage wherever some point has moved `lam` since the last one, and at every
        corner; the last stage is the desired shape at the goal poses."""
        stages: list[_Stage] = []
        last = plan.nodes[0].points
        for dense in plan.dense:
            for k, eq in enumerate(dense):
                corner = k == len(dense) - 1
                if corner or float(np.abs(eq.points - last).max()) >= lam:
                    stages.append(_Stage(eq.points.copy(), self._to_command(eq.poses)))
                    last = eq.points
        goal_poses = self._to_command(plan.nodes[-1].poses)
        if stages:
            stages.pop()  # the goal: the desired shape itself takes its place
        stages.append(_Stage(desired, goal_poses))
        return stages

    # ------------------------------------------------------------------------------------------
    # Execution
    def perceive(self, seen: np.ndarray) -> np.ndarray:
        """Occluded points (NaN rows) from the model's shape at the poses just reached: the
        equilibrium followed along the path, or the inner planner's while it closes the loop
        (a straight interpolation would cut the corners of a bent cable and, followed
        closed-loop, pull the real cable there); by interpolation before any model state."""
        missing = np.isnan(seen).any(axis=1)
        model = self._track if self._track is not None else self.inner.eq
        if not missing.any() or model is None:
            return super().perceive(seen)
        filled = np.array(seen, float)
        filled[missing] = model.points[missing]
        return filled

    def plan(self, measured: np.ndarray, poses: np.ndarray, profile: np.ndarray) -> np.ndarray:
        poses = np.asarray(poses, float)
        if self._delegate or not self._stages:
            return self.inner.plan(measured, poses, profile)
        stage = self._stage_of(profile)
        last = len(self._internal) - 1
        cap = last if (self._replanned or stage == len(self._stages) - 1) else stage
        while self._cursor <= cap and np.array_equal(poses, self._internal[self._cursor].poses):
            self._cursor += 1
        if self._cursor <= cap:
            if self._left_branch(measured, poses) and self._replan_from(measured, poses):
                return self.plan(measured, poses, profile)
            final_leg = self._cursor == cap == last
            if not (final_leg and self._hand_over(measured)):
                return self._toward(poses, self._internal[self._cursor].poses, final_leg)
            self._cursor = last + 1  # the inner planner takes over
        # The planned pose of this stage is reached: close the loop on its profile.
        closing = last if self._cursor > last else cap
        target_profile = self._internal[closing].profile
        if self._replanned or closing == last:
            target_profile = self._desired
        if self._closed_stage != closing:
            self.inner.reset(measured, poses)
            self._closed_stage = closing
        self._track = None
        return self.inner.plan(measured, poses, target_profile)

    def _stage_of(self, profile: np.ndarray) -> int:
        for k, stage in enumerate(self._stages):
            if stage.profile is profile:
                return k
        errors = [float(np.abs(s.profile - profile).max()) for s in self._stages]
        return int(np.argmin(errors))

    def _toward(self, poses: np.ndarray, target: np.ndarray, slow: bool = False) -> np.ndarray:
        """Straight toward `target`, every coordinate scaled alike to honour its step bound.
        With `slow`, the last `approach_s` seconds of travel become an exponential approach
        with that time constant: stopping at full speed makes a soft cable ring for seconds
        (seen on mass-spring: +-0.5 mm at the goal after a 1 rad end rotation)."""
        change = target - poses
        bound = self.context.step_bound
        moving = np.abs(change) > 0
        if not moving.any():
            return target.copy()
        ratio = float(np.min(bound[moving] / np.abs(change[moving])))
        if slow:
            ratio = min(ratio, self.context.dt / self.approach)
            if np.all(np.abs(change) <= 1e-3 * bound):  # an exponential never arrives
                ratio = 1.0
        if ratio >= 1.0:
            return target.copy()
        return poses + change * ratio

    def _hand_over(self, measured: np.ndarray) -> bool:
        """On the last leg: True once the model's shape at the commanded poses is within
        `handover_mm` of the goal, or once the measured error to the desired shape has not
        improved for `_HANDOVER_STEPS` control steps (a plant unlike the model: the goal poses
        are not its best, the closed loop has to find them, and the runner ends a last stage
        that makes no progress for 1 s). Not while the cable may have left the planned branch:
        the replan test decides that first."""
        error = float(np.linalg.norm(measured - self._desired, axis=1).mean())
        if not self._on_branch:  # maybe off the planned branch: the replan test decides first
            self._no_better = 0
        elif error < self._best_final:
            self._best_final, self._no_better = error, 0
        else:
            self._no_better += 1
        if self._no_better >= _HANDOVER_STEPS:
            return True
        if self._track is None:
            return False
        gap = np.linalg.norm(self._track.points - self._goal_eq.points, axis=1).mean()
        return float(gap) < self.handover

    def _left_branch(self, measured: np.ndarray, poses: np.ndarray) -> bool:
        """Follow the model along the commanded poses; True when the measured cable is on
        another branch (it snapped, or a mismatched plant went elsewhere).

        Far from the model's shape (mean > `replan_mm`) is not enough: a finer or mismatched
        cable can hold the same branch 10 mm away from the model (seen on the MuJoCo chain in
        an S shape). The test is where the measured shape settles on the model: on the tracked
        branch, nothing to do; elsewhere, replan from there. It runs at most every
        `_SETTLE_EVERY` control steps while the shapes stay far apart, and a replan needs two
        tests in a row that agree."""
        try:
            if self._track is None:
                self._track = self._model_start(measured, poses)
            else:
                model_poses = self._to_model(poses)
                self._track = self.model.solve(model_poses, self._track.theta, self._track.mu)
        except EquilibriumNotFound:
            self._track = None
            return False
        if self._diag["route_replans"] >= self.max_replans:
            return False
        far = float(np.linalg.norm(measured - self._track.points, axis=1).mean())
        self._since_settle += 1
        if far <= self.replan:
            self._on_branch = True
            return False
        if self._since_settle < _SETTLE_EVERY:
            return False
        self._since_settle = 0
        try:
            settled = self._model_start(measured, poses)
        except EquilibriumNotFound:
            return False
        previous, self._settled = self._settled, None
        self._on_branch = self._same_branch(settled, self._track)
        if self._on_branch:
            return False
        self._settled = settled
        # Twice in a row on the same other branch: not a cable caught in the middle of a snap.
        return previous is not None and self._same_branch(previous, settled)

    def _replan_from(self, measured: np.ndarray, poses: np.ndarray) -> bool:
        """Search again from the measured shape and the current poses; True if a new path was
        found (then followed to its end)."""
        self._diag["route_replans"] += 1
        t0 = time.perf_counter()
        start = self._settled if self._settled is not None else self._model_start(measured, poses)
        self._settled = None
        plan, method = self._search(start, self._goal_eq)
        self._diag["route_plan_time_s"] += time.perf_counter() - t0
        self._track = start
        if plan is None:
            self._diag["route_failures"].append(f"replan: {method}")
            return False
        self._diag["route_replan_methods"].append(method)
        self._internal = self._stages_from(plan, self._desired, self._lam)
        self._cursor = 0
        self._closed_stage = None
        self._replanned = True
        return True


class _Follower:
    """Newton's method on the shape model's KKT system from a warm start, failing fast: the
    branch-following step of every edge check. :meth:`ElasticaModel.solve` falls back on a
    globalised descent where Newton fails, which finds where a snapping cable lands (what a
    plant needs) but costs 10-30 ms; for a path search a failure only means "not this way".
    The equations are the model's (its weights, rest angles, l_s and end compliance)."""

    def __init__(self, model: ElasticaModel, tol: float = 1e-10, max_iter: int = 12):
        n = model.n
        joints = n - 2
        d = np.zeros((joints, n - 1))
        d[np.arange(joints), np.arange(joints)] = -1.0
        d[np.arange(joints), np.arange(1, joints + 1)] = 1.0
        self.model, self.d, self.tol, self.max_iter = model, d, tol, max_iter
        self.h_ff = (d.T @ (model.k[:, None] * d))[1:-1, 1:-1]
        self.m = m = n - 3
        self.template = np.zeros((m + 2, m + 2))
        self.template[:m, :m] = self.h_ff
        self.template[m:, m:] = -model.compliance * np.eye(2)

    def margin(self, eq: Equilibrium, least: float) -> bool:
        """True when the softest mode (``ElasticaModel.softest_mode``) is at least `least`
        (> 0: stable): a Cholesky factorisation of the shifted Hessian, no eigenvalues."""
        ls, comp = self.model.l_s, self.model.compliance
        s, c = np.sin(eq.theta[1:-1]), np.cos(eq.theta[1:-1])
        hess = self.h_ff + (ls * ls / comp) * (np.outer(s, s) + np.outer(c, c))
        hess[np.diag_indices(self.m)] += ls * (-c * eq.mu[0] - s * eq.mu[1]) - least
        _, info = _dpotrf(hess, lower=1)
        return info == 0

    def __call__(self, eq: Equilibrium, poses: np.ndarray) -> Equilibrium | None:
        model, m, ls, comp = self.model, self.m, self.model.l_s, self.model.compliance
        k, gamma0 = model.k, model.gamma0
        theta = eq.theta.copy()
        theta[0], theta[-1] = poses[0, 2], poses[1, 2]
        mu0, mu1 = float(eq.mu[0]), float(eq.mu[1])
        dx, dy = float(poses[1, 0] - poses[0, 0]), float(poses[1, 1] - poses[0, 1])
        f = np.empty(m + 2)
        for _ in range(self.max_iter):
            s, c = np.sin(theta), np.cos(theta)
            sf, cf = s[1:-1], c[1:-1]
            bend = k * (theta[1:] - theta[:-1] - gamma0)
            f[:m] = (bend[:-1] - bend[1:]) + ls * (cf * mu1 - sf * mu0)  # dE/du + C^T mu
            f[m] = ls * c.sum() - dx - comp * mu0
            f[m + 1] = ls * s.sum() - dy - comp * mu1
            af = np.abs(f)
            if af[:m].max(initial=0.0) + af[m:].max() / ls < self.tol:
                mu = np.array([mu0, mu1])
                points = model.points(theta, poses[0, :2])
                return Equilibrium(theta, mu, np.array(poses, float), points, True)
            kkt = self.template.copy()
            kkt.reshape(-1)[: m * (m + 3) : m + 3] += ls * (-cf * mu0 - sf * mu1)
            kkt[:m, m] = kkt[m, :m] = -ls * sf
            kkt[:m, m + 1] = kkt[m + 1, :m] = ls * cf
            _, _, step, info = _dgesv(kkt, f)
            if info != 0 or not np.isfinite(step).all():
                return None
            biggest = np.abs(step[:m]).max(initial=0.0)
            if biggest > 0.25:  # stay near the warm start's branch
                step *= 0.25 / biggest
            theta[1:-1] -= step[:m]
            mu0, mu1 = mu0 - float(step[m]), mu1 - float(step[m + 1])
        return None


_dpotrf = lapack.dpotrf
_dgesv = lapack.dgesv


class _Tree:
    """A search tree: free pose coordinates, the equilibrium at each, parent indices."""

    def __init__(self, q: np.ndarray, eq: Equilibrium):
        self.q: list[np.ndarray] = [np.asarray(q, float)]
        self.eq: list[Equilibrium] = [eq]
        self.parent: list[int] = [-1]

    def add(self, q: np.ndarray, eq: Equilibrium, parent: int) -> int:
        self.q.append(np.asarray(q, float))
        self.eq.append(eq)
        self.parent.append(parent)
        return len(self.q) - 1

    def nearest(self, q: np.ndarray, scale: np.ndarray) -> int:
        d = (np.asarray(self.q) - q) * scale
        return int(np.argmin(np.einsum("ij,ij->i", d, d)))

    def path(self, k: int) -> list[np.ndarray]:
        """Root to node k."""
        out = []
        while k >= 0:
            out.append(self.q[k])
            k = self.parent[k]
        return out[::-1]


def _bulge_side(eq: Equilibrium) -> float:
    """+1 when the cable bulges to the left of the chord from end 1 to end 2, else -1."""
    d = eq.poses[1, :2] - eq.poses[0, :2]
    rel = eq.points - eq.poses[0, :2]
    return 1.0 if float(np.sum(d[0] * rel[:, 1] - d[1] * rel[:, 0])) >= 0.0 else -1.0


def _largest_phi(poses: np.ndarray) -> float:
    """The largest |phi| of the two grippers, wrapped to (-pi, pi]."""
    return max(abs(math.remainder(float(phi), 2.0 * math.pi)) for phi in poses[:, 2])


def _chord(eq: Equilibrium) -> float:
    return float(np.linalg.norm(eq.poses[1, :2] - eq.poses[0, :2]))


def _wrap(angle: float) -> float:
    return float((angle + np.pi) % (2.0 * np.pi) - np.pi)


def _check(
    name: str, value: Any, *, lower: float, upper: float | None = None, strict: bool = True
) -> None:
    ok = isinstance(value, (int, float, np.number)) and not isinstance(value, bool)
    ok = ok and math.isfinite(value) and (value > lower if strict else value >= lower)
    ok = ok and (upper is None or value <= upper)
    if not ok:
        where = f"{'>' if strict else '>='} {lower:g}" + (
            f" and <= {upper:g}" if upper is not None else ""
        )
        raise ConfigError(f"planner option {name}: expected a number {where}, got {value!r}")
