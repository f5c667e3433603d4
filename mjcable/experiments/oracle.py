"""The best shape error a setup can achieve on a task, whatever the path: for the UIDeform cases
whose desired shape breaks the clamp (TC2, TC4, TC6), how close one arm could get; and, on a
mismatched cable, how close any planner could get (an oracle that knows the plant's statics).

Levenberg-Marquardt over the setup's free pose coordinates on the planner's shape model
(:mod:`mjcable.cables.shape_model`), every trial pose reached by branch continuation from the
initial equilibrium, from several starts (the initial poses, the free coordinates put at the desired
shape's poses, and for a generated task the end of its generating path); the lowest mean error wins.
It ignores velocity bounds and stages: a lower bound on any planner's error on the nominal cable (up
to local minima, hence the starts).

The model may be finer than the task (the MuJoCo chain's statics,
:func:`~mjcable.cables.statics.chain_statics`): its points are then observed as the plant measures
them, N points evenly spaced by arc length, a fixed linear map of the model's points because its
segments all have the same length.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from mjcable.cables.shape_model import ElasticaModel, EquilibriumNotFound

# The plants' statics live with the cable models; named here too for the oracle's callers.
from mjcable.cables.statics import plant_statics
from mjcable.core.geometry import poses_from_shape, resample_by_arclength, wrap_angle_low
from mjcable.core.metrics import shape_metrics
from mjcable.core.task import PlantMismatch, Task


def arclength_weights(n_model: int, n: int) -> np.ndarray:
    """(n, n_model) linear map from the points of an equal-segment polyline to n points evenly
    spaced along it by arc length (what :func:`~mjcable.core.geometry.resample_by_arclength`
    does)."""
    s = np.linspace(0.0, n_model - 1.0, n)  # arc length in segments
    k = np.minimum(np.floor(s).astype(int), n_model - 2)
    frac = s - k
    w = np.zeros((n, n_model))
    w[np.arange(n), k] = 1.0 - frac
    w[np.arange(n), k + 1] = frac
    return w


#: How far the oracle may pull a taut cable beyond its length, as a fraction of L: the
#: `equilibrium` planner's own limit. The shape model's stiff end spring would otherwise let it
#: "reach" a shape with the grippers 10 cm too far apart (seen on uideform-tc2), which no real
#: cable (strain ~1e-6 at these forces) can follow.
MAX_STRETCH_FRACTION = 1e-5
#: Penalty weight on stretch beyond the limit, against the shape residual (both in metres).
_STRETCH_WEIGHT = 1e4


class _Observed:
    """A shape model seen through a fixed linear map of its points (identity if n matches),
    with the stretch limit as one more (penalty) residual."""

    def __init__(self, model: ElasticaModel, n: int, length: float):
        self.model = model
        self.w = None if model.n == n else arclength_weights(model.n, n)
        self.limit = MAX_STRETCH_FRACTION * length

    def points(self, eq) -> np.ndarray:
        return eq.points if self.w is None else self.w @ eq.points

    def overstretch(self, eq) -> float:
        """How far (m) the cable is pulled beyond the limit (0 within it)."""
        return max(0.0, self.model.stretch(eq) - self.limit)

    def residual(self, eq, desired: np.ndarray) -> np.ndarray:
        shape = (self.points(eq) - desired).ravel()
        return np.append(shape, _STRETCH_WEIGHT * self.overstretch(eq))

    def jacobian(self, eq) -> np.ndarray:
        jac, dstretch = self.model.jacobian(eq, with_stretch=True)
        if self.w is not None:
            per_point = jac.reshape(self.model.n, 2, 6)
            jac = np.einsum("ik,kdj->idj", self.w, per_point).reshape(-1, 6)
        active = self.overstretch(eq) > 0.0
        return np.vstack([jac, _STRETCH_WEIGHT * dstretch if active else np.zeros(6)])

    def from_points(self, poses, points) -> object:
        if self.w is not None:
            points = resample_by_arclength(points, self.model.n)
        return self.model.solve_from_points(poses, points)


def _descend(seen: _Observed, eq, desired, free, iterations=150):
    model = seen.model
    lam = 1e-3
    err = float(np.sum(seen.residual(eq, desired) ** 2))
    for _ in range(iterations):
        jac = seen.jacobian(eq)[:, free]
        r = seen.residual(eq, desired)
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
        trial_err = float(np.sum(seen.residual(trial, desired) ** 2))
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


def error_bounds(task: Task, statics: ElasticaModel | None) -> dict:
    """The bounds a run's result.json gets: ``best_reachable`` (a task its setup cannot reach:
    the best on the planner's model) and ``oracle_best`` (a plant whose statics, `statics`,
    differ from the planner's model: a mismatch, or a finer discretisation)."""
    bounds = {}
    wanted = {}
    if task.expect_unreachable:
        wanted["best_reachable"] = None
    if statics is not None and (not task.mismatch.is_nominal or statics.n != task.cable.points):
        wanted["oracle_best"] = statics
    for key, model in wanted.items():
        try:
            bounds[key] = best_error(task, model)
        except EquilibriumNotFound as exc:  # a bound is extra: never lose the run for it
            bounds[key] = {"e_mean_mm": float("nan"), "reason": f"no equilibrium: {exc}"}
    return bounds


