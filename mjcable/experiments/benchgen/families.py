"""The benchmark's task families: random gripper waypoints from a chord description, and the
check that a shape is what its family promises (see :mod:`mjcable.experiments.benchgen`)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from mjcable.core.geometry import unit
from mjcable.core.task import (
    SETUP_DOF,
    SETUPS,
    Cable,
)
from mjcable.experiments.benchgen.paths import PathRejected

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


def bend_sides(points: np.ndarray, floor: float) -> np.ndarray:
    """The sides (+1 left, -1 right of the end-to-end chord) the interior points lie on, in
    order along the cable, ignoring points within `floor` (m) of the chord."""
    chord = points[-1] - points[0]
    normal = np.array([-chord[1], chord[0]]) / np.linalg.norm(chord)
    offsets = (points[1:-1] - points[0]) @ normal
    return np.sign(offsets[np.abs(offsets) > floor])


def check_outcome(family: str, initial: np.ndarray, desired: np.ndarray, cable: Cable) -> None:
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
