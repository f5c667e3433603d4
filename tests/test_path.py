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
    stages = math.ceil(np.abs(delta).max() / (0.5 * ls))
    assert len(profiles) == max(1, stages)
    assert np.array_equal(profiles[-1], task.desired)  # the last stage is the target itself
    for k, p in enumerate(profiles[:-1], start=1):
        gaps = np.linalg.norm(np.diff(p, axis=0), axis=1)
        assert np.allclose(gaps, ls, rtol=0, atol=1e-12)  # spacing kept by re-chaining
        # c_1 is never re-chained: it moves on the straight line from c^0_1 to t_1.
        assert np.allclose(p[0], task.initial[0] + delta[0] * k / stages, atol=1e-12)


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
