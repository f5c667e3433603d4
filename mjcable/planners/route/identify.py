"""The route planner's model identification: the shape model's joint weights and rest angles
fitted to the shapes the cable was measured at rest in (see :mod:`mjcable.planners.route`,
"Identification").

On a plant whose joints are not alike (a stiffness scatter), the closed loop, whose Jacobian is
the nominal model's, stops where the model's gradient of the error vanishes, not the cable's:
seen 0.5-4.6 mm worse than the best the cable could reach. The elastica's equilibrium equations
(:mod:`mjcable.cables.shape_model`) are linear in the joint weights k_j and in c_j = k_j gamma0_j
(gamma0_j the rest angle), given a measured shape:

    k_{i-1} b_{i-1} - c_{i-1} - k_i b_i + c_i + l_s (cos theta_i mu_1 - sin theta_i mu_0) = 0

for every free segment angle theta_i, with b_j = theta_{j+1} - theta_j the joint angles and mu the
shape's own end force (two more unknowns per shape). A shape at rest gives N - 3 equations and two
unknowns; the 2 (N - 2) weights and rest angles need three shapes or more, and a uniform scale of
every k changes no shape, nor does a uniform rest angle where the k are alike (a clamped cable's
joint angles sum to phi2 - phi1), so no number of shapes fixes those. :func:`fit_joint_model`
solves the stacked equations in least squares with a weak prior toward the nominal model
(k = 1, gamma0 = 0) that fixes what the shapes leave open; only shape ratios are fitted, no
stiffness magnitude.

Checked on a mass-spring cable with +-30 % scatter: from its settled initial shape and two
stalled shapes the fitted weights match the plant's to 1e-3, and the closed loop steered by the
fitted model ends at the plant statics' optimum. A fit is kept only where it predicts the
measured shapes better than the nominal model (:func:`prediction_error`): on a plant the model
cannot describe (friction, noise) the fit is checked before it steers anything; a cable whose end
chords do not lie along the grippers (:func:`clamp_mismatch`) is not fitted at all.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from mjcable.cables.shape_model import ElasticaModel, EquilibriumNotFound
from mjcable.core.geometry import segment_angles, wrap_angle_low
from mjcable.core.metrics import mean_point_distance

#: Prior standard deviations of the fit: of each joint weight about 1, of each c_j = k_j gamma0_j
#: about 0 (rad), and of an equation's residual (rad): a residual far below a joint angle lets the
#: shapes decide whatever they can, the prior only the rest.
WEIGHT_SD = 0.5
REST_SD = 0.05
RESIDUAL_SD = 1e-4
#: Fitted weights below this fraction of their mean are no cable: the fit is refused.
MIN_WEIGHT = 0.05
#: The fit assumes the model's clamp: the end segments along the grippers' phi. A cable whose
#: measured end chords are farther off at rest (rad) is not of the model's family and is not
#: fitted: a MuJoCo chain measured by arc length between its nodes is 0.04-0.3 rad off
#: (20 capsules, either end treatment), the mass-spring cable exactly on.
CLAMP_TOLERANCE = 0.01


def fit_joint_model(
    shapes: Sequence[np.ndarray], poses: Sequence[np.ndarray], l_s: float
) -> ElasticaModel | None:
    """The elastica with the joint weights (mean 1) and rest angles that make every shape in
    `shapes` ((N, 2) points, each measured at rest at the (2, 3) `poses` of the same index) an
    equilibrium, in least squares with the prior above; None where the fit gives a weight below
    MIN_WEIGHT.

    The first and last segment angles are the poses' phi, as in the model, not the measured end
    chords: on a cable whose measured points are not its nodes (a chain measured by arc length,
    its end capsules half as long) they differ (seen: 0.09 rad), and a fit to the chords would
    describe shapes the model, clamped at phi, never takes."""
    n = int(np.asarray(shapes[0]).shape[0])
    joints, count = n - 2, len(shapes)
    unknowns = 2 * joints + 2 * count
    rows = np.zeros(((n - 3) * count + 2 * joints, unknowns))
    rhs = np.zeros(rows.shape[0])
    free = np.arange(1, n - 2)
    for s, (points, g) in enumerate(zip(shapes, poses, strict=True)):
        theta = segment_angles(np.asarray(points, float))
        for k, end in ((0, 0), (-1, 1)):  # phi on the measured chord's 2 pi sheet
            theta[k] += wrap_angle_low(float(g[end][2]) - theta[k])
        bend = np.diff(theta)
        block = slice((n - 3) * s, (n - 3) * (s + 1))
        r = rows[block]
        r[free - 1, free - 1] = bend[free - 1]  # the weights, about 1 + delta
        r[free - 1, free] = -bend[free]
        r[free - 1, joints + free - 1] = -1.0  # c_{i-1}
        r[free - 1, joints + free] = 1.0  # c_i
        r[:, 2 * joints + 2 * s] = -l_s * np.sin(theta[free])  # mu_0
        r[:, 2 * joints + 2 * s + 1] = l_s * np.cos(theta[free])  # mu_1
    # Unknowns: delta = k - 1 (then the equations' right-hand side is the nominal k's term).
    nominal = rows[: (n - 3) * count, :joints].sum(axis=1)
    rhs[: (n - 3) * count] = -nominal
    rows[: (n - 3) * count] /= RESIDUAL_SD
    rhs[: (n - 3) * count] /= RESIDUAL_SD
    prior = (n - 3) * count
    rows[prior + np.arange(joints), np.arange(joints)] = 1.0 / WEIGHT_SD
    rows[prior + joints + np.arange(joints), joints + np.arange(joints)] = 1.0 / REST_SD
    x = np.linalg.lstsq(rows, rhs, rcond=None)[0]
    k = 1.0 + x[:joints]
    if not np.all(np.isfinite(x)) or k.min() < MIN_WEIGHT * k.mean():
        return None
    return ElasticaModel(n, l_s, k / k.mean(), x[joints : 2 * joints] / k)


def prediction_error(
    model: ElasticaModel, shapes: Sequence[np.ndarray], poses: Sequence[np.ndarray]
) -> float:
    """The largest mean point distance (m) between a measured shape and `model`'s equilibrium
    at its poses on its branch; inf where the model has none there."""
    worst = 0.0
    for points, g in zip(shapes, poses, strict=True):
        try:
            eq = model.solve_from_points(np.asarray(g, float), np.asarray(points, float))
        except EquilibriumNotFound:
            return float("inf")
        error = mean_point_distance(eq.points, points)
        if not math.isfinite(error):
            return float("inf")
        worst = max(worst, error)
    return worst


def clamp_mismatch(points: np.ndarray, poses: np.ndarray) -> float:
    """The larger angle (rad) between a measured shape's end chord and its gripper's phi."""
    theta = segment_angles(np.asarray(points, float))
    return max(
        abs(float(wrap_angle_low(float(poses[0][2]) - theta[0]))),
        abs(float(wrap_angle_low(float(poses[1][2]) - theta[-1]))),
    )
