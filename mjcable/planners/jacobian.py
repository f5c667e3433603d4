"""The `jacobian` planner: model-free shape servoing on a deformation Jacobian learnt online.

The family the paper compares itself with (its Table 4; Navarro-Alarcon et al., IEEE T-RO 2016;
Yu et al., ICRA 2022). No shape model at all: the planner learns J = d(points)/d(poses)
(2N x 6; only the setup's free columns, the fixed ones stay zero) from the measured motion and
servos the measured shape to the current profile of Algorithm 1 (the base class's profiles).
It works in scaled pose coordinates x = dg / (eta dt), one step's bound, so that metres and
radians are weighed alike (as :func:`~mjcable.planners.bounded_step` does).

1. **Exploration.** The first control steps excite each free coordinate in turn with a doublet:
   `explore_steps` steps of `explore_fraction` of its bound up, twice as many down, as many up
   again, ending exactly where it started. Its column is the least-squares slope of the shape
   change against the offset, the change counted from the shape at the start of that doublet
   (so what the previous doublet left ringing does not leak in). The slope reads a dynamic
   cable's lag as a smaller gain: the estimate is rough on the slow, long BIDeform cable.
2. **Broyden updates.** Afterwards the secant over the last `window` steps, dc = c_k - c_{k-w}
   and x = x_k - x_{k-w}, updates J by the rank-one step

       J += rate * (dc - J x) x^T / (x^T x).

   A dynamic cable lags its grippers by a few control periods, so a secant only measures J
   while the grippers move steadily: the update is made only when each of the last
   `steady_steps` steps is within `steady_tol` of their mean step (scaled norm; once the
   motion has been steady that long the cable's transient has died down and the response
   to a constant velocity is J times it), and the window's motion |x| is at least
   `min_motion` steps' worth (below it the shape change is mostly the cable's own ringing).
   `rate` < 1 damps what gets through. On a quasi-static cable an update is exact up to J's
   change over the window.
3. **Refresh.** Broyden corrects J only along the directions the grippers move in, so on a
   long path the other columns go stale. Each time the measured shape has moved `refresh_mm`
   (mean point distance) from where J was last explored, the planner holds still for
   `refresh_hold` steps and explores the next column afresh (round robin): 0.3 s each, well
   inside the runner's 1 s stall window.
4. **Control.** The bounded damped least-squares step toward the profile,
   ``bounded_step(context, J, gain * (measured - profile), reg)``, with the gain schedule of
   the `equilibrium` planner: `gain` at the profile rising linearly with the mean error to
   `far_gain` at `far_mm` and beyond.
5. **Limits** that a learnt Jacobian knows nothing of: it sees a taut cable's stretch as a
   small shape change like any other and would pull on. The control step holds the grippers,
   to first order in its step, within `max_span` times the cable's length (N - 1) l_s, and the
   measured polygon's length within `max_stretch` of the cable's, its change predicted
   through J; a limit the step would break becomes a stiff row that holds its linearised
   value at the limit. An exploration never pulls a taut cable (:meth:`_explore_step`).

The defaults were chosen on the shipped tasks on the mass-spring cable, where the outcome of a
few tasks turns on them (`explore_steps` most of all).

:meth:`JacobianPlanner.observe` is the estimator alone (one measured shape and the poses it was
measured at), so tests can drive it with poses of their own once the exploration is done.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np

from mjcable.errors import ConfigError
from mjcable.planners import PlannerContext, bounded_step
from mjcable.planners.base import Planner
from mjcable.planners.boxls import ActiveSetMemory


class JacobianPlanner(Planner):
    """Shape servoing on a Jacobian estimated online (see the module docstring).

    Options (keyword arguments, ``RunConfig.planner_options``; steps are control periods):

    - ``explore_steps`` (5): steps of each leg of a doublet (4 legs' worth per doublet).
    - ``explore_fraction`` (1.0): each exploration step, as a fraction of its bound eta * dt.
    - ``window`` (10): steps the Broyden secant spans.
    - ``steady_steps`` (30), ``steady_tol`` (0.3): how long and how evenly the grippers must
      have moved for a secant to count.
    - ``min_motion`` (2.0): smallest scaled motion over the window that updates J.
    - ``rate`` (0.5): fraction of the Broyden correction applied, in (0, 1].
    - ``refresh_mm`` (15.0; 0 never): shape motion after which the next column is explored
      afresh; ``refresh_hold`` (10): steps held still before such a doublet.
    - ``gain`` (0.01), ``far_gain`` (0.05), ``far_mm`` (5.0): the fraction of the error a step
      aims to correct, at the profile and from `far_mm` of mean error on.
    - ``reg`` (1e-2): Levenberg-Marquardt damping of the step, relative to J's mean squared
      column norm in scaled units.
    - ``max_span`` (1.0), ``max_stretch`` (1e-3): the limits, as fractions of the length.
    """

    def __init__(
        self,
        context: PlannerContext,
        *,
        explore_steps: int = 5,
        explore_fraction: float = 1.0,
        window: int = 10,
        steady_steps: int = 30,
        steady_tol: float = 0.3,
        min_motion: float = 2.0,
        rate: float = 0.5,
        gain: float = 0.01,
        far_gain: float = 0.05,
        far_mm: float = 5.0,
        reg: float = 1e-2,
        max_span: float = 1.0,
        max_stretch: float = 1e-3,
        refresh_mm: float = 15.0,
        refresh_hold: int = 10,
    ):
        _whole("explore_steps", explore_steps, 1)
        _whole("window", window, 1)
        _whole("steady_steps", steady_steps, 1)
        _number("steady_tol", steady_tol, 0.0, math.inf, closed=True)
        _number("explore_fraction", explore_fraction, 0.0, 1.0)
        _number("rate", rate, 0.0, 1.0)
        _number("gain", gain, 0.0, 1.0)
        _number("far_gain", far_gain, 0.0, 1.0)
        if far_gain < gain:
            raise ConfigError(f"planner far_gain: expected >= gain ({gain}), got {far_gain}")
        _number("far_mm", far_mm, 0.0, math.inf)
        _number("min_motion", min_motion, 0.0, math.inf, closed=True)
        _number("reg", reg, 0.0, math.inf, closed=True)
        _number("max_span", max_span, 0.0, 1.0)
        _number("max_stretch", max_stretch, 0.0, 0.05, closed=True)
        _number("refresh_mm", refresh_mm, 0.0, math.inf, closed=True)
        _whole("refresh_hold", refresh_hold, 0)
        self.context = context
        self.explore_steps, self.explore_fraction = int(explore_steps), float(explore_fraction)
        self.window, self.min_motion, self.rate = int(window), float(min_motion), float(rate)
        self.steady_steps, self.steady_tol = int(steady_steps), float(steady_tol)
        self.gain, self.far_gain, self.far = float(gain), float(far_gain), far_mm * 1e-3
        self.reg = float(reg)
        # One per problem solved each step: the step, and the step with limit rows added.
        self._bounds_held = ActiveSetMemory()
        self._bounds_held_limited = ActiveSetMemory()
        self.refresh = refresh_mm * 1e-3
        self.refresh_hold = int(refresh_hold)
        length = context.l_s * (context.n - 1)
        self.max_span = max_span * length
        self.max_length = length * (1.0 + max_stretch)  # of the measured polygon
        # How far an exploration may pull a taut cable: more than a sideways doublet does (to
        # second order: 2e-6 of the length at the default amplitude), far less than one step
        # (a straight MuJoCo chain pulled 0.3 mm apart breaks its grasp).
        self.span_slack = 1e-5 * length
        self.bound = context.step_bound.ravel()  # (6,) eta * dt, 0 where fixed
        self.free = self.bound > 0
        self.reset(np.zeros((context.n, 2)), np.zeros((2, 3)))

    # -- estimator ---------------------------------------------------------------------------

    def reset(self, measured: np.ndarray, poses: np.ndarray) -> None:
        c = np.asarray(measured, float).ravel().copy()
        g = np.asarray(poses, float).ravel().copy()
        span = max(self.window, self.steady_steps) + 1
        self.history: deque[tuple[np.ndarray, np.ndarray]] = deque([(c, g)], span)
        self.jac_scaled = np.zeros((2 * self.context.n, int(self.free.sum())))
        self.updates = 0
        self.explored = 0
        self.explorations = 0
        self.next_refresh = 0
        self._start_exploration(c, g, list(range(int(self.free.sum()))))

    def _start_exploration(
        self, c: np.ndarray, g: np.ndarray, columns: list[int], hold: int = 0
    ) -> None:
        """Queue one doublet per column: (column, scaled offset from `g`, last step), after
        `hold` steps at `g` (the shape at the end of the hold is the doublet's reference)."""
        legs = [1.0] * self.explore_steps + [-1.0] * (2 * self.explore_steps)
        legs += [1.0] * self.explore_steps
        self.queue: deque[tuple[int, float, bool]] = deque()
        if hold:
            self.queue.extend([(columns[0], 0.0, False)] * (hold - 1) + [(-1, 0.0, True)])
        for j in columns:
            levels = np.cumsum(legs) * self.explore_fraction
            levels[-1] = 0.0  # back exactly where it started
            self.queue.extend((j, float(v), k == len(legs) - 1) for k, v in enumerate(levels))
        self.exploring = bool(self.queue)
        self.current: tuple[int, float, bool] | None = None  # the step commanded last
        self.origin, self.reference, self.explored_shape = g, c, c
        self.sums = (np.zeros(self.jac_scaled.shape[0]), 0.0)
        self.explorations += 1

    def observe(self, measured: np.ndarray, poses: np.ndarray) -> None:
        """Learn from one measured shape (N, 2) at these poses (2, 3): an exploration sample
        while exploring (each column is fitted once its doublet is done), a Broyden update
        after."""
        c = np.asarray(measured, float).ravel().copy()
        g = np.asarray(poses, float).ravel().copy()
        self.history.append((c, g))
        if self.exploring:
            self._explore_sample(c)
            return
        if len(self.history) < self.history.maxlen:
            return
        xs = np.array([h[1][self.free] / self.bound[self.free] for h in self.history])
        steps = np.diff(xs[-self.steady_steps - 1 :], axis=0)
        mean = steps.mean(axis=0)
        if np.linalg.norm(steps - mean, axis=1).max() > self.steady_tol * np.linalg.norm(mean):
            return  # not a steady motion: the cable's response still carries its dynamics
        x = xs[-1] - xs[-self.window - 1]
        xx = float(x @ x)
        if math.sqrt(xx) < max(self.min_motion, 1e-12):
            return
        dc = c - self.history[-self.window - 1][0]
        self.jac_scaled += self.rate * np.outer(dc - self.jac_scaled @ x, x) / xx
        self.updates += 1

    def _explore_sample(self, c: np.ndarray) -> None:
        """One coordinate is off its start at a time: its column is the least-squares slope of
        the shape change against its offset, the change counted from the shape at the start of
        its own doublet (so what the previous doublet left ringing or bent does not leak in)."""
        if self.current is None:
            return
        j, level, last = self.current
        sxc, sxx = self.sums
        self.sums = (sxc + level * (c - self.reference), sxx + level * level)
        if last:
            if j >= 0 and self.sums[1] > 0:  # (a doublet the span limit blocked keeps J)
                self.jac_scaled[:, j] = self.sums[0] / self.sums[1]
            self.sums = (np.zeros_like(sxc), 0.0)
            self.reference = c
            self.exploring = bool(self.queue)
        self.current = None

    @property
    def jacobian(self) -> np.ndarray:
        """The current estimate of d(points)/d(poses), (2N, 6); zero in the fixed columns."""
        jac = np.zeros((2 * self.context.n, 6))
        jac[:, self.free] = self.jac_scaled / self.bound[self.free]
        return jac

    def condition(self) -> float:
        """Condition number of the estimate's free columns in units of one step's bound."""
        if not self.free.any():
            return 1.0
        s = np.linalg.svd(self.jac_scaled, compute_uv=False)
        return float(s[0] / s[-1]) if s[-1] > 0 else math.inf

    # -- control -----------------------------------------------------------------------------

    def plan(self, measured: np.ndarray, poses: np.ndarray, profile: np.ndarray) -> np.ndarray:
        measured, poses = np.asarray(measured, float), np.asarray(poses, float)
        self.observe(measured, poses)
        if not self.free.any():
            return poses.copy()
        moved = np.linalg.norm(measured - self.explored_shape.reshape(-1, 2), axis=1).mean()
        if not self.exploring and self.refresh > 0 and moved > self.refresh:
            # Far from where J was last explored: explore the next column afresh (one at a
            # time, so that the pause stays well inside the runner's stall window).
            j, self.next_refresh = self.next_refresh, (self.next_refresh + 1) % self.free.sum()
            self._start_exploration(
                measured.ravel().copy(), poses.ravel().copy(), [j], self.refresh_hold
            )
        if self.exploring:
            return self._explore_step(poses)
        error = measured - profile
        closeness = min(1.0, float(np.linalg.norm(error, axis=1).mean()) / self.far)
        residual = (self.gain + (self.far_gain - self.gain) * closeness) * error.ravel()
        jac = self.jacobian
        dg = bounded_step(self.context, jac, residual, self.reg, self._bounds_held)
        # The limits (module docstring, 5.): each one the step would break becomes a stiff row.
        limits = [
            (*_span(poses.ravel()), self.max_span),
            (*_stretch(measured, jac), self.max_length),
        ]
        active: list[int] = []
        for _ in limits:
            broken = [
                k
                for k, (value, grad, limit) in enumerate(limits)
                if k not in active and value + grad @ dg.ravel() > limit
            ]
            if not broken:
                break
            active += broken
            weight = 1e3 * math.sqrt(self.context.n)
            rows = np.array([weight * limits[k][1] for k in active])
            augmented = np.vstack([jac, rows])
            # The stiff rows would also set bounded_step's relative damping: scale `reg` back so
            # that the damping stays what J alone gives.
            scale = _column_scale(augmented[:, self.free] * self.bound[self.free])
            reg = self.reg * _column_scale(self.jac_scaled) / max(scale, 1e-300)
            excess = [weight * (limits[k][0] - limits[k][2]) for k in active]
            dg = bounded_step(
                self.context,
                augmented,
                np.append(residual, excess),
                reg,
                self._bounds_held_limited,
            )
        return poses + dg

    def _explore_step(self, poses: np.ndarray) -> np.ndarray:
        """The next exploration pose. A step that would part the grippers by more than 1e-5 of
        the length beyond both `max_span` and the span the exploration started from is not
        taken: a taut cable is explored sideways (which changes the span to second order
        only), in rotation and inward, never pulled. The slope is fitted to the offsets
        actually commanded."""
        self.explored += 1
        j, level, last = self.queue.popleft()
        target = self.origin.copy()
        if level:
            i = int(np.flatnonzero(self.free)[j])
            target[i] += level * self.bound[i]
            if _span(target)[0] > max(self.max_span, _span(self.origin)[0]) + self.span_slack:
                target[i] = poses.ravel()[i]
            level = (target[i] - self.origin[i]) / self.bound[i]
        self.current = (j, level, last)
        step = target - poses.ravel()
        if np.all(np.abs(step) <= self.bound * (1.0 + 1e-12)):
            return target.reshape(2, 3)  # exactly the doublet's level: it ends where it began
        return poses + np.clip(step, -self.bound, self.bound).reshape(2, 3)

    def diagnostics(self) -> dict[str, Any]:
        return {
            "jacobian_exploration_steps": self.explored,
            "jacobian_explorations": self.explorations,
            "jacobian_broyden_updates": self.updates,
            "jacobian_condition": self.condition(),
        }


def _span(poses: np.ndarray) -> tuple[float, np.ndarray]:
    """The distance between the grippers and its gradient (6,) in the pose coordinates."""
    d = poses[3:5] - poses[0:2]
    span = float(np.linalg.norm(d))
    u = d / max(span, 1e-12)
    grad = np.zeros(6)
    grad[0:2], grad[3:5] = -u, u
    return span, grad


def _stretch(measured: np.ndarray, jac: np.ndarray) -> tuple[float, np.ndarray]:
    """The measured polygon's length and its predicted gradient (6,) in the poses, through J."""
    d = np.diff(measured, axis=0)
    lengths = np.linalg.norm(d, axis=1)
    u = d / np.maximum(lengths, 1e-12)[:, None]
    dlen = np.zeros_like(measured)  # d(sum of lengths)/d(points)
    dlen[:-1] -= u
    dlen[1:] += u
    return float(lengths.sum()), dlen.ravel() @ jac


def _column_scale(scaled: np.ndarray) -> float:
    """Mean squared column norm, as bounded_step's relative damping takes it."""
    return float(np.mean(np.sum(scaled * scaled, axis=0)))


def _whole(name: str, value: Any, low: int) -> None:
    """ConfigError naming the option unless `value` is a whole number >= low."""
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ConfigError(f"planner {name}: expected a whole number >= {low}, got {value!r}")


def _number(name: str, value: Any, low: float, high: float, closed: bool = False) -> None:
    """ConfigError naming the option unless `value` is a finite number in (low, high] (with
    `closed`: [low, high])."""
    ok = (
        not isinstance(value, bool)
        and isinstance(value, (int, float))
        and math.isfinite(value)
        and (low <= value if closed else low < value)
        and value <= high
    )
    if not ok:
        above = f"{'>=' if closed else '>'} {low:g}"
        expected = above if math.isinf(high) else f"{above} and <= {high:g}"
        raise ConfigError(f"planner {name}: expected a number {expected}, got {value!r}")
