"""Path generation: Algorithm 1 of the paper, as written.

Given the initial shape c^0 and the desired shape t (N points each, l_s apart):

    Delta = t - c^0,   Delta_max = max |Delta|   (largest absolute coordinate, as the listing's
                                                   max(|Delta|); the text's "maximum distance" would
                                                   give fewer stages on diagonal moves)
    kappa_max = ceil(Delta_max / lambda),   delta = Delta / kappa_max,   c^{kappa_max} = t
    for kappa = kappa_max - 1 .. 1:
        c^kappa = c^{kappa+1} - delta                       (from the *projected* next profile)
        theta_i = atan2 of c^kappa's chords                 (once, before re-chaining)
        re-chain from c_1: c_{i+1} = c_i + l_s e(theta_i)   where |rho_i - l_s| > tol

Kept exactly as printed (see the paper notes): theta is taken from the shifted shape before any
point moves; the first point of every profile lies on the straight line from c^0_1 to t_1; every
profile has spacing l_s; the last point drifts from the straight line, and the drift compounds.
The printed test `|rho_i - l_s| > 0` is the default (`tol=0.0`), which in floating point
re-chains every segment. lambda defaults to 0.5 l_s as in the listing and may be set.
"""

from __future__ import annotations

import math

import numpy as np


def generate_path(
    initial: np.ndarray,
    desired: np.ndarray,
    l_s: float,
    lam: float | None = None,
    tol: float = 0.0,
) -> list[np.ndarray]:
    """Intermediate profiles c^1 .. c^kappa_max (the last one is `desired` itself).

    Returns at least one profile. `lam` is the largest coordinate step between stages
    (default 0.5 * l_s)."""
    initial = np.asarray(initial, float)
    desired = np.asarray(desired, float)
    if initial.shape != desired.shape or initial.ndim != 2 or initial.shape[1] != 2:
        raise ValueError(f"shapes must both be (N, 2), got {initial.shape} and {desired.shape}")
    lam = 0.5 * l_s if lam is None else float(lam)
    if not lam > 0.0:
        raise ValueError(f"lambda must be > 0, got {lam}")
    delta_all = desired - initial
    delta_max = float(np.abs(delta_all).max())
    stages = max(1, math.ceil(delta_max / lam))
    delta = delta_all / stages
    profiles = [desired.copy()]
    for _ in range(stages - 1):
        c = profiles[-1] - delta
        chords = np.diff(c, axis=0)
        theta = np.arctan2(chords[:, 1], chords[:, 0])
        for i in range(len(c) - 1):
            rho = math.hypot(c[i + 1, 0] - c[i, 0], c[i + 1, 1] - c[i, 1])
            if abs(rho - l_s) > tol:
                c[i + 1, 0] = c[i, 0] + l_s * math.cos(theta[i])
                c[i + 1, 1] = c[i, 1] + l_s * math.sin(theta[i])
        profiles.append(c)
    profiles.reverse()
    return profiles
