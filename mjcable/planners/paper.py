"""The `paper` planner: eq. 5 with the eq. 6-7 substitution, interior points at the measured shape.

    min_g  sum_i q ||c^kappa_i - c_i(g)||^2 + alpha sum_i (l_i(g) - l_s)^2    s.t. |dg| <= eta*dt

Only c_1, c_2, c_{N-1}, c_N depend on g (eqs. 6-7); the interior points are held at the measured
shape, so only the first- and last-but-one segment lengths vary. Deviation from the print: the
length term is squared. The printed alpha * sum(l_i - l_s) is unbounded below and rewards
compression (about alpha / (2 q) ~ 2.5 mm of bias on c_2 and c_{N-1}).

Solved as a bounded Gauss-Newton problem, two linearisations inside the per-step box (a third
changed e_mean by < 1e-8 mm on bideform-tc2, bmdeform-tc4 and uideform-tc2).
"""

from __future__ import annotations

import math

import numpy as np

from mjcable.planners import PlannerContext, bounded_step
from mjcable.planners.base import Planner
from mjcable.planners.boxls import ActiveSetMemory
from mjcable.planners.options import check_count, check_number


class PaperPlanner(Planner):
    def __init__(self, context: PlannerContext, *, iterations: int = 2, reg: float = 1e-12):
        check_count("iterations", iterations)
        check_number("reg", reg, lower=0.0, strict=False)
        self.context = context
        self.iterations = iterations
        self.reg = reg
        self._bounds_held = ActiveSetMemory()
        self._ls = float(context.l_s)
        self._sq, self._sa = float(np.sqrt(context.q)), float(np.sqrt(context.alpha))
        self._bound = context.step_bound
        self._nbound = -self._bound
        # The constant entries of the residual's Jacobian (scaled by sqrt(q) as the others).
        jac = np.zeros((10, 6))
        for row in (0, 2):  # c1, c2 follow p1
            jac[row, 0] = jac[row + 1, 1] = self._sq
        for row in (4, 6):  # c_{N-1}, c_N follow p2
            jac[row, 3] = jac[row + 1, 4] = self._sq
        self._jac_template = jac

    def _residual(self, g: np.ndarray, measured: np.ndarray, profile: np.ndarray):
        """Residuals (8 + 2,) and their Jacobian (10, 6) in the pose coordinates.

        On Python floats where the arithmetic is element by element (the same operations in
        the same order as on arrays, so the same bits); the matrix products stay numpy's."""
        ls, sq, sa = self._ls, self._sq, self._sa
        x1, y1, f1, x2, y2, f2 = g.ravel().tolist()
        c1, s1, c2, s2 = math.cos(f1), math.sin(f1), math.cos(f2), math.sin(f2)
        # c1, c2, c_{N-1}, c_N (eqs. 6-7, as core.geometry.clamped_points)
        ends = (x1, y1, x1 + ls * c1, y1 + ls * s1, x2 - ls * c2, y2 - ls * s2, x2, y2)
        targets = profile[:2].ravel().tolist() + profile[-2:].ravel().tolist()
        r = np.empty(10)
        r[:8] = [sq * (e - t) for e, t in zip(ends, targets, strict=True)]
        jac = self._jac_template.copy()
        jac[2, 2], jac[3, 2] = (-s1 * ls) * sq, (c1 * ls) * sq
        jac[4, 5], jac[5, 5] = (-(-s2 * ls)) * sq, (-(c2 * ls)) * sq
        # Segment lengths that depend on g: l_2 = |c_3 - c_2|, l_{N-2} = |c_{N-1} - c_{N-2}|.
        m2x, m2y = measured[2].tolist()
        m3x, m3y = measured[-3].tolist()
        d_a = np.array([m2x - ends[2], m2y - ends[3]])
        d_b = np.array([ends[4] - m3x, ends[5] - m3y])
        la, lb = math.sqrt(d_a.dot(d_a)), math.sqrt(d_b.dot(d_b))  # np.linalg.norm's way
        r[8], r[9] = sa * (la - ls), sa * (lb - ls)
        ua, ub = d_a / max(la, 1e-12), d_b / max(lb, 1e-12)
        jac[8] = sa * (-ua @ jac[2:4] / sq)
        jac[9] = sa * (ub @ jac[4:6] / sq)
        return r, jac

    def plan(self, measured: np.ndarray, poses: np.ndarray, profile: np.ndarray) -> np.ndarray:
        bound, nbound = self._bound, self._nbound
        g = poses.copy()
        for _ in range(self.iterations):
            r, jac = self._residual(g, measured, profile)
            # Stay in the box around the *commanded* poses: shift the residual to dg = g - poses.
            offset = (g - poses).ravel()
            step = bounded_step(self.context, jac, r - jac @ offset, self.reg, self._bounds_held)
            g = poses + step.clip(nbound, bound)
        return g
