"""Eqs. 8-10 (mjcable.core.metrics) and the angle wrap (mjcable.core.geometry), against values
worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mjcable.core.geometry import wrap_angle
from mjcable.core.metrics import point_errors, shape_metrics


def test_the_metrics_of_a_three_point_shape_by_hand():
    desired = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    # Errors: point 0 by (3, 4) mm -> 5 mm; point 1 by (0, -1) mm -> 1 mm; point 2 exact.
    shape = desired + np.array([[3e-3, 4e-3], [0.0, -1e-3], [0.0, 0.0]])
    np.testing.assert_allclose(point_errors(shape, desired), [5e-3, 1e-3, 0.0], atol=1e-15)
    m = shape_metrics(shape, desired)
    assert m["e_max_mm"] == pytest.approx(4.0)  # eq. 8: the largest coordinate error
    assert m["e_max_euclid_mm"] == pytest.approx(5.0)
    assert m["e_mean_mm"] == pytest.approx(2.0)  # eq. 9: (5 + 1 + 0) / 3
    # eq. 10 as the population standard deviation of (5, 1, 0): sqrt((9 + 1 + 4) / 3)
    assert m["e_std_mm"] == pytest.approx(math.sqrt(14.0 / 3.0))


def test_an_exact_shape_has_zero_error():
    shape = np.array([[0.1, 0.2], [0.3, 0.4]])
    assert all(v == 0.0 for v in shape_metrics(shape, shape.copy()).values())


@pytest.mark.parametrize(
    "angle, wrapped",
    [
        (0.0, 0.0),
        (math.pi, math.pi),  # the interval is (-pi, pi]: pi stays
        (-math.pi, math.pi),
        (3 * math.pi / 2, -math.pi / 2),
        (-3 * math.pi / 2, math.pi / 2),
        (2 * math.pi + 0.25, 0.25),
        (-0.25 - 4 * math.pi, -0.25),
    ],
)
def test_wrap_angle_by_hand(angle, wrapped):
    assert float(wrap_angle(angle)) == pytest.approx(wrapped, abs=1e-12)


def test_wrap_angle_works_elementwise():
    np.testing.assert_allclose(
        wrap_angle(np.array([3 * math.pi, -3 * math.pi, 0.5])), [math.pi, math.pi, 0.5]
    )


def test_mean_point_distance_is_e_mean_in_metres():
    """Two points 5 m and 0 m apart (a 3-4-5 triangle): mean 2.5 m."""
    from mjcable.core.metrics import mean_point_distance

    a = np.array([[0.0, 0.0], [1.0, 1.0]])
    b = np.array([[3.0, 4.0], [1.0, 1.0]])
    assert mean_point_distance(a, b) == 2.5
