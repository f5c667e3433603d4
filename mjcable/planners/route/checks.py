"""Edge checking for the route planner: continuation along a pose segment, every substep checked
against the limits a task generator applies to its paths (see :mod:`mjcable.planners.route`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mjcable.cables.shape_model import ElasticaModel, Equilibrium, EquilibriumNotFound
from mjcable.core import workspace
from mjcable.planners.route.follower import Follower

#: How often a substep with a large move is split in four before the move counts as a snap.
REFINE_DEPTH = 3


@dataclass
class Limits:
    """What every equilibrium along a path must satisfy."""

    mode: float  # least softest mode
    chord: float  # largest end distance, m
    stretch: float  # largest pull beyond the length (ElasticaModel.stretch), m
    gap: float  # least end distance, m
    phi: float  # largest |gripper angle| (wrapped), rad
    box: tuple[float, float, float, float]  # x_min, x_max, y_min, y_max
    crossing: bool  # check for self-crossing


@dataclass
class Plan:
    nodes: list[Equilibrium]  # the path's corners, start first, goal last
    dense: list[list[Equilibrium]] = field(default_factory=list)  # per edge, its substeps


class EdgeChecker:
    """Continues the model's equilibrium along straight pose segments and checks each substep.
    Lengths in m (`length`, the cable's, `substep_m`, `snap`, `branch`, `min_gap`), the rest
    as the planner's options; `edges_checked` counts the edges tried."""

    def __init__(
        self,
        model: ElasticaModel,
        *,
        length: float,
        min_mode: float,
        max_chord: float,
        max_stretch: float,
        min_gap: float,
        substep_m: float,
        substep_rad: float,
        snap: float,
        branch: float,
    ):
        self.model = model
        self.length = length
        self.min_mode, self.max_chord, self.min_gap = min_mode, max_chord, min_gap
        self.max_stretch = max_stretch
        self.substep_m, self.substep_rad = substep_m, substep_rad
        self.snap, self.branch = snap, branch
        self.follow = Follower(model)
        i, j = np.triu_indices(model.n - 1, k=2)
        self._pairs = (i, j)
        self.edges_checked = 0

    def limits(self, start: Equilibrium, goal: Equilibrium) -> Limits:
        """The generator's limits, relaxed where the start or the goal itself breaks them."""
        ends = [start, goal]
        chords = [end_distance(e) for e in ends]
        stretches = [self.model.stretch(e) for e in ends]
        modes = [self.model.softest_mode(e) for e in ends]
        pts = np.vstack([e.points for e in ends])
        x0, x1, y0, y1 = workspace.BOX
        box = (
            min(x0, float(pts[:, 0].min())),
            max(x1, float(pts[:, 0].max())),
            min(y0, float(pts[:, 1].min())),
            max(y1, float(pts[:, 1].max())),
        )
        return Limits(
            mode=min(self.min_mode, 0.5 * min(modes)),
            chord=max(self.max_chord * self.length, max(chords) + 1e-9),
            stretch=max(self.max_stretch * self.length, max(stretches) + 1e-12),
            gap=min(self.min_gap, min(chords) - 1e-9),
            phi=max(workspace.MAX_ABS_PHI, max(largest_phi(e.poses) for e in ends) + 1e-9),
            box=box,
            crossing=not any(self.crosses(e.points) for e in ends),
        )

    def crosses(self, points: np.ndarray, theta: np.ndarray | None = None) -> bool:
        """True when two non-adjacent segments of the polyline intersect. A polyline that turns
        by less than pi in all cannot (given `theta`, its segment angles, that is checked
        first: it spares the pairwise test almost always)."""
        if theta is not None and float(np.abs(np.diff(theta)).sum()) < np.pi:
            return False
        i, j = self._pairs
        a, b = points[i], points[i + 1]
        c, d = points[j], points[j + 1]

        def orient(p, q, r):
            return (q[:, 0] - p[:, 0]) * (r[:, 1] - p[:, 1]) - (q[:, 1] - p[:, 1]) * (
                r[:, 0] - p[:, 0]
            )

        o1, o2 = orient(a, b, c), orient(a, b, d)
        o3, o4 = orient(c, d, a), orient(c, d, b)
        return bool(np.any((o1 * o2 < 0) & (o3 * o4 < 0)))

    def violation(self, eq: Equilibrium, lim: Limits) -> str | None:
        """Why `eq` may not lie on a path (None: it may)."""
        if not self.follow.margin(eq, lim.mode):
            return "fold"
        chord = end_distance(eq)
        if chord > lim.chord or self.model.stretch(eq) > lim.stretch:
            return "taut"
        if chord < lim.gap:
            return "gap"
        if largest_phi(eq.poses) > lim.phi:
            return "gripper angle"
        x, y = eq.points[:, 0], eq.points[:, 1]
        x0, x1, y0, y1 = lim.box
        if x.min() < x0 or x.max() > x1 or y.min() < y0 or y.max() > y1:
            return "workspace"
        if lim.crossing and self.crosses(eq.points, eq.theta):
            return "self-crossing"
        return None

    def edge(
        self, eq: Equilibrium, target: np.ndarray, lim: Limits
    ) -> tuple[list[Equilibrium], str | None]:
        """Continue from `eq` toward the model poses `target` in substeps, checking each. Returns
        the equilibria reached (the last at `target` when the reason is None) and why it
        stopped."""
        self.edges_checked += 1
        start = eq.poses
        change = np.asarray(target, float) - start
        count = int(
            math.ceil(
                max(
                    float(np.abs(change[:, :2]).max()) / self.substep_m,
                    float(np.abs(change[:, 2]).max()) / self.substep_rad,
                    1.0,
                )
            )
        )
        out: list[Equilibrium] = []
        for k in range(1, count + 1):
            poses = start + change * (k / count) if k < count else np.asarray(target, float)
            new = self.advance(eq, poses, REFINE_DEPTH)
            if new is None:
                return out, "snap"
            why = self.violation(new, lim)
            if why is not None:
                return out, why
            out.append(new)
            eq = new
        return out, None

    def advance(self, eq: Equilibrium, poses: np.ndarray, depth: int) -> Equilibrium | None:
        """The equilibrium at `poses` on the branch of `eq`, or None where the cable would snap:
        a move of more than `snap` (or no Newton convergence) is split in four, `depth` more
        times at most; a jump that does not shrink with the step is a snap, and so is a branch
        that ends (Newton finds no equilibrium near it)."""
        new = self.follow(eq, poses)
        if new is not None and not self.follow.margin(new, 0.0):
            # Newton stayed on an unstable branch (a straight cable pushed together): where the
            # cable really goes, the model's descent says; a jump is caught as below.
            try:
                new = self.model.solve(poses, eq.theta, eq.mu)
            except EquilibriumNotFound:
                new = None
        if new is not None and float(np.abs(new.points - eq.points).max()) <= self.snap:
            return new
        if depth == 0:
            return None
        start = eq.poses
        for j in range(1, 5):
            eq = self.advance(eq, start + (poses - start) * (j / 4) if j < 4 else poses, depth - 1)
            if eq is None:
                return None
        return eq

    def same_branch(self, a: Equilibrium, b: Equilibrium) -> bool:
        return float(np.abs(a.points - b.points).max()) <= self.branch

    def path_to(
        self, start: Equilibrium, waypoints: list[np.ndarray], goal: Equilibrium, lim: Limits
    ) -> Plan | None:
        """Follow start -> waypoints -> goal poses; a plan if every edge passes and the cable
        arrives on the goal's branch."""
        nodes, dense = [start], []
        eq = start
        for target in [*waypoints, goal.poses]:
            if np.array_equal(target, eq.poses):
                continue
            reached, why = self.edge(eq, target, lim)
            if why is not None:
                return None
            eq = reached[-1]
            nodes.append(eq)
            dense.append(reached)
        if not self.same_branch(eq, goal):
            return None
        nodes[-1] = goal if len(nodes) > 1 else nodes[-1]
        return Plan(nodes, dense)


def largest_phi(poses: np.ndarray) -> float:
    """The largest |phi| of the two grippers, wrapped to (-pi, pi]."""
    return max(abs(math.remainder(float(phi), 2.0 * math.pi)) for phi in poses[:, 2])


def end_distance(eq: Equilibrium) -> float:
    return float(np.linalg.norm(eq.poses[1, :2] - eq.poses[0, :2]))
