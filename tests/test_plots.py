"""The per-run figures: drawn on one figure per process, so no run may leave anything behind."""

from __future__ import annotations

import io

import numpy as np
from PIL import Image

from mjcable.core.task import load_task
from mjcable.experiments.plots import plot_run_error, plot_run_shapes
from mjcable.resources import shipped_task


def _png(draw, *args) -> bytes:
    buffer = io.BytesIO()
    draw(buffer, *args)
    data = buffer.getvalue()
    assert Image.open(io.BytesIO(data)).size[0] > 100
    return data


def _log(t_end: float, scale: float) -> dict[str, np.ndarray]:
    t = np.arange(0.0, t_end, 0.01)
    return {
        "t": t,
        "stage": (t // 2).astype(int),
        "e_mean": scale * np.exp(-t),
        "e_max": 2 * scale * np.exp(-t),
        "e_profile": scale * np.exp(-2 * t),
    }


def test_a_figure_drawn_after_another_is_the_same_as_before():
    a, b = load_task(shipped_task("bideform-tc2")), load_task(shipped_task("uideform-tc3"))
    profiles_a = [a.initial + 0.01 * k for k in range(5)] + [a.desired]
    shapes = _png(plot_run_shapes, b, [b.desired], b.desired, "b")
    error = _png(plot_run_error, _log(3.0, 0.01), "b")
    _png(plot_run_shapes, a, profiles_a, a.desired + 0.002, "a")
    _png(plot_run_error, _log(40.0, 0.1), "a")
    assert _png(plot_run_shapes, b, [b.desired], b.desired, "b") == shapes
    assert _png(plot_run_error, _log(3.0, 0.01), "b") == error


def test_figures_of_runs_without_data():
    task = load_task(shipped_task("bideform-tc1"))
    _png(plot_run_shapes, task, [], None, "no profiles, no final shape")
    empty = {k: np.array([]) for k in ("t", "stage", "e_mean", "e_max", "e_profile")}
    _png(plot_run_error, empty, "no steps")
    _png(plot_run_error, _log(0.01, 0.01), "one step")
