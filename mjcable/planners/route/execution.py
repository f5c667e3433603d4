"""Execution for the route planner, closed loop on the measured shape: along the planned path
stage by stage, the branch watched, a replan where the cable has left it (see
:mod:`mjcable.planners.route`, "Execution")."""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from mjcable.cables.shape_model import Equilibrium, EquilibriumNotFound
from mjcable.core.metrics import mean_point_distance
from mjcable.planners.base import Planner
from mjcable.planners.route.identify import fit_joint_model, prediction_error
from mjcable.planners.route.refine import RefineSettings, RelaxedNewton

#: While the measured shape is far from the model's, test where it settles on the model at most
#: this often (control steps): one more equilibrium solve, not needed every step.
SETTLE_EVERY = 10
#: On the path's last leg, this many control steps without a better measured error hand the
#: cable to the closed loop.
HANDOVER_STEPS = 20
#: In the last stage's closed loop, this many control steps without a 1 % better measured error
#: start the refinement (:mod:`mjcable.planners.route.refine`): well inside the runner's 1 s
#: stall window, which a cable that slips back after its best (seen: 1.02 -> 1.27 mm in 0.26 s)
#: trips early.
REFINE_STEPS = 20
#: A refinement ends this long before the runner's stage timeout (the context's
#: `stage_timeout_s`): after it the grippers hold still, and the runner's stall rule needs its
#: window (1 s by default) to end the stage, which a timeout would fail whatever its error.
STAGE_END_MARGIN_S = 2.0
#: The refinement judges its steps by single measured shapes, whose gains are tenths of a
#: millimetre: it starts only where one measured shape scatters about the cable by less than
#: this (mm, as a mean point distance; :meth:`Execution._scatter_floor`). With perception noise
#: of sigma 0.5 mm a shape exactly at the goal measures 0.63 mm off (sigma sqrt(pi / 2)), above
#: the 0.5 mm `refine_mm`, and the refinement chased the noise (seen: 0.02 -> 1.2 mm on the
#: mass-spring cable); a chain on a table stalls with a scatter of micrometres.
STEADY_MM = 0.1
#: A relaxation on the way that moves the cable (mean) less than this fraction of `relax_mm`
#: shows a lag that friction does not hold (the model differs from the cable): relaxations are
#: off from then on. A frictionless cable at rest does not move at all; on a table a cable
#: dragged 36 mm off moved 3.9 mm and recovered at the next planned poses.
SLIP_FRACTION = 0.25
#: A relaxation on the way that left the cable more than `relax_mm` from the model's
#: equilibrium but at most this fraction of its lag before is repeated, up to `RELAX_REPEATS`
#: relaxations at a planned pose: one dither frees a large lag only in part (seen on the chain
#: at friction 0.3: 13.9 -> 6.7 mm, and the next legs dragged it on to 69 mm and across a fold).
RELAX_GAIN = 0.75
RELAX_REPEATS = 3
#: Identify the model only at a stall farther than this (mean, mm) from the desired shape: a
#: loop on a plant like its model ends at 0.01-0.03 mm.
IDENTIFY_ABOVE_MM = 0.05
#: A fitted model steers the closed loop only where it predicts the rest shapes (the largest
#: mean point error) at most this fraction of the nominal model's error, and within
#: `IDENTIFY_FIT_MM`: a model family that cannot describe the cable (a 20-capsule chain with
#: second-order ends, measured at 10 points: fits 5-9 mm off, and one that steered by them
#: snapped the cable, 28 mm) must not steer it; on a mass-spring cable with +-30 % scatter the
#: first kept fits were 0.09 mm off at most (130 runs).
IDENTIFY_GAIN = 0.5
IDENTIFY_FIT_MM = 0.5
#: A stalled shape is fitted only at rest: the grippers hold still until the measured points
#: have moved less than `REST_MM` (mean, mm) between two frames `REST_WINDOW_S` (s) apart, for at
#: most `REST_MAX_S` (s). With 0.1 s a turning point of the cable's ringing passed for rest (a
#: shape 1.4 mm from the plant statics' equilibrium); a ringing whose period divides the window
#: would still pass, and then only the fit's own check (`IDENTIFY_FIT_MM`) stands guard. A cable
#: that has not come to rest by then is no elastic equilibrium to fit (seen on the table with
#: friction: it crept 30 mm in four 5 s holds): that round fits nothing, and a second such
#: round in a row ends the identification (see `_rest_then_identify`).
REST_MM = 0.01
REST_WINDOW_S = 0.5
REST_MAX_S = 4.0


