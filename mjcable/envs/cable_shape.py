"""A Gymnasium environment for cable shape control: any task, any plant, your own policy.

One episode is one run of a task (:class:`mjcable.episode.Episode`, the runner's own loop): the
cable settles at the initial poses, then every step moves the grippers by the action over one
control period dt, and the stages of Algorithm 1 (the paper's intermediate profiles, as the
`paper` and `equilibrium` planners get them) advance by the runner's rules.

- **Observation** (a dict of float64 arrays): ``points`` (N, 2), the measured cable;
  ``poses`` (2, 3), the commanded end-effector poses (x, y, phi per end); ``target`` (N, 2), the
  current stage's profile (the desired shape in the last stage); ``desired`` (N, 2).
- **Action**: the pose change of the setup's free coordinates only (UIDeform 3, BIDeform 4,
  BMDeform 6 numbers, in the order x1, y1, phi1, x2, y2, phi2 with the fixed ones left out),
  each within eta * dt (the action space's bounds). An action of the wrong shape, non-finite
  or outside the bounds raises :class:`ActionError` naming what was expected.
- **Reward**: ``reward="desired"`` (default): minus the mean point error to the desired shape,
  in mm, after the step; ``"profile"``: to the current profile; or any callable
  ``f(points, target, desired) -> float``.
- **terminated** when the run ended with success (the runner's verdict: e_mean <= 1 mm and
  Euclidean e_max <= 5 mm after the final stage and the settle phase) or the plant failed;
  **truncated** when the run ended without success (the last stage stalled or timed out) or
  at a time limit (`max_sim_s`, or `max_episode_steps`). ``info["summary"]`` then holds what
  result.json would.
- Deterministic: the plants are; ``reset(seed=...)`` seeds ``self.np_random`` (no randomness is
  used by the environment itself).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from mjcable.core.metrics import point_errors
from mjcable.core.path import generate_path
from mjcable.core.task import Task, load_task
from mjcable.episode import Episode
from mjcable.errors import ConfigError, MjcableError, RunFailure

REWARDS = ("desired", "profile")
#: Observation bounds: metres for points, metres and radians (unwrapped) for poses.
POINT_LIMIT_M = 100.0
POSE_LIMIT = 1e4


class ActionError(MjcableError, ValueError):
    """An action the environment cannot take (wrong shape, non-finite, out of bounds)."""


class CableShapeEnv(gymnasium.Env):
    """See the module docstring. `task`: a :class:`~mjcable.core.task.Task` or a task file; `model`:
    a plant name (``mass-spring``, ``mujoco``, ``mujoco-iiwa``, ... or ``module:Class``);
    `config`: :class:`~mjcable.runner.RunConfig` fields (dt, eta, tolerances, time limits,
    plant_options)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        task: Task | str | Path,
        model: str = "mass-spring",
        *,
        reward: str | Callable[[np.ndarray, np.ndarray, np.ndarray], float] = "desired",
        config: dict[str, Any] | None = None,
        render_mode: str | None = None,
    ):
        from mjcable.runner import RunConfig, check_config

        self.task = task if isinstance(task, Task) else load_task(task)
        self.run_config = RunConfig(model=model, planner="external", **(config or {}))
        check_config(self.run_config, self.task)
        if not (callable(reward) or reward in REWARDS):
            raise ConfigError(
                f"reward: expected one of {', '.join(REWARDS)} or a callable, got {reward!r}"
            )
        if render_mode not in (None, "rgb_array"):
            raise ConfigError(f"render_mode: expected None or 'rgb_array', got {render_mode!r}")
        self.reward_kind, self.render_mode = reward, render_mode
        n = self.task.cable.points
        self.free = self.task.dof.ravel()
        bound = np.asarray(self.run_config.eta, float) * self.run_config.dt
        self.action_bound = bound[self.free]
        self.action_space = spaces.Box(-self.action_bound, self.action_bound, dtype=np.float64)
        # Finite bounds far outside any workspace: a cable that would leave them ends the run
        # as diverged (a point faster than max_point_speed) before it is observed there.
        shape_box = spaces.Box(-POINT_LIMIT_M, POINT_LIMIT_M, shape=(n, 2), dtype=np.float64)
        self.observation_space = spaces.Dict(
            {
                "points": shape_box,
                "poses": spaces.Box(-POSE_LIMIT, POSE_LIMIT, shape=(2, 3), dtype=np.float64),
                "target": shape_box,
                "desired": shape_box,
            }
        )
        self.episode: Episode | None = None

    # ------------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.episode = Episode(self.task, self.run_config)
        self.episode.begin()
        l_s = self.task.cable.segment_length
        self.episode.set_profiles(
            generate_path(self.task.initial, self.task.desired, l_s, self.run_config.lam)
        )
        return self._observation(), {"stage": 1, "stages": len(self.episode.profiles)}

    def step(self, action):
        ep = self.episode
        if ep is None or ep.done:
            raise ActionError("step: call reset() first (the episode is over)")
        change = np.zeros(6)
        change[self.free] = self._checked(action)
        failed = None
        try:
            ep.step(change.reshape(2, 3))
        except RunFailure as exc:
            failed = exc.reason
        except (FloatingPointError, np.linalg.LinAlgError) as exc:
            failed = f"error: {type(exc).__name__}: {exc}"
        if failed is not None:
            ep.fail(failed)
        reward = self._reward()
        info: dict[str, Any] = {"stage": ep.stage + 1, "stages": len(ep.profiles)}
        terminated = truncated = False
        if ep.done:
            summary = ep.summary("external", {})
            info["summary"], info["success"] = summary, summary["success"]
            time_limit = str(summary["reason"] or "").startswith("time limit")
            plant_failed = failed is not None and not time_limit
            terminated = summary["success"] or plant_failed
            truncated = not terminated
        return self._observation(), reward, terminated, truncated, info

    def render(self):
        if self.render_mode != "rgb_array" or self.episode is None:
            return None
        overlays = {"desired": self.task.desired, "profile": self.episode.profile}
        return self.episode.plant.render(640, 480, overlays)

    def close(self):
        self.episode = None

    # ------------------------------------------------------------------------------------------
    def _checked(self, action) -> np.ndarray:
        try:
            a = np.asarray(action, dtype=float)
        except (TypeError, ValueError):
            raise ActionError(
                f"action: expected {self.action_space.shape[0]} numbers, got {action!r}"
            ) from None
        if a.shape != self.action_space.shape:
            raise ActionError(
                f"action: expected shape {self.action_space.shape} (the setup's free pose "
                f"coordinates), got {a.shape}"
            )
        if not np.all(np.isfinite(a)):
            raise ActionError(f"action: expected finite numbers, got {a.tolist()}")
        excess = np.abs(a) - self.action_bound * (1.0 + 1e-9)
        if np.any(excess > 0):
            i = int(np.argmax(excess))
            raise ActionError(
                f"action[{i}]: expected |value| <= {self.action_bound[i]:.6g} (eta * dt), "
                f"got {a[i]:.6g}"
            )
        return a

    def _observation(self) -> dict[str, np.ndarray]:
        ep = self.episode
        return {
            "points": np.array(ep.shape, dtype=np.float64),
            "poses": np.array(ep.commanded, dtype=np.float64),
            "target": np.array(ep.profile, dtype=np.float64),
            "desired": np.array(self.task.desired, dtype=np.float64),
        }

    def _reward(self) -> float:
        ep = self.episode
        if callable(self.reward_kind):
            return float(self.reward_kind(ep.shape, ep.profile, self.task.desired))
        target = self.task.desired if self.reward_kind == "desired" else ep.profile
        error = point_errors(ep.shape, target)
        return -float(error.mean()) * 1e3 if np.all(np.isfinite(error)) else -1e6
