"""The route planner's last resort where its closed loop stalls: Newton steps on the *relaxed*
cable (see :mod:`mjcable.planners.route`, "Refinement").

On a table with friction the closed loop drags the cable: the shape it measures lags behind the
cable's equilibrium at the commanded poses, the loop stalls 1-2 mm from the goal and the shape
still changes once the grippers stop (seen on the default MuJoCo chain at friction 0.3: 1.27 mm
at the stall, 1.76 mm after the runner's 1 s settle). A small dither of the grippers about fixed
poses lets the cable slide to its equilibrium there (measured at friction 0.3: six decaying
cycles of 5 mm and 0.01 rad left five cables 0.02-0.26 mm from the frictionless chain's shape
at the same poses; two of them had been 0.96 and 1.0 mm from it before), and the relaxed
shape is what the model predicts: a function of the poses again, not of the way there.

:class:`RelaxedNewton` alternates: dither about the poses and measure the relaxed shape; a
Gauss-Newton step on the model's Jacobian, Broyden-updated from the relaxed shapes measured so
far, inside a trust region; move there at the step bound and relax. A step that lowered the
relaxed error is kept and the region grows; otherwise the grippers go back, the cable is relaxed
there again (friction makes that no exact reset: seen 11.4 mm, then 15.7 mm at the same poses)
and the region shrinks. A relaxation that moves the cable farther than `leave_m` (the route
planner's `replan_mm`) has taken it off its branch and ends the refinement there. It ends at the
last kept poses, within a budget of control steps (the
runner ends a stage after its timeout, busy or not). On a frictionless plant where the loop has
converged, the first step is its own fixed point, close to zero, and it ends after the first
relaxation.

It is a generator: each ``send(measured)`` returns the next commanded poses (the model frame is
the caller's); it ends with the last kept poses and their relaxed error as StopIteration's value.
"""

from __future__ import annotations

from collections.abc import Callable, Generator
from dataclasses import dataclass

import numpy as np

from mjcable.cables.shape_model import ElasticaModel, Equilibrium, EquilibriumNotFound
from mjcable.core.metrics import mean_point_distance
from mjcable.planners import PlannerContext

#: Dither cycles per relaxation; their amplitude falls linearly (to 1/12), and each cycle's period
#: with it (the same peak speed): a small dither relaxes the last millimetres better (measured
#: at friction 0.3 on tasks made for the chain, at their generating poses: 2 mm cycles left
#: 0.01-0.04 mm where 5 mm ones left 0.03-0.17 mm) and costs less time; the large first
#: cycles relax a large offset faster.
RELAX_CYCLES = 12
#: Held still after a dither before the shape is read, s.
RELAX_HOLD_S = 0.5
#: Peak dither speed, as a fraction of the velocity bound.
DITHER_SPEED = 0.9


@dataclass(frozen=True)
class RefineSettings:
    amplitude_m: float  # dither amplitude of each translation, m
    amplitude_rad: float  # of each angle, rad
    iterations: int  # Newton steps at most
    radius: float  # first trust radius, scaled pose units (1 rad, or L/2 of translation)
    budget_steps: int  # no relaxation or step is started that could end past this many steps
    leave_m: float  # a relaxation moving the cable farther than this (mean) ends it, m


Poses = np.ndarray
Manoeuvre = Generator[Poses, np.ndarray, tuple[Poses, float]]


