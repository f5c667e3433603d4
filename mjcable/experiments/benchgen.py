"""Benchmark tasks reachable by construction (`mjcable make-benchmark`).

Each task starts from an equilibrium of a cable model at random grasp poses and follows a random
pose path, in small substeps of branch continuation, to the desired shape: the equilibrium where
the path ends. Only the setup's free coordinates move (UIDeform: end 2; BIDeform: end 1 only
turns, end 2 is free; BMDeform: all six), so a planner that follows the path exists.

Models (``--model``): ``mass-spring``, the N-point discrete elastica the `equilibrium` planner
also uses (:class:`~mjcable.cables.shape_model.ElasticaModel`); ``mujoco``, the statics of the
plants' 20-capsule chain (:func:`~mjcable.experiments.oracle.chain_statics`, a 21-point elastica)
observed at the task's N points evenly spaced by arc length, as the MuJoCo plants measure it.

The path is rejected, and another drawn, if at any substep:

* the solve snaps: the largest point move exceeds SNAP_RATIO times the move the branch's
  Jacobian predicts for that pose change (plus a floor), or the solve fails or lands on an
  unstable equilibrium;
* the cable comes close to a fold: the softest mode of the potential, scaled to the task's N
  (it falls as 1 / (segments)^2 for the same cable), is below taskgen.MIN_SOFTEST_MODE;
* it goes taut (end distance > TAUT_FRACTION * L, or the stiff end spring pulled beyond the
  planners' MAX_STRETCH_FRACTION) or the grippers come closer than workspace.MIN_GRIPPER_GAP
  (0.30 m, what the arms need; not the 0.12 m first asked for);
* a cable point leaves :data:`mjcable.core.workspace.BOX` or a gripper pose fails
  :func:`mjcable.core.workspace.pose_reachable` (the initial poses with ``start``: each gripper on
  its arm's side);
* the cable crosses itself (:func:`mjcable.core.geometry.self_intersects` on the model's points) or
  bends tighter than :func:`mjcable.core.shape_rules.curvature_limit` at a joint of the model;

and at the end if the desired shape is within the family's MIN_CHANGE_MM (mean point distance)
of the initial one, is not what the family promises, or the task fails
:func:`mjcable.core.task.task_from_dict`. Each task file gives its initial grasp poses
(``shape.initial_poses``): on the ``mujoco`` model the end chords of the N observed points are
not the grippers' angles (by up to 0.29 rad measured on strongly bent ends).

Poses are built from a chord: end 1 at p1 (UIDeform, BIDeform) or the chord's centre
(BMDeform), the chord's direction psi and length D, and each end's angle to the chord, a1 and a2
(a1 > 0 > a2: an arch bulging to the left of the chord, "up" for psi = 0; a1 < 0 < a2: a U;
a1 and a2 of one sign: an S). UIDeform and BIDeform use the 0.70 m cable with end 1 near the
origin, BMDeform the 0.50 m cable centred between the arms' bases (the shipped tasks' cables);
D starts in U(0.78, 0.93) L (U(a, b): uniform). Families, with their random parameters:

* ``gentle`` (every setup): from a random bend (a1, a2 in U(-0.4, 0.4)), each free coordinate
  nudged (angles +-0.3 rad, D +-0.04 L, psi +-0.1 rad, BMDeform's centre +-3 cm);
* ``inversion`` (BIDeform, BMDeform; UIDeform cannot turn end 1, and with its tangent held an
  arch can only become a U by snapping through): an arch (a = U(0.3, 0.7)) becomes a U or back
  through a shallow S: the chord lengthens to (1 - delta) L, delta in U(0.02, 0.06), the ends
  go to +-k sqrt(delta), k in U(2.35, 2.6), one end then the other turns over, and the chord
  shortens again to the mirrored bend (see :func:`_inversion` for why k);
* ``c-to-s`` (every setup): a C (a1 = -a2, a in U(0.3, 0.6)) becomes an S (one end turned to
  the other side, to U(0.8, 1.2) a, the chord not shortening) or back; UIDeform turns end 2,
  the others either end;
* ``rotation`` (BMDeform): the whole cable turned about its chord's centre by U(30, 90) degrees
  either way while its bend changes (gentle nudges, end 1 +-0.3 rad more), in legs of at most
  15 degrees;
* ``translation`` (BMDeform): the whole cable moved U(0.1, 0.3) m in a random direction (its
  centre staying in x 0.2-0.5 m, y +-0.15 m) while its bend changes, in three legs;
* ``end-rotation`` (every setup): one end (UIDeform: end 2; else either) turned by |dphi| in
  U(0.8, 1.5) rad "with" the bulge, from an S to a C, ending 0.3-0.9 rad from the chord, the
  chord shortened by up to 0.08 L.

A shape must also be what its family promises (:func:`bend_sides`): an inversion goes from a C
to the mirror C, c-to-s between a C and an S (points within OUTCOME_FLOOR L of the chord count
on neither side).

A task file carries its family, the model it was made on, its own seed (the path is
reproducible from it alone), its difficulty and its generating poses (the waypoints the path
runs through in straight lines of pose space; the oracle's, never a planner's) in the optional
``[benchmark]`` table (:class:`mjcable.core.task.BenchmarkInfo`). Difficulty: the gripper
translation along the path (both ends summed, m), the total |dphi| (rad), the largest |theta_j -
theta_{j-1}| of the N observed points along the path and the least slack 1 - (largest end distance)
/ L. Task ``i`` of a benchmark has setup and family ``combos[i % len(combos)]`` (setups outer,
families inner, the order of SETUPS and FAMILIES) and draws from ``default_rng(seed_i)``, seed_i
from ``SeedSequence([seed, i])``: no task depends on another; the same seed gives byte-identical
files.
"""

