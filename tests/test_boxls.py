"""The bounded least-squares solver of the planners' per-step problems, against brute force."""

from __future__ import annotations

import itertools

import numpy as np

from mjcable.planners.boxls import box_lsq


def _brute_force(a, b, lo, hi, reg):
    """Exact minimiser by enumerating every active set (each unknown at lo, free or at hi):
    the objective is strictly convex, so the best feasible stationary point is the answer."""
    n = a.shape[1]
    hess = a.T @ a + reg * np.eye(n)
    rhs = a.T @ b
    best, best_x = np.inf, None
    for kinds in itertools.product((-1, 0, 1), repeat=n):
        x = np.where(np.array(kinds) < 0, lo, np.where(np.array(kinds) > 0, hi, 0.0))
        free = np.array(kinds) == 0
        if free.any():
            r = rhs[free] - hess[np.ix_(free, ~free)] @ x[~free]
            x[free] = np.linalg.solve(hess[np.ix_(free, free)], r)
        if np.any(x < lo - 1e-12) or np.any(x > hi + 1e-12):
            continue
        value = np.sum((a @ x - b) ** 2) + reg * x @ x
        if value < best:
            best, best_x = value, x
    return best_x


def _random_problem(rng, largest_n):
    """A random bounded problem (a, b, lo, hi) with 1..largest_n unknowns, x = 0 feasible."""
    n = int(rng.integers(1, largest_n + 1))
    a = rng.normal(size=(int(rng.integers(n, 14)), n))
    b = 3.0 * rng.normal(size=a.shape[0])
    lo, hi = -rng.uniform(0.05, 1, n), rng.uniform(0.05, 1, n)
    return a, b, lo, hi


def test_box_lsq_matches_brute_force_with_active_bounds(rng):
    active = 0
    for _ in range(150):
        a, b, lo, hi = _random_problem(rng, 5)
        reg = float(rng.choice([0.0, 1e-3, 0.5]))
        x = box_lsq(a, b, lo, hi, reg)
        ref = _brute_force(a, b, lo, hi, reg)
        assert np.abs(x - ref).max() < 1e-9
        active += bool(np.any((x == lo) | (x == hi)))
    assert active > 50  # the active-set path, not only the unconstrained shortcut, was tested


def test_box_lsq_returns_the_unconstrained_minimiser_inside_the_box(rng):
    a = rng.normal(size=(20, 6))
    b = 1e-3 * rng.normal(size=20)
    x = box_lsq(a, b, -np.ones(6), np.ones(6), 1e-3)
    ref = np.linalg.solve(a.T @ a + 1e-3 * np.eye(6), a.T @ b)
    assert np.abs(ref).max() < 1.0
    assert np.allclose(x, ref, rtol=0, atol=1e-14)


def test_box_lsq_with_a_singular_normal_matrix(rng):
    # Two equal columns and no damping: the free block is singular; any minimiser will do.
    a = rng.normal(size=(10, 3))
    a[:, 2] = a[:, 1]
    b = 5.0 * rng.normal(size=10)
    lo, hi = -np.ones(3), np.ones(3)
    x = box_lsq(a, b, lo, hi)
    assert np.all(x >= lo) and np.all(x <= hi)
    # The same problem with the twin columns merged (their sum bounded by [-2, 2]).
    merged = box_lsq(a[:, :2] * [1.0, 2.0], b, -np.ones(2), np.ones(2))
    best = np.sum((a[:, :2] * [1.0, 2.0] @ merged - b) ** 2)
    assert np.sum((a @ x - b) ** 2) <= best + 1e-9


def _reference_box_lsq(a, b, lo, hi, reg):
    """The active-set method as first written (fancy indexing, numpy throughout): the solver
    must give these very bits, its blocks taken another way (a block's memory layout picks the
    BLAS path, and so the rounding)."""
    from mjcable.planners.boxls import _solve

    n = a.shape[1]
    hess = a.T @ a
    if reg:
        hess.reshape(-1)[:: n + 1] += reg
    rhs = a.T @ b
    t = _solve(hess, rhs)
    if (t <= hi).all() and (t >= lo).all():
        return t
    low, high = lo.tolist(), hi.tolist()
    x, fixed = [0.0] * n, [False] * n
    tiny = 1e-15 * (1.0 + float(np.abs(hess).max()))
    t = t.tolist()
    for _ in range(10 * n + 10):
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
            grad = (hess @ np.array(x) - rhs).tolist()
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