class RelaxedNewton:
    """One refinement from `poses` toward `desired`; drive it with :meth:`run`."""

    def __init__(
        self,
        context: PlannerContext,
        model: ElasticaModel,
        settings: RefineSettings,
        scale: np.ndarray,
        to_model: Callable[[Poses], Poses],
        rng: np.random.Generator,
        check: Callable[[Equilibrium, Poses], bool],
    ):
        self.context, self.model, self.settings = context, model, settings
        self.free = np.asarray(context.dof, bool).ravel()
        self.scale = np.asarray(scale, float)[self.free]
        self.to_model = to_model
        self.rng = rng
        self.check = check  # may the model's cable go from this equilibrium to these poses?
        self.bound = context.step_bound
        self.errors_mm: list[float] = []  # relaxed mean error after each relaxation
        self._steps = 0  # control steps so far
        self.left = False  # the last relaxation took the cable off its branch
        #: Where the first relaxation was: "goal" (the `start_at` poses) or "stall".
        self.started_at: str | None = None
        #: The model's equilibrium at the last relaxed shape (fills occluded points meanwhile).
        self.eq: Equilibrium | None = None
        self.cycles_run = 0  # dither cycles of the last relaxation (others: refused, skipped)

    def _error(self, measured: np.ndarray, desired: np.ndarray) -> float:
        return mean_point_distance(measured, desired)

    def run(
        self,
        measured: np.ndarray,
        poses: Poses,
        desired: np.ndarray,
        start_at: Poses | None = None,
    ) -> Manoeuvre:
        """From the cable `measured` at `poses`; with `start_at`, the first relaxation is
        there (the planned goal poses, where the model's equilibrium is the desired shape),
        not at `poses`, if the model's cable may get there and the move fits the budget."""
        s = self.settings
        self._steps = 0
        g = np.array(poses, float)
        if self.relax_steps() > s.budget_steps:  # not even one relaxation fits
            return g, self._error(measured, desired)
        if start_at is not None and not np.array_equal(start_at, g):
            target = np.array(start_at, float)
            try:
                here = self.model.solve_from_points(self.to_model(g), measured)
                allowed = self.check(here, self.to_model(target))
            except EquilibriumNotFound:
                allowed = False
            cost = self._move_steps(g, target) + self.relax_steps()
            if allowed and cost <= s.budget_steps:
                measured = yield from self._move(g, target, measured)
                g = target
                self.started_at = "goal"
        self.started_at = self.started_at or "stall"
        before = measured
        measured = yield from self.relax(g, measured)
        error = self._error(measured, desired)
        self.errors_mm.append(error * 1e3)
        if self._left(before, measured):
            return g, error
        try:
            self.eq = self.model.solve_from_points(self.to_model(g), measured)
            jac = self.model.jacobian(self.eq)[:, self.free]
        except (EquilibriumNotFound, np.linalg.LinAlgError):
            return g, error
        radius = s.radius
        for _ in range(s.iterations):
            residual = (measured - desired).ravel()
            try:
                dx = np.linalg.lstsq(jac, -residual, rcond=1e-8)[0]
            except np.linalg.LinAlgError:
                break
            size = float(np.abs(dx * self.scale).max())
            if size < 1e-4:  # the model's own fixed point: nothing left to correct
                break
            if size > radius:
                dx *= radius / size
            target = self._slack_target(g, dx, self.eq)
            if target is None:
                break
            # There and back (if refused), each with a relaxation: it must fit in the budget.
            cost = 2 * (self._move_steps(g, target) + self.relax_steps())
            if self._steps + cost > s.budget_steps:
                break
            dx = (target - g).ravel()[self.free]
            moved = yield from self._move(g, target, measured)
            trial = yield from self.relax(target, moved)
            trial_error = self._error(trial, desired)
            self.errors_mm.append(trial_error * 1e3)
            if self._left(moved, trial):
                return target, trial_error
            # Broyden's update along the step, from two relaxed shapes.
            change = (trial - measured).ravel()
            jac += np.outer(change - jac @ dx, dx) / float(dx @ dx)
            if trial_error < error:  # accepted: the trust region grows
                g, measured, error = target, trial, trial_error
                radius = min(2.0 * radius, 4.0 * s.radius)
                try:  # the model's state at the new poses, for the next checks
                    self.eq = self.model.solve_from_points(self.to_model(g), measured)
                except EquilibriumNotFound:
                    pass
            else:  # refused: back to the best poses, relaxed again, in a smaller region
                radius *= 0.5
                back = yield from self._move(target, g, trial)
                measured = yield from self.relax(g, back)
                error = self._error(measured, desired)
                self.errors_mm.append(error * 1e3)
        return g, error

    def _left(self, before: np.ndarray, after: np.ndarray) -> bool:
        """A relaxation that moved the cable farther (mean) than `leave_m` has taken it off
        the branch it was on (seen: 47 mm, a snap): the refinement ends there."""
        self.left = mean_point_distance(after, before) > self.settings.leave_m
        return self.left

    def _move_steps(self, start: Poses, target: Poses) -> int:
        moving = self.bound > 0
        change = np.abs(target - start)[moving]
        return int(np.ceil(float(np.max(change / self.bound[moving])))) if change.size else 0

    def relax_steps(self) -> int:
        """Control steps of one relaxation (:meth:`relax`) with every dither cycle run."""
        return sum(self._cycle_steps(c) for c in range(RELAX_CYCLES)) + self._hold_steps()

    def _scale(self, cycle: int) -> float:
        """The amplitude of dither cycle `cycle`, as a fraction of the full one."""
        return 1.0 - cycle / RELAX_CYCLES

    def _cycle_steps(self, cycle: int) -> int:
        """Control steps of dither cycle `cycle`: its period shrinks with its amplitude."""
        left = RELAX_CYCLES - cycle  # in whole numbers: no round-off up to the next step
        return max(2, -(-self._period_steps() * left // RELAX_CYCLES))

    def _amplitude(self) -> np.ndarray:
        """(2, 3) dither amplitude per coordinate, zero where the setup fixes it."""
        s = self.settings
        dof = np.asarray(self.context.dof, bool)
        return np.where(dof, [[s.amplitude_m, s.amplitude_m, s.amplitude_rad]] * 2, 0.0)

    def _period_steps(self) -> int:
        dof = np.asarray(self.context.dof, bool)
        amplitude = self._amplitude()
        eta = np.asarray(self.context.eta, float).reshape(2, 3)
        period = float(np.max(2.0 * np.pi * amplitude[dof] / (DITHER_SPEED * eta[dof])))
        return max(2, int(np.ceil(period / self.context.dt)))

    def _hold_steps(self) -> int:
        return max(1, round(RELAX_HOLD_S / self.context.dt))

    # ------------------------------------------------------------------------------------------
    def _move(self, start: Poses, target: Poses, measured: np.ndarray):
        """Straight from `start` to `target`, every coordinate at most its step bound."""
        change = target - start
        steps = self._move_steps(start, target)
        for k in range(1, steps + 1):
            self._steps += 1
            measured = yield start + change * (k / steps)
        return measured

    def relax(self, base: Poses, measured: np.ndarray):
        """Dither about `base`, one random direction per cycle, the amplitude (and the period)
        falling linearly to 1/12; hold; the measured shape. An amplitude that `check` refuses (the
        model's cable would snap, fold or go taut) is halved, up to four times, else that cycle
        is skipped (a taut cable may allow none). :attr:`cycles_run` counts the cycles
        dithered."""
        amplitude = self._amplitude()
        try:
            eq = self.model.solve_from_points(self.to_model(base), measured)
        except EquilibriumNotFound:
            eq = None
        self.cycles_run = 0
        for cycle in range(RELAX_CYCLES):
            direction = amplitude * self.rng.uniform(-1.0, 1.0, (2, 3)) * self._scale(cycle)
            offset = self._slack_offset(base, direction, eq)
            if offset is None:
                continue
            self.cycles_run += 1
            steps = self._cycle_steps(cycle)
            for k in range(1, steps + 1):
                self._steps += 1
                measured = yield base + offset * np.sin(2.0 * np.pi * k / steps)
        for _ in range(self._hold_steps()):
            self._steps += 1
            measured = yield base.copy()
        return measured

    def _slack_target(self, g: Poses, dx: np.ndarray, eq: Equilibrium) -> Poses | None:
        """`g` moved by `dx`, halved (up to four times) until `check` lets the model's cable
        get there from `eq` (no snap, no fold, slack: the route planner's edge checks); None if
        it never does."""
        for _ in range(5):
            target = g.copy()
            target.ravel()[self.free] += dx
            if self.check(eq, self.to_model(target)):
                return target
            dx = 0.5 * dx
        return None

    def _slack_offset(self, base: Poses, offset: Poses, eq: Equilibrium | None) -> Poses | None:
        """`offset`, halved (up to four times) until `check` lets the model's cable get to
        both `base` + `offset` and `base` - `offset` from `eq`; None if it never does."""
        if eq is None:
            return None
        for _ in range(5):
            if all(self.check(eq, self.to_model(base + sign * offset)) for sign in (1.0, -1.0)):
                return offset
            offset = 0.5 * offset
        return None
