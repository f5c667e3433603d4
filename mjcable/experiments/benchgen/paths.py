"""Following a gripper path on a cable model by branch continuation, with every check a
benchmark path must pass (snaps, folds, tautness, workspace, self-crossing, bend limit): see
:mod:`mjcable.experiments.benchgen` for the rules."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mjcable.cables.shape_model import ElasticaModel, Equilibrium, EquilibriumNotFound
from mjcable.cables.statics import chain_statics, corrected_chain_statics
from mjcable.core import workspace
from mjcable.core.geometry import resample_by_arclength, segment_angles, self_intersects, unit
from mjcable.core.shape_rules import curvature_limit
from mjcable.core.task import (
    Cable,
    Task,
)
from mjcable.errors import ConfigError, MjcableError, TaskError
from mjcable.experiments.oracle import MAX_STRETCH_FRACTION, arclength_weights
from mjcable.experiments.taskgen import MIN_SOFTEST_MODE

#: "mujoco" is the MuJoCo plants' default chain (second-order, half-length end capsules);
#: "mujoco-paper-ends" the chain with the paper's rigid full-length end capsules, on which the
#: published reconfig-chain set was made.
MODELS = ("mass-spring", "mujoco", "mujoco-paper-ends")
CHAIN_SEGMENTS = 20

#: Largest end distance along a path, as a fraction of L: beyond it the cable is nearly taut.
TAUT_FRACTION = 0.995
#: Continuation substeps: at most this fraction of l_s of gripper travel, and this many rad.
STEP_FRACTION = 0.05
STEP_RAD = 0.02
#: A substep snaps when the largest point move exceeds SNAP_RATIO times the Jacobian's
#: prediction plus SNAP_FLOOR * l_s; on a branch the two agree to second order in the step.
SNAP_RATIO = 2.0
SNAP_FLOOR = 1e-3


class PathRejected(MjcableError):
    """A drawn path broke one of the checks; `reason` is a short key (counted per family)."""

    def __init__(self, reason: str, detail: str = ""):
        self.reason = reason
        super().__init__(f"{reason}: {detail}" if detail else reason)


# ---------------------------------------------------------------------------------------------
# The model a benchmark is made on, seen at the task's N points.


@dataclass
class Statics:
    """A cable model and how the task sees it: N points evenly spaced by arc length."""

    name: str
    model: ElasticaModel
    cable: Cable
    #: Flexible segments and the distance between flexible joints: the model's n - 1 and l_s,
    #: or half and twice them on the corrected chain's half-length grid, whose every other joint
    #: stands for a rigid capsule.
    segments: int = 0
    joint_spacing: float = 0.0
    _w: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if self.model.n != self.cable.points:
            self._w = arclength_weights(self.model.n, self.cable.points)
        if not self.segments:
            self.segments, self.joint_spacing = self.model.n - 1, self.model.l_s

    def observe(self, eq: Equilibrium) -> np.ndarray:
        return eq.points if self._w is None else self._w @ eq.points

    def margin(self, eq: Equilibrium) -> float:
        """Softest mode scaled to the task's N: comparable with taskgen.MIN_SOFTEST_MODE (it
        falls as the square of the number of segments). On the half-length grid each capsule's
        angle is two of the model's angles, which halves the eigenvalue of the same mode: it is
        scaled by segments / (n - 1) as well (0.45-0.48 of a uniform 19-segment chain's
        unscaled, measured on three shipped shapes)."""
        scale = ((self.model.n - 1) / (self.cable.points - 1)) ** 2
        if self.segments != self.model.n - 1:
            scale *= self.segments / (self.model.n - 1)
        return self.model.softest_mode(eq) * scale

    def from_shape(self, poses: np.ndarray, shape: np.ndarray) -> Equilibrium:
        """The equilibrium at `poses` nearest a task shape (resampled to the model's points)."""
        if self._w is not None:
            shape = resample_by_arclength(shape, self.model.n)
        return self.model.solve_from_points(poses, shape)

    def guess(self, poses: np.ndarray) -> np.ndarray:
        """Segment angles of a cubic Hermite curve between the poses (a warm start)."""
        p1, p2 = poses[0, :2], poses[1, :2]
        t1, t2 = unit(poses[0, 2]), unit(poses[1, 2])
        s = np.linspace(0.0, 1.0, 400)[:, None]
        h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
        h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
        length = self.cable.length
        curve = h00 * p1 + h10 * length * t1 + h01 * p2 + h11 * length * t2
        return segment_angles(resample_by_arclength(curve, self.model.n))


def statics_for(cable: Cable, model: str) -> Statics:
    """The named model of `cable` (one of MODELS)."""
    if model == "mass-spring":
        return Statics(model, ElasticaModel(cable.points, cable.segment_length), cable)
    if model in ("mujoco", "mujoco-paper-ends"):
        shape = np.zeros((cable.points, 2))
        holder = Task("statics", "BMDeform", "", cable, shape, shape)
        if model == "mujoco-paper-ends":
            return Statics(model, chain_statics(holder, CHAIN_SEGMENTS), cable)
        grid = corrected_chain_statics(holder, CHAIN_SEGMENTS)
        return Statics(model, grid, cable, segments=CHAIN_SEGMENTS - 1, joint_spacing=2 * grid.l_s)
    raise ConfigError(f"--model: expected one of {', '.join(MODELS)}, got {model!r}")


# ---------------------------------------------------------------------------------------------
# Following a path, with every check.


@dataclass
class Trace:
    """What a path did: its end equilibria and its difficulty."""

    initial: Equilibrium
    final: Equilibrium
    max_end_distance: float
    max_joint_bend: float
    substeps: int


def _check_state(statics: Statics, eq: Equilibrium, start: bool = False) -> None:
    cable = statics.cable
    gap = float(np.linalg.norm(eq.poses[1, :2] - eq.poses[0, :2]))
    if gap > TAUT_FRACTION * cable.length:
        raise PathRejected("taut", f"end distance {gap:.4f} m")
    if statics.model.stretch(eq) > MAX_STRETCH_FRACTION * cable.length:
        raise PathRejected("taut", "the cable is pulled straight between the grippers")
    if gap < workspace.MIN_GRIPPER_GAP:
        raise PathRejected("grippers close", f"{gap:.3f} m")
    margin = statics.margin(eq)
    if margin < MIN_SOFTEST_MODE:
        raise PathRejected("fold", f"softest mode {margin:.3f}")
    if workspace.first_point_outside(eq.points) is not None:
        raise PathRejected("workspace", "a cable point leaves the box")
    for end in (0, 1):
        if not workspace.pose_reachable(end, eq.poses[end], start):
            raise PathRejected("arm reach", f"end {end + 1} pose {np.round(eq.poses[end], 3)}")
    if self_intersects(eq.points):
        raise PathRejected("self-crossing")
    bend = float(np.abs(np.diff(eq.theta)).max()) / statics.joint_spacing
    if bend > curvature_limit(cable):
        raise PathRejected("too sharp", f"curvature {bend:.1f} /m")


def start(statics: Statics, poses: np.ndarray) -> Equilibrium:
    """The stable equilibrium at `poses` from a Hermite warm start, checked."""
    try:
        eq = statics.model.solve(poses, statics.guess(poses))
    except EquilibriumNotFound as exc:
        raise PathRejected("no equilibrium", str(exc)) from None
    if not eq.stable:
        raise PathRejected("unstable")
    _check_state(statics, eq, start=True)
    return eq


def follow(statics: Statics, eq: Equilibrium, waypoints: np.ndarray) -> Trace:
    """Continue from `eq` (at waypoints[0]) along straight legs through `waypoints` (K, 2, 3),
    in substeps, checking every substep. Raises PathRejected."""
    model, l_s = statics.model, statics.cable.segment_length
    floor = SNAP_FLOOR * l_s
    first = eq
    max_dist = float(np.linalg.norm(eq.poses[1, :2] - eq.poses[0, :2]))
    max_bend = _max_bend(statics.observe(eq))
    substeps = 0
    for a, b in zip(waypoints[:-1], waypoints[1:], strict=True):
        change = b - a
        count = int(
            math.ceil(
                max(
                    np.abs(change[:, :2]).max() / (STEP_FRACTION * l_s),
                    np.abs(change[:, 2]).max() / STEP_RAD,
                    1.0,
                )
            )
        )
        for k in range(1, count + 1):
            poses = a + change * (k / count) if k < count else b
            predicted = (model.jacobian(eq) @ (poses - eq.poses).ravel()).reshape(-1, 2)
            try:
                new = model.solve(poses, eq.theta, eq.mu)
            except EquilibriumNotFound as exc:
                raise PathRejected("no equilibrium", str(exc)) from None
            if not new.stable:
                raise PathRejected("unstable")
            moved = float(np.linalg.norm(new.points - eq.points, axis=1).max())
            expected = float(np.linalg.norm(predicted, axis=1).max())
            if moved > SNAP_RATIO * expected + floor:
                raise PathRejected("snap", f"moved {moved * 1e3:.2f} mm, {expected * 1e3:.2f} mm")
            eq = new
            _check_state(statics, eq)
            max_dist = max(max_dist, float(np.linalg.norm(eq.poses[1, :2] - eq.poses[0, :2])))
            max_bend = max(max_bend, _max_bend(statics.observe(eq)))
            substeps += 1
    return Trace(first, eq, max_dist, max_bend, substeps)


def _max_bend(points: np.ndarray) -> float:
    return float(np.abs(np.diff(segment_angles(points))).max())


def replay(task: Task) -> Trace:
    """Follow a generated task's path again from its initial shape, on the model it was made on
    (every check applies). Raises PathRejected, or TaskError for a task without the table."""
    info = task.benchmark
    if info is None or info.generating_poses is None:
        raise TaskError(task.source, "benchmark.generating_poses", "missing (not generated)")
    statics = statics_for(task.cable, info.model)
    waypoints = info.generating_poses.reshape(-1, 2, 3)
    eq = statics.from_shape(waypoints[0], task.initial)
    return follow(statics, eq, waypoints)
