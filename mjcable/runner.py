"""The runner: closes the loop between a plant and a planner, stage by stage.

One run:
1. Build the plant from the task (it holds the initial shape), let it settle for
   `initial_settle_s` at the initial poses (a mismatched cable relaxes to its own rest shape).
2. Reset the planner on the measured shape and take its intermediate profiles
   (:meth:`~mjcable.planners.base.Planner.profiles`: Algorithm 1, :mod:`mjcable.path`, from the
   task's initial to its desired shape, unless the planner plans its own path).
3. Every control period dt: measure, ask the planner for the next poses, check they honour the
   setup's fixed coordinates and |dg| <= eta dt, and move the plant there over dt.
4. A stage ends when the mean point error to its profile is below `stage_tol_mm` (the last
   stage: `final_tol_mm`), or when in the last `stall_window_s` the error has improved by less
   than `stall_fraction` while no pose coordinate made real net progress (the planner has done
   what it can), or after `stage_timeout_s`.
5. Settle: hold the last poses for `settle_s`, then measure the final shape and the metrics.

Every failure (a plant that diverges: non-finite points, or a point moving faster than
`max_point_speed`, energy the cable cannot have; an unreachable pose; a planner that breaks its
bounds; a run past `max_sim_s` or `max_wall_s`) ends the run with `success: false` and a
`reason`; the metrics of the last measured shape are still reported. The numbers are
deterministic: the same task and options give bit-identical results (only `wall_time_s` and
plants' timing diagnostics vary).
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
from mjcable.errors import ConfigError, RunFailure
from mjcable.geometry import poses_from_shape
from mjcable.metrics import point_errors, shape_metrics
from mjcable.planners import DEFAULT_ETA, PlannerContext, make_planner
from mjcable.plants import make_plant
from mjcable.shape_model import EquilibriumNotFound
from mjcable.task import Task


@dataclass
class RunConfig:
    model: str = "mass-spring"
    planner: str = "equilibrium"
    dt: float = 0.01  # control period, s (Table 1's h)
    lam: float | None = None  # Algorithm 1's lambda, m (None: 0.5 l_s)
    eta: tuple[float, ...] = DEFAULT_ETA
    stage_tol_mm: float = 2.0
    final_tol_mm: float = 0.01
    stall_window_s: float = 1.0
    stall_fraction: float = 0.01
    stage_timeout_s: float = 60.0
    initial_settle_s: float = 0.5
    settle_s: float = 1.0
    max_sim_s: float = 600.0
    max_wall_s: float = 900.0
    #: A measured point moving faster than this (m/s, between control steps) means the
    #: simulation is gaining energy it cannot have: the grippers move at 0.03 m/s.
    max_point_speed: float = 5.0
    success_mean_mm: float = 1.0
    success_max_mm: float = 5.0
    plant_options: dict[str, Any] = field(default_factory=dict)
    planner_options: dict[str, Any] = field(default_factory=dict)

    def validate(self) -> None:
        positive = (
            "dt",
            "stage_tol_mm",
            "final_tol_mm",
            "stall_window_s",
            "stage_timeout_s",
            "max_sim_s",
            "max_wall_s",
            "success_mean_mm",
            "success_max_mm",
            "max_point_speed",
        )
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError(f"--{name.replace('_', '-')}: expected a number > 0, got {value}")
        for name in ("initial_settle_s", "settle_s", "stall_fraction"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigError(
                    f"--{name.replace('_', '-')}: expected a number >= 0, got {value}"
                )
        if self.lam is not None and not (math.isfinite(self.lam) and self.lam > 0):
            raise ConfigError(f"--lam: expected a length > 0 in metres, got {self.lam}")
        if len(self.eta) != 6 or not all(math.isfinite(e) and e > 0 for e in self.eta):
            raise ConfigError(f"--eta: expected 6 numbers > 0, got {self.eta}")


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
        d = point_errors(shape, desired)
        self.t.append(t)
        self.stage.append(stage)
        self.e_mean.append(float(d.mean()))
        self.e_max.append(float(d.max()))
        self.e_profile.append(float(point_errors(shape, profile).mean()))
        self.poses.append(np.asarray(poses, float).ravel().copy())

    def arrays(self) -> dict[str, np.ndarray]:
        return {
            "t": np.array(self.t),
            "stage": np.array(self.stage),
            "e_mean": np.array(self.e_mean),
            "e_max": np.array(self.e_max),
            "e_profile": np.array(self.e_profile),
            "poses": np.array(self.poses).reshape(-1, 6),
        }


@dataclass
class RunResult:
    summary: dict[str, Any]  # what result.json holds
    profiles: list[np.ndarray]
    final_shape: np.ndarray
    log: RunLog
    task: Task
    #: The plant's quasi-static model (``plant.statics()``, optional), for the oracle.
    statics: Any = None


class _Stall:
    """True once, over the last `window` seconds, the tracked error has improved by less than
    `fraction` *and* the poses have made little net progress (no coordinate moved by more than a
    quarter of what its velocity bound allows): the planner has done what it can. A planner
    still turning a gripper at full speed toward the goal is not stalled, even while the error
    wobbles."""

    def __init__(self, window: float, fraction: float, eta: np.ndarray):
        self.window, self.fraction = window, fraction
        self.reach = np.maximum(np.asarray(eta, float).reshape(2, 3) * window, 1e-12)
        self.history: deque[tuple[float, float, np.ndarray]] = deque()

    def reset(self) -> None:
        self.history.clear()

    def update(self, t: float, error: float, poses: np.ndarray) -> bool:
        self.history.append((t, error, poses))
        if t - self.history[0][0] < self.window - 1e-9:
            return False
        while len(self.history) > 2 and t - self.history[1][0] >= self.window - 1e-9:
            self.history.popleft()
        _, old, old_poses = self.history[0]
        progress = float(np.max(np.abs(poses - old_poses) / self.reach))
        return error > (1.0 - self.fraction) * old - 1e-7 and progress < 0.25


def run_task(
    task: Task,
    config: RunConfig | None = None,
    *,
    progress: Callable[[dict[str, Any]], None] | None = None,
    frame_sink: Callable[[np.ndarray], None] | None = None,
    fps: float = 30.0,
) -> RunResult:
    """Run one task to the end. Never raises for a failed run; see the module docstring."""
    config = config or RunConfig()
    config.validate()
    wall0 = time.perf_counter()
    l_s = task.cable.segment_length
    profiles: list[np.ndarray] = [task.desired]  # until the planner has made its own
    log = RunLog()
    context = PlannerContext.from_task(task, eta=np.asarray(config.eta, float), dt=config.dt)
    planner = make_planner(config.planner, context, **config.planner_options)
    plant = make_plant(config.model, task, **config.plant_options)

    state: dict[str, Any] = {"stage": 0, "completed": 0, "shape": task.initial.copy()}
    stage_ends: list[dict[str, Any]] = []
    reason: str | None = None
    renderer = getattr(plant, "render", None) if frame_sink is not None else None
    next_frame = [0.0]

    def emit_frame(profile: np.ndarray) -> None:
        if renderer is None:
            return
        while plant.time + 1e-9 >= next_frame[0]:
            frame_sink(renderer(640, 480, {"desired": task.desired, "profile": profile}))
            next_frame[0] += 1.0 / fps

    def move(poses: np.ndarray, duration: float, profile: np.ndarray) -> np.ndarray:
        plant.move(poses, duration)
        shape = plant.measure()
        if not np.all(np.isfinite(shape)):
            raise RunFailure("diverged: the plant returned non-finite points")
        speed = float(np.linalg.norm(shape - state["shape"], axis=1).max()) / duration
        if speed > config.max_point_speed:
            raise RunFailure(
                f"diverged: a cable point moved at {speed:.3g} m/s (limit "
                f"{config.max_point_speed:g} m/s) at t = {plant.time:.2f} s"
            )
        state["shape"] = shape
        emit_frame(profile)
        if plant.time > config.max_sim_s:
            raise RunFailure(f"time limit: {config.max_sim_s:g} s of simulated time")
        if time.perf_counter() - wall0 > config.max_wall_s:
            raise RunFailure(f"time limit: {config.max_wall_s:g} s of wall time")
        return shape

    commanded = poses_from_shape(task.initial)
    bound = context.step_bound
    try:
        shape = plant.measure()
        state["shape"] = shape
        emit_frame(profiles[0])
        if config.initial_settle_s > 0:
            shape = move(commanded, config.initial_settle_s, profiles[0])
        planner.reset(shape, commanded)
        profiles = planner.profiles(task.initial, task.desired, l_s, config.lam)
        stall = _Stall(config.stall_window_s, config.stall_fraction, np.asarray(config.eta))
        for k, profile in enumerate(profiles):
            last = k == len(profiles) - 1
            tol = (config.final_tol_mm if last else config.stage_tol_mm) * 1e-3
            state["stage"] = k + 1
            stall.reset()
            t_start = plant.time
            how = "timeout"
            while plant.time - t_start < config.stage_timeout_s:
                target = planner.plan(shape, commanded, profile)
                _check_step(target, commanded, bound)
                shape = move(target, config.dt, profile)
                commanded = np.asarray(target, float).copy()
                log.record(plant.time, k + 1, shape, task.desired, profile, commanded)
                error = log.e_profile[-1]
                if error < tol:
                    how = "tolerance"
                    break
                if stall.update(plant.time, error, commanded):
                    how = "stalled"
                    break
            stage_ends.append(
                {
                    "stage": k + 1,
                    "end": how,
                    "t": plant.time,
                    "e_profile_mm": log.e_profile[-1] * 1e3 if log.t else None,
                }
            )
            state["completed"] = k + 1
            if progress is not None:
                progress({"stage": k + 1, "stages": len(profiles), "t": plant.time, "end": how})
        if config.settle_s > 0:
            shape = move(commanded, config.settle_s, profiles[-1])
            log.record(plant.time, len(profiles), shape, task.desired, profiles[-1], commanded)
    except RunFailure as exc:
        reason = exc.reason
    except EquilibriumNotFound as exc:
        reason = f"planner: shape model failed ({exc})"
    except (FloatingPointError, np.linalg.LinAlgError, ValueError) as exc:
        reason = f"error: {type(exc).__name__}: {exc}"

    final = np.asarray(state["shape"], float)
    metrics = (
        shape_metrics(final, task.desired)
        if np.all(np.isfinite(final))
        else {
            "e_max_mm": math.nan,
            "e_max_euclid_mm": math.nan,
            "e_mean_mm": math.nan,
            "e_std_mm": math.nan,
        }
    )
    if reason is None and stage_ends and stage_ends[-1]["end"] == "timeout":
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
        "planner": config.planner,
        "success": reason is None,
        "reason": reason,
        **metrics,
        "stages": len(profiles),
        "stages_completed": state["completed"],
        "sim_time_s": float(plant.time),
        "wall_time_s": time.perf_counter() - wall0,
        "expect_unreachable": task.expect_unreachable,
        "plant_mismatch": asdict(task.plant),
        "point_errors_mm": (point_errors(final, task.desired) * 1e3).tolist(),
        "final_shape": final.tolist(),
        "final_poses": commanded.tolist(),
        "stage_ends": stage_ends,
        "diagnostics": _plain(plant.diagnostics()),
        "config": _plain(asdict(config)),
        "source": task.source,
        "mjcable_version": __version__,
    }
    summary.update(_plain(planner.diagnostics()))
    try:  # the plant's own statics, for the oracle; optional, and never worth the run
        statics = plant.statics() if hasattr(plant, "statics") else None
    except (ValueError, EquilibriumNotFound):
        statics = None
    return RunResult(summary, profiles, final, log, task, statics)


def _check_step(target: np.ndarray, commanded: np.ndarray, bound: np.ndarray) -> None:
    target = np.asarray(target, float)
    if target.shape != (2, 3) or not np.all(np.isfinite(target)):
        raise RunFailure(f"planner returned invalid poses {target.tolist()}")
    excess = np.abs(target - commanded) - bound * (1.0 + 1e-9) - 1e-15
    if np.any(excess > 0):
        end, coord = np.unravel_index(int(np.argmax(excess)), (2, 3))
        raise RunFailure(
            f"planner broke the velocity bound or a fixed coordinate: end {end + 1} "
            f"{('x', 'y', 'phi')[coord]} moved {abs(target - commanded)[end, coord]:.3g}"
        )


def _plain(value: Any) -> Any:
    """Make a value JSON-friendly (numpy scalars and arrays to Python)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value