from __future__ import annotations

import math
import sys
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from mjcable.cables.shape_model import ElasticaModel, Equilibrium, EquilibriumNotFound
from mjcable.core import workspace
from mjcable.core.geometry import resample_by_arclength, segment_angles, self_intersects, unit
from mjcable.core.shape_rules import curvature_limit
from mjcable.core.task import (
    SETUP_DOF,
    SETUPS,
    BenchmarkInfo,
    Cable,
    Task,
    task_from_dict,
    task_to_toml,
)
from mjcable.errors import ConfigError, MjcableError, TaskError
from mjcable.experiments.oracle import MAX_STRETCH_FRACTION, arclength_weights, chain_statics
from mjcable.experiments.taskgen import CABLE_50, CABLE_70, MIN_SOFTEST_MODE

FAMILIES = ("gentle", "inversion", "c-to-s", "rotation", "translation", "end-rotation")
#: The setups each family applies to (see the module docstring for why the others cannot).
FAMILY_SETUPS = {
    "gentle": SETUPS,
    "inversion": ("BIDeform", "BMDeform"),
    "c-to-s": SETUPS,
    "rotation": ("BMDeform",),
    "translation": ("BMDeform",),
    "end-rotation": SETUPS,
}
MODELS = ("mass-spring", "mujoco")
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
#: Least mean point distance (mm) between the initial and the desired shape, per family.
MIN_CHANGE_MM = {
    "gentle": 3.0,
    "inversion": 20.0,
    "c-to-s": 15.0,
    "rotation": 40.0,
    "translation": 80.0,
    "end-rotation": 20.0,
}
#: Points closer to their chord than this fraction of L count on neither side of it when a
#: shape is classified as a C or an S.
OUTCOME_FLOOR = 0.02
#: Paths drawn per task before giving up.
MAX_ATTEMPTS = 60


class PathRejected(MjcableError):
    """A drawn path broke one of the checks; `reason` is a short key (counted per family)."""

    def __init__(self, reason: str, detail: str = ""):
        self.reason = reason
        super().__init__(f"{reason}: {detail}" if detail else reason)


class GenerationFailed(MjcableError):
    """No path passed the checks within MAX_ATTEMPTS draws."""


# ---------------------------------------------------------------------------------------------
# The model a benchmark is made on, seen at the task's N points.


@dataclass
class Statics:
    """A cable model and how the task sees it: N points evenly spaced by arc length."""

    name: str
    model: ElasticaModel
    cable: Cable
    _w: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if self.model.n != self.cable.points:
            self._w = arclength_weights(self.model.n, self.cable.points)

    def observe(self, eq: Equilibrium) -> np.ndarray:
        return eq.points if self._w is None else self._w @ eq.points

    def margin(self, eq: Equilibrium) -> float:
        """Softest mode scaled to the task's N: comparable with taskgen.MIN_SOFTEST_MODE."""
        scale = ((self.model.n - 1) / (self.cable.points - 1)) ** 2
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
    if model == "mujoco":
        shape = np.zeros((cable.points, 2))
        holder = Task("statics", "BMDeform", "", cable, shape, shape)
        return Statics(model, chain_statics(holder, CHAIN_SEGMENTS), cable)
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
    bend = float(np.abs(np.diff(eq.theta)).max()) / statics.model.l_s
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


