"""A small exact solver for bounded linear least squares, for the planners' per-step problems.

    minimise ||A x - b||^2 + reg ||x||^2   subject to   lo <= x <= hi

Primal active-set method (Lawson-Hanson style) on the normal equations. The planners' problems
have at most 6 unknowns, where this is several times faster than scipy.optimize.lsq_linear and
exact (it stops at a KKT point, not at a tolerance). The unconstrained minimiser is tried first:
on most control steps it lies inside the box and is the answer.

A planner solves one such problem per control step, and consecutive ones differ little: an
:class:`ActiveSetMemory` passed along makes the solver try the last solution's bounds first
(the same bounds on 98 % of the steps of `mjcable reproduce` that hit any, counted with a
scratch recording of its problems). That guess is
accepted only where it is feasible and satisfies the KKT conditions, so the answer is the one
the cold start finds (the minimiser is unique where the damping makes the problem strictly
convex), computed by the very same final solve.
"""

from __future__ import annotations

import math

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


class ActiveSetMemory:
    """The bounds held at a previous solution (one sequence of similar problems each)."""

    __slots__ = ("held",)

    def __init__(self) -> None:
        #: per unknown: -1 held at lo, +1 at hi, 0 free; None before the first solution
        self.held: list[int] | None = None

    def remember(self, x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
        # A held unknown is exactly its bound (the solver sets it so), a free one almost never.
        self.held = ((x >= hi).astype(int) - (x <= lo).astype(int)).tolist()


def box_lsq(
    a: np.ndarray,
    b: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    reg: float = 0.0,
    memory: ActiveSetMemory | None = None,
) -> np.ndarray:
    """Solve the bounded least-squares problem; requires lo <= 0 <= hi (x = 0 is feasible).
    With `memory`, its bounds are tried first, and it is given the new solution's."""
    n = a.shape[1]
    hess = a.T @ a
    if reg:
        hess.reshape(-1)[:: n + 1] += reg
    rhs = a.T @ b
    if memory is not None and memory.held is not None and len(memory.held) == n:
        x = _try_held(hess, rhs, lo, hi, memory.held)
        if x is not None:
            return x
    # First iterate of the active-set method from x = 0 with every variable free.
    target = _solve(hess, rhs)
    if ((target <= hi) & (target >= lo)).all():
        x = target
    else:
        x = _active_set(hess, rhs, lo, hi, target)
    if memory is not None:
        memory.remember(x, lo, hi)
    return x


def _try_held(
    hess: np.ndarray, rhs: np.ndarray, lo: np.ndarray, hi: np.ndarray, signs: list[int]
) -> np.ndarray | None:
    """The minimiser with the unknowns of `signs` held at their bounds and the others free, if
    it is the problem's solution (feasible, and no held bound that pulls the wrong way); else
    None. Only a guess with some bound held is tried: the cold start tries none held first."""
    n = len(signs)
    held = [i for i in range(n) if signs[i]]
    if not held:
        return None
    low, high = lo.tolist(), hi.tolist()
    x = [(high[i] if signs[i] > 0 else low[i]) if signs[i] else 0.0 for i in range(n)]
    free = [i for i in range(n) if not signs[i]]
    if free:  # the active-set method's final solve, operation for operation
        coupling = hess.take(held, 0).take(free, 1).T  # hess[free][:, held]
        known = rhs.take(free) - coupling @ np.array([x[i] for i in held])
        sol = _solve(hess.take(free, 0).take(free, 1), known).tolist()
        for j, i in enumerate(free):
            if not low[i] <= sol[j] <= high[i]:
                return None
            x[i] = sol[j]
    grad = (hess @ np.array(x) - rhs).tolist()  # KKT: at lo need grad >= 0, at hi <= 0
    most = max(-grad[i] if signs[i] < 0 else grad[i] for i in held)
    if not most <= 1e-15 * (1.0 + float(np.abs(hess).max())):  # NaN too: the cold start shows it
        return None
    return np.array(x)


def _active_set(
    hess: np.ndarray, rhs: np.ndarray, lo: np.ndarray, hi: np.ndarray, target: np.ndarray
) -> np.ndarray:
    """The active-set iterations from x = 0, all free, whose first target is `target`.

    The bookkeeping is on Python floats: with at most 6 unknowns, numpy's per-call overhead
    would cost more than the arithmetic. `hess` is symmetric (A^T A plus a diagonal, exactly):
    its blocks are taken with ``take``, the coupling block as the transpose of its mirror
    image, which has the very layout (and so the very BLAS path) of ``hess[free][:, held]``."""
    n = hess.shape[0]
    low, high = lo.tolist(), hi.tolist()
    x = [0.0] * n
    fixed = [False] * n
    nfixed = 0
    t = target.tolist()
    inf = math.inf
    for _ in range(10 * n + 10):
        # Largest feasible fraction of the step t - x (the first blocking coordinate on ties).
        alpha, block = inf, -1
        for i in range(n):
            step = t[i] - x[i]
            if fixed[i] or step == 0.0:
                continue
            limit = ((high[i] if step > 0 else low[i]) - x[i]) / step
            if limit < alpha:
                alpha, block = limit, i
        if alpha >= 1.0:
            x = t
            if not nfixed:
                return np.array(x)
            grad = (hess @ np.array(x) - rhs).tolist()  # KKT: at lo need grad >= 0, at hi <= 0
            worst, most = -1, -inf
            for i in range(n):
                wrong = 0.0
                if fixed[i]:
                    wrong = (-grad[i] if x[i] <= low[i] else 0.0) + (
                        grad[i] if x[i] >= high[i] else 0.0
                    )
                if wrong > most:
                    worst, most = i, wrong
            if most <= 1e-15 * (1.0 + float(np.abs(hess).max())):
                return np.array(x)
            fixed[worst] = False
            nfixed -= 1
        else:
            up = t[block] > x[block]
            x = [x[i] + alpha * (t[i] - x[i]) for i in range(n)]
            x[block] = high[block] if up else low[block]
            fixed[block] = True
            nfixed += 1
        t = list(x)
        if nfixed < n:
            free = [i for i in range(n) if not fixed[i]]
            if nfixed:
                held = [i for i in range(n) if fixed[i]]
                coupling = hess.take(held, 0).take(free, 1).T  # hess[free][:, held]
                known = rhs.take(free) - coupling @ np.array([x[i] for i in held])
            else:  # minus the product with no held coordinates, all +0.0: changes no bit
                known = rhs.take(free)
            sol = _solve(hess.take(free, 0).take(free, 1), known).tolist()
            for j, i in enumerate(free):
                t[i] = sol[j]
    return np.clip(np.array(x), lo, hi)
