"""Parameters of the mass-spring cable: the named choices, the stiffness laws (eq. 34,
deviation 3), the joint springs (deviations 2 and 6) and the driven points (deviations 5, 6)."""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

CLAMPS = ("paper", "corrected")
SOLVERS = ("banded", "cg")
BENDING_LAWS = ("continuum", "paper")


def bending_stiffness(cable: Any, bending_law: str = "continuum") -> float:
    """Joint stiffness k_b in N m / rad for a :class:`mjcable.core.task.Cable` (deviation 3)."""
    if bending_law not in BENDING_LAWS:
        raise ValueError(f"bending_law must be one of {BENDING_LAWS}, got {bending_law!r}")
    factor = 3.0 if bending_law == "paper" else 1.0
    return factor * cable.bending_rigidity / cable.segment_length


def stretch_stiffness(cable: Any) -> float:
    """k_l = Y A / l_s (eq. 34), N/m."""
    return cable.youngs_modulus * cable.area / cable.segment_length


def check_choices(n: int, clamp: str, solver: str, h: float) -> None:
    """Raise ValueError for a point count, clamp, solver or time step the model cannot take."""
    if n < 5:
        raise ValueError(f"n must be >= 5, got {n}")
    if clamp not in CLAMPS:
        raise ValueError(f"clamp must be one of {CLAMPS}, got {clamp!r}")
    if solver not in SOLVERS:
        raise ValueError(f"solver must be one of {SOLVERS}, got {solver!r}")
    if not (h > 0 and math.isfinite(h)):
        raise ValueError(f"h must be a finite number > 0, got {h}")


class JointSprings(NamedTuple):
    """Bending springs at all N points and the points the end-effectors drive."""

    #: (N,) stiffness; the end entries are the clamp springs of clamp="corrected" (deviation 6),
    #: zero with clamp="paper".
    stiffness: np.ndarray
    #: (N,) rest angles gamma0.
    rest_angles: np.ndarray
    #: Driven point indices (deviation 5): the first kA and the last kB points.
    driven: np.ndarray
    kA: int
    kB: int
    #: Which of the 2 k pose targets (k per end, :meth:`MassSpringCable._set_poses`) the driven
    #: points take; None: all (both ends held).
    targets: list[int] | None


def joint_springs(
    n: int,
    bending_stiffness: float | np.ndarray,
    rest_angle: float | np.ndarray,
    clamp: str,
    held: tuple[bool, bool],
) -> JointSprings:
    """The joint springs and driven points of an N-point cable with this clamp and these held
    ends (a free end is neither driven nor clamped)."""
    k_int = np.broadcast_to(np.asarray(bending_stiffness, float), (n - 2,)).copy()
    g0_int = np.broadcast_to(np.asarray(rest_angle, float), (n - 2,)).copy()
    kj = np.zeros(n)
    kj[1:-1] = k_int
    g0 = np.zeros(n)
    g0[1:-1] = g0_int
    k = 1 if clamp == "corrected" else 2  # driven points at a held end
    kA, kB = (k if held[0] else 0), (k if held[1] else 0)
    if clamp == "corrected":
        if held[0]:
            kj[0], g0[0] = 2.0 * k_int[0], 0.5 * g0_int[0]
        if held[1]:
            kj[-1], g0[-1] = 2.0 * k_int[-1], 0.5 * g0_int[-1]
    driven = np.r_[np.arange(kA), np.arange(n - kB, n)].astype(np.intp)
    targets = (
        None
        if held == (True, True)
        else [i for i in range(2 * k) if (i < k and held[0]) or (i >= k and held[1])]
    )
    return JointSprings(kj, g0, driven, kA, kB, targets)
