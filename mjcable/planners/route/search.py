"""Path search for the route planner: the straight pose line, fixed waypoint families, then
RRT-Connect with continuation as steering; every edge checked by
:class:`~mjcable.planners.route.checks.EdgeChecker` (see :mod:`mjcable.planners.route`)."""

from __future__ import annotations

import time

import numpy as np

from mjcable.cables.shape_model import Equilibrium
from mjcable.planners.route.checks import EdgeChecker, Limits, Plan


class RouteSearch:
    """Searches a checked path between two equilibria. `dof` (2, 3): the coordinates that may
    move; `scale` (6,): scaled pose units for distances and steering; `length`, `min_gap` in m;
    the rest as the planner's options."""

    def __init__(
        self,
        checks: EdgeChecker,
        dof: np.ndarray,
        *,
        length: float,
        min_gap: float,
        scale: np.ndarray,
        step: float,
        max_iterations: int,
        shortcuts: int,
        max_plan_s: float,
        seed: int,
    ):
        self.checks = checks
        self.dof = np.asarray(dof, bool)
        self.free = self.dof.ravel()
        self.length, self.min_gap, self.scale = length, min_gap, scale
        self.step = step
        self.max_iterations, self.shortcuts = max_iterations, shortcuts
        self.max_plan_s, self.seed = max_plan_s, seed

    def search(self, start: Equilibrium, goal: Equilibrium) -> tuple[Plan | None, str]:
        """A checked path from `start` to `goal`, and the method that found it (or why none):
        one that the companion (finer) model follows too, else one the model alone does."""
        start, goal = self.checks.attach(start), self.checks.attach(goal)
        plan, method = self._search(start, goal)
        if plan is not None or not self.checks.use_fine:
            return plan, method
        self.checks.use_fine = False
        try:
            plan, alone = self._search(start, goal)
        finally:
            self.checks.use_fine = True
        if plan is None:
            return None, method
        return plan, f"{alone} (model only: {method})"

    def _search(self, start: Equilibrium, goal: Equilibrium) -> tuple[Plan | None, str]:
        t0 = time.perf_counter()
        lim = self.checks.limits(start, goal)
        if self.checks.same_branch(start, goal) and np.allclose(
            start.poses, goal.poses, atol=1e-12
        ):
            return Plan([start, goal], [[goal]]), "none needed"
        plan = self.checks.path_to(start, [], goal, lim)
        if plan is not None:
            return plan, "direct"
        for name, waypoints in self._waypoint_families(start, goal):
            plan = self.checks.path_to(start, waypoints, goal, lim)
            if plan is not None:
                return self._shortcut_waypoints(plan, goal, lim), f"waypoints:{name}"
            if time.perf_counter() - t0 > self.max_plan_s:
                return None, "search: wall-clock cap reached in the waypoint families"
        poses, why = self._rrt(start, goal, lim, t0)
        if poses is None:
            return None, why
        plan = self.checks.path_to(start, poses[1:-1], goal, lim)
        if plan is None:
            return None, "rrt: the path found did not replay forward"
        return self._smooth(plan, goal, lim), "rrt"

    def _waypoint_families(self, start: Equilibrium, goal: Equilibrium):
        """Named waypoint sequences from the start's model poses to the goal's (only free
        coordinates differ between them)."""
        dof = self.dof
        g0, g1, g0_eq = start.poses, goal.poses, start

        def take(base: np.ndarray, mask: np.ndarray) -> np.ndarray:
            out = base.copy()
            out[mask & dof] = g1[mask & dof]
            return out

        pos = np.array([[True, True, False]] * 2)
        ang = ~pos
        end1 = np.array([[True] * 3, [False] * 3])
        phi1 = ang & end1
        phi2 = ang & ~end1
        yield "angles first", [take(g0, ang)]
        yield "positions first", [take(g0, pos)]
        yield "end 1 first", [take(g0, end1)]
        yield "end 2 first", [take(g0, ~end1)]
        yield "phi1, phi2, positions", [take(g0, phi1), take(g0, ang)]
        yield "phi2, phi1, positions", [take(g0, phi2), take(g0, ang)]
        for fraction in (0.9, 0.93, 0.95, 0.97):
            apart = self._with_chord(g0, fraction * self.length)
            if apart is None:
                continue
            tag = f"apart to {fraction:g} L"
            yield f"{tag}, phi1, phi2, back", [apart, take(apart, phi1), take(apart, ang)]
            yield f"{tag}, phi2, phi1, back", [apart, take(apart, phi2), take(apart, ang)]
            yield f"{tag}, angles, back", [apart, take(apart, ang)]
        # Inversions: nearly taut, the ends turned toward the side the start bulges to, then
        # one after the other past the goal's angles toward the goal's side (both at once meets
        # the straight bifurcation), then to the goal.
        start_side, goal_side = bulge_side(g0_eq), bulge_side(goal)
        for fraction in (0.93, 0.95):
            apart = self._with_chord(g0, fraction * self.length)
            if apart is None or not dof[:, 2].all():
                continue
            d = apart[1, :2] - apart[0, :2]
            chord = float(np.arctan2(d[1], d[0]))
            chord += 2.0 * np.pi * round((float(g0[:, 2].mean()) - chord) / (2.0 * np.pi))
            for turn in (0.6, 0.9):
                pre = apart.copy()
                pre[:, 2] = chord + start_side * turn * np.array([1.0, -1.0])
                over = apart.copy()
                over[:, 2] = chord + goal_side * turn * np.array([1.0, -1.0])
                first1, first2 = pre.copy(), pre.copy()
                first1[0, 2], first2[1, 2] = over[0, 2], over[1, 2]
                tag = f"apart to {fraction:g} L, ends turned {turn:g} rad"
                yield f"{tag}, phi1 first, back", [apart, pre, first1, over]
                yield f"{tag}, phi2 first, back", [apart, pre, first2, over]
        chord0 = float(np.linalg.norm(g0[1, :2] - g0[0, :2]))
        for fraction in (0.85, 0.7):
            together = self._with_chord(g0, fraction * chord0)
            if together is None:
                continue
            tag = f"together to {fraction:g} chord"
            yield f"{tag}, angles, positions", [together, take(together, ang)]
            yield (
                f"{tag}, phi1, phi2, positions",
                [
                    together,
                    take(together, phi1),
                    take(together, ang),
                ],
            )

    def _with_chord(self, g: np.ndarray, chord: float) -> np.ndarray | None:
        """`g` with the end distance set to `chord` along the current chord, moving the free end
        positions symmetrically (or only the free one)."""
        dof = self.dof
        d = g[1, :2] - g[0, :2]
        now = float(np.linalg.norm(d))
        if now < 1e-9 or chord < self.min_gap:
            return None
        u = d / now
        move1, move2 = bool(dof[0, :2].all()), bool(dof[1, :2].all())
        if not (move1 or move2):
            return None
        out = g.copy()
        extra = chord - now
        share = 0.5 if (move1 and move2) else 1.0
        if move1:
            out[0, :2] -= share * extra * u
        if move2:
            out[1, :2] += share * extra * u
        return out

    def _shortcut_waypoints(self, plan: Plan, goal: Equilibrium, lim: Limits) -> Plan:
        """Drop each waypoint that the path does not need (greedy, from the start)."""
        k = 1
        while k < len(plan.nodes) - 1:
            poses = [n.poses for n in plan.nodes[1:-1]]
            trial = self.checks.path_to(plan.nodes[0], poses[: k - 1] + poses[k:], goal, lim)
            if trial is not None:
                plan = trial
            else:
                k += 1
        return plan

    def _smooth(self, plan: Plan, goal: Equilibrium, lim: Limits) -> Plan:
        """Random shortcuts: replace the path between two corners by a straight edge where that
        edge passes and arrives on the same branch (seeded)."""
        rng = np.random.default_rng(self.seed + 1)
        for _ in range(self.shortcuts):
            count = len(plan.nodes)
            if count <= 2:
                break
            i, j = sorted(rng.choice(count, size=2, replace=False))
            if j - i < 2:
                continue
            reached, why = self.checks.edge(plan.nodes[i], plan.nodes[j].poses, lim)
            if why is not None or not self.checks.same_branch(reached[-1], plan.nodes[j]):
                continue
            poses = [n.poses for n in plan.nodes[1 : i + 1]] + [n.poses for n in plan.nodes[j:-1]]
            trial = self.checks.path_to(plan.nodes[0], poses, goal, lim)
            if trial is not None:
                plan = trial
        return self._shortcut_waypoints(plan, goal, lim)

    def _rrt(
        self, start: Equilibrium, goal: Equilibrium, lim: Limits, t0: float
    ) -> tuple[list[np.ndarray] | None, str]:
        """RRT-Connect in the free pose coordinates; continuation steers. Returns the model
        poses of the path's corners (start first, goal last) or None and why."""
        rng = np.random.default_rng(self.seed)
        free, scale = self.free, self.scale[self.free]
        q0, q1 = start.poses.ravel()[free], goal.poses.ravel()[free]
        lo, hi = np.minimum(q0, q1), np.maximum(q0, q1)
        angle = np.tile([False, False, True], 2)[free]
        margin = np.where(angle, 1.0, 0.3 * self.length)
        lo, hi = lo - margin, hi + margin
        x0, x1, y0, y1 = lim.box
        box_lo = np.tile([x0, y0, -np.inf], 2)[free]
        box_hi = np.tile([x1, y1, np.inf], 2)[free]
        lo, hi = np.maximum(lo, box_lo), np.minimum(hi, box_hi)
        template = start.poses.ravel().copy()

        def full(q: np.ndarray) -> np.ndarray:
            out = template.copy()
            out[free] = q
            return out.reshape(2, 3)

        trees = [Tree(q0, start), Tree(q1, goal)]
        for it in range(self.max_iterations):
            if time.perf_counter() - t0 > self.max_plan_s:
                return None, f"rrt: wall-clock cap of {self.max_plan_s:g} s after {it} iterations"
            a, b = trees[it % 2], trees[(it + 1) % 2]
            target = b.q[0] if rng.random() < 0.1 else lo + (hi - lo) * rng.random(lo.size)
            new = self._extend(a, target, full, scale, lim, connect=False)
            if new is None:
                continue
            reached = self._extend(b, a.q[new], full, scale, lim, connect=True)
            if reached is None or not np.array_equal(b.q[reached], a.q[new]):
                continue
            if not self.checks.same_branch(a.eq[new], b.eq[reached]):
                continue
            path_a = a.path(new)
            path_b = b.path(reached)
            forward = path_a + path_b[::-1][1:] if a is trees[0] else path_b + path_a[::-1][1:]
            return [full(q) for q in forward], "rrt"
        return None, f"rrt: no path within {self.max_iterations} iterations"

    def _extend(self, tree, target, full, scale, lim, *, connect: bool) -> int | None:
        """Grow `tree` from its node nearest `target` by steps of `self.step` (scaled); one step,
        or (connect) until it arrives or is blocked. Returns the index of the last node added."""
        near = tree.nearest(target, scale)
        added = None
        while True:
            q = tree.q[near]
            delta = (target - q) * scale
            dist = float(np.linalg.norm(delta))
            if dist < 1e-12:
                return added if added is not None else near
            q_new = target if dist <= self.step else q + delta * (self.step / dist) / scale
            reached, why = self.checks.edge(tree.eq[near], full(q_new), lim)
            if why is not None:
                return added
            near = tree.add(q_new, reached[-1], near)
            added = near
            if not connect:
                return added


