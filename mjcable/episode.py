"""One run of a task on a plant, stepped from outside: the runner's loop without the planner.

:class:`Episode` holds the plant, the stages and the log. Whoever drives it (the runner with a
planner, :mod:`mjcable.envs` with an agent) calls :meth:`Episode.begin` (build the plant, let the
cable settle at the initial poses), :meth:`Episode.set_profiles` (the stages), then
:meth:`Episode.step` with a pose change each control period until :attr:`Episode.done`, and
:meth:`Episode.summary` at the end. Both drivers go through the same arithmetic (the commanded
poses plus the pose change), so a planner's steps give the same numbers either way.

The rules are the runner's (:mod:`mjcable.runner`): a stage ends when the mean point error to
its profile is below `stage_tol_mm` (the last one: `final_tol_mm`), when the planner has stalled
(:class:`Stall`), or after `stage_timeout_s`; after the last stage the cable settles for
`settle_s`; a point moving faster than `max_point_speed`, non-finite points and the time limits
raise :class:`~mjcable.errors.RunFailure`.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from mjcable import __version__
from mjcable.core.metrics import point_errors, shape_metrics
from mjcable.core.task import Task
from mjcable.errors import ConfigError, RunFailure
from mjcable.planners import PlannerContext
from mjcable.plants import make_plant

_add_reduce = np.add.reduce

#: Longest single plant move: longer holds (settle phases) are cut into pieces of this length,
#: so the time limits are checked however long the hold is.
MAX_MOVE_S = 1.0


def planner_context(task: Task, config: Any) -> PlannerContext:
    """What a planner may know of `task` run with `config` (a
    :class:`~mjcable.runner.RunConfig`): the task's cable and setup, the control period, the
    velocity bounds and the stage timeout."""
    return PlannerContext.from_task(
        task,
        eta=np.asarray(config.eta, float),
        dt=config.dt,
        stage_timeout_s=config.stage_timeout_s,
    )


@dataclass
class RunLog:
    """Time series of one run, for plots (kept out of result.json, written to log.npz)."""

    t: list[float] = field(default_factory=list)
    stage: list[int] = field(default_factory=list)
    e_mean: list[float] = field(default_factory=list)  # to the desired shape, m
    e_max: list[float] = field(default_factory=list)  # Euclidean, m
    e_profile: list[float] = field(default_factory=list)  # mean, to the current profile, m
    poses: list[np.ndarray] = field(default_factory=list)

    def record(self, t: float, stage: int, shape, desired, profile, poses) -> None:
        # point_errors (np.linalg.norm(axis=1)) and mean() spelt out: the same ufuncs on the
        # same arrays (the same numbers) without their wrappers, which cost more than the work.
        diff = np.subtract(shape, desired)
        d = np.sqrt(_add_reduce(np.multiply(diff, diff, out=diff), axis=1))
        self.t.append(t)
        self.stage.append(stage)
        self.e_mean.append(float(_add_reduce(d)) / d.size)
        self.e_max.append(float(d.max()))
        diff = np.subtract(shape, profile)
        e = np.sqrt(_add_reduce(np.multiply(diff, diff, out=diff), axis=1))
        self.e_profile.append(float(_add_reduce(e)) / e.size)
        self.poses.append(np.array(poses, float).ravel())

    def arrays(self) -> dict[str, np.ndarray]:
        return {
            "t": np.array(self.t),
            "stage": np.array(self.stage),
            "e_mean": np.array(self.e_mean),
            "e_max": np.array(self.e_max),
            "e_profile": np.array(self.e_profile),
            "poses": np.array(self.poses).reshape(-1, 6),
        }


class Stall:
    """True once, over the last `window` seconds, the tracked error has improved by less than
    `fraction` of itself or by less than `floor` (m/s) times the window, *and* the poses have
    made little net progress (no coordinate moved by more than a quarter of what its velocity
    bound allows): the planner has done what it can. A planner still turning a gripper at full
    speed toward the goal is not stalled, even while the error wobbles. The absolute floor ends
    a stage whose error is already tiny but still shrinks by a few per cent a second (a cable
    on a table creeping toward the goal by micrometres a second, the grippers held still)."""

    def __init__(self, window: float, fraction: float, eta: np.ndarray, floor: float = 0.0):
        self.window, self.fraction = window, fraction
        self.floor = floor * window  # m, over one window
        self.reach = np.maximum(np.asarray(eta, float).reshape(2, 3) * window, 1e-12)
        self._reach = self.reach.ravel().tolist()
        self.history: deque[tuple[float, float, np.ndarray]] = deque()

    def reset(self) -> None:
        self.history.clear()

    def update(self, t: float, error: float, poses: np.ndarray) -> bool:
        poses = np.asarray(poses, float).ravel().tolist()  # 6 numbers: Python floats are cheaper
        history = self.history
        history.append((t, error, poses))
        if t - history[0][0] < self.window - 1e-9:
            return False
        while len(history) > 2 and t - history[1][0] >= self.window - 1e-9:
            history.popleft()
        _, old, old_poses = history[0]
        progress = max(
            abs(a - b) / r for a, b, r in zip(poses, old_poses, self._reach, strict=True)
        )
        # 1e-7 m: an improvement that small beyond the fraction is rounding, not progress.
        threshold = min((1.0 - self.fraction) * old - 1e-7, old - self.floor)
        return error > threshold and progress < 0.25


def check_step(target: np.ndarray, commanded: np.ndarray, bound: np.ndarray) -> None:
    """RunFailure unless `target` is finite (2, 3) and within `bound` of `commanded`."""
    target = np.asarray(target, float)
    if target.shape != (2, 3):
        raise RunFailure(f"planner returned invalid poses {target.tolist()}")
    # On Python floats (6 numbers; the same arithmetic as on arrays, where numpy's per-call
    # overhead would cost more than the checks).
    values = target.ravel().tolist()
    if not all(map(math.isfinite, values)):
        raise RunFailure(f"planner returned invalid poses {target.tolist()}")
    pairs = zip(values, np.ravel(commanded).tolist(), np.ravel(bound).tolist(), strict=True)
    if any(abs(a - c) - b * (1.0 + 1e-9) - 1e-15 > 0 for a, c, b in pairs):
        excess = np.abs(target - commanded) - bound * (1.0 + 1e-9) - 1e-15
        end, coord = np.unravel_index(int(np.argmax(excess)), (2, 3))
        raise RunFailure(
            f"planner broke the velocity bound or a fixed coordinate: end {end + 1} "
            f"{('x', 'y', 'phi')[coord]} moved {abs(target - commanded)[end, coord]:.3g}"
        )


class Episode:
    """One run of `task` under `config` (a :class:`~mjcable.runner.RunConfig`), stepped from
    outside. `frame_sink` receives rendered frames at `fps` (plants that can render);
    `progress` a dict at the end of every stage."""

    def __init__(
        self,
        task: Task,
        config: Any,
        *,
        progress: Callable[[dict[str, Any]], None] | None = None,
        frame_sink: Callable[[np.ndarray], None] | None = None,
        fps: float = 30.0,
    ):
        self.task, self.config = task, config
        self.wall0 = time.perf_counter()
        self.context = planner_context(task, config)
        try:
            self.plant = make_plant(config.model, task, **config.plant_options)
        except RunFailure as exc:  # e.g. a chain too coarse to lie along the initial shape
            raise ConfigError(f"--model {config.model}: {exc.reason}") from None
        self.progress, self.frame_sink, self.fps = progress, frame_sink, fps
        self.next_frame = 0.0
        self.log = RunLog()
        self.profiles: list[np.ndarray] = [task.desired]  # until set_profiles
        self.commanded = task.grasp_poses()
        self.bound = self.context.step_bound
        self.shape = task.initial.copy()
        self.stage = 0  # index of the current profile
        self.completed = 0
        self.stage_ends: list[dict[str, Any]] = []
        self.stall = Stall(
            config.stall_window_s,
            config.stall_fraction,
            np.asarray(config.eta),
            floor=config.stall_floor_mm_s * 1e-3,
        )
        self.t_start = 0.0
        self.done = False
        self.reason: str | None = None

    # ------------------------------------------------------------------------------------------
    @property
    def profile(self) -> np.ndarray:
        """The current stage's profile (N, 2)."""
        return self.profiles[min(self.stage, len(self.profiles) - 1)]

    def begin(self) -> np.ndarray:
        """Measure the initial shape, let it settle at the initial poses; the measured shape."""
        self.shape = self.plant.measure()
        self._emit_frame()
        if self.config.initial_settle_s > 0:
            self._hold(self.config.initial_settle_s)
        return self.shape

    def set_profiles(self, profiles: list[np.ndarray]) -> None:
        """The stages of the run (each (N, 2); the last is the desired shape)."""
        if not profiles:
            raise ValueError("a run needs at least one profile")
        self.profiles = [np.asarray(p, float) for p in profiles]
        self.stage = 0
        self.stall.reset()
        self.t_start = self.plant.time

    def step(self, change: np.ndarray, busy: bool = False) -> None:
        """Move the grippers by `change` (2, 3) over one control period and apply the stage
        rules; after the last stage, settle and set :attr:`done`. `busy` (the planner's
        :meth:`~mjcable.planners.base.Planner.busy`) suspends the stall rule, whose window then
        starts again. Raises RunFailure."""
        if self.done:
            raise RuntimeError("the episode is over")
        target = self.commanded + np.asarray(change, float)
        check_step(target, self.commanded, self.bound)
        profile = self.profile
        self._move(target, self.config.dt)
        self.commanded = target.copy()
        k = self.stage
        self.log.record(
            self.plant.time, k + 1, self.shape, self.task.desired, profile, self.commanded
        )
        error = self.log.e_profile[-1]
        last = k == len(self.profiles) - 1
        tol = (self.config.final_tol_mm if last else self.config.stage_tol_mm) * 1e-3
        how = None
        if error < tol:
            how = "tolerance"
        elif not busy and self.stall.update(self.plant.time, error, self.commanded):
            how = "stalled"
        elif self.plant.time - self.t_start >= self.config.stage_timeout_s:
            how = "timeout"
        if busy:
            self.stall.reset()
        if how is not None:
            self._end_stage(how)

    def fail(self, reason: str) -> None:
        """End the run without success."""
        self.reason, self.done = reason, True

    # ------------------------------------------------------------------------------------------
    def _end_stage(self, how: str) -> None:
        k = self.stage
        self.stage_ends.append(
            {
                "stage": k + 1,
                "end": how,
                "t": self.plant.time,
                "e_profile_mm": self.log.e_profile[-1] * 1e3,
            }
        )
        self.completed = k + 1
        if self.progress is not None:
            self.progress(
                {"stage": k + 1, "stages": len(self.profiles), "t": self.plant.time, "end": how}
            )
        self.stage = k + 1
        self.stall.reset()
        self.t_start = self.plant.time
        if self.stage == len(self.profiles):
            if self.config.settle_s > 0:
                self._hold(self.config.settle_s)
                n = len(self.profiles)
                self.log.record(
                    self.plant.time,
                    n,
                    self.shape,
                    self.task.desired,
                    self.profiles[-1],
                    self.commanded,
                )
            self.done = True

    def _emit_frame(self) -> None:
        render = self.plant.render if self.frame_sink is not None else None
        if render is None:
            return
        while self.plant.time + 1e-9 >= self.next_frame:
            overlays = {"desired": self.task.desired, "profile": self.profile}
            frame = render(640, 480, overlays)
            if frame is None:
                return
            self.frame_sink(frame)
            self.next_frame += 1.0 / self.fps

    def _hold(self, duration: float) -> None:
        """Hold the commanded poses for `duration`, in pieces of at most MAX_MOVE_S."""
        pieces = max(1, math.ceil(duration / MAX_MOVE_S - 1e-9))
        for _ in range(pieces):
            self._move(self.commanded, duration / pieces)

    def _move(self, poses: np.ndarray, duration: float) -> None:
        config, plant = self.config, self.plant
        plant.move(poses, duration)
        shape = plant.measure()
        if not np.isfinite(shape).all():
            raise RunFailure("diverged: the plant returned non-finite points")
        # The largest point displacement: np.linalg.norm(axis=1).max() spelt out (the same ufuncs)
        diff = np.subtract(shape, self.shape)
        speed = float(np.sqrt(_add_reduce(np.multiply(diff, diff, out=diff), axis=1)).max())
        speed /= duration
        if speed > config.max_point_speed:
            raise RunFailure(
                f"diverged: a cable point moved at {speed:.3g} m/s (limit "
                f"{config.max_point_speed:g} m/s) at t = {plant.time:.2f} s"
            )
        self.shape = shape
        self._emit_frame()
        if plant.time > config.max_sim_s:
            raise RunFailure(f"time limit: {config.max_sim_s:g} s of simulated time")
        if time.perf_counter() - self.wall0 > config.max_wall_s:
            raise RunFailure(f"time limit: {config.max_wall_s:g} s of wall time")

    # ------------------------------------------------------------------------------------------
    def summary(self, planner_name: str, planner_diagnostics: dict[str, Any]) -> dict[str, Any]:
        """The run's result.json contents: metrics of the last measured shape, the verdict of
        the run itself (the error bounds and the oracle are added by
        :mod:`mjcable.experiments.pipeline`)."""
        task, config, plant = self.task, self.config, self.plant
        final = np.asarray(self.shape, float)
        nan = math.nan
        metrics = (
            shape_metrics(final, task.desired)
            if np.all(np.isfinite(final))
            else {"e_max_mm": nan, "e_max_euclid_mm": nan, "e_mean_mm": nan, "e_std_mm": nan}
        )
        reason = self.reason
        if reason is None and not self.done:
            reason = "the run was stopped before its last stage"
        if reason is None and self.stage_ends and self.stage_ends[-1]["end"] == "timeout":
            reason = f"final stage did not converge within {config.stage_timeout_s:g} s"
        if reason is None and not (
            metrics["e_mean_mm"] <= config.success_mean_mm
            and metrics["e_max_euclid_mm"] <= config.success_max_mm
        ):
            reason = (
                f"final error above tolerance: e_mean {metrics['e_mean_mm']:.2f} mm "
                f"(<= {config.success_mean_mm:g}), e_max {metrics['e_max_euclid_mm']:.2f} mm "
                f"(<= {config.success_max_mm:g})"
            )
        summary: dict[str, Any] = {
            "task": task.name,
            "setup": task.setup,
            "model": config.model,
            "planner": planner_name,
            "success": reason is None,
            "reason": reason,
            **metrics,
            "stages": len(self.profiles),
            "stages_completed": self.completed,
            "sim_time_s": float(plant.time),
            "wall_time_s": time.perf_counter() - self.wall0,
            "expect_unreachable": task.expect_unreachable,
            "plant_mismatch": asdict(task.mismatch),
            "point_errors_mm": (point_errors(final, task.desired) * 1e3).tolist(),
            "final_shape": final.tolist(),
            "final_poses": self.commanded.tolist(),
            "stage_ends": self.stage_ends,
            "diagnostics": plain(plant.diagnostics()),
            "config": plain(asdict(config)),
            "source": task.source,
            "mjcable_version": __version__,
        }
        summary.update(plain(planner_diagnostics))
        return summary


def plain(value: Any) -> Any:
    """Make a value JSON-friendly (numpy scalars and arrays to Python)."""
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value
