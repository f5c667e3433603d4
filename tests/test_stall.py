"""The runner's stall rule (:class:`mjcable.episode.Stall`) against closed forms: an error that
decays exponentially, the poses held still."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mjcable.episode import Stall
from mjcable.runner import RunConfig

ETA = np.array([0.03, 0.03, 0.1, 0.03, 0.03, 0.1])
HELD = np.zeros(6)


def first_stall(stall: Stall, error, dt: float = 0.01, until: float = 120.0) -> float | None:
    """The first time `stall` says stalled for the error series `error(t)`, poses held still."""
    for i in range(1, round(until / dt) + 1):
        t = i * dt
        if stall.update(t, error(t), HELD):
            return t
    return None


@pytest.mark.parametrize("e0, rate", [(50e-6, 0.03), (80e-6, 0.05)])
def test_the_floor_ends_a_tiny_error_that_still_shrinks_by_a_few_per_cent(e0, rate):
    """e(t) = e0 exp(-rate t) shrinks by rate > 1 % of itself a second, so the fraction alone
    never calls it a stall; with a floor f the window's improvement e(t - 1)(1 - exp(-rate))
    falls below f once e(t - 1) < f / (1 - exp(-rate)), i.e. at
    t = 1 + ln(e0 (1 - exp(-rate)) / f) / rate."""
    floor = 1e-6  # m/s
    error = lambda t: e0 * math.exp(-rate * t)  # noqa: E731
    expected = 1.0 + math.log(e0 * (1.0 - math.exp(-rate)) / floor) / rate
    t = first_stall(Stall(1.0, 0.01, ETA, floor=floor), error)
    assert t is not None and abs(t - expected) <= 0.011
    # Without the floor only the 0.1 um rounding margin ends it, past a 60 s stage timeout.
    assert first_stall(Stall(1.0, 0.01, ETA, floor=0.0), error, until=60.0) is None


def test_the_floor_leaves_a_large_error_to_the_fraction():
    """At 2 mm shrinking by 0.5 %/s (10 um/s, far above the floor) the fraction decides: the
    first full window (the series starts at 0.01 s) already shows less than 1 %; at 2 %/s it
    never stalls, floor or not."""
    slow = lambda t: 2e-3 * math.exp(-0.005 * t)  # noqa: E731
    fast = lambda t: 2e-3 * math.exp(-0.02 * t)  # noqa: E731
    for floor in (0.0, 1e-6):
        assert first_stall(Stall(1.0, 0.01, ETA, floor=floor), slow) == pytest.approx(1.01)
        assert first_stall(Stall(1.0, 0.01, ETA, floor=floor), fast, until=30.0) is None


def test_moving_poses_are_not_a_stall_even_below_the_floor():
    """A gripper turning at its full speed is progress, however little the error changes."""
    stall = Stall(1.0, 0.01, ETA, floor=1e-6)
    for i in range(1, 301):
        t = i * 0.01
        poses = HELD.copy()
        poses[2] = ETA[2] * t
        assert not stall.update(t, 10e-6, poses)


def test_the_runner_floor_is_five_micrometres_a_second_and_refuses_a_bad_one():
    from mjcable.errors import ConfigError

    assert RunConfig().stall_floor_mm_s == 0.005
    for bad in (-1.0, math.nan, "1", True):
        with pytest.raises(ConfigError, match="--stall-floor-mm-s"):
            RunConfig(stall_floor_mm_s=bad).validate()


def test_without_a_floor_the_rule_is_the_fraction_alone():
    """floor = 0: on random error and pose series, stalled exactly where the error has not
    fallen below (1 - fraction) times the window's first less 0.1 um, the poses near still."""
    rng = np.random.default_rng(0)
    for _ in range(50):
        stall = Stall(0.05, 0.01, ETA, floor=0.0)
        errors = np.cumsum(rng.uniform(-1e-5, 1.2e-5, 40)) + 1e-3
        poses = np.cumsum(rng.uniform(-1, 1, (40, 6)) * ETA * 0.01 * 0.3, axis=0)
        for i in range(40):
            t = (i + 1) * 0.01
            said = stall.update(t, errors[i], poses[i])
            if i < 5:  # a window of 0.05 s spans 6 samples, the first at 0.01 s
                assert not said
                continue
            reach = ETA * 0.05
            moved = np.max(np.abs(poses[i] - poses[i - 5]) / reach)
            expected = errors[i] > 0.99 * errors[i - 5] - 1e-7 and moved < 0.25
            assert said == expected
