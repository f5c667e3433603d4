"""A small exact solver for bounded linear least squares, for the planners' per-step problems.

    minimise ||A x - b||^2 + reg ||x||^2   subject to   lo <= x <= hi

Primal active-set method (Lawson-Hanson style) on the normal equations. The planners' problems
have at most 6 unknowns, where this is several times faster than scipy.optimize.lsq_linear and
exact (it stops at a KKT point, not at a tolerance).
"""

from __future__ import annotations

import numpy as np


def box_lsq(
    a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray, reg: float = 0.0
) -> np.ndarray:
    """Solve the bounded least-squares problem; requires lo <= 0 <= hi (x = 0 is feasible)."""
    n = a.shape[1]
    hess = a.T @ a
    if reg:
        hess[np.diag_indices(n)] += reg
    rhs = a.T @ b
    x = np.zeros(n)
    fixed = np.zeros(n, dtype=bool)
    tiny = 1e-15 * (1.0 + np.abs(hess).max())
    inf = np.full(n, np.inf)
    for _ in range(10 * n + 10):
        free = ~fixed
        target = x.copy()
        if free.any():
            rows = hess[free]
            h_ff = rows[:, free]
            r_f = rhs[free] - rows[:, fixed] @ x[fixed]
            try:
                target[free] = np.linalg.solve(h_ff, r_f)
            except np.linalg.LinAlgError:
                target[free] = np.linalg.lstsq(h_ff, r_f, rcond=None)[0]
        step = target - x
        # Largest feasible fraction of the step (divisions only where the step is nonzero).
        limits = inf.copy()
        up = (step > 0) & free
        down = (step < 0) & free
        limits[up] = (hi[up] - x[up]) / step[up]
        limits[down] = (lo[down] - x[down]) / step[down]
        alpha = float(limits.min(initial=np.inf))
        if alpha >= 1.0:
            x = target
            grad = hess @ x - rhs  # KKT: at lo need grad >= 0, at hi grad <= 0
            wrong = np.where(fixed & (x <= lo), -grad, 0.0) + np.where(fixed & (x >= hi), grad, 0.0)
            worst = int(np.argmax(wrong))
            if wrong[worst] <= tiny:
                return x
            fixed[worst] = False
        else:
            x = x + alpha * step
            block = int(np.argmin(limits))
            x[block] = hi[block] if step[block] > 0 else lo[block]
            fixed[block] = True
    return np.clip(x, lo, hi)
