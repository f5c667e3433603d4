"""Algorithm 1: the invariants of the listing as printed."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import TASKS

from mjcable.core.path import generate_path
from mjcable.core.task import find_tasks, load_task


@pytest.mark.parametrize("path", find_tasks(TASKS), ids=lambda p: p.stem)
def test_invariants_on_every_task(path):
    task = load_task(path)
    ls = task.cable.segment_length
    profiles = generate_path(task.initial, task.desired, ls)
    delta = task.desired - task.initial
    # The fewest stages whose coordinate step is at most lambda = l_s / 2: one stage fewer would
    # need a step above lambda (stated as a property, not as the listing's ceil formula).
    stages = len(profiles)
    biggest = np.abs(delta).max()
    assert biggest / stages <= 0.5 * ls * (1 + 1e-12)
    assert stages == 1 or biggest / (stages - 1) > 0.5 * ls
    assert np.array_equal(profiles[-1], task.desired)  # the last stage is the target itself
    for k, p in enumerate(profiles[:-1], start=1):
        gaps = np.linalg.norm(np.diff(p, axis=0), axis=1)
        assert np.allclose(gaps, ls, rtol=0, atol=1e-12)  # spacing kept by re-chaining
        # c_1 is never re-chained: it moves on the straight line from c^0_1 to t_1.
        assert np.allclose(p[0], task.initial[0] + delta[0] * k / stages, atol=1e-12)


def test_profiles_of_a_three_point_cable_worked_by_hand():
    """N = 3, l_s = 1: from the straight (0,0) (1,0) (2,0) to the bent (0,1) (1,1) (1,2).
    Delta = (0,1) (0,1) (-1,2), Delta_max = 2.

    lambda = 1: kappa_max = 2, delta = (0,.5) (0,.5) (-.5,1). c^1 = t - delta = (0,.5) (1,.5)
    (1.5,1); its chords (1,0) and (.5,.5) give theta = 0, pi/4; re-chained from c_1:
    c^1 = (0,.5) (1,.5) (1 + 1/sqrt2, .5 + 1/sqrt2).

    lambda = 0.7: kappa_max = ceil(2/0.7) = 3, delta = Delta/3. c^2 = t - delta = (0,2/3) (1,2/3)
    (4/3,4/3); chords (1,0) and (1/3,2/3): re-chained, c^2_3 = (1,2/3) + (1,2)/sqrt5. c^1 is
    c^2 (re-chained) minus delta: (0,1/3) (1,1/3) (4/3 + 1/sqrt5, 2/sqrt5); its last chord
    u = (1/3 + 1/sqrt5, 2/sqrt5 - 1/3), so c^1_3 = (1,1/3) + u/|u|."""
    initial = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    desired = np.array([[0.0, 1.0], [1.0, 1.0], [1.0, 2.0]])
    r2, r5 = math.sqrt(2.0), math.sqrt(5.0)

    two = generate_path(initial, desired, 1.0, lam=1.0)
    assert len(two) == 2
    assert np.allclose(two[0], [[0, 0.5], [1, 0.5], [1 + 1 / r2, 0.5 + 1 / r2]], rtol=0, atol=1e-15)
    assert np.array_equal(two[1], desired)

    three = generate_path(initial, desired, 1.0, lam=0.7)
    assert len(three) == 3
    u = np.array([1 / 3 + 1 / r5, 2 / r5 - 1 / 3])
    c1_last = np.array([1.0, 1 / 3]) + u / math.hypot(*u)
    expected_c1 = [[0, 1 / 3], [1, 1 / 3], c1_last]
    expected_c2 = [[0, 2 / 3], [1, 2 / 3], [1 + 1 / r5, 2 / 3 + 2 / r5]]
    assert np.allclose(three[0], expected_c1, rtol=0, atol=1e-14)
    assert np.allclose(three[1], expected_c2, rtol=0, atol=1e-14)
    assert np.array_equal(three[2], desired)


def test_lambda_sets_the_number_of_stages():
    n, ls = 10, 0.05
    initial = np.stack([np.arange(n) * ls, np.zeros(n)], axis=1)
    desired = initial + [0.0, 0.1]
    assert len(generate_path(initial, desired, ls, lam=0.01)) == 10
    assert len(generate_path(initial, desired, ls, lam=0.1)) == 1
    assert len(generate_path(initial, desired, ls)) == 4  # 0.1 / 0.025


def test_pure_translation_keeps_every_profile_a_translate():
    n, ls = 8, 0.05
    initial = np.stack([np.arange(n) * ls, np.zeros(n)], axis=1)
    desired = initial + [0.03, 0.12]
    for p in generate_path(initial, desired, ls):
        shift = p - initial
        assert np.allclose(shift, shift[0], atol=1e-12)


def test_bad_input():
    with pytest.raises(ValueError):
        generate_path(np.zeros((5, 2)), np.zeros((6, 2)), 0.1)
    with pytest.raises(ValueError):
        generate_path(np.zeros((5, 2)), np.ones((5, 2)), 0.1, lam=0.0)
