"""The Gymnasium environment: the checker on every plant, an episode driven by the
`equilibrium` planner equal to `mjcable run` bit for bit, and clear errors for bad actions."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import TASKS

gymnasium = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402

import mjcable.envs  # noqa: E402,F401  (registers the id)
from mjcable.core.task import load_task  # noqa: E402
from mjcable.envs.cable_shape import ActionError, CableShapeEnv  # noqa: E402
from mjcable.planners import PlannerContext  # noqa: E402
from mjcable.planners.equilibrium import EquilibriumPlanner  # noqa: E402
from mjcable.runner import RunConfig, run_task  # noqa: E402

FAST = {"max_sim_s": 3.0}


@pytest.mark.parametrize(
    "model",
    ["mass-spring", "mujoco", "mujoco-flex", pytest.param("mujoco-iiwa", marks=[pytest.mark.iiwa])],
)
def test_the_gymnasium_checker_passes_on_every_plant(model):
    env = gymnasium.make(
        "mjcable/CableShape-v0", task=str(TASKS / "bmdeform-tc5.toml"), model=model, config=FAST
    )
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    # BMDeform frees all six coordinates; the bounds are eta * dt.
    assert env.action_space.shape == (6,)
    np.testing.assert_allclose(env.action_space.high, [3e-4, 3e-4, 8e-4] * 2)


def test_an_episode_of_planner_actions_ends_where_mjcable_run_ends():
    task = load_task(TASKS / "bideform-tc4.toml")
    reference = run_task(task, RunConfig(model="mass-spring", planner="equilibrium"))
    env = CableShapeEnv(task, "mass-spring")
    obs, _ = env.reset(seed=0)
    planner = EquilibriumPlanner(PlannerContext.from_task(task))
    planner.reset(obs["points"], obs["poses"])
    free = task.dof.ravel()
    done = False
    steps = 0
    while not done:
        target = planner.plan(obs["points"], obs["poses"], obs["target"])
        action = (target - obs["poses"]).ravel()[free]
        obs, reward, terminated, truncated, info = env.step(action)
        done = terminated or truncated
        steps += 1
    assert terminated and info["success"]
    assert np.array_equal(obs["points"], reference.final_shape)  # bit for bit
    assert info["summary"]["e_mean_mm"] == reference.summary["e_mean_mm"]
    assert reward == pytest.approx(-reference.summary["e_mean_mm"], rel=1e-12)
    assert steps == len(reference.log.t) - 1  # the runner logs the settle phase once more


def test_bad_actions_get_one_line_naming_what_was_expected():
    env = CableShapeEnv(TASKS / "bideform-tc1.toml", "mass-spring")
    env.reset()
    with pytest.raises(ActionError, match=r"action: expected shape \(4,\)"):
        env.step(np.zeros(6))
    with pytest.raises(ActionError, match=r"action\[0\]: expected \|value\| <= 0.0008"):
        env.step(np.array([0.01, 0.0, 0.0, 0.0]))
    with pytest.raises(ActionError, match="finite"):
        env.step(np.array([np.nan, 0.0, 0.0, 0.0]))


def test_a_vectorised_environment_steps_every_copy():
    envs = gymnasium.vector.SyncVectorEnv(
        [
            lambda: CableShapeEnv(TASKS / "bideform-tc1.toml", "mass-spring", config=FAST)
            for _ in range(2)
        ]
    )
    obs, _ = envs.reset(seed=0)
    assert obs["points"].shape == (2, 10, 2)
    obs, rewards, *_ = envs.step(np.zeros((2, 4)))
    assert rewards.shape == (2,) and np.all(rewards < 0)
    envs.close()