@dataclass
class Stage:
    profile: np.ndarray  # (N, 2), what the runner gets
    poses: np.ndarray  # (2, 3) planned poses, in the commanded angle sheet


class Execution(Planner):
    """The closed-loop half of :class:`~mjcable.planners.route.RoutePlanner`, which holds the
    plan (`_stages`, `_internal`, `_cursor`, ...), the model frame (`_model_start`, `_to_model`),
    `search`, `checks`, `inner`, builds stages (`_stages_from`) and may change its clamp
    (`_switch_to_rod`)."""

    def perceive(self, seen: np.ndarray) -> np.ndarray:
        """Occluded points (NaN rows) from the model's shape at the poses just reached: the
        equilibrium followed along the path, the inner planner's while it closes the loop, the
        refinement's at its last relaxed shape while it runs
        (a straight interpolation would cut the corners of a bent cable and, followed
        closed-loop, pull the real cable there); by interpolation before any model state."""
        missing = np.isnan(seen).any(axis=1)
        self._hidden = self._hidden or bool(missing.any())
        model = self._track if self._track is not None else self.inner.eq
        if self._refining is not None and self._refiner.eq is not None:
            model = self._refiner.eq  # the inner planner is idle meanwhile
        if not missing.any() or model is None:
            return super().perceive(seen)
        filled = np.array(seen, float)
        filled[missing] = model.points[missing]
        return filled

    def busy(self) -> bool:
        """True while a refinement or a relaxation on the way dithers or steps (its error does
        not fall within a window), while the closed loop moves toward a fitted model's fixed
        point (it may first pass shapes no better than the stall it left), and on the way
        (:meth:`_on_the_way`)."""
        busy = self._refining is not None or self._resting is not None or self._identifying
        return busy or self._relaxing is not None or self._on_the_way()

    def _on_the_way(self) -> bool:
        """True while the plan's poses are followed, before the closed loop takes over, in the
        runner's last stage or on a replanned path: the path goes by its own poses, and the
        errors the stall rule watches need not fall meanwhile (a cable that friction holds
        behind the model improves by less than the rule asks, seen 0.07 mm/s at 7 mm; a path
        that flips a branch first moves away from the stage profiles), so the rule must not
        end those stages (their timeouts still do; :meth:`_hand_over` ends a last leg that
        makes no progress)."""
        on_way = self._stages and not self._delegate and self._cursor <= len(self._internal) - 1
        return bool(on_way) and (self._replanned or self._final_steps > 0)

    def plan(self, measured: np.ndarray, poses: np.ndarray, profile: np.ndarray) -> np.ndarray:
        poses = np.asarray(poses, float)
        if self._is_final(profile):
            self._final_steps += 1
        self._recent.append(np.array(measured, float))
        return self._next_poses(measured, poses, profile)

    def _next_poses(
        self, measured: np.ndarray, poses: np.ndarray, profile: np.ndarray
    ) -> np.ndarray:
        """:meth:`plan` for one control step, counted there (called again after a replan)."""
        if self._relaxing is not None:
            try:
                return self._relaxing.send(measured)
            except StopIteration:
                self._relaxing = None
        if self._refining is not None:
            try:
                return self._refining.send(measured)
            except StopIteration as stop:
                self._refining = None
                kept, error = stop.value
                if error <= self._error_before_refining + 1e-6:  # (no worse, to 1 um)
                    self._held = kept
                else:  # it did not help: the closed loop takes the cable back from here
                    self.inner.reset(measured, poses)
        if self._resting is not None:
            try:
                return self._resting.send(measured)
            except StopIteration:
                self._resting = None
        if self._held is not None:  # refined: hold the poses it kept
            return self._held.copy()
        stalled = self._final_stall(measured, profile)
        if stalled is not None:
            self._identifying = False
            if self._rounds_left > 0 and stalled > IDENTIFY_ABOVE_MM * 1e-3:
                self._resting = self._rest_then_identify(measured, poses)
                return next(self._resting)
            elif self._may_refine(stalled):
                return self._start_refinement(measured, poses)
        if self._delegate or not self._stages:
            return self.inner.plan(measured, poses, profile)
        stage = self._stage_of(profile)
        last = len(self._internal) - 1
        cap = last if (self._replanned or stage == len(self._stages) - 1) else stage
        while self._cursor <= cap and np.array_equal(poses, self._internal[self._cursor].poses):
            lag = self._lag(measured, poses)
            if lag is not None:
                self._relaxing = self._relaxation(measured, poses, *lag)
                return next(self._relaxing)
            self._cursor += 1
        if self._cursor <= cap:
            if self._left_branch(measured, poses) and self._replan_from(measured, poses):
                return self._next_poses(measured, poses, profile)
            final_leg = self._cursor == cap == last
            if not (final_leg and self._hand_over(measured)):
                return self._toward(poses, self._internal[self._cursor].poses, final_leg)
            self._cursor = last + 1  # the inner planner takes over
        # The planned pose of this stage is reached: close the loop on its profile.
        closing = last if self._cursor > last else cap
        target_profile = self._internal[closing].profile
        if self._replanned or closing == last:
            target_profile = self._desired
        if closing in self._relaxed:
            # Relaxed at this planned pose: a closed loop would drag the cable over the
            # table again. Hold: the runner's stall rule ends the stage.
            return poses.copy()
        if self._closed_stage != closing:
            self.inner.reset(measured, poses)
            self._closed_stage = closing
        self._track = None
        return self.inner.plan(measured, poses, target_profile)

    def _final_stall(self, measured: np.ndarray, profile: np.ndarray) -> float | None:
        """The measured error (m) once, in the runner's last stage (the desired shape) and after
        the closed loop has taken over, it has not bettered by 1 % for `REFINE_STEPS` control
        steps; None before, and where no identification or refinement is left or running."""
        pending = self._rounds_left > 0 or self._identifying or self._refine_pending()
        if not pending or self._desired is None:
            return None
        if not self._is_final(profile):
            return None
        if self._stages and not self._delegate and self._cursor <= len(self._internal) - 1:
            return None  # still on the way: the closed loop has not taken over
        self._stall_window.append(np.array(measured, float))
        error = self._error(measured)
        if error < 0.99 * self._best_closed:
            self._best_closed, self._closed_steps = error, 0
            return None
        self._closed_steps += 1
        return error if self._closed_steps >= REFINE_STEPS else None

    def _is_final(self, profile: np.ndarray) -> bool:
        """`profile` is the runner's last stage's: the desired shape."""
        desired = self._desired
        return desired is not None and (profile is desired or np.array_equal(profile, desired))

    def _refine_settings(self) -> RefineSettings:
        """The refinement's settings, its budget cut to end `STAGE_END_MARGIN_S` before the
        runner's stage timeout (counted from the last stage's start) where the context has one."""
        left = self._last_stage_steps_left()
        if left is None:
            return self.refine
        return replace(self.refine, budget_steps=max(0, min(self.refine.budget_steps, left)))

    def _last_stage_steps_left(self) -> int | None:
        """Control steps left in the runner's last stage before `STAGE_END_MARGIN_S` ahead of
        its timeout; None before that stage and where the context has no timeout."""
        limit = self.context.stage_timeout_s
        if limit is None or self._final_steps == 0:
            return None
        return int((limit - STAGE_END_MARGIN_S) / self.context.dt) - self._final_steps

    def _error(self, measured: np.ndarray) -> float:
        """The measured shape's mean point distance to the desired shape, m."""
        return mean_point_distance(measured, self._desired)

    def _lag(self, measured: np.ndarray, poses: np.ndarray) -> tuple[float, Equilibrium] | None:
        """At planned pose `_cursor` (reached, not the last, not yet tested): the measured
        cable's mean distance (m) from the model's equilibrium there, on the branch being
        followed, and that equilibrium, where the distance less the shapes' scatter is above
        `relax_mm` and (in the runner's last stage) a relaxation ends before the margin ahead
        of its timeout; else None. The equilibrium becomes the tracked branch."""
        k = self._cursor
        if self.relax_above <= 0 or k >= len(self._internal) - 1 or self._relaxed_at == k:
            return None
        if self._track is None:
            return None
        try:
            here = self.model.solve(self._to_model(poses), self._track.theta, self._track.mu)
        except EquilibriumNotFound:
            return None
        lag = mean_point_distance(measured, here.points)
        self._relaxed_at = k  # once per planned pose, whatever the answer
        if lag - self._scatter_floor(self._recent) <= self.relax_above:
            return None
        if not self._relaxation_fits():
            self._diag["route_relax_skipped"] = "no time left in the last stage"
            return None
        self._track = here
        self._diag.setdefault("route_relaxed_lags_mm", []).append(round(lag * 1e3, 3))
        self._relaxed.add(k)
        return lag, here

    def _relaxation_fits(self) -> bool:
        """One relaxation (every dither cycle and the hold) ends before the margin ahead of
        the runner's last stage's timeout, or the runner is not in its last stage."""
        left = self._last_stage_steps_left()
        return left is None or self._relaxed_newton(self.refine, 0).relax_steps() <= left

    def _relaxation(self, measured: np.ndarray, poses: np.ndarray, lag: float, here: Equilibrium):
        """Dither about `poses` and hold (the refinement's relaxation). The tracked branch
        stays `here`, the model's equilibrium at `poses` (set by :meth:`_lag`): a relaxation
        that snapped the cable shows to the branch test as one that left it. Where the cable
        slipped less than :data:`SLIP_FRACTION` of `relax_mm`, friction was not what held it
        `lag` (m) off: relaxations end, and this stage's closed loop runs. Where it is still
        more than `relax_mm` off (less the shapes' scatter) but at most :data:`RELAX_GAIN` of
        the lag before, it is relaxed again, up to :data:`RELAX_REPEATS` times (in the
        runner's last stage, while one still ends before the margin ahead of its timeout).
        A cable relaxed and still more than `replan_mm` from `here` is tested for its branch
        at once (:meth:`_test_relaxed`)."""
        relaxed = yield from self._relax_at(measured, poses, lag, here)
        if relaxed is not None:
            self._test_relaxed(relaxed, poses, here)

    def _test_relaxed(self, relaxed: np.ndarray, poses: np.ndarray, here: Equilibrium) -> None:
        """Where the relaxed cable is more than `replan_mm` from `here` and settles on the model
        on another branch, the next branch test replans from there (:meth:`_left_branch`). A
        dithered and held cable has come to rest: no snap is under way, and one test suffices
        (seen: a straight cable dragged sideways on a table bowed to the side opposite the
        plan's; friction held it there, 12 mm off, from the first planned pose on)."""
        self._settled = None  # an earlier test's, from before the relaxation
        if not self._replans_left() or mean_point_distance(relaxed, here.points) <= self.replan:
            return
        try:
            settled = self._model_start(relaxed, poses)
        except EquilibriumNotFound:
            return
        if not self.checks.same_branch(settled, here):
            self._settled, self._relaxed_elsewhere = settled, True

    def _relax_at(self, measured: np.ndarray, poses: np.ndarray, lag: float, here: Equilibrium):
        """The relaxations of :meth:`_relaxation`; the last relaxed shape, or None where nothing
        was relaxed (no dither allowed) or friction did not hold the cable."""
        relaxer = self._relaxed_newton(self.refine, self._refine_seed + self._cursor)
        relaxed = yield from relaxer.relax(np.array(poses, float), measured)
        if self._undithered(relaxer):
            self._relaxed.discard(self._cursor)  # nothing relaxed: this stage's loop runs
            return None
        # between two noisy shapes, sqrt(2) times one's scatter is noise, not slip
        scatter = self._scatter_floor(self._recent)
        slip = mean_point_distance(relaxed, measured)
        slip -= math.sqrt(2.0) * scatter
        if slip < SLIP_FRACTION * self.relax_above:
            self.relax_above = 0.0
            self._relaxed.discard(self._cursor)
            self._diag["route_relax_off"] = (
                f"a relaxation moved the cable {slip * 1e3:.3f} mm for a lag of {lag * 1e3:.3f} mm"
            )
            return None
        for _ in range(RELAX_REPEATS - 1):
            left = mean_point_distance(relaxed, here.points)
            if left - scatter <= self.relax_above or left > RELAX_GAIN * lag:
                return relaxed
            if not self._relaxation_fits():
                return relaxed
            lag = left
            self._diag["route_relaxed_lags_mm"].append(round(lag * 1e3, 3))
            relaxed = yield from relaxer.relax(np.array(poses, float), relaxed)
            if self._undithered(relaxer):
                break  # held still meanwhile: still the relaxed cable
        return relaxed

    def _undithered(self, relaxer: RelaxedNewton) -> bool:
        """True (and counted in the diagnostics) where the model allowed none of the last
        relaxation's dither cycles (a taut cable): it relaxed nothing, and the cable not
        moving says nothing of friction."""
        if relaxer.cycles_run > 0:
            return False
        self._diag["route_relax_undithered"] = self._diag.get("route_relax_undithered", 0) + 1
        return True

    def _relaxed_newton(self, settings: RefineSettings, seed: int) -> RelaxedNewton:
        """The refinement's machinery on the closed loop's model, with `settings` and its
        dither directions drawn from `seed`."""
        return RelaxedNewton(
            self.context,
            self.inner.model,
            settings,
            self.search.scale,
            self._to_model,
            np.random.default_rng(seed),
            self._move_allowed,
        )

    def _refine_pending(self) -> bool:
        return self.refine.iterations > 0 and not self._refined

    def _may_refine(self, error: float) -> bool:
        """The refinement starts at a stall `error` (m) above `refine_mm`, where no fitted
        model steers and the measured shapes are steady enough to tell `error` from their
        scatter (:data:`STEADY_MM`)."""
        if not (self._refine_pending() and error > self.refine_above):
            return False
        if self._fitted:
            # The fitted model predicts where this cable rests: its loop ends at the cable's
            # optimum, which the refinement's steps can only leave (seen: 1.4 -> 84 mm, a snap,
            # on a mismatched cable).
            self._diag["route_refine_skipped"] = "a fitted model steers"
            return False
        floor = self._scatter_floor(self._stall_window)
        if floor <= STEADY_MM * 1e-3:
            return True
        self._diag["route_refine_skipped"] = f"measured shapes scatter {floor * 1e3:.3f} mm"
        return False

    @staticmethod
    def _scatter_floor(window: deque[np.ndarray]) -> float:
        """The mean point distance (m) by which one measured shape scatters about the cable,
        from successive measured shapes (`window`): each point's step between two of them has
        variance 4 sigma^2 (two coordinates, two draws) if the cable stands still, and the mean
        distance of one draw is sigma sqrt(pi / 2). The cable's own motion adds to it."""
        shapes = np.asarray(window)
        if len(shapes) < 2:
            return 0.0
        steps = np.diff(shapes, axis=0)
        sigma = math.sqrt(float((steps**2).sum(axis=-1).mean()) / 4.0)
        return sigma * math.sqrt(math.pi / 2.0)

    def _rest_then_identify(self, measured: np.ndarray, poses: np.ndarray):
        """Hold the poses until the cable rests, then :meth:`_identify`; where it does not rest
        within `REST_MAX_S` the loop goes on, and a second such hold in a row ends the
        identification (a generator of poses, like the refinement's)."""
        self._rounds_left -= 1
        self._best_closed, self._closed_steps = math.inf, 0
        history = [measured]
        window = max(1, round(REST_WINDOW_S / self.context.dt))
        for _ in range(max(window, round(REST_MAX_S / self.context.dt))):
            history.append((yield poses.copy()))
            if len(history) > window:
                # Two frames a window apart: requiring every frame of the window within REST_MM
                # of the last, a stalled mass-spring cable never passed in 4 s (seen on a C-to-S
                # with 30 % scatter, which then ended 2.64 mm off against 1.95).
                moved = mean_point_distance(history[-1], history[-1 - window])
                if moved < REST_MM * 1e-3:
                    self._restless = False
                    self._identify(history[-1], poses, (len(history) - 1) * self.context.dt)
                    return
                if self._hidden:  # points filled in by a model are no measurement to fit
                    break
        self._diag["route_identified"].append(
            {
                "shapes": len(self._rest_shapes),
                "kept": False,
                "hold_s": round((len(history) - 1) * self.context.dt, 3),
                "reason": "hidden points" if self._hidden else "not at rest",
            }
        )
        # The loop goes on as it would have without this round. One hold without rest may be a
        # cable still ringing after a snap (seen for 4 s on a C-to-S at 30 % scatter, which
        # rested at the next stall): the next stall tries again while rounds are left. A second
        # in a row (a cable on a table that creeps, a noisy sensor) or hidden points end it.
        if self._hidden or self._restless:
            self._rounds_left = 0
        self._restless = True

    def _identify(self, measured: np.ndarray, poses: np.ndarray, hold_s: float) -> None:
        """One round: the stalled shape joins the rest shapes, the model is fitted to them and,
        where it predicts them better than the nominal model by `IDENTIFY_GAIN` and within
        `IDENTIFY_FIT_MM`, steers the closed loop from here
        (:mod:`~mjcable.planners.route.identify`). A fit refused ends the identification only
        where no fit has been kept and the nominal model does not predict the shapes either."""
        self._rest_shapes.append(np.array(measured, float))
        self._rest_poses.append(np.array(poses, float))
        fitted = fit_joint_model(self._rest_shapes, self._rest_poses, self.context.l_s)
        nominal = prediction_error(self.model, self._rest_shapes, self._rest_poses)
        error = (
            math.inf
            if fitted is None
            else (prediction_error(fitted, self._rest_shapes, self._rest_poses))
        )
        kept = error <= min(IDENTIFY_GAIN * nominal, IDENTIFY_FIT_MM * 1e-3)
        self._diag["route_identified"].append(
            {
                "shapes": len(self._rest_shapes),
                "hold_s": round(hold_s, 3),
                "nominal_mm": mm_or_none(nominal),
                "fitted_mm": mm_or_none(error),  # None: no fit, or no equilibrium of it somewhere
                "kept": kept,
            }
        )
        if kept:
            self.inner.model = fitted
            self.inner.reset(measured, poses)
            self._identifying = True
            self._fitted = True
        elif not self._fitted and not nominal <= IDENTIFY_FIT_MM * 1e-3:
            # Neither the nominal model nor a fit describes this cable (a finer chain): steer
            # by the rod's clamp where it describes the rest shapes better, or stop.
            # Otherwise the model that steers is good enough, and the loop, maybe only slow
            # (seen at 0.38 mm on a plant equal to the model), goes on.
            if not self._switch_to_rod(measured, poses, min(nominal, error)):
                self._end_identification(poses, measured)

    def _end_identification(self, poses: np.ndarray, measured: np.ndarray) -> None:
        """No model to steer by: hold the poses where the loop stalled, and the runner's stall
        rule ends the stage. A stalled loop that is kept going can drift (seen on
        the frictionless chain after a hold: 1.6 mm into a snap, 37 mm); a refinement, if on and
        the error is above its `refine_mm`, starts at the next stall instead."""
        self._rounds_left = 0
        if not self._may_refine(self._error(measured)):
            self._held = np.array(poses, float)

    def _start_refinement(self, measured: np.ndarray, poses: np.ndarray) -> np.ndarray:
        self._refined = True
        self._error_before_refining = self._error(measured)
        refiner = self._relaxed_newton(self._refine_settings(), self._refine_seed)
        self._refiner = refiner
        goal = self._internal[-1].poses if self._refine_from_goal and self._internal else None
        self._refining = refiner.run(measured, poses, self._desired, start_at=goal)
        try:
            return next(self._refining)
        except StopIteration:  # not even one relaxation fits in the time left: the loop goes on
            self._refining = None
            return self.inner.plan(measured, poses, self._desired)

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
        improved for `HANDOVER_STEPS` control steps (a plant unlike the model: the goal poses
        are not its best, the closed loop has to find them, and the runner ends a last stage
        that makes no progress for 1 s). Not while the cable may have left the planned branch:
        the replan test decides that first."""
        error = self._error(measured)
        if not self._on_branch:  # maybe off the planned branch: the replan test decides first
            self._no_better = 0
        elif error < self._best_final:
            self._best_final, self._no_better = error, 0
        else:
            self._no_better += 1
        if self._no_better >= HANDOVER_STEPS:
            return True
        if self._track is None:
            return False
        gap = mean_point_distance(self._track.points, self._goal_eq.points)
        return gap < self.handover

    def _move_allowed(self, eq, target: np.ndarray) -> bool:
        """May the model's cable go from `eq` to the model poses `target`: the path's edge
        checks (no snap, no fold, slack, in the workspace), limits relaxed to `eq`'s own."""
        return self.checks.edge(eq, target, self.checks.limits(eq, eq), fine=False)[1] is None

    def _left_branch(self, measured: np.ndarray, poses: np.ndarray) -> bool:
        """Follow the model along the commanded poses; True when the measured cable is on
        another branch (it snapped, or a mismatched plant went elsewhere).

        Far from the model's shape (mean > `replan_mm`) is not enough: a finer or mismatched
        cable can hold the same branch 10 mm away from the model (seen on the MuJoCo chain in
        an S shape). The test is where the measured shape settles on the model: on the tracked
        branch, nothing to do; elsewhere, replan from there. It runs at most every
        `SETTLE_EVERY` control steps while the shapes stay far apart, and a replan needs two
        tests in a row that agree, or one after a relaxation (:meth:`_test_relaxed`). With no
        replan left the test decides nothing: the cable counts as on the branch (the last
        leg's hand-over may go by its error)."""
        try:
            if self._track is None:
                self._track = self._model_start(measured, poses)
            else:
                model_poses = self._to_model(poses)
                self._track = self.model.solve(model_poses, self._track.theta, self._track.mu)
        except EquilibriumNotFound:
            self._track = None
            self._relaxed_elsewhere, self._settled = False, None
            return False
        if not self._replans_left():
            self._relaxed_elsewhere, self._settled, self._on_branch = False, None, True
            return False
        if self._relaxed_elsewhere:  # a relaxation settled it on another branch (`_settled`)
            self._relaxed_elsewhere, self._on_branch = False, False
            return True
        far = mean_point_distance(measured, self._track.points)
        self._since_settle += 1
        if far <= self.replan:
            self._on_branch = True
            return False
        if self._since_settle < SETTLE_EVERY:
            return False
        self._since_settle = 0
        try:
            settled = self._model_start(measured, poses)
        except EquilibriumNotFound:
            return False
        previous, self._settled = self._settled, None
        self._on_branch = self.checks.same_branch(settled, self._track)
        if self._on_branch:
            return False
        self._settled = settled
        # Twice in a row on the same other branch: not a cable caught in the middle of a snap.
        return previous is not None and self.checks.same_branch(previous, settled)

    def _replans_left(self) -> bool:
        return self._diag["route_replans"] < self.max_replans

    def _replan_from(self, measured: np.ndarray, poses: np.ndarray) -> bool:
        """Search again from the measured shape and the current poses; True if a new path was
        found (then followed to its end)."""
        self._diag["route_replans"] += 1
        t0 = time.perf_counter()
        start = self._settled if self._settled is not None else self._model_start(measured, poses)
        self._settled = None
        plan, method = self.search.search(start, self._goal_eq)
        self._diag["route_plan_time_s"] += time.perf_counter() - t0
        self._track = start
        if plan is None:
            self._diag["route_failures"].append(f"replan: {method}")
            return False
        self._diag["route_replan_methods"].append(method)
        self._internal = self._stages_from(plan, self._desired, self._lam)
        self._cursor = 0
        self._relaxed_at, self._relaxed = -1, set()
        self._closed_stage = None
        self._replanned = True
        return True


def mm_or_none(metres: float) -> float | None:
    """Metres as mm to 0.1 um for the diagnostics (JSON), None where not finite."""
    return round(metres * 1e3, 4) if math.isfinite(metres) else None
