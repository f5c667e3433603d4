"""The route planner itself: its options, its run state, the model frame and the plan handed to
the runner (see :mod:`mjcable.planners.route`)."""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Mapping
from typing import Any

import numpy as np

from mjcable.cables.shape_model import ENDS, ElasticaModel, Equilibrium, EquilibriumNotFound
from mjcable.core import workspace
from mjcable.core.geometry import segment_angles, wrap_angle_low
from mjcable.core.metrics import mean_point_distance
from mjcable.core.path import generate_path
from mjcable.errors import ConfigError
from mjcable.planners import PlannerContext
from mjcable.planners.equilibrium import EquilibriumPlanner
from mjcable.planners.options import check_choice, check_count, check_number
from mjcable.planners.route.checks import EdgeChecker, Plan
from mjcable.planners.route.execution import (
    REFINE_STEPS,
    SETTLE_EVERY,
    Execution,
    Stage,
    mm_or_none,
)
from mjcable.planners.route.goal import goal_equilibrium
from mjcable.planners.route.identify import CLAMP_TOLERANCE, clamp_mismatch, prediction_error
from mjcable.planners.route.refine import RefineSettings, RelaxedNewton
from mjcable.planners.route.search import RouteSearch

#: On `model_ends` "auto", the paper's clamp is taken only where its equilibrium is nearer the
#: measured initial shape than the rod's by more than this (m): the mass-spring cable is the
#: paper's clamp (0 against millimetres; with the mismatch's natural curvature and scatter
#: 0.69 against 1.28 mm), a MuJoCo chain at rest is the rod's (0.2-1.5 mm against 0.8-17 mm);
#: a straight cable, which both predict alike, is taken for a rod, as a real cable is.
AUTO_TIE_M = 1e-6
#: `model_resolution` on the rod's clamp unless given: 28 model points for 10 measured ones
#: keep a 20-capsule chain's frictionless rest shapes within 1.0 mm (19: 2.6 mm); README, "The
#: planners' shape model".
DEFAULT_RESOLUTION = 3
#: The finest `model_resolution`: the model's dense KKT solves grow as its points cubed (at 10
#: measured points, 91 model points).
MAX_RESOLUTION = 10


