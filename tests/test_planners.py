"""The planners alone, on a quasi-static plant, and the bounded least-squares solver."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import QUASI_STATIC, TASKS
from scipy.optimize import lsq_linear

from mjcable.cables.statics import plant_statics
from mjcable.core.geometry import poses_from_shape
from mjcable.core.task import PlantMismatch, load_task
from mjcable.experiments.oracle import best_error
from mjcable.planners import PlannerContext, make_planner
from mjcable.planners.boxls import box_lsq
from mjcable.runner import RunConfig, run_task


def test_box_lsq_matches_scipy(rng):
    for _ in range(200):
        n = rng.integers(1, 7)
        a = rng.normal(size=(12, n))
        b = rng.normal(size=12)
        lo = -rng.uniform(0, 1, n)
        hi = rng.uniform(0, 1, n)
        x = box_lsq(a, b, lo, hi)
        ref = lsq_linear(a, b, bounds=(lo, hi), method="bvls", tol=1e-14).x
        assert np.all(x >= lo - 1e-15) and np.all(x <= hi + 1e-15)
        assert np.sum((a @ x - b) ** 2) <= np.sum((a @ ref - b) ** 2) + 1e-10


@pytest.mark.parametrize("name", ["paper", "equilibrium"])
@pytest.mark.parametrize("setup", ["UIDeform", "BIDeform", "BMDeform"])
def test_steps_respect_bounds_and_fixed_coordinates(name, setup, rng):
    task = load_task(TASKS / f"{setup.lower()}-tc5.toml")
    ctx = PlannerContext.from_task(task)
    planner = make_planner(name, ctx)
    poses = poses_from_shape(task.initial)
    planner.reset(task.initial, poses)
    nxt = planner.plan(task.initial, poses, task.desired)
    dg = np.abs(nxt - poses)
    assert np.all(dg <= ctx.step_bound * (1 + 1e-12))
    assert np.all(dg[~task.dof] == 0.0)
    assert dg.max() > 0  # it does move toward a different shape


def test_paper_planner_puts_the_grippers_at_the_profile_ends():
    task = load_task(TASKS / "bmdeform-tc5.toml")
    ctx = PlannerContext.from_task(task)
    planner = make_planner("paper", ctx)
    poses = poses_from_shape(task.initial)
    target = task.initial + [0.002, 0.001]  # a small shift: reachable within a few steps
    for _ in range(20):  # interior measured on the target: the length term is then satisfied too
        poses = planner.plan(target, poses, target)
    assert np.allclose(poses[:, :2], target[[0, -1]], atol=1e-6)


def _run(name, planner, mismatch=None):
    task = load_task(TASKS / f"{name}.toml")
    if mismatch is not None:
        task = task.with_mismatch(mismatch)
    return run_task(task, RunConfig(model=QUASI_STATIC, planner=planner)).summary


@pytest.mark.parametrize("name", ["bideform-tc1", "bideform-tc2", "bmdeform-tc2"])
def test_equilibrium_planner_reaches_reachable_targets(name):
    s = _run(name, "equilibrium")
    assert s["success"], s["reason"]
    assert s["e_mean_mm"] < 0.1


def test_equilibrium_planner_closes_the_loop_on_a_mismatched_cable():
    """On a cable with +-30 % stiffness scatter the desired shape is no longer an equilibrium:
    the planner must come within 10 % of the best any pose could give (an oracle on the plant's
    own statics), with no knowledge of the scatter."""
    mismatch = PlantMismatch(1.5, 0.03, 0.3, 0)
    task = load_task(TASKS / "bideform-tc2.toml").with_mismatch(mismatch)
    oracle = best_error(task, plant_statics(task))
    s = _run("bideform-tc2", "equilibrium", mismatch)
    assert s["e_mean_mm"] <= 1.1 * oracle["e_mean_mm"] + 0.05
    nominal = _run("bideform-tc2", "equilibrium")
    assert nominal["e_mean_mm"] < 0.1


def test_one_arm_cannot_reach_a_target_that_needs_end_one_to_turn():
    s = _run("uideform-tc2", "equilibrium")
    assert not s["success"] and "final error above tolerance" in s["reason"]
    assert s["e_mean_mm"] > 10.0


def test_timed_planner_delegates_and_reports_step_times():
    from mjcable.tools.bench import TimedPlanner, format_planner_rows, resampled

    task = load_task(TASKS / "bideform-tc2.toml")
    ctx = PlannerContext.from_task(task)
    timed, plain = TimedPlanner(ctx, inner="equilibrium"), make_planner("equilibrium", ctx)
    poses = poses_from_shape(task.initial)
    for p in (timed, plain):
        p.reset(task.initial, poses)
    assert np.array_equal(
        timed.plan(task.initial, poses, task.desired), plain.plan(task.initial, poses, task.desired)
    )
    diag = timed.diagnostics()
    assert len(diag["plan_step_ms"]) == 1 and diag["planner_resyncs"] == 0
    fine = resampled(task, 20)
    gaps = np.linalg.norm(np.diff(fine.initial, axis=0), axis=1)
    assert fine.initial.shape == (20, 2) and np.allclose(gaps, fine.cable.segment_length, rtol=1e-2)
    text = format_planner_rows([{"planner": "x", "n": 10, "error": "boom"}])
    assert "failed: boom" in text


@pytest.mark.parametrize("setup", ["BIDeform", "UIDeform", "BMDeform"])
def test_bounded_step_gives_the_bits_of_the_plain_formulation(setup, rng):
    """bounded_step's cached bounds and its all-free shortcut change no bit: the reference is
    the formulation with a column selection every step (whose Fortran layout the sums and
    products follow)."""
    from mjcable.core.task import SETUP_DOF
    from mjcable.planners import bounded_step

    context = PlannerContext(n=10, l_s=0.05, dof=SETUP_DOF[setup])
    for rows in (10, 20, 21):
        jac, residual = rng.normal(size=(rows, 6)), 0.05 * rng.normal(size=rows)
        bound = context.step_bound.ravel()
        free = np.flatnonzero(bound > 0)
        scaled = jac[:, free] * bound[free]
        columns = np.sum(scaled * scaled, axis=0)
        ones = np.ones(free.size)
        ref = np.zeros(6)
        ref[free] = bound[free] * box_lsq(
            scaled, -residual, -ones, ones, 1e-3 * (float(columns.sum()) / columns.size)
        )
        assert bounded_step(context, jac, residual, 1e-3).tobytes() == ref.reshape(2, 3).tobytes()
