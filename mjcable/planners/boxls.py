"""A small exact solver for bounded linear least squares, for the planners' per-step problems.

    minimise ||A x - b||^2 + reg ||x||^2   subject to   lo <= x <= hi

Primal active-set method (Lawson-Hanson style) on the normal equations. The planners' problems
have at most 6 unknowns, where this is several times faster than scipy.optimize.lsq_linear and
exact (it stops at a KKT point, not at a tolerance). The unconstrained minimiser is tried first:
on most control steps it lies inside the box and is the answer.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

# Bound once; LAPACK directly, as np.linalg.solve's checks cost more than a 6 x 6 solve.
_dgesv = lapack.dgesv


def _solve(h: np.ndarray, r: np.ndarray) -> np.ndarray:
    """h^-1 r, or the least-squares solution where h is singular."""
    _, _, x, info = _dgesv(h, r)
    if info != 0:
        return np.linalg.lstsq(h, r, rcond=None)[0]
    return x


def box_lsq(
    a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray, reg: float = 0.0
) -> np.ndarray:
    """Solve the bounded least-squares problem; requires lo <= 0 <= hi (x = 0 is feasible)."""
    n = a.shape[1]
    hess = a.T @ a
    if reg:
        hess.reshape(-1)[:: n + 1] += reg
    rhs = a.T @ b
    # First iterate of the active-set method from x = 0 with every variable free.
    target = _solve(hess, rhs)
    if (target <= hi).all() and (target >= lo).all():
        return target
    return _active_set(hess, rhs, lo, hi, target)


def _active_set(
    hess: np.ndarray, rhs: np.ndarray, lo: np.ndarray, hi: np.ndarray, target: np.ndarray
) -> np.ndarray:
    """The active-set iterations from x = 0, all free, whose first target is `target`.

    The bookkeeping is on Python floats: with at most 6 unknowns, numpy's per-call overhead
    would cost more than the arithmetic."""
    n = hess.shape[0]
    low, high = lo.tolist(), hi.tolist()
    x = [0.0] * n
    fixed = [False] * n
    tiny = 1e-15 * (1.0 + float(np.abs(hess).max()))
    t = target.tolist()
    for _ in range(10 * n + 10):
        # Largest feasible fraction of the step t - x (the first blocking coordinate on ties).
        alpha, block = np.inf, -1
        for i in range(n):
            step = t[i] - x[i]
            if fixed[i] or step == 0.0:
                continue
            limit = ((high[i] if step > 0 else low[i]) - x[i]) / step
            if limit < alpha:
                alpha, block = limit, i
        if alpha >= 1.0:
            x = t
            if not any(fixed):
                return np.array(x)
            grad = (hess @ np.array(x) - rhs).tolist()  # KKT: at lo need grad >= 0, at hi <= 0
            worst, most = -1, -np.inf
            for i in range(n):
                wrong = 0.0
                if fixed[i]:
                    wrong = (-grad[i] if x[i] <= low[i] else 0.0) + (
                        grad[i] if x[i] >= high[i] else 0.0
                    )
                if wrong > most:
                    worst, most = i, wrong
            if most <= tiny:
                return np.array(x)
            fixed[worst] = False
        else:
            up = t[block] > x[block]
            x = [x[i] + alpha * (t[i] - x[i]) for i in range(n)]
            x[block] = high[block] if up else low[block]
            fixed[block] = True
        free = [i for i in range(n) if not fixed[i]]
        t = list(x)
        if free:
            held = [i for i in range(n) if fixed[i]]
            rows = hess[free]
            sol = _solve(rows[:, free], rhs[free] - rows[:, held] @ np.array(x)[held])
            for j, i in enumerate(free):
                t[i] = float(sol[j])
    return np.clip(np.array(x), lo, hi)
