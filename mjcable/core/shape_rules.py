"""What a task's shape must be: N points evenly spaced along a cable of length L that bends no
tighter than a cable can (:func:`check_shape`), and an end the setup clamps left in place
(:func:`check_clamps`). Each rule raises a :class:`~mjcable.errors.TaskError` naming the field.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from mjcable.core.geometry import segment_angles, self_intersects, wrap_angle_low
from mjcable.errors import TaskError

if TYPE_CHECKING:
    from mjcable.core.task import Cable

#: No chord (the distance between adjacent points) may exceed l_s by more than this fraction
#: (0.5 %): points spaced by l_s along the cable are at most l_s apart, and the shapes made by
#: `mjcable make-tasks` are inextensible, exact to round-off.
SPACING_RTOL = 5e-3

#: The tightest bend a task's cable may take, as two limits (:func:`curvature_limit`): a radius
#: of MIN_BEND_DIAMETERS diameters (bending strain d / 2R = 10 %: an elastic cable kinks or yields
#: before), and at most MAX_TURN_PER_CHORD rad of turning between adjacent points (beyond a
#: quarter turn the N points no longer say which way the cable ran between them, and the
#: planners, Algorithm 1 and the metrics, which all join the points by straight chords, would
#: see another cable). For the shipped cables (L = 0.70 m and 0.50 m, N = 10, d = 4 mm) the
#: second limit binds: 20.2 /m and 28.3 /m, chords down to 90.0 % of l_s.
MIN_BEND_DIAMETERS = 5.0
MAX_TURN_PER_CHORD = math.pi / 2

#: How closely the desired first point (UIDeform, BIDeform) must equal the initial one, and the
#: desired second point the initial one for the N-point model's rigid first segment, in metres.
CLAMP_ATOL = 1e-6

#: UIDeform on a cable finer than N points: how far the desired start tangent may differ from the
#: initial one, rad. The tangent at c1 is estimated from the first two chord angles,
#: (3 a_1 - a_2) / 2, exact on a circular arc; on a curve whose curvature changes at a rate
#: kappa' it is off by kappa' l_s^2 / 3. In an elastica kappa' = F_perp / EI (the internal
#: force across the cable), so two shapes with F_perp / EI up to 3 * tol / (2 l_s^2) each pass:
#: 37 /m^2 at L = 0.70 m, N = 10 (half the clamped-clamped buckling load 4 pi^2 / L^2).
#: Measured on 150 UIDeform tasks made on the 20-capsule chain (`make-benchmark --model mujoco`):
#: at most 0.043 rad (the estimate itself is off by up to 0.16 rad there, alike in both
#: shapes). Tighter than the smallest end-1 turn of the shipped UIDeform TC2/4/6 (0.22 rad,
#: which the estimate reads as 0.28 rad on the N-point model), which must stay refused.
START_TANGENT_ATOL = 0.15

#: How closely given grasp poses (``shape.initial_poses``, ``benchmark.generating_poses``) must
#: hold their shape's end points, m (the shape model's stiff end spring gives way by micrometres).
POSE_ATOL = 1e-5


def curvature_limit(cable: Cable) -> float:
    """The tightest curvature (1/m) a task's shape may have: see MIN_BEND_DIAMETERS."""
    return min(
        1.0 / (MIN_BEND_DIAMETERS * cable.diameter), MAX_TURN_PER_CHORD / cable.segment_length
    )


def shortest_chord(cable: Cable) -> float:
    """The shortest distance (m) between two points l_s apart along a cable that bends no
    tighter than :func:`curvature_limit`: the chord of an arc of that curvature,
    2 sin(kappa l_s / 2) / kappa. By Schur's comparison theorem no curve of length l_s with
    |curvature| <= kappa (and kappa l_s <= pi) has a shorter chord."""
    kappa, l_s = curvature_limit(cable), cable.segment_length
    return 2.0 * math.sin(0.5 * kappa * l_s) / kappa


def start_tangent(points: np.ndarray) -> float:
    """The cable's direction at its first point, rad, estimated as (3 a_1 - a_2) / 2 from the
    first two chord angles (exact for points on a circular arc)."""
    a = segment_angles(points[:3])
    return float(1.5 * a[0] - 0.5 * a[1])


def check_shape(points: np.ndarray, cable: Cable, where: str, src: str) -> None:
    """N points evenly spaced along a cable of length L: no chord longer than l_s (within
    SPACING_RTOL), none shorter than :func:`shortest_chord`, and no chords crossing."""
    l_s = cable.segment_length
    shortest = shortest_chord(cable)
    gaps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    bad = np.flatnonzero((gaps > (1.0 + SPACING_RTOL) * l_s) | (gaps < shortest))
    if bad.size:
        i = int(bad[0])
        radius = 1.0 / curvature_limit(cable)
        raise TaskError(
            src,
            where,
            f"points {i} and {i + 1} are {gaps[i] * 1e3:.3f} mm apart; expected at most "
            f"length/(points-1) = {l_s * 1e3:.3f} mm (+{SPACING_RTOL:.1%}) and at least "
            f"{shortest * 1e3:.3f} mm (the chord of a bend of radius {radius * 1e3:.1f} mm, "
            f"the tightest allowed)",
        )
    if self_intersects(points):
        raise TaskError(src, where, "the cable crosses itself (two non-adjacent chords meet)")


def check_clamps(
    setup: str, initial: np.ndarray, desired: np.ndarray, unreachable: bool, src: str
) -> None:
    """A clamped end cannot move: BIDeform keeps c1 (it may rotate), UIDeform c1 and the
    cable's tangent there. On the N-point model the tangent is the first chord, so c2 stays
    put; on a finer cable c2 moves as the cable bends, and the start tangent is compared
    (:func:`start_tangent`, within START_TANGENT_ATOL)."""
    if setup == "BMDeform":
        return
    if np.linalg.norm(desired[0] - initial[0]) > CLAMP_ATOL:
        raise TaskError(
            src,
            "shape.desired[0]",
            f"{setup} clamps the first cable point at ({initial[0, 0]:.4f}, {initial[0, 1]:.4f}); "
            f"the desired shape starts at ({desired[0, 0]:.4f}, {desired[0, 1]:.4f})",
        )
    if setup != "UIDeform" or unreachable:
        return
    if np.linalg.norm(desired[1] - initial[1]) <= CLAMP_ATOL:
        return
    turn = start_tangent(desired) - start_tangent(initial)
    turn = wrap_angle_low(turn)
    if abs(turn) > START_TANGENT_ATOL:
        raise TaskError(
            src,
            "shape.desired[1]",
            f"UIDeform holds end 1 fixed, but the desired shape leaves it turned by {turn:.3f} "
            f"rad (allowed: {START_TANGENT_ATOL} rad for a cable finer than N points; set "
            "expect_unreachable = true to run it anyway and measure the best error)",
        )
