"""A quasi-static test plant: the cable is always at the elastica equilibrium for its poses.

Only for tests of the planners and the runner in isolation (no dynamics, no MuJoCo). It takes
the task's `[plant]` mismatch into account, so it can differ from the planner's model."""

from __future__ import annotations

import numpy as np

from mjcable.cables.shape_model import ElasticaModel, EquilibriumNotFound
from mjcable.errors import PlantFailure
from mjcable.plants.base import Plant


class QuasiStaticPlant(Plant):
    def __init__(self, task, **_):
        n = task.cable.points
        self.model = ElasticaModel(
            n,
            task.cable.segment_length,
            task.mismatch.joint_factors(n - 2),
            np.full(n - 2, task.mismatch.natural_curvature),
        )
        self.g = task.grasp_poses()
        self.eq = self.model.solve_from_points(self.g, task.initial)
        self.time = 0.0

    def measure(self):
        return self.eq.points.copy()

    def poses(self):
        return self.g.copy()

    def move(self, target, duration):
        try:
            self.eq = self.model.continue_to(self.eq, target)
        except EquilibriumNotFound as exc:
            raise PlantFailure(f"quasi-static plant: {exc}") from None
        self.g = np.array(target, float)
        self.time += duration

    def diagnostics(self):
        return {}


class NoStaticsPlant(QuasiStaticPlant):
    """The same plant without a quasi-static model of its own to offer the oracle (as
    `mujoco-flex`)."""

    def statics(self):
        return None


class RodStaticPlant(QuasiStaticPlant):
    """The same plant whose cable is clamped as a continuous rod (end tangents along phi, the
    shape model's "rod" clamp), as a MuJoCo chain is; no `[plant]` mismatch."""

    def __init__(self, task, **_):
        n = task.cable.points
        self.model = ElasticaModel(n, task.cable.segment_length, ends="rod")
        self.g = task.grasp_poses()
        self.eq = self.model.solve_from_points(self.g, task.initial)
        self.time = 0.0


class LaidRodPlant(QuasiStaticPlant):
    """A rod-clamped cable (three model segments per measured one) that lies in the task's
    initial shape, whatever that is, until its grippers first move, as a cable laid on a
    table with friction does; from then on it is at its own equilibrium for its poses."""

    def __init__(self, task, **_):
        n = task.cable.points
        self.model = ElasticaModel(
            3 * (n - 1) + 1, task.cable.segment_length / 3, ends="rod", observed=n
        )
        self.g = task.grasp_poses()
        self.laid = np.array(task.initial, float)
        self.eq = self.model.solve_from_points(self.g, task.initial)
        self.time = 0.0

    def measure(self):
        return self.laid.copy() if self.laid is not None else self.eq.points.copy()

    def move(self, target, duration):
        if not np.array_equal(target, self.g):
            self.laid = None
        super().move(target, duration)


class StickyPlant(QuasiStaticPlant):
    """A crude table with static friction: the measured cable is halfway between its
    equilibrium now and the one where it was last freed, so it lags the grippers' moves more the
    farther they go; grippers that reverse direction twice (a dither) free it, and it is at
    its equilibrium until they move on."""

    def __init__(self, task, **_):
        super().__init__(task)
        self.freed = self.eq.points.copy()
        self.velocity = np.zeros((2, 3))
        self.reversals = 0

    def measure(self):
        return 0.5 * (self.eq.points + self.freed)

    def move(self, target, duration):
        velocity = np.asarray(target, float) - self.g
        if np.any(velocity * self.velocity < 0):
            self.reversals += 1
        if np.any(velocity != 0):
            self.velocity = velocity
        super().move(target, duration)
        if self.reversals >= 2:
            self.freed, self.reversals = self.eq.points.copy(), 0
