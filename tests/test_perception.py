"""Perception noise and occlusion: the sensor, the fill-in, and that metrics use the true shape."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import TASKS

from mjcable.core.task import load_task
from mjcable.errors import ConfigError
from mjcable.perception import Perception, Sensor, fill_missing
from mjcable.runner import RunConfig, run_task


def test_fill_missing_interpolates_along_the_cable_by_hand():
    points = np.array([[0.0, 0.0], [np.nan, np.nan], [np.nan, np.nan], [3.0, 6.0], [4.0, 4.0]])
    filled = fill_missing(points)
    np.testing.assert_allclose(filled[1], [1.0, 2.0])
    np.testing.assert_allclose(filled[2], [2.0, 4.0])
    np.testing.assert_array_equal(filled[[0, 3, 4]], points[[0, 3, 4]])
    with pytest.raises(ValueError, match="end points"):
        fill_missing(np.array([[np.nan, np.nan], [1.0, 1.0]]))


def test_the_sensor_is_seeded_and_has_the_noise_and_gaps_asked_for():
    shape = np.zeros((10, 2))
    sensor = Sensor(Perception(noise_mm=2.0, occluded=3, seed=7), 10)
    seen = [sensor.observe(shape) for _ in range(2000)]
    again = Sensor(Perception(noise_mm=2.0, occluded=3, seed=7), 10).observe(shape)
    np.testing.assert_array_equal(again, seen[0])
    stack = np.array(seen)
    hidden = np.isnan(stack).any(axis=2)
    assert np.all(hidden.sum(axis=1) == 3)
    assert not hidden[:, [0, -1]].any()  # the ends are never hidden
    values = stack[~np.isnan(stack)]
    assert abs(values.mean()) < 1e-4 and values.std() == pytest.approx(2e-3, rel=0.03)


@pytest.mark.parametrize(
    "perception, message",
    [
        (Perception(noise_mm=-1.0), "--noise-mm"),
        (Perception(occluded=9), "--occluded: expected 0 to 8"),
        (Perception(seed=-1), "--perception-seed"),
    ],
)
def test_bad_perception_settings_name_the_flag(perception, message):
    with pytest.raises(ConfigError, match=message):
        perception.validate(10)


def test_metrics_are_on_the_true_shape_and_occlusion_is_survivable():
    task = load_task(TASKS / "bideform-tc1.toml")
    seen = Perception(noise_mm=0.5, occluded=2, seed=1)
    result = run_task(task, RunConfig(model="mass-spring", perception=seen))
    s = result.summary
    true_error = np.linalg.norm(result.final_shape - task.desired, axis=1).mean() * 1e3
    assert s["e_mean_mm"] == pytest.approx(true_error, rel=1e-12)
    assert not np.isnan(result.final_shape).any()
    assert s["success"], s["reason"]


@pytest.mark.parametrize("planner", ["equilibrium", "route"])
def test_model_based_planners_fill_hidden_points_from_their_model(planner):
    """Three of eight interior points hidden on every measurement of a bent cable: filled by
    straight interpolation they would be millimetres off; the model-based planners fill them
    from their model and still reach the shape."""
    task = load_task(TASKS / "bmdeform-tc3.toml")
    seen = Perception(occluded=3, seed=2)
    result = run_task(task, RunConfig(model="mass-spring", planner=planner, perception=seen))
    assert result.summary["success"], result.summary["reason"]
    assert result.summary["e_mean_mm"] < 0.1
    # The interpolation alone would have been this far off on the desired shape itself:
    hidden = task.desired.copy()
    hidden[[3, 4, 5]] = np.nan
    assert np.abs(fill_missing(hidden) - task.desired).max() > 1e-3