# ---------------------------------------------------------------------------------------------
# Families: waypoints from a chord description.


@dataclass
class Chord:
    """Grasp poses as a chord: `anchor` is end 1 (UIDeform, BIDeform) or the chord's centre
    (BMDeform); psi its direction, dist its length, a1 / a2 each end's angle to it."""

    anchor: np.ndarray
    psi: float
    dist: float
    a1: float
    a2: float

    def poses(self, setup: str, phi1: float | None = None) -> np.ndarray:
        e = unit(self.psi)
        if setup == "BMDeform":
            p1 = self.anchor - 0.5 * self.dist * e
        else:
            p1 = self.anchor
        p2 = p1 + self.dist * e
        first = self.psi + self.a1 if phi1 is None else phi1
        return np.array([[p1[0], p1[1], first], [p2[0], p2[1], self.psi + self.a2]])


def _lerp(a: Chord, b: Chord, t: float) -> Chord:
    return Chord(
        a.anchor + (b.anchor - a.anchor) * t,
        a.psi + (b.psi - a.psi) * t,
        a.dist + (b.dist - a.dist) * t,
        a.a1 + (b.a1 - a.a1) * t,
        a.a2 + (b.a2 - a.a2) * t,
    )


def _base(setup: str, cable: Cable, rng: np.random.Generator, a1: float, a2: float) -> Chord:
    length = cable.length
    if setup == "BMDeform":
        # Centred between the arms' bases: each gripper starts on its own arm's side.
        anchor = np.array([rng.uniform(0.33, 0.37), rng.uniform(-0.12, 0.12)])
        psi = rng.uniform(-0.3, 0.3)
    else:
        anchor = np.array([rng.uniform(0.0, 0.05), rng.uniform(-0.1, 0.1)])
        psi = rng.uniform(-0.2, 0.2)
    return Chord(anchor, psi, length * rng.uniform(0.78, 0.93), a1, a2)


def _sign(rng: np.random.Generator) -> float:
    return 1.0 if rng.random() < 0.5 else -1.0


def _nudge(c: Chord, setup: str, cable: Cable, rng: np.random.Generator, scale: float) -> Chord:
    """Small random changes of the free coordinates (scale 1: the gentle family's)."""
    anchor = c.anchor
    if setup == "BMDeform":
        anchor = anchor + rng.uniform(-0.03, 0.03, 2) * scale
    length = cable.length
    dist = float(
        np.clip(c.dist + rng.uniform(-0.04, 0.04) * length * scale, 0.7 * length, 0.95 * length)
    )
    return Chord(
        anchor,
        c.psi + rng.uniform(-0.1, 0.1) * scale,
        dist,
        c.a1 + rng.uniform(-0.3, 0.3) * scale,
        c.a2 + rng.uniform(-0.3, 0.3) * scale,
    )


def _gentle(setup, cable, rng) -> list[Chord]:
    c0 = _base(setup, cable, rng, rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4))
    return [c0, _nudge(c0, setup, cable, rng, 1.0)]


def _inversion(setup, cable, rng) -> list[Chord]:
    a, side = rng.uniform(0.3, 0.7), _sign(rng)
    c0 = _base(setup, cable, rng, side * a, -side * a)
    # Through a shallow S near the straight cable, but not at its bifurcation: the chord
    # lengthens to (1 - delta) L and the end angles go to +-b, b = k sqrt(delta). A buckled cable
    # with compression delta has slopes of about 2 sqrt(delta); with k a little above 2 the S
    # its ends impose is stable and the bulge moves over smoothly as one end, then the other,
    # turns over. The S's softest mode depends on k alone (measured, delta 0.02-0.06: k = 2.0
    # gives 0.22 on the 10-point model and 0.06 on the 20-capsule chain, k = 2.35 gives 0.8
    # and 0.25, k = 2.6 gives 2.4-2.9 and 0.42; the 10-point cable is taut at k = 2.8).
    delta = rng.uniform(0.02, 0.06)
    b = rng.uniform(2.35, 2.6) * math.sqrt(delta)
    c1 = replace(c0, dist=cable.length * (1.0 - delta), a1=side * b, a2=-side * b)
    c2 = replace(c1, a2=side * b) if rng.random() < 0.5 else replace(c1, a1=-side * b)
    c3 = replace(c1, a1=-side * b, a2=side * b)
    c4 = _nudge(c0, setup, cable, rng, 0.3)
    c4 = replace(c4, a1=-c0.a1 * rng.uniform(0.8, 1.2), a2=-c0.a2 * rng.uniform(0.8, 1.2))
    return [c0, c1, c2, c3, c4]


