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

import numpy as np

from mjcable.core.geometry import clamped_points
from mjcable.planners import PlannerContext, bounded_step
from mjcable.planners.base import Planner


class PaperPlanner(Planner):
    def __init__(self, context: PlannerContext, *, iterations: int = 2, reg: float = 1e-12):
        self.context = context
        self.iterations = iterations
        self.reg = reg

    def _residual(self, g: np.ndarray, measured: np.ndarray, profile: np.ndarray):
        """Residuals (12 + 2,) and their Jacobian (14, 6) in the pose coordinates."""
        ctx = self.context
        ls, sq, sa = ctx.l_s, np.sqrt(ctx.q), np.sqrt(ctx.alpha)
        ends = clamped_points(g, ls)  # c1, c2, c_{N-1}, c_N
        targets = profile[[0, 1, -2, -1]]
        r_pts = sq * (ends - targets).ravel()
        j_pts = np.zeros((8, 6))
        e1 = np.array([-np.sin(g[0, 2]), np.cos(g[0, 2])]) * ls
        e2 = np.array([-np.sin(g[1, 2]), np.cos(g[1, 2])]) * ls
        for row in (0, 2):  # c1, c2 follow p1
            j_pts[row, 0] = j_pts[row + 1, 1] = 1.0
        j_pts[2:4, 2] = e1
        for row in (4, 6):  # c_{N-1}, c_N follow p2
            j_pts[row, 3] = j_pts[row + 1, 4] = 1.0
        j_pts[4:6, 5] = -e2
        j_pts *= sq
        # Segment lengths that depend on g: l_2 = |c_3 - c_2|, l_{N-2} = |c_{N-1} - c_{N-2}|.
        d_a = measured[2] - ends[1]
        d_b = ends[2] - measured[-3]
        la, lb = np.linalg.norm(d_a), np.linalg.norm(d_b)
        r_len = sa * np.array([la - ls, lb - ls])
        j_len = np.zeros((2, 6))
        ua, ub = d_a / max(la, 1e-12), d_b / max(lb, 1e-12)
        j_len[0] = sa * (-ua @ j_pts[2:4] / sq)
        j_len[1] = sa * (ub @ j_pts[4:6] / sq)
        return np.concatenate([r_pts, r_len]), np.vstack([j_pts, j_len])

    def plan(self, measured: np.ndarray, poses: np.ndarray, profile: np.ndarray) -> np.ndarray:
        bound = self.context.step_bound
        g = poses.copy()
        for _ in range(self.iterations):
            r, jac = self._residual(g, measured, profile)
            # Stay in the box around the *commanded* poses: shift the residual to dg = g - poses.
            offset = (g - poses).ravel()
            step = bounded_step(self.context, jac, r - jac @ offset, self.reg)
            g = poses + np.clip(step, -bound, bound)
        return g