def oracle_over_seeds(task: Task, mismatch: PlantMismatch, seeds) -> np.ndarray:
    """The oracle's best e_mean (mm) on the mass-spring cable for `mismatch` with each seed in
    `seeds`: how much the one stiffness draw a run uses decides what is reachable at all."""
    values = []
    for seed in seeds:
        drawn = task.with_mismatch(replace(mismatch, seed=int(seed)))
        values.append(best_error(drawn, plant_statics(drawn))["e_mean_mm"])
    return np.array(values)


def _along(model: ElasticaModel, eq, waypoints: np.ndarray, legs: int = 10):
    """Continue `eq` to waypoints[0], then along the straight legs through `waypoints`, each in
    `legs` parts (continue_to subdivides them further)."""
    eq = model.continue_to(eq, waypoints[0])
    for a, b in zip(waypoints[:-1], waypoints[1:], strict=True):
        for s in np.linspace(0.0, 1.0, legs + 1)[1:]:
            eq = model.continue_to(eq, a + (b - a) * s)
    return eq


def best_error(task: Task, model: ElasticaModel | None = None) -> dict:
    """Best metrics (mm) one can reach on `task` with its setup's free coordinates, on `model`
    (default: the planner's nominal model; a model with other than N points is observed at N
    points evenly spaced by arc length, as the MuJoCo plants measure their chain), pulling the
    cable no more than MAX_STRETCH_FRACTION * L beyond its length. A local optimum from a few
    starts: a planner's path can end slightly below it."""
    if model is None:
        model = ElasticaModel(task.cable.points, task.cable.segment_length)
    seen = _Observed(model, task.cable.points, task.cable.length)
    free = task.dof.ravel()
    g0 = task.grasp_poses()
    eq0 = seen.from_points(g0, task.initial)
    goal = poses_from_shape(task.desired)
    goal[:, 2] = g0[:, 2] + wrap_angle_low(goal[:, 2] - g0[:, 2])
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
    info = task.benchmark
    if info is not None and info.generating_poses is not None:  # the path a generated task took
        try:
            candidates.append(_along(model, eq0, info.generating_poses.reshape(-1, 2, 3)))
        except EquilibriumNotFound:
            pass
    if not task.expect_unreachable:  # the desired shape's own poses, on the branch nearest it
        try:
            candidates.append(seen.from_points(goal, task.desired))
        except EquilibriumNotFound:
            pass
    for eq in candidates:
        try:
            eq = _descend(seen, eq, task.desired, free)
        except EquilibriumNotFound:
            continue
        if seen.overstretch(eq) > 0.1 * seen.limit:  # the penalty could not bring it back
            continue
        shape = seen.points(eq)
        metrics = shape_metrics(shape, task.desired)
        if best is None or metrics["e_mean_mm"] < best["e_mean_mm"]:
            best = {
                **metrics,
                "poses": eq.poses.tolist(),
                "shape": shape.tolist(),
                "stretch_m": model.stretch(eq),
            }
    return best or {
        "e_mean_mm": float("nan"),
        "reason": "no equilibrium found within the stretch limit",
    }
