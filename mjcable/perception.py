"""What the planner sees: the measured cable with perception noise and occlusion.

A real shape sensor (a camera and a cable tracker) returns the points with noise and loses some
of them behind the grippers or the cable itself. :class:`Sensor` imitates both, seeded:

- Gaussian noise of ``noise_mm`` (standard deviation, mm, each coordinate of each point);
- ``occluded`` interior points (never the two ends, which the grippers hold and the robot knows)
  missing from every measurement, drawn anew each time; a missing point is a row of NaN in the
  array the planner gets.

The metrics are always taken on the true shape. A planner receives the marked array through
:meth:`mjcable.planners.base.Planner.perceive`, whose default fills each missing point by
linear interpolation along the cable between the nearest points it has (:func:`fill_missing`);
a planner that can use the gaps itself overrides it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mjcable.errors import ConfigError


@dataclass(frozen=True)
class Perception:
    """Settings of the shape sensor (all zero: the planner sees the exact points)."""

    noise_mm: float = 0.0
    occluded: int = 0
    seed: int = 0

    def validate(self, n: int, occluded_flag: str = "--occluded") -> None:
        """ConfigError naming the flag unless the settings fit a cable of `n` points."""
        if not (isinstance(self.noise_mm, (int, float)) and math.isfinite(self.noise_mm)):
            raise ConfigError(f"--noise-mm: expected a number >= 0, got {self.noise_mm!r}")
        if self.noise_mm < 0:
            raise ConfigError(f"--noise-mm: expected a number >= 0, got {self.noise_mm!r}")
        if isinstance(self.occluded, bool) or not isinstance(self.occluded, int):
            raise ConfigError(f"{occluded_flag}: expected a whole number, got {self.occluded!r}")
        if not 0 <= self.occluded <= n - 2:
            raise ConfigError(
                f"{occluded_flag}: expected 0 to {n - 2} (the interior points of a "
                f"{n}-point cable), got {self.occluded}"
            )
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f"--perception-seed: expected a whole number >= 0, got {self.seed!r}")

    @property
    def exact(self) -> bool:
        return self.noise_mm == 0 and self.occluded == 0


class Sensor:
    """Turns true shapes into what the planner sees (see the module docstring)."""

    def __init__(self, perception: Perception, n: int):
        perception.validate(n)
        self.perception = perception
        self.n = n
        self.rng = np.random.default_rng(perception.seed)

    def observe(self, shape: np.ndarray) -> np.ndarray:
        shape = np.array(shape, dtype=float)
        if self.perception.exact:
            return shape
        if self.perception.noise_mm > 0:
            shape += self.rng.normal(0.0, self.perception.noise_mm * 1e-3, size=shape.shape)
        if self.perception.occluded:
            hidden = self.rng.choice(np.arange(1, self.n - 1), self.perception.occluded, False)
            shape[hidden] = np.nan
        return shape


def fill_missing(points: np.ndarray) -> np.ndarray:
    """Points with every NaN row replaced by linear interpolation (by index along the cable)
    between the nearest known rows; the ends must be known."""
    points = np.asarray(points, dtype=float)
    missing = np.isnan(points).any(axis=1)
    if not missing.any():
        return points
    if missing[0] or missing[-1]:
        raise ValueError("the end points of the cable must be known")
    index = np.arange(len(points))
    known = ~missing
    filled = points.copy()
    for k in range(2):
        filled[missing, k] = np.interp(index[missing], index[known], points[known, k])
    return filled