def test_box_lsq_gives_the_bits_of_the_plain_formulation(rng):
    active = 0
    for _ in range(300):
        n = int(rng.integers(1, 7))
        a = rng.normal(size=(int(rng.integers(n, 22)), n))
        if rng.random() < 0.5:
            a = np.asfortranarray(a)  # as the planners' column selections are
        b = 3.0 * rng.normal(size=a.shape[0])
        lo, hi = -rng.uniform(0.05, 1, n), rng.uniform(0.05, 1, n)
        if rng.random() < 0.5:
            lo, hi = -np.ones(n), np.ones(n)
        reg = float(rng.choice([0.0, 1e-12, 1e-3, 0.5]))
        x = box_lsq(a, b, lo, hi, reg)
        assert x.tobytes() == _reference_box_lsq(a, b, lo, hi, reg).tobytes()
        active += bool(np.any((x == lo) | (x == hi)))
    assert active > 100


def _drifting_problems(rng, count):
    """A sequence of problems as a planner's control steps make them: the same size and bounds,
    the matrix and the target drifting a little from one to the next, many bounds active."""
    n = 6
    a = np.asfortranarray(rng.normal(size=(20, n)))
    b = 3.0 * rng.normal(size=20)
    lo, hi = -np.ones(n), np.ones(n)
    for _ in range(count):
        a = np.asfortranarray(a + 0.02 * rng.normal(size=a.shape))
        b = b + 0.3 * rng.normal(size=b.shape)
        yield a, b, lo, hi


def test_a_remembered_active_set_changes_no_bit_of_the_answer(rng):
    from mjcable.planners.boxls import ActiveSetMemory

    memory = ActiveSetMemory()
    held = 0
    for a, b, lo, hi in _drifting_problems(rng, 400):
        guess = memory.held
        x = box_lsq(a, b, lo, hi, 1e-3, memory)
        assert x.tobytes() == box_lsq(a, b, lo, hi, 1e-3).tobytes()
        held += guess is not None and any(guess)
    assert held > 200  # most steps started from a remembered set with some bound held


def test_a_wrong_remembered_active_set_is_not_taken(rng):
    from mjcable.planners.boxls import ActiveSetMemory

    wrong = 0
    for _ in range(200):
        a, b, lo, hi = _random_problem(rng, 6)
        memory = ActiveSetMemory()
        memory.held = rng.integers(-1, 2, a.shape[1]).tolist()  # any guess at all
        guess = list(memory.held)
        x = box_lsq(a, b, lo, hi, 1e-3, memory)
        ref = _brute_force(a, b, lo, hi, 1e-3)
        assert np.abs(x - ref).max() < 1e-9
        truth = ((ref >= hi - 1e-12).astype(int) - (ref <= lo + 1e-12).astype(int)).tolist()
        wrong += guess != truth
        assert memory.held == truth  # and the memory now holds the answer's bounds
    assert wrong > 150  # most guesses were wrong, and none was taken


def test_a_remembered_active_set_hides_no_nan():
    """A problem with a NaN in it gives NaN whatever the memory holds (the runner then ends the
    run with a reason), never the remembered bounds."""
    from mjcable.planners.boxls import ActiveSetMemory

    a = np.ones((10, 6))
    a[3, 2] = np.nan
    lo, hi = -np.ones(6), np.ones(6)
    for guess in ([1] * 6, [1, 0, 1, 1, 1, 1], [-1] * 6):
        memory = ActiveSetMemory()
        memory.held = guess
        assert np.isnan(box_lsq(a, np.ones(10), lo, hi, 1e-3, memory)).all()
