"""The best shape error a setup can achieve on a task, whatever the path: for the UIDeform cases
whose desired shape breaks the clamp (TC2, TC4, TC6), how close one arm could get; and, on a
mismatched cable, how close any planner could get (an oracle that knows the plant's statics).

Levenberg-Marquardt over the setup's free pose coordinates on the planner's shape model
(:mod:`mjcable.shape_model`), every trial pose reached by branch continuation from the initial
equilibrium, from several starts (the initial poses, and the free coordinates put at the desired
shape's poses); the lowest mean error wins. It ignores velocity bounds and stages: a lower bound
on any planner's error on the nominal cable (up to local minima, hence the starts).
"""

from __future__ import annotations

import numpy as np

from mjcable.geometry import poses_from_shape
from mjcable.metrics import shape_metrics
from mjcable.shape_model import ElasticaModel, EquilibriumNotFound
from mjcable.task import Task


def _descend(model, eq, desired, free, iterations=150):
    lam = 1e-3
    err = float(np.sum((eq.points - desired) ** 2))
    for _ in range(iterations):
        jac = model.jacobian(eq)[:, free]
        r = (eq.points - desired).ravel()
        h = jac.T @ jac
        step_free = np.linalg.solve(h + lam * np.diag(np.diag(h) + 1e-12), -jac.T @ r)
        biggest = np.abs(step_free).max()
        if biggest > 0.05:
            step_free *= 0.05 / biggest
        poses = eq.poses.copy().ravel()
        poses[free] += step_free
        try:
            trial = model.continue_to(eq, poses.reshape(2, 3))
        except EquilibriumNotFound:
            lam *= 10.0
            continue
        trial_err = float(np.sum((trial.points - desired) ** 2))
        if trial_err < err:
            improvement = err - trial_err
            eq, err, lam = trial, trial_err, max(lam / 3.0, 1e-9)
            if improvement < 1e-14:
                break
        else:
            lam *= 10.0
            if lam > 1e8:
                break
    return eq


def plant_statics(task: Task) -> ElasticaModel:
    """The quasi-static model of the *simulated* cable, `[plant]` mismatch included: what an
    oracle that knew the plant's stiffness scatter and rest angles would use."""
    n = task.cable.points
    return ElasticaModel(
        n,
        task.cable.segment_length,
        task.plant.joint_factors(n - 2),
        np.full(n - 2, task.plant.natural_curvature),
    )


def best_error(task: Task, model: ElasticaModel | None = None) -> dict:
    """Best metrics (mm) one can reach on `task` with its setup's free coordinates, on `model`
    (default: the planner's nominal model)."""
    if model is None:
        model = ElasticaModel(task.cable.points, task.cable.segment_length)
    free = task.dof.ravel()
    g0 = poses_from_shape(task.initial)
    eq0 = model.solve_from_points(g0, task.initial)
    goal = poses_from_shape(task.desired)
    goal[:, 2] = g0[:, 2] + (goal[:, 2] - g0[:, 2] + np.pi) % (2 * np.pi) - np.pi
    starts = [g0.copy()]
    aimed = g0.copy().ravel()
    aimed[free] = goal.ravel()[free]
    starts.append(aimed.reshape(2, 3))
    best = None
    candidates = []
    for start in starts:
        try:
            eq = eq0
            for s in np.linspace(0.0, 1.0, 21)[1:]:
                eq = model.continue_to(eq, g0 + (start - g0) * s)
            candidates.append(eq)
        except EquilibriumNotFound:
            continue
    if not task.expect_unreachable:  # the desired shape's own poses, on the branch nearest it
        try:
            candidates.append(model.solve_from_points(goal, task.desired))
        except EquilibriumNotFound:
            pass
    for eq in candidates:
        try:
            eq = _descend(model, eq, task.desired, free)
        except EquilibriumNotFound:
            continue
        metrics = shape_metrics(eq.points, task.desired)
        if best is None or metrics["e_mean_mm"] < best["e_mean_mm"]:
            best = {**metrics, "poses": eq.poses.tolist(), "shape": eq.points.tolist()}
    return best or {"e_mean_mm": float("nan"), "reason": "no equilibrium found"}
