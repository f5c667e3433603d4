"""Shape-error metrics, eqs. 8-10 of the paper, with their ambiguities resolved.

- e_max (eq. 8) is read as printed: the largest *per-coordinate* absolute error max |t - c| over
  all x and y entries, with c^z taken as the desired shape t. The Euclidean maximum
  max_i ||t_i - c_i|| is reported beside it as `e_max_euclid_mm`.
- e_mean (eq. 9): the mean of the per-point Euclidean errors d_i = ||t_i - c_i||.
- e_std (eq. 10) subtracts a scalar mean from coordinates as printed; we take the population
  standard deviation of the same d_i, sqrt(mean((d_i - e_mean)^2)).
All N points count, the clamped ones included.
"""

from __future__ import annotations

import numpy as np


def point_errors(shape: np.ndarray, desired: np.ndarray) -> np.ndarray:
    """d_i = ||t_i - c_i|| in metres, (N,)."""
    return np.linalg.norm(np.asarray(shape) - np.asarray(desired), axis=1)


def mean_point_distance(shape: np.ndarray, other: np.ndarray) -> float:
    """The mean of the point distances ||t_i - c_i|| (metres): e_mean in metres."""
    return float(point_errors(shape, other).mean())


def shape_metrics(shape: np.ndarray, desired: np.ndarray) -> dict[str, float]:
    """The paper's metrics in millimetres."""
    d = point_errors(shape, desired)
    return {
        "e_max_mm": float(np.abs(np.asarray(shape) - desired).max() * 1e3),
        "e_max_euclid_mm": float(d.max() * 1e3),
        "e_mean_mm": float(d.mean() * 1e3),
        "e_std_mm": float(d.std() * 1e3),
    }