def _c_to_s(setup, cable, rng) -> list[Chord]:
    # One end turns over to the other side of the chord, the chord not shortening (an S under
    # more compression is closer to a fold). UIDeform turns end 2, the others either end.
    a, side = rng.uniform(0.3, 0.6), _sign(rng)
    c0 = _base(setup, cable, rng, side * a, -side * a)
    turn = side * a * rng.uniform(0.8, 1.2)
    c1 = _nudge(c0, setup, cable, rng, 0.3)
    dist = max(c1.dist, c0.dist)
    if setup == "UIDeform" or rng.random() < 0.5:
        c1 = replace(c1, a1=c0.a1, a2=turn, dist=dist)
    else:
        c1 = replace(c1, a1=-turn, a2=c0.a2, dist=dist)
    chords = [c0, c1]
    return chords[::-1] if rng.random() < 0.5 else chords


def _rotation(setup, cable, rng) -> list[Chord]:
    a, side = rng.uniform(0.2, 0.5), _sign(rng)
    c0 = _base(setup, cable, rng, side * a, -side * a)
    beta = _sign(rng) * math.radians(rng.uniform(30.0, 90.0))
    end = _nudge(c0, setup, cable, rng, 1.0)
    end = replace(end, psi=c0.psi + beta, a1=end.a1 + 0.3 * _sign(rng), anchor=c0.anchor)
    legs = int(math.ceil(abs(beta) / math.radians(15.0)))
    return [_lerp(c0, end, k / legs) for k in range(legs + 1)]


def _translation(setup, cable, rng) -> list[Chord]:
    a, side = rng.uniform(0.2, 0.5), _sign(rng)
    c0 = _base(setup, cable, rng, side * a, -side * a)
    for _ in range(100):  # a move that keeps the chord's centre well inside the box
        shift = rng.uniform(0.1, 0.3) * unit(rng.uniform(-math.pi, math.pi))
        target = c0.anchor + shift
        if 0.2 <= target[0] <= 0.5 and -0.15 <= target[1] <= 0.15:
            break
    end = _nudge(c0, setup, cable, rng, 1.0)
    end = replace(end, anchor=target, a1=end.a1 + 0.3 * _sign(rng))
    return [_lerp(c0, end, k / 3) for k in range(4)]


def _end_rotation(setup, cable, rng) -> list[Chord]:
    # One end turns "with" the bulge: from an S (both ends on one side of the chord) to a C
    # bulging to `side`. Turned the other way, from a C, the end pushes against the bulge
    # and the cable folds as in an inversion (measured: most such paths fold).
    # It ends turned 0.3-0.9 rad from the chord (measured: beyond 0.9 rad two thirds fold).
    side, turn = _sign(rng), rng.uniform(0.8, 1.5)
    begin = rng.uniform(max(0.2, turn - 0.9), min(0.7, turn - 0.3))
    other = rng.uniform(0.2, 0.45)
    if setup == "UIDeform" or rng.random() < 0.5:  # end 2
        c0 = _base(setup, cable, rng, side * other, side * begin)
        c1 = replace(c0, a2=side * (begin - turn))
    else:
        c0 = _base(setup, cable, rng, -side * begin, -side * other)
        c1 = replace(c0, a1=side * (turn - begin))
    return [c0, replace(c1, dist=c1.dist - rng.uniform(0.0, 0.08) * cable.length)]


_FAMILY_PATHS: dict[str, Callable[[str, Cable, np.random.Generator], list[Chord]]] = {
    "gentle": _gentle,
    "inversion": _inversion,
    "c-to-s": _c_to_s,
    "rotation": _rotation,
    "translation": _translation,
    "end-rotation": _end_rotation,
}


