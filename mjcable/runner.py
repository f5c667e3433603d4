"""The runner: closes the loop between a plant and a planner, stage by stage.

One run:
1. Build the plant from the task (it holds the initial shape), let it settle for
   `initial_settle_s` at the initial poses (a mismatched cable relaxes to its own rest shape).
2. Reset the planner on the measured shape and take its intermediate profiles
   (:meth:`~mjcable.planners.base.Planner.profiles`: Algorithm 1, :mod:`mjcable.core.path`, from the
   task's initial to its desired shape, unless the planner plans its own path).
3. Every control period dt: measure, ask the planner for the next poses, check they honour the
   setup's fixed coordinates and |dg| <= eta dt, and move the plant there over dt.
4. A stage ends when the mean point error to its profile is below `stage_tol_mm` (the last
   stage: `final_tol_mm`), or when in the last `stall_window_s` the error has improved by less
   than `stall_fraction` of itself or by less than `stall_floor_mm_s` a second, while no pose
   coordinate made real net progress (the planner has done what it can; not while the planner
   says it is busy), or after `stage_timeout_s`.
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
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mjcable.core.task import Task
from mjcable.episode import Episode, RunLog, planner_context
from mjcable.errors import ConfigError, EquilibriumNotFound, PlannerFailure, RunFailure
from mjcable.perception import Perception, Sensor
from mjcable.planners import DEFAULT_ETA, make_planner

#: Bounds of the control period dt: a longer step could outlast the stall window and a stage's
#: progress checks; a shorter one than any plant's simulation step cannot be honoured.
MAX_DT = 1.0
#: Most stages Algorithm 1 may make (a tiny `lam` would otherwise make millions of profiles).
MAX_STAGES = 1000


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
    #: An improvement slower than this (mm/s) is a stall however small the error: half of
    #: `final_tol_mm` a second, at which pace a loop is done for any purpose of the 1 mm
    #: success criterion (a cable on a table creeps toward the goal at 2-5 um/s with the
    #: grippers held, or a slow loop converges by 3 % a second at 0.1 mm, for 60 s).
    stall_floor_mm_s: float = 0.005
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
    #: What the planner sees: noise and occluded points (:mod:`mjcable.perception`).
    perception: Perception = field(default_factory=Perception)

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
        for name in ("initial_settle_s", "settle_s", "stall_fraction", "stall_floor_mm_s"):
            value = getattr(self, name)
            number = isinstance(value, (int, float)) and not isinstance(value, bool)
            if not (number and math.isfinite(value) and value >= 0):
                raise ConfigError(
                    f"--{name.replace('_', '-')}: expected a number >= 0, got {value}"
                )
        if self.lam is not None and not (math.isfinite(self.lam) and self.lam > 0):
            raise ConfigError(f"--lam: expected a length > 0 in metres, got {self.lam}")
        if len(self.eta) != 6 or not all(math.isfinite(e) and e > 0 for e in self.eta):
            raise ConfigError(f"--eta: expected 6 numbers > 0, got {self.eta}")
        if self.dt > MAX_DT:
            raise ConfigError(f"--dt: expected at most {MAX_DT:g} s, got {self.dt:g}")


def check_config(config: RunConfig, task: Task) -> None:
    """Everything about `config` that can be wrong for `task`, before any plant is built: the
    values (:meth:`RunConfig.validate`), the plant's options (as the plant declares them) and
    resources (a robot model on disk), a control period that is a whole number of the plant's
    simulation steps (else the log would not step by dt), and a lambda that gives at most
    :data:`MAX_STAGES` stages. Raises ConfigError (MenagerieNotFound) naming the problem."""
    from mjcable.plants import (
        check_plant_options,
        check_plant_resources,
        check_plant_task,
        plant_time_step,
    )

    config.validate()
    config.perception.validate(task.cable.points)
    check_plant_options(config.model, config.plant_options)
    check_plant_resources(config.model)
    check_plant_task(config.model, task)
    step = plant_time_step(config.model, config.plant_options)
    if step is not None and step > 0:
        ratio = config.dt / step
        if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-6 * max(1.0, ratio):
            raise ConfigError(
                f"--dt: {config.dt:g} s is not a whole number of the {config.model} plant's "
                f"{step:g} s simulation steps"
            )
    if config.lam is not None:
        delta_max = float(np.abs(task.desired - task.initial).max())
        stages = math.ceil(delta_max / config.lam)
        if stages > MAX_STAGES:
            raise ConfigError(
                f"--lam: {config.lam:g} m makes {stages} stages for {task.name} (at most "
                f"{MAX_STAGES}: lam >= {delta_max / MAX_STAGES:.3g} m)"
            )


@dataclass
class RunResult:
    summary: dict[str, Any]  # what result.json holds
    profiles: list[np.ndarray]
    final_shape: np.ndarray
    log: RunLog
    task: Task
    #: The plant's quasi-static model (``plant.statics()``, optional), for the oracle.
    statics: Any = None


#: Errors that end a run with `success: false` instead of propagating: the project's own run
#: failures (plant, planner, a shape model that found no equilibrium) and numerical breakdowns.
#: Anything else is a bug and propagates (a batch reports it as a crashed run).
RUN_ERRORS = (RunFailure, EquilibriumNotFound, FloatingPointError, np.linalg.LinAlgError)


def describe_failure(exc: BaseException) -> str:
    """The `reason` of a run that ended with `exc`."""
    if isinstance(exc, PlannerFailure):
        return f"planner: {exc}"
    if isinstance(exc, RunFailure):
        return exc.reason
    if isinstance(exc, EquilibriumNotFound):
        return f"planner: shape model failed ({exc})"
    return f"error: {type(exc).__name__}: {exc}"


def run_task(
    task: Task,
    config: RunConfig | None = None,
    *,
    progress: Callable[[dict[str, Any]], None] | None = None,
    frame_sink: Callable[[np.ndarray], None] | None = None,
    fps: float = 30.0,
) -> RunResult:
    """Run one task to the end. Never raises for a failed run (see the module docstring); raises
    ConfigError before anything runs for options the task cannot run with (:func:`check_config`,
    or a plant that cannot be built for it, e.g. a chain too coarse for its shape)."""
    config = config or RunConfig()
    check_config(config, task)
    context = planner_context(task, config)
    planner = make_planner(config.planner, context, **config.planner_options)
    episode = Episode(task, config, progress=progress, frame_sink=frame_sink, fps=fps)
    sensor = Sensor(config.perception, task.cable.points)
    try:
        episode.begin()
        planner.reset(planner.perceive(sensor.observe(episode.shape)), episode.commanded)
        episode.set_profiles(
            planner.profiles(task.initial, task.desired, task.cable.segment_length, config.lam)
        )
        while not episode.done:
            seen = planner.perceive(sensor.observe(episode.shape))
            target = planner.plan(seen, episode.commanded, episode.profile)
            # The pose change, as an agent of mjcable.envs gives it: the same arithmetic.
            episode.step(np.asarray(target, float) - episode.commanded, busy=planner.busy())
    except RUN_ERRORS as exc:
        episode.fail(describe_failure(exc))
    summary = episode.summary(config.planner, planner.diagnostics())
    try:  # the plant's own statics, for the oracle; optional, and never worth the run
        statics = episode.plant.statics()
    except (EquilibriumNotFound, ValueError):
        statics = None
    final = np.asarray(episode.shape, float)
    return RunResult(summary, episode.profiles, final, episode.log, task, statics)
