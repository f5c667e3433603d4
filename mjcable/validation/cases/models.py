"""The mass-spring model as the validation cases measure it (:mod:`mjcable.validation.cases`)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.linalg import eigh

from mjcable.cables.mass_spring import MassSpringCable
from mjcable.core.geometry import poses_from_shape
from mjcable.core.task import Cable
from mjcable.validation.cases.base import (
    VALIDATION_CABLE,
)


class MassSpringModel:
    """:class:`MassSpringCable` on :data:`VALIDATION_CABLE` with N points."""

    name = "mass-spring"

    def __init__(self, cable: Cable = VALIDATION_CABLE, stiffness_factor: float = 1.0):
        self.cable = cable
        self.stiffness_factor = float(stiffness_factor)

    def _cable(self, n: int) -> Cable:
        return replace(self.cable, points=int(n))

    def _model(self, n: int, end: str, law: str, held=(True, True)) -> MassSpringCable:
        return MassSpringCable.from_cable(
            self._cable(n),
            bending_law=law,
            clamp=end,
            held=held,
            joint_factors=np.full(n - 2, self.stiffness_factor),
        )

    def spacing(self, n: int, end: str) -> float:
        return self.cable.length / (n - 1)

    def arc_lengths(self, n: int, end: str) -> np.ndarray:
        return np.arange(n) * self.spacing(n, end)

    def cantilever(self, n: int, end: str, law: str, load: tuple[float, float]) -> np.ndarray:
        """(n, 2) points of the cantilever (clamped at the origin along +x) under the dead tip
        load ``load`` in units of E I / L^2."""
        L, ei = self.cable.length, self.cable.bending_rigidity
        m = self._model(n, end, law, held=(True, False))
        c0 = np.c_[np.linspace(0.0, L, n), np.zeros(n)]
        f = np.zeros((n, 2))
        f[-1] = np.asarray(load, float) * ei / L**2
        big = float(np.hypot(*load)) > 0.5
        return m.equilibrium(c0, poses_from_shape(c0), f, substeps=8 if big else 1)

    def buckled(self, n: int, end: str, law: str, compression: float) -> tuple[np.ndarray, dict]:
        L = self.cable.length
        m = self._model(n, end, law)
        guess = buckling_guess(L, compression, n)
        poses = np.array([[0.0, 0.0, 0.0], [(1 - compression) * L, 0.0, 0.0]])
        pts = m.equilibrium(guess, poses)
        return pts, {}

    def frequencies(self, n: int, end: str, law: str, modes: int = 2) -> np.ndarray:
        """Lowest transverse natural frequencies (rad/s) of the linearised cantilever."""
        m = self._model(n, end, law, held=(True, False))
        L = self.cable.length
        c = np.c_[np.linspace(0.0, L, n), np.zeros(n)]
        dfdc, _ = m.jacobians(c, np.zeros((n, 2)))
        free_pts = np.setdiff1d(np.arange(n), m.driven)
        dofs = np.sort(np.r_[2 * free_pts, 2 * free_pts + 1])
        K = -dfdc[np.ix_(dofs, dofs)]
        K = 0.5 * (K + K.T)
        mass = np.repeat(m.masses[free_pts], 2)
        w2, vec = eigh(K, np.diag(mass))
        transverse = (vec[1::2] ** 2 * mass[1::2, None]).sum(axis=0) / (
            (vec**2) * mass[:, None]
        ).sum(axis=0)
        w2 = w2[transverse > 0.99]
        return np.sqrt(w2[:modes])


@dataclass
class SettleInfo:
    steps: int
    residual: float  # max |qvel| * tau at the end
    end_gap_m: float = 0.0
    end_gap_rad: float = 0.0


def buckling_guess(length: float, compression: float, count: int) -> np.ndarray:
    """(count, 2) start of a buckling solve: the ends `compression` L closer, one cosine bump."""
    s = np.linspace(0.0, 1.0, count)
    return length * np.c_[(1 - compression) * s, 0.15 * (1 - np.cos(2 * np.pi * s))]