class RoutePlanner(Execution):
    """Plans through the model's stable equilibria before moving; see :mod:`mjcable.planners.route`.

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
      replan (and a relaxation of the refinement that moves the cable this far ends it);
      `max_replans` (3).
    - `approach_s` (1.0): the path's last leg ends in an exponential approach with this time
      constant, s; `handover_mm` (1.0): the inner `equilibrium` planner takes over once the
      model's shape at the commanded poses is this close (mean) to the goal, or once the
      measured error has not improved for 20 control steps.
    - `final_options` (None): keyword options of the inner `equilibrium` planner.
    - `refine_iterations` (8; 0: off): Newton steps of the refinement on the relaxed cable
      (:mod:`~mjcable.planners.route.refine`) where the last stage's closed loop stalls. On a
      table with friction it is what reaches the last millimetres (README, "The planners'
      shape model"); on a plant like the model the loop converges below `refine_mm` and it
      never starts, nor where a fitted model steers or the measured shapes scatter
      (:data:`~mjcable.planners.route.execution.STEADY_MM`).
    - `model_ends` ("auto"): the shape model's clamp (:data:`~mjcable.cables.shape_model.ENDS`):
      "paper" (the end segments along phi, eqs. 6-7: the mass-spring cable's statics, one model
      segment per measured one), "rod" (the end tangents along phi, a continuous rod's clamp,
      with `model_resolution` segments per measured one: what a MuJoCo chain is), or "auto": the
      one whose equilibrium at the initial poses is nearer the measured initial shape, "rod"
      on a tie (:data:`AUTO_TIE_M`): a straight cable, which both predict, or one neither model
      finds an equilibrium for. On a table with friction the measured initial shape is the
      one laid down, not the cable's own rest shape: a chain laid in a shape made on the paper's
      clamp gets "paper" (bideform-tc3 on the default MuJoCo chain). Identification needs the
      paper's clamp: where the model is the rod's it is off. On "auto", where the paper's
      model and its fit both fail to predict the shapes measured at rest and the rod's clamp
      predicts them better, the planner steers by the rod's from there (``route_identified``
      records ``switched_to``).
    - `model_resolution` (:data:`DEFAULT_RESOLUTION`, 3): segments of the "rod" model per
      measured segment (its points every k-th of the model's; the paper's clamp is always the
      N-point model, and refuses any other). Given the
      frictionless chain's rest shapes at the end of six shipped-task runs, the 10-point
      models settle from them onto shapes 1-62 mm away (the paper's all six 6.8 mm or more), a
      "rod" model of 19 points within 2.6 mm, of 28 within 1.0 mm (README, "The planners'
      shape model").
    - `identify_rounds` (4; 0: off): at most this many fits of the closed loop's model to the
      shapes measured at rest (:mod:`~mjcable.planners.route.identify`), one at each stall of
      the last stage's closed loop while its error is above
      :data:`~mjcable.planners.route.execution.IDENTIFY_ABOVE_MM`; before any refinement.
    - `relax_mm` (1.0; 0: off): on the way, at each planned pose before the last, where the
      measured cable lags the model's equilibrium there by more than this (mean, less the
      measurement's own scatter), relax it first: dither about the pose as the refinement does,
      then hold. On a table friction holds the cable behind the equilibrium the grippers
      move it along, and the lag grows leg by leg until the cable is dragged across a fold
      (the two inversions of README, "The default cable": 120 and 108 mm off with `route`'s
      own path driven straight on `mujoco`, 0.25 and 0.31 mm with a relaxation at each pose).
      One that frees the cable in part (still more than `relax_mm` off, by at most
      :data:`~mjcable.planners.route.execution.RELAX_GAIN` of the lag before) is repeated,
      up to :data:`~mjcable.planners.route.execution.RELAX_REPEATS` at a pose. Relaxations
      end once one moves the cable less than
      :data:`~mjcable.planners.route.execution.SLIP_FRACTION` of `relax_mm` (no friction held
      it); one in which the model allowed no dither (a taut cable) says nothing of that.
      A relaxed cable still more than `replan_mm` off that settles on another branch of the
      model replans at once (the next branch test).
    - `refine_mm` (0.5): refine only where that stall is farther than this (mean) from the
      desired shape: below it a relaxation's own scatter (0.02-0.26 mm, measured at friction
      0.3 with six 5 mm cycles) is as large as what it could gain.
    - `dither_mm` (5.0) and `dither_rad` (0.01): the dither's full amplitude per translation
      and angle; each cycle's period is the shortest the velocity bounds allow for its
      amplitude.
    - `refine_from` ("goal"): where the refinement's first relaxation is: at the plan's goal
      poses, where the model's equilibrium is the desired shape (the loop on a table drags the
      cable away from them), or ("stall") at the poses where the closed loop stalled; where the
      model's checks refuse the move to the goal, or it does not fit the budget, at the
      stall's (the diagnostic ``route_refine_from`` says which).
    - `refine_s` (55.0): simulated time the refinement may take from its start; no relaxation
      or step is begun that could end later. It ends
      :data:`~mjcable.planners.route.execution.STAGE_END_MARGIN_S` before the context's
      `stage_timeout_s` (the runner's, counted from the last stage's start) at the latest: a
      stage the runner times out fails whatever its error.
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
        refine_mm: float = 0.5,
        relax_mm: float = 1.0,
        refine_iterations: int = 8,
        dither_mm: float = 5.0,
        dither_rad: float = 0.01,
        refine_s: float = 55.0,
        identify_rounds: int = 4,
        model_ends: str = "auto",
        model_resolution: int | None = None,
        refine_from: str = "goal",
    ):
        _check_options(
            min_mode=min_mode,
            max_chord=max_chord,
            max_stretch=max_stretch,
            min_gap=min_gap,
            substep=substep,
            substep_rad=substep_rad,
            snap=snap,
            branch_mm=branch_mm,
            step=step,
            max_iterations=max_iterations,
            shortcuts=shortcuts,
            max_plan_s=max_plan_s,
            seed=seed,
            replan_mm=replan_mm,
            max_replans=max_replans,
            approach_s=approach_s,
            handover_mm=handover_mm,
            final_options=final_options,
            refine_mm=refine_mm,
            relax_mm=relax_mm,
            refine_iterations=refine_iterations,
            dither_mm=dither_mm,
            dither_rad=dither_rad,
            refine_s=refine_s,
            identify_rounds=identify_rounds,
        )
        check_choice("model_ends", model_ends, ("auto", *ENDS))
        if model_resolution is None:
            model_resolution = 1 if model_ends == "paper" else DEFAULT_RESOLUTION
        whole = isinstance(model_resolution, (int, np.integer)) and not isinstance(
            model_resolution, bool
        )
        if not (whole and 1 <= model_resolution <= MAX_RESOLUTION):
            raise ConfigError(
                f"planner option model_resolution: expected a whole number from 1 to "
                f"{MAX_RESOLUTION}, got {model_resolution!r}"
            )
        if model_ends == "paper" and model_resolution != 1:
            raise ConfigError(
                "planner option model_resolution: the paper's clamp is the N-point model "
                f"(resolution 1), got {model_resolution!r}; it applies to model_ends=rod or auto"
            )
        self.model_ends, self.resolution = model_ends, int(model_resolution)
        check_choice("refine_from", refine_from, ("stall", "goal"))
        self._refine_from_goal = refine_from == "goal"
        self.context = context
        self.model = self._shape_model("paper" if model_ends == "auto" else model_ends)
        self.length = context.l_s * (context.n - 1)
        self.replan, self.max_replans = replan_mm * 1e-3, int(max_replans)
        self.handover = handover_mm * 1e-3
        self.approach = approach_s
        self.inner = EquilibriumPlanner(context, **dict(final_options or {}))
        self.checks = EdgeChecker(
            self.model,
            length=self.length,
            min_mode=min_mode,
            max_chord=max_chord,
            max_stretch=max_stretch,
            min_gap=min_gap,
            substep_m=substep * context.l_s,
            substep_rad=substep_rad,
            snap=snap * context.l_s,
            branch=branch_mm * 1e-3,
        )
        self.search = RouteSearch(
            self.checks,
            context.dof,
            length=self.length,
            min_gap=min_gap,
            # Scaled pose units for distances and steering: 1 rad weighs like L/2 of translation.
            scale=np.tile([2.0 / self.length, 2.0 / self.length, 1.0], 2),
            step=step,
            max_iterations=int(max_iterations),
            shortcuts=int(shortcuts),
            max_plan_s=max_plan_s,
            seed=int(seed),
        )
        self.refine = RefineSettings(
            amplitude_m=dither_mm * 1e-3,
            amplitude_rad=dither_rad,
            iterations=int(refine_iterations),
            radius=0.05,
            budget_steps=int(round(refine_s / context.dt)),
            leave_m=replan_mm * 1e-3,
        )
        self.refine_above = refine_mm * 1e-3
        self.relax_mm = float(relax_mm)
        self.identify_rounds = int(identify_rounds)
        self._refine_seed = int(seed)
        self._reset_state()

    # ------------------------------------------------------------------------------------------
    # Run state
    def _reset_state(self) -> None:
        self.relax_above = self.relax_mm * 1e-3  # 0 once a relaxation showed no friction
        self._measured: np.ndarray | None = None
        self._poses: np.ndarray | None = None
        self._offset = np.zeros(2)  # commanded phi - model phi, per end (multiples of 2 pi)
        self._stages: list[Stage] = []
        self._internal: list[Stage] = []  # the plan being followed (differs after a replan)
        self._cursor = 0  # next planned pose of `_internal` to reach
        self._closed_stage: int | None = None  # stage whose closed loop the inner planner runs
        self._delegate = False  # fallback: the inner planner follows the runner's profiles
        self._replanned = False
        self._track: Equilibrium | None = None  # the model along the commanded poses
        self._settled: Equilibrium | None = None  # where the measured shape settles, if elsewhere
        self._relaxed_elsewhere = False  # a relaxation left the cable on another branch
        self._since_settle = SETTLE_EVERY
        self._best_final, self._no_better = math.inf, 0  # the measured error on the last leg
        self._on_branch = True  # the measured shape is near the model's, or on its branch
        self._goal_eq: Equilibrium | None = None
        self._desired: np.ndarray | None = None
        self._lam = 0.5 * self.context.l_s
        self._refining = None  # the refinement's generator while it runs
        self._refiner: RelaxedNewton | None = None
        self._refined = False  # it has run (once per run)
        self._held: np.ndarray | None = None  # its poses, held once it has ended (if better)
        self._error_before_refining = math.inf
        self._best_closed, self._closed_steps = math.inf, 0  # the last stage's closed loop
        self._stall_window: deque[np.ndarray] = deque(maxlen=REFINE_STEPS + 1)  # its shapes
        self._recent: deque[np.ndarray] = deque(maxlen=REFINE_STEPS + 1)  # the last measured
        self._relaxing = None  # a relaxation at a planned pose on the way, while it runs
        self._relaxed_at = -1  # the planned pose (index into `_internal`) last tested for a lag
        self._relaxed: set[int] = set()  # the planned poses relaxed at
        self._final_steps = 0  # control steps so far in the runner's last stage
        # Shapes measured at rest and their commanded poses: the identification's data.
        self._rest_shapes: list[np.ndarray] = []
        self._rest_poses: list[np.ndarray] = []
        self._rounds_left = self.identify_rounds
        self._resting = None  # the hold before a fit while it runs
        self._restless = False  # the last hold ended without the cable at rest
        self._fitted = False  # a fit has been kept
        self._hidden = False  # some measured point was occluded (filled in) this run
        self._identifying = False  # a fitted model steers the closed loop, not yet stalled
        # the nominal model
        self.inner.model = self._shape_model(self.model.ends)
        self._diag: dict[str, Any] = {
            "route_plan_time_s": 0.0,
            "route_method": None,
            "route_waypoints": 0,
            "route_stages": 0,
            "route_replans": 0,
            "route_replan_methods": [],
            "route_edges_checked": 0,
            "route_failures": [],
            "route_identified": [],
        }
        self.checks.edges_checked = 0

    def reset(self, measured: np.ndarray, poses: np.ndarray) -> None:
        measured = np.asarray(measured, float).copy()
        poses = np.asarray(poses, float).copy()
        self._use_ends(self._choose_ends(measured, poses))
        self._reset_state()
        self._measured, self._poses = measured, poses
        self.inner.reset(self._measured, self._poses)
        self._rest_shapes.append(self._measured.copy())
        self._rest_poses.append(self._poses.copy())
        self._diag["route_model_ends"] = self.model.ends
        self._diag["route_model_ends_mm"] = self._ends_mm
        off = clamp_mismatch(self._measured, self._poses)
        if self._rounds_left > 0 and self.model.ends != "paper":
            self._rounds_left = 0
            self._diag["route_identified"].append(
                {"kept": False, "reason": f"the model's clamp is {self.model.ends!r}"}
            )
        elif self._rounds_left > 0 and off > CLAMP_TOLERANCE:
            self._rounds_left = 0
            self._diag["route_identified"].append(
                {"kept": False, "reason": f"end chords {off:.3f} rad off the grippers' phi"}
            )

    def _choose_ends(self, measured: np.ndarray, poses: np.ndarray) -> str:
        """The `model_ends` option, or on "auto" the clamp whose equilibrium at `poses` is
        nearer (mean) the measured shape: "paper" only where nearer by more than AUTO_TIE_M."""
        self._ends_mm: dict[str, float | None] = {}
        if self.model_ends != "auto":
            return self.model_ends
        errors = {}
        for ends in ENDS:
            try:
                eq = self._shape_model(ends).solve_from_points(poses, measured)
                errors[ends] = mean_point_distance(eq.points, measured)
            except EquilibriumNotFound:
                errors[ends] = math.inf
            self._ends_mm[ends] = mm_or_none(errors[ends])
        return "paper" if errors["paper"] < errors["rod"] - AUTO_TIE_M else "rod"

    def _switch_to_rod(self, measured: np.ndarray, poses: np.ndarray, beaten: float) -> bool:
        """On `model_ends` "auto", where the paper's clamp was taken: if the rod's clamp
        predicts the shapes measured at rest (the initial one and the stalls) better than
        `beaten` (m; the paper's nominal model and its fit), steer by the rod's from here. On
        a table with friction a cable laid in a shape made on the paper's clamp stays in it,
        and "auto" takes the paper's at the start; the stalls are the cable's own. The plan's
        goal poses become the rod model's (the refinement from the goal starts there), and the
        identification, which needs the paper's clamp, ends. False where it stays as it was."""
        if self.model_ends != "auto" or self.model.ends != "paper" or self._desired is None:
            return False
        rod = self._shape_model("rod")
        rod_error = prediction_error(rod, self._rest_shapes, self._rest_poses)
        self._diag["route_identified"][-1]["rod_mm"] = mm_or_none(rod_error)
        if not rod_error < beaten:
            return False
        try:
            here = rod.solve_from_points(self._to_model(poses), measured)
            goal = goal_equilibrium(rod, here, self._desired, self.context.dof, self.length)
        except EquilibriumNotFound:
            return False
        self.model = rod
        self.checks.use_model(rod)
        self.inner.model = rod
        self.inner.reset(measured, poses)
        self._rounds_left = 0
        self._track = None
        goal_poses = self._to_command(goal.poses)
        for plan in (self._internal, self._stages):  # followed, and reported by planned()
            if plan:
                plan[-1] = Stage(plan[-1].profile, goal_poses.copy())
        self._diag["route_identified"][-1]["switched_to"] = "rod"
        self._diag["route_model_ends"] = "rod"  # the clamp that steers from here
        return True

    def _shape_model(self, ends: str) -> ElasticaModel:
        """The planner's model with the clamp `ends`: "paper" with a segment per measured one
        (the mass-spring cable's statics), "rod" with `model_resolution` of them."""
        split = self.resolution if ends == "rod" else 1
        n = self.context.n
        return ElasticaModel(split * (n - 1) + 1, self.context.l_s / split, ends=ends, observed=n)

    def _use_ends(self, ends: str) -> None:
        if ends != self.model.ends:
            self.model = self._shape_model(ends)
            self.checks.use_model(self.model)

    def planned(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """The plan handed to the runner: (profile (N, 2), planned poses (2, 3)) per stage, the
        poses in the commanded angle sheet; empty before :meth:`profiles` or after a fallback."""
        return [(s.profile, s.poses.copy()) for s in self._stages]

    def diagnostics(self) -> dict[str, Any]:
        self._diag["route_edges_checked"] = self.checks.edges_checked
        # The measured error where the refinement started, and its relaxed errors (the last
        # is that of the poses it kept), mm.
        self._diag["route_refine_start_mm"] = (
            mm_or_none(self._error_before_refining) if self._refiner else None
        )
        self._diag["route_refined_mm"] = (
            [round(e, 4) for e in self._refiner.errors_mm] if self._refiner else []
        )
        self._diag["route_refine_from"] = self._refiner.started_at if self._refiner else None
        return {**self._diag, **self.inner.diagnostics()}

    # ------------------------------------------------------------------------------------------
    # Model frame: the model's angles are on the measured shape's 2 pi sheet.
    def _model_start(self, measured: np.ndarray, poses: np.ndarray) -> Equilibrium:
        """The model's equilibrium that the measured cable settles to at `poses` (commanded)."""
        theta = self.model.angles(measured)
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
        the equilibria along it (the last is `desired`); see :mod:`mjcable.planners.route`."""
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
                theta_m[k] + wrap_angle_low(self._poses[end, 2] - theta_m[k])
            )
        try:
            start = self._model_start(self._measured, self._poses)
            goal = goal_equilibrium(self.model, start, desired, self.context.dof, self.length)
        except EquilibriumNotFound as exc:
            return self._fall_back(initial, desired, l_s, lam, f"no model equilibrium: {exc}", t0)
        self._goal_eq = goal
        plan, method = self.search.search(start, goal)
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
    # Profiles
    def _stages_from(self, plan: Plan, desired: np.ndarray, lam: float) -> list[Stage]:
        """One stage wherever some point has moved `lam` since the last one, and at every
        corner; the last stage is the desired shape at the goal poses."""
        stages: list[Stage] = []
        last = plan.nodes[0].points
        for dense in plan.dense:
            for k, eq in enumerate(dense):
                corner = k == len(dense) - 1
                if corner or float(np.abs(eq.points - last).max()) >= lam:
                    stages.append(Stage(eq.points.copy(), self._to_command(eq.poses)))
                    last = eq.points
        goal_poses = self._to_command(plan.nodes[-1].poses)
        if stages:
            stages.pop()  # the goal: the desired shape itself takes its place
        stages.append(Stage(desired, goal_poses))
        return stages


def _check_options(
    *,
    min_mode: Any,
    max_chord: Any,
    max_stretch: Any,
    min_gap: Any,
    substep: Any,
    substep_rad: Any,
    snap: Any,
    branch_mm: Any,
    step: Any,
    max_iterations: Any,
    shortcuts: Any,
    max_plan_s: Any,
    seed: Any,
    replan_mm: Any,
    max_replans: Any,
    approach_s: Any,
    handover_mm: Any,
    final_options: Any,
    refine_mm: Any,
    relax_mm: Any,
    refine_iterations: Any,
    dither_mm: Any,
    dither_rad: Any,
    refine_s: Any,
    identify_rounds: Any,
) -> None:
    """ConfigError for the first option out of its range."""
    check_number("min_mode", min_mode, lower=0.0, strict=False)
    check_number("max_chord", max_chord, lower=0.0, upper=1.0)
    check_number("max_stretch", max_stretch, lower=0.0, strict=False)
    check_number("min_gap", min_gap, lower=0.0, strict=False)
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
        ("refine_mm", refine_mm),
        ("dither_mm", dither_mm),
        ("dither_rad", dither_rad),
    ):
        check_number(name, value, lower=0.0)
    # At most a day of simulated time: the budget is a count of control steps.
    check_number("refine_s", refine_s, lower=0.0, upper=86400.0)
    check_number("relax_mm", relax_mm, lower=0.0, strict=False)
    for name, value in (
        ("max_iterations", max_iterations),
        ("shortcuts", shortcuts),
        ("seed", seed),
        ("max_replans", max_replans),
        ("refine_iterations", refine_iterations),
        ("identify_rounds", identify_rounds),
    ):
        check_count(name, value)
    if final_options is not None and not isinstance(final_options, Mapping):
        raise ConfigError(
            f"planner option final_options: expected a table of options, got {final_options!r}"
        )
