"""Forces, Jacobians, the system of eq. 17 and energies of the mass-spring cable at any state
(tests, validation, statics). None of these changes the model's state."""

from __future__ import annotations

import numpy as np


class EvaluationMixin:
    """The evaluation part of :class:`~mjcable.cables.mass_spring.MassSpringCable`."""

    n: int
    h: float
    k_l: float
    l_s: float
    masses: np.ndarray
    joint_stiffness: np.ndarray
    rest_angles: np.ndarray

    def _at(self, c: np.ndarray | None, v: np.ndarray | None, poses: np.ndarray | None):
        saved = (self._S.copy(), self._V.copy(), self._poses)
        if c is not None:
            self._S[:] = self._as_2n(c, "c")
        if v is not None:
            self._V[:] = self._as_2n(v, "v")
        if poses is not None:
            self._set_poses(np.array(poses, float))
        self._geom_valid = False
        return saved

    def _restore(self, saved) -> None:
        self._S[:], self._V[:] = saved[0], saved[1]
        self._set_poses(saved[2])
        self._geom_valid = False

    def forces(
        self,
        c: np.ndarray | None = None,
        v: np.ndarray | None = None,
        poses: np.ndarray | None = None,
        external_force: np.ndarray | None = None,
    ) -> np.ndarray:
        """Total force f = f_l + f_b + f_d (+ external) on every point, (N, 2). Defaults: the
        current state and poses (poses matter for clamp="corrected" only) and the model's
        external force."""
        saved = self._at(c, v, poses)
        try:
            self._kernel(0.0, 1.0, 0.0, 1.0, True)
            f = self._bT.T.copy()
        finally:
            self._restore(saved)
        fext = self._fext if external_force is None else self._as_2n(external_force, "force")
        if fext is not None:
            f += fext.T
        return f

    def jacobians(
        self,
        c: np.ndarray | None = None,
        v: np.ndarray | None = None,
        poses: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Dense (df/dc, df/dv), each (2N, 2N) in the DoF order (x_1, y_1, x_2, y_2, ...)."""
        saved = self._at(c, v, poses)
        try:
            dfdc = -self._dense(self._kernel(0.0, 0.0, 1.0, 1.0, True))
            dfdv = -self._dense(self._kernel(0.0, 1.0, 0.0, 1.0, True))
        finally:
            self._restore(saved)
        return dfdc, dfdv

    def system(
        self,
        c: np.ndarray | None = None,
        v: np.ndarray | None = None,
        poses: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Dense (A, b) of eq. 17 without the Dirichlet rows: A = M - h df/dv - h^2 df/dc,
        b = h (f + h df/dc v), f including the external force."""
        saved = self._at(c, v, poses)
        h = self.h
        try:
            A = self._dense(self._kernel(1.0, h, h * h, h, True))
            b = self._bvec.copy()
        finally:
            self._restore(saved)
        if self._fext is not None:
            b += h * self._fext.T.ravel()
        return A, b

    def potential_energy(
        self,
        c: np.ndarray | None = None,
        poses: np.ndarray | None = None,
        external_force: np.ndarray | None = None,
    ) -> float:
        """Stretch + bending energy (J), minus the work potential of the external force."""
        saved = self._at(c, None, poses)
        try:
            e = self._potential(
                self._fext if external_force is None else self._as_2n(external_force, "f")
            )
        finally:
            self._restore(saved)
        return e

    def _potential(self, fext: np.ndarray | None, parts: bool = False):
        self._ensure_geometry()
        e_l = 0.5 * self.k_l * float(np.sum((self._l - self.l_s) ** 2))
        Db, Da = self._Db, self._Da
        gam = np.arctan2(Db[0] * Da[1] - Db[1] * Da[0], np.einsum("ij,ij->j", Db, Da))
        e_b = 0.5 * float(np.sum(self.joint_stiffness * (gam - self.rest_angles) ** 2))
        w = 0.0 if fext is None else float(np.sum(fext * self._S))
        if parts:
            return e_l, e_b, w
        return e_l + e_b - w

    def energy(
        self,
        c: np.ndarray | None = None,
        v: np.ndarray | None = None,
        poses: np.ndarray | None = None,
    ) -> float:
        """Kinetic + stretch + bending energy (J) at (c, v) (defaults: the current state). The
        external force's potential is not included."""
        saved = self._at(c, v, poses)
        try:
            e_l, e_b, _ = self._potential(None, parts=True)
            kin = 0.5 * float(np.sum(self.masses * (self._V * self._V).sum(axis=0)))
        finally:
            self._restore(saved)
        return kin + e_l + e_b

    def energy_gradient(
        self,
        c: np.ndarray | None = None,
        poses: np.ndarray | None = None,
        external_force: np.ndarray | None = None,
    ) -> np.ndarray:
        """Gradient (N, 2) of :meth:`potential_energy` with respect to every point."""
        return -self.forces(c, np.zeros((self.n, 2)), poses, external_force=external_force)