def waypoints(family: str, setup: str, cable: Cable, rng: np.random.Generator) -> np.ndarray:
    """(K, 2, 3) generating poses of one random path of `family` for `setup`."""
    chords = _FAMILY_PATHS[family](setup, cable, rng)
    phi1 = None
    if setup == "UIDeform":  # end 1 fully held: its angle is the first chord's, throughout
        phi1 = chords[0].psi + chords[0].a1
    poses = np.array([c.poses(setup, phi1) for c in chords])
    fixed = ~SETUP_DOF[setup]
    assert np.all(poses[:, fixed] == poses[0, fixed]), "a family moved a held coordinate"
    return poses


# ---------------------------------------------------------------------------------------------
# Tasks.


def bend_sides(points: np.ndarray, floor: float) -> np.ndarray:
    """The sides (+1 left, -1 right of the end-to-end chord) the interior points lie on, in
    order along the cable, ignoring points within `floor` (m) of the chord."""
    chord = points[-1] - points[0]
    normal = np.array([-chord[1], chord[0]]) / np.linalg.norm(chord)
    offsets = (points[1:-1] - points[0]) @ normal
    return np.sign(offsets[np.abs(offsets) > floor])


def _check_outcome(family: str, initial: np.ndarray, desired: np.ndarray, cable: Cable) -> None:
    """The shapes are what the family promises: an inversion goes from a C to the mirror C,
    c-to-s between a C (all on one side of its chord) and an S (both sides)."""
    if family not in ("inversion", "c-to-s"):
        return
    floor = OUTCOME_FLOOR * cable.length
    sides = [bend_sides(shape, floor) for shape in (initial, desired)]
    if any(side.size == 0 for side in sides):
        raise PathRejected("off family", "a shape lies along its chord")
    is_c = [bool(np.all(side == side[0])) for side in sides]
    if family == "inversion" and not (all(is_c) and sides[0][0] != sides[1][0]):
        raise PathRejected("off family", "not a C turned into its mirror")
    if family == "c-to-s" and is_c[0] == is_c[1]:
        raise PathRejected("off family", "not a C turned into an S or back")


def cable_for(setup: str) -> Cable:
    """The shipped tasks' cables: 0.70 m for UIDeform and BIDeform, 0.50 m for BMDeform."""
    return CABLE_50 if setup == "BMDeform" else CABLE_70