class Tree:
    """A search tree: free pose coordinates, the equilibrium at each, parent indices."""

    def __init__(self, q: np.ndarray, eq: Equilibrium):
        self.q: list[np.ndarray] = [np.asarray(q, float)]
        self.eq: list[Equilibrium] = [eq]
        self.parent: list[int] = [-1]

    def add(self, q: np.ndarray, eq: Equilibrium, parent: int) -> int:
        self.q.append(np.asarray(q, float))
        self.eq.append(eq)
        self.parent.append(parent)
        return len(self.q) - 1

    def nearest(self, q: np.ndarray, scale: np.ndarray) -> int:
        d = (np.asarray(self.q) - q) * scale
        return int(np.argmin(np.einsum("ij,ij->i", d, d)))

    def path(self, k: int) -> list[np.ndarray]:
        """Root to node k."""
        out = []
        while k >= 0:
            out.append(self.q[k])
            k = self.parent[k]
        return out[::-1]


def bulge_side(eq: Equilibrium) -> float:
    """+1 when the cable bulges to the left of the chord from end 1 to end 2, else -1."""
    d = eq.poses[1, :2] - eq.poses[0, :2]
    rel = eq.points - eq.poses[0, :2]
    return 1.0 if float(np.sum(d[0] * rel[:, 1] - d[1] * rel[:, 0])) >= 0.0 else -1.0
