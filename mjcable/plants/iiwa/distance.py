"""The distance between the two arms, for the plant's diagnostics."""

from __future__ import annotations

import math

import mujoco
import numpy as np


class ArmDistance:
    """Smallest distance (m) between two sets of geoms (the arms' collision proxies): bounding
    spheres prune the pairs, :func:`mujoco.mj_geomDistance` measures the closest few exactly.
    Conservative for the arms, since the proxies enclose the Menagerie's collision spheres."""

    def __init__(self, model: mujoco.MjModel, groups: list[list[int]], exact: int = 2):
        self.model = model
        a, b = np.array(groups[0]), np.array(groups[1])
        pa, pb = np.repeat(a, len(b)), np.tile(b, len(a))
        static = (
            model.body_weldid[model.geom_bodyid[pa]] == model.body_weldid[model.geom_bodyid[pb]]
        )
        self.a, self.b = pa[~static], pb[~static]
        self.rsum = model.geom_rbound[self.a] + model.geom_rbound[self.b]
        self.exact = exact
        self._fromto = np.zeros(6)

    def __call__(self, data: mujoco.MjData, below: float = math.inf) -> float:
        """The smallest distance, or `below` if no pair can be closer than that (a running
        minimum then costs one vectorised bound)."""
        diff = data.geom_xpos[self.a] - data.geom_xpos[self.b]
        lower = np.sqrt(np.einsum("ij,ij->i", diff, diff)) - self.rsum
        best = below
        if lower.min() >= best:
            return best
        for k in np.argsort(lower)[: self.exact]:
            if lower[k] >= best:
                break
            dist = mujoco.mj_geomDistance(
                self.model, data, int(self.a[k]), int(self.b[k]), 10.0, self._fromto
            )
            best = min(best, float(dist))
        return best