def task_seed(seed: int, index: int) -> int:
    """Task `index`'s own seed, from the benchmark's."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


@dataclass
class Made:
    task: Task
    attempts: int
    rejections: Counter


def make_task(name: str, setup: str, family: str, model: str, seed: int) -> Made:
    """One task: draw paths from ``default_rng(seed)`` until one passes every check."""
    if setup not in FAMILY_SETUPS[family]:
        raise ConfigError(f"--families: {family} does not apply to {setup}")
    rng = np.random.default_rng(seed)
    cable = cable_for(setup)
    statics = statics_for(cable, model)
    rejections: Counter = Counter()
    for attempt in range(1, MAX_ATTEMPTS + 1):
        path = waypoints(family, setup, cable, rng)
        try:
            task = _task_from_path(name, setup, family, statics, seed, path)
        except PathRejected as exc:
            rejections[exc.reason] += 1
            continue
        return Made(task, attempt, rejections)
    raise GenerationFailed(
        f"{name}: no {family} path passed the checks in {MAX_ATTEMPTS} draws "
        f"({', '.join(f'{k} {v}' for k, v in rejections.most_common())})"
    )


def _task_from_path(name, setup, family, statics: Statics, seed, path) -> Task:
    trace = follow(statics, start(statics, path[0]), path)
    initial, desired = statics.observe(trace.initial), statics.observe(trace.final)
    change = float(np.linalg.norm(desired - initial, axis=1).mean()) * 1e3
    if change < MIN_CHANGE_MM[family]:
        raise PathRejected("too close", f"{change:.1f} mm")
    _check_outcome(family, initial, desired, statics.cable)
    moves = np.diff(path, axis=0)
    info = BenchmarkInfo(
        family=family,
        model=statics.name,
        seed=seed,
        path_length_m=float(
            np.linalg.norm(moves[:, 0, :2], axis=1).sum()
            + np.linalg.norm(moves[:, 1, :2], axis=1).sum()
        ),
        path_length_rad=float(np.abs(moves[:, :, 2]).sum()),
        max_joint_bend=trace.max_joint_bend,
        min_slack=1.0 - trace.max_end_distance / statics.cable.length,
        generating_poses=path.reshape(-1, 6),
    )
    data = {
        "name": name,
        "setup": setup,
        "description": f"Generated {family} task on the {statics.name} statics.",
        "cable": asdict(statics.cable),  # the field names are the schema's
        "shape": {
            "initial": initial.tolist(),
            "desired": desired.tolist(),
            "initial_poses": trace.initial.poses.tolist(),
        },
        "benchmark": info.to_dict(),
    }
    try:
        return task_from_dict(data, f"<generated {name}>")
    except TaskError as exc:
        raise PathRejected("task check", str(exc)) from None


def combos(setups: tuple[str, ...], families: tuple[str, ...]) -> list[tuple[str, str]]:
    """The (setup, family) pairs a benchmark cycles through, in a fixed order."""
    return [
        (s, f)
        for s in SETUPS
        if s in setups
        for f in FAMILIES
        if f in families and s in FAMILY_SETUPS[f]
    ]


@dataclass
class Summary:
    """Per family: tasks made, paths drawn, and why the rejected ones failed; seconds per task."""

    made: Counter = field(default_factory=Counter)
    drawn: Counter = field(default_factory=Counter)
    reasons: dict[str, Counter] = field(default_factory=dict)
    seconds: list[float] = field(default_factory=list)

    def lines(self) -> list[str]:
        out = []
        for family in FAMILIES:
            if not self.made[family]:
                continue
            drawn = self.drawn[family]
            rejected = drawn - self.made[family]
            why = ", ".join(f"{k} {v}" for k, v in self.reasons[family].most_common())
            out.append(
                f"{family}: {self.made[family]} tasks, {drawn} paths drawn, "
                f"{rejected / drawn:.0%} rejected{f' ({why})' if why else ''}"
            )
        if self.seconds:
            t = np.array(self.seconds)
            out.append(
                f"time per task: mean {t.mean():.2f} s, max {t.max():.2f} s, total {t.sum():.1f} s"
            )
        return out


def make_benchmark(
    count: int,
    seed: int,
    setups: tuple[str, ...] = SETUPS,
    families: tuple[str, ...] = FAMILIES,
    model: str = "mass-spring",
    progress: Callable[[str], None] | None = None,
) -> tuple[list[Task], Summary]:
    """`count` tasks spread evenly over the setups x families that apply."""
    pairs = combos(tuple(setups), tuple(families))
    if not pairs:
        raise ConfigError(
            f"--families: none of {', '.join(families)} applies to {', '.join(setups)}"
        )
    width = max(3, len(str(count - 1)))
    tasks, summary = [], Summary()
    for index in range(count):
        setup, family = pairs[index % len(pairs)]
        name = f"bench-{setup.lower()}-{family}-{index:0{width}d}"
        began = time.perf_counter()
        made = make_task(name, setup, family, model, task_seed(seed, index))
        took = time.perf_counter() - began
        tasks.append(made.task)
        summary.made[family] += 1
        summary.drawn[family] += made.attempts
        summary.reasons.setdefault(family, Counter()).update(made.rejections)
        summary.seconds.append(took)
        if progress is not None:
            rejected = ", ".join(f"{k} {v}" for k, v in made.rejections.most_common())
            progress(
                f"[{index + 1}/{count}] {name}: {made.attempts} path(s)"
                f"{f' (rejected: {rejected})' if rejected else ''}, {took:.2f} s"
            )
    return tasks, summary


def write_benchmark(directory: str | Path, tasks: list[Task]) -> list[Path]:
    """One `<name>.toml` per task in `directory` (made if missing)."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for task in tasks:
        path = directory / f"{task.name}.toml"
        path.write_text(
            "# Made by `mjcable make-benchmark` (mjcable/experiments/benchgen.py).\n"
            + task_to_toml(task)
        )
        paths.append(path)
    return paths


def stderr_progress(line: str) -> None:
    """Progress lines go to stderr, one per task."""
    sys.stderr.write(line + "\n")
    sys.stderr.flush()
