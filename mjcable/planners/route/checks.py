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
#: The companion model splits each of the model's segments in this many (see `EdgeChecker`).
FINE_SPLIT = 2


@dataclass
class Tracked(Equilibrium):
    """A model equilibrium with the companion (finer) model's equilibrium on the same path."""

    fine: Equilibrium | None = None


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
    fine_mode: float | None = None  # least softest mode of the companion model (None: unchecked)


@dataclass
class Plan:
    nodes: list[Equilibrium]  # the path's corners, start first, goal last
    dense: list[list[Equilibrium]] = field(default_factory=list)  # per edge, its substeps


class EdgeChecker:
    """Continues the model's equilibrium along straight pose segments and checks each substep.
    Lengths in m (`length`, the cable's, `substep_m`, `snap`, `branch`, `min_gap`), the rest
    as the planner's options; `edges_checked` counts the edges tried.

    Where a fold lies depends on the discretisation: near a cusp of the fold set, a path that
    passes around it on the N-point model can cross it on a finer or continuous cable, which
    then snaps (seen on a 20-capsule chain, the N-point path's softest mode never below 0.1).
    So every substep is also followed on a companion model, the same elastica with each
    segment split in `FINE_SPLIT` (step doubling, the usual estimate of a discretisation's
    error), which must not snap either, keep the same margin from folds (the softest mode
    scales as the segment length squared) and arrive on the goal's branch. Only equilibria
    wrapped as :class:`Tracked` carry it (:meth:`attach`); `use_fine` False turns it off."""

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
        self.length = length
        self.min_mode, self.max_chord, self.min_gap = min_mode, max_chord, min_gap
        self.max_stretch = max_stretch
        self.substep_m, self.substep_rad = substep_m, substep_rad
        self.snap, self.branch = snap, branch
        self.use_model(model)
        self.use_fine = True
        self.edges_checked = 0

    def use_model(self, model: ElasticaModel) -> None:
        """Check edges on `model`, and on the same elastica (its clamp) with each segment split
        in FINE_SPLIT."""
        self.model = model
        self.follow = Follower(model)
        self.fine_model = ElasticaModel(
            FINE_SPLIT * (model.n - 1) + 1, model.l_s / FINE_SPLIT, ends=model.ends
        )
        self.fine_follow = Follower(self.fine_model)
        # `min_mode` is for a model with a segment per measured one: the softest mode of a
        # finer model falls with its segment length squared.
        self.mode_scale = 1.0 / model.stride**2
        self.fine_scale = self.mode_scale / FINE_SPLIT**2
        i, j = np.triu_indices(model.observed - 1, k=2)  # the observed polyline's segments
        self._pairs = (i, j)

    def limits(self, start: Equilibrium, goal: Equilibrium) -> Limits:
        """The generator's limits, relaxed where the start or the goal itself breaks them."""
        ends = [start, goal]
        chords = [end_distance(e) for e in ends]
        stretches = [self.model.stretch(e) for e in ends]
        modes = [self.model.softest_mode(e) for e in ends]
        pts = np.vstack([e.points for e in ends])
        fine_mode = None
        if self.use_fine and all(isinstance(e, Tracked) and e.fine is not None for e in ends):
            fine_modes = [self.fine_model.softest_mode(e.fine) for e in ends]
            fine_mode = min(self.fine_scale * self.min_mode, 0.5 * min(fine_modes))
        x0, x1, y0, y1 = workspace.BOX
        box = (
            min(x0, float(pts[:, 0].min())),
            max(x1, float(pts[:, 0].max())),
            min(y0, float(pts[:, 1].min())),
            max(y1, float(pts[:, 1].max())),
        )
        return Limits(
            mode=min(self.mode_scale * self.min_mode, 0.5 * min(modes)),
            chord=max(self.max_chord * self.length, max(chords) + 1e-9),
            stretch=max(self.max_stretch * self.length, max(stretches) + 1e-12),
            gap=min(self.min_gap, min(chords) - 1e-9),
            phi=max(workspace.MAX_ABS_PHI, max(largest_phi(e.poses) for e in ends) + 1e-9),
            box=box,
            crossing=not any(self.crosses(e.points) for e in ends),
            fine_mode=fine_mode,
        )

    def attach(self, eq: Equilibrium) -> Tracked:
        """`eq` with the companion model's equilibrium at the same poses, from the same polyline
        (each segment split); without one where that finds none, or none stable."""
        if isinstance(eq, Tracked) and eq.fine is not None:
            return eq
        fine = None
        try:
            fine = self.fine_model.solve(eq.poses, self.model.split_angles(eq.theta, FINE_SPLIT))
        except EquilibriumNotFound:
            pass
        return _tracked(eq, fine if fine is not None and fine.stable else None)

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
        self, eq: Equilibrium, target: np.ndarray, lim: Limits, fine: bool = True
    ) -> tuple[list[Equilibrium], str | None]:
        """Continue from `eq` toward the model poses `target` in substeps, checking each (on the
        companion model too, unless `fine` is False). Returns the equilibria reached (the last
        at `target` when the reason is None) and why it stopped."""
        self.edges_checked += 1
        fine_start = getattr(eq, "fine", None) if fine else None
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
        # The companion model only where the model passes: most edges tried fail on it.
        return self.follow_fine(fine_start, out, lim)

    def follow_fine(
        self, fine: Equilibrium | None, dense: list[Equilibrium], lim: Limits
    ) -> tuple[list[Equilibrium], str | None]:
        """Follow the companion model from `fine` through the poses of `dense` (the model's
        equilibria along a path), checking it; `dense` with the companion attached, or the
        part it passed and why it stopped. Unchanged where there is nothing to follow."""
        if fine is None or lim.fine_mode is None:
            return dense, None
        out: list[Equilibrium] = []
        for new in dense:
            fine = self.advance(fine, new.poses, REFINE_DEPTH, fine=True)
            if fine is None:
                return out, "snap (finer model)"
            if not self.fine_follow.margin(fine, lim.fine_mode):
                return out, "fold (finer model)"
            out.append(_tracked(new, fine))
        return out, None

    def advance(
        self, eq: Equilibrium, poses: np.ndarray, depth: int, fine: bool = False
    ) -> Equilibrium | None:
        """The equilibrium at `poses` on the branch of `eq` (of the companion model with
        `fine`), or None where the cable would snap: a move of more than `snap` (or no Newton
        convergence) is split in four, `depth` more times at most; a jump that does not shrink
        with the step is a snap, and so is a branch that ends (Newton finds no equilibrium
        near it)."""
        model, follow = (self.fine_model, self.fine_follow) if fine else (self.model, self.follow)
        new = follow(eq, poses)
        if new is not None and not follow.margin(new, 0.0):
            # Newton stayed on an unstable branch (a straight cable pushed together): where the
            # cable really goes, the model's descent says; a jump is caught as below.
            try:
                new = model.solve(poses, eq.theta, eq.mu)
            except EquilibriumNotFound:
                new = None
        if new is not None and float(np.abs(new.points - eq.points).max()) <= self.snap:
            return new
        if depth == 0:
            return None
        start = eq.poses
        for j in range(1, 5):
            part = start + (poses - start) * (j / 4) if j < 4 else poses
            eq = self.advance(eq, part, depth - 1, fine)
            if eq is None:
                return None
        return eq

    def same_branch(self, a: Equilibrium, b: Equilibrium) -> bool:
        """The same branch: the shapes agree within `branch`, and so do the companion model's
        where both carry one."""
        if float(np.abs(a.points - b.points).max()) > self.branch:
            return False
        fa, fb = getattr(a, "fine", None), getattr(b, "fine", None)
        return fa is None or fb is None or float(np.abs(fa.points - fb.points).max()) <= self.branch

    def path_to(
        self, start: Equilibrium, waypoints: list[np.ndarray], goal: Equilibrium, lim: Limits
    ) -> Plan | None:
        """Follow start -> waypoints -> goal poses; a plan if every edge passes and the cable
        arrives on the goal's branch, on the model, then on the companion model."""
        nodes, dense = [start], []
        eq = start
        for target in [*waypoints, goal.poses]:
            if np.array_equal(target, eq.poses):
                continue
            reached, why = self.edge(eq, target, lim, fine=False)
            if why is not None:
                return None
            eq = reached[-1]
            nodes.append(eq)
            dense.append(reached)
        if not self.same_branch(eq, goal):
            return None
        fine = getattr(start, "fine", None)
        for k, reached in enumerate(dense):
            reached, why = self.follow_fine(fine, reached, lim)
            if why is not None:
                return None
            dense[k], nodes[k + 1] = reached, reached[-1]
            fine = getattr(reached[-1], "fine", None)
        if not self.same_branch(nodes[-1], goal):
            return None
        nodes[-1] = goal if len(nodes) > 1 else nodes[-1]
        return Plan(nodes, dense)


def _tracked(eq: Equilibrium, fine: Equilibrium | None) -> Tracked:
    return Tracked(eq.theta, eq.mu, eq.poses, eq.points, eq.stable, fine)


def largest_phi(poses: np.ndarray) -> float:
    """The largest |phi| of the two grippers, wrapped to (-pi, pi]."""
    return max(abs(math.remainder(float(phi), 2.0 * math.pi)) for phi in poses[:, 2])


def end_distance(eq: Equilibrium) -> float:
    return float(np.linalg.norm(eq.poses[1, :2] - eq.poses[0, :2]))
