"""The `equilibrium` planner: eq. 5 with a predicted cable shape in place of eqs. 6-7 alone.

Each control step it predicts how the *whole* cable moves when the poses change, from the
quasi-static shape model (:mod:`mjcable.cables.shape_model`: the inextensible discrete elastica,
which needs no mass, damping or stiffness magnitudes), and picks the bounded pose change that brings
the measured shape closest to the current profile:

    min_dg  || c_meas + J dg - c^kappa ||^2_Q + reg ||dg||^2    s.t.  |dg| <= eta * dt,
                                                                      fixed coordinates held.

- J = d(points)/d(poses) is exact (implicit function theorem) on the model's equilibrium branch,
  which is followed by continuation along the commanded poses, started from the measured shape
  and re-started from it whenever model and measurement drift apart by more than `resync_mm`.
- The prediction is anchored on the *measured* shape (closed loop), so a plant that differs
  from the model (stiffness, natural curvature, scatter, a MuJoCo chain) only perturbs J, not
  the fixed point: the step is zero only where the measured shape can no longer be improved.
- Only a fraction of the error is corrected per control period: `gain` (0.01, a time constant
  dt / gain = 1 s) at the profile, rising linearly with the mean error to `far_gain` (0.05) at
  `far_mm` (5 mm) and beyond. Far from the profile the velocity bound limits the
  step anyway; close to it the small gain keeps the loop from ringing with the cable's own
  dynamics (seen on the mass-spring cable with 0.05 throughout: the error oscillated at 1-3 mm).
- The length term of eq. 5 becomes a constraint: the model is inextensible, so the only way to
  stretch the cable is to pull a taut one, and the step is limited so that the predicted pull
  stays below `max_stretch` (1e-5 L by default), linearised like the rest.
"""

from __future__ import annotations

import numpy as np

from mjcable.cables.shape_model import ElasticaModel, Equilibrium, EquilibriumNotFound
from mjcable.errors import ConfigError
from mjcable.planners import PlannerContext, bounded_step
from mjcable.planners.base import Planner
from mjcable.planners.boxls import ActiveSetMemory
from mjcable.planners.options import check_number


class EquilibriumPlanner(Planner):
    def __init__(
        self,
        context: PlannerContext,
        *,
        resync_mm: float = 10.0,
        reg: float = 1e-3,
        max_stretch: float | None = None,
        gain: float = 0.01,
        far_gain: float = 0.05,
        far_mm: float = 5.0,
    ):
        check_number("resync_mm", resync_mm, lower=0.0)
        check_number("reg", reg, lower=0.0, strict=False)
        if max_stretch is not None:
            check_number("max_stretch", max_stretch, lower=0.0, strict=False)
        for name, value in (("gain", gain), ("far_gain", far_gain), ("far_mm", far_mm)):
            check_number(name, value, lower=0.0)
        self.context = context
        self.model = ElasticaModel(context.n, context.l_s)
        length = context.l_s * (context.n - 1)
        self.max_stretch = 1e-5 * length if max_stretch is None else max_stretch
        self.resync = resync_mm * 1e-3
        if not 0.0 < gain <= far_gain <= 1.0:
            raise ConfigError(
                f"planner gains: expected 0 < gain <= far_gain <= 1, got {gain} and {far_gain}"
            )
        if not far_mm > 0:
            raise ConfigError(f"planner far_mm: expected a number > 0, got {far_mm}")
        self.gain, self.far_gain, self.far = gain, far_gain, far_mm * 1e-3
        self.reg = reg
        # One per problem solved each step: the step, and the step with the stretch held.
        self._bounds_held = ActiveSetMemory()
        self._bounds_held_taut = ActiveSetMemory()
        self.eq: Equilibrium | None = None
        self.resyncs = 0

    def reset(self, measured: np.ndarray, poses: np.ndarray) -> None:
        self.eq = self.model.solve_from_points(poses, measured)
        self.resyncs = 0

    def perceive(self, seen: np.ndarray) -> np.ndarray:
        """Occluded points (NaN rows) are taken from the model's prediction of the cable at the
        poses just reached (its tracked equilibrium), which follows a bent cable where a
        straight interpolation between the neighbours would cut the corner; before the first
        plan, by interpolation (the base class)."""
        missing = np.isnan(seen).any(axis=1)
        if not missing.any() or self.eq is None:
            return super().perceive(seen)
        filled = np.array(seen, float)
        filled[missing] = self.eq.points[missing]
        return filled

    def diagnostics(self) -> dict:
        return {"planner_resyncs": self.resyncs}

    def _track(self, measured: np.ndarray, poses: np.ndarray) -> Equilibrium:
        """The model's equilibrium at the commanded poses, on the measured cable's branch."""
        eq = None
        if self.eq is not None:
            try:
                eq = self.model.continue_to(self.eq, poses)
            except EquilibriumNotFound:
                eq = None
        if eq is None or np.abs(eq.points - measured).max() > self.resync:
            # Lost the branch (or the cable snapped): restart from the measured shape.
            try:
                eq = self.model.solve_from_points(poses, measured)
                self.resyncs += 1
            except EquilibriumNotFound:
                if eq is None and self.eq is None:
                    raise
                eq = eq or self.eq  # keep the last good state; the loop is closed on measurement
        self.eq = eq
        return eq

    def plan(self, measured: np.ndarray, poses: np.ndarray, profile: np.ndarray) -> np.ndarray:
        eq = self._track(measured, poses)
        jac, dstretch = self.model.jacobian(eq, with_stretch=True)
        # Aim for a fraction `gain` of the remaining error each control period: the cable needs
        # a few tenths of a second to settle after a move, and correcting the whole error every
        # 10 ms against a shape that is still moving makes the loop ring (seen on mass-spring).
        error = measured - profile
        distances = np.sqrt((error * error).sum(axis=1))  # np.linalg.norm(axis=1), cheaper
        closeness = min(1.0, float(distances.sum()) / distances.size / self.far)
        residual = (self.gain + (self.far_gain - self.gain) * closeness) * error.ravel()
        dg = bounded_step(self.context, jac, residual, self.reg, self._bounds_held)
        stretch = self.model.stretch(eq)
        if stretch + dstretch @ dg.ravel() > self.max_stretch:
            # The step would pull a taut cable: hold the predicted stretch at the limit instead.
            weight = 1e3 * np.sqrt(self.context.n)
            jac = np.vstack([jac, weight * dstretch])
            residual = np.append(residual, weight * (stretch - self.max_stretch))
            dg = bounded_step(self.context, jac, residual, self.reg, self._bounds_held_taut)
        return poses + dg
