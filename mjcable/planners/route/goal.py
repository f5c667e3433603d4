"""The route planner's goal: the equilibrium at the desired shape's own end poses nearest it,
refined over the free coordinates (see :mod:`mjcable.planners.route`)."""

from __future__ import annotations

import numpy as np

from mjcable.cables.shape_model import ElasticaModel, Equilibrium, EquilibriumNotFound
from mjcable.core.geometry import poses_from_shape

#: How far the goal refinement may pull a taut cable beyond its length, as a fraction of L
#: (the `equilibrium` planner's own limit), and its penalty weight against the shape residual.
_MAX_STRETCH_FRACTION = 1e-5
_STRETCH_WEIGHT = 1e4


def goal_equilibrium(
    model: ElasticaModel, start: Equilibrium, desired: np.ndarray, dof: np.ndarray, length: float
) -> Equilibrium:
    """The equilibrium at the desired shape's own poses nearest it, refined over the free
    coordinates (Levenberg-Marquardt, every trial reached by continuation)."""
    theta_d = model.angles(desired)
    theta_d = theta_d + 2.0 * np.pi * np.round(
        float(np.mean(start.theta - theta_d)) / (2.0 * np.pi)
    )
    goal = poses_from_shape(desired)
    goal[0, 2], goal[1, 2] = theta_d[0], theta_d[-1]
    goal[~dof] = start.poses[~dof]
    eq = model.solve(goal, theta_d)
    return refine(model, eq, desired, np.asarray(dof, bool).ravel(), length)


def refine(
    model: ElasticaModel,
    eq: Equilibrium,
    desired: np.ndarray,
    free: np.ndarray,
    length: float,
    iterations: int = 60,
) -> Equilibrium:
    limit = _MAX_STRETCH_FRACTION * length

    def residual(e: Equilibrium) -> np.ndarray:
        over = max(0.0, model.stretch(e) - limit)
        return np.append((e.points - desired).ravel(), _STRETCH_WEIGHT * over)

    r = residual(eq)
    err = float(r @ r)
    damping = 1e-3
    for _ in range(iterations):
        if err < 1e-16:
            break
        jac, dstretch = model.jacobian(eq, with_stretch=True)
        active = model.stretch(eq) > limit
        jac = np.vstack([jac, _STRETCH_WEIGHT * dstretch if active else np.zeros(6)])[:, free]
        h = jac.T @ jac
        step = np.linalg.solve(h + damping * np.diag(np.diag(h) + 1e-12), -jac.T @ r)
        biggest = float(np.abs(step).max())
        if biggest > 0.05:
            step *= 0.05 / biggest
        poses = eq.poses.ravel().copy()
        poses[free] += step
        try:
            trial = model.continue_to(eq, poses.reshape(2, 3))
        except EquilibriumNotFound:
            damping *= 10.0
            continue
        t_r = residual(trial)
        t_err = float(t_r @ t_r)
        if t_err < err:
            done = err - t_err < 1e-14
            eq, r, err, damping = trial, t_r, t_err, max(damping / 3.0, 1e-9)
            if done:
                break
        else:
            damping *= 10.0
            if damping > 1e8:
                break
    return eq
