"""Time stepping of the mass-spring cable: linearised backward Euler (eqs. 17-21) with the driven
points as Dirichlet rows (deviation 5), solved by banded LU or CG (deviation 8), and the step
control that splits a step whose linearisation fails visibly (deviation 10)."""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

from mjcable.cables.mass_spring.band import BW, dirichlet_indices
from mjcable.cables.mass_spring.errors import SolveFailure
from mjcable.core.geometry import wrap_angle

_dgbsv = lapack.dgbsv


class SteppingMixin:
    """The time stepping part of :class:`~mjcable.cables.mass_spring.MassSpringCable`."""

    n: int
    h: float
    l_s: float
    solver: str
    substep_strain: float | None
    max_substep_depth: int

    def _init_stepping(self) -> None:
        """Saved states for the step splitting, one per depth, and the Dirichlet rows of the
        driven DoFs (identity rows, deviation 5): all in-band entries of those rows, and their
        diagonal."""
        N, nd = self.n, 2 * self.n
        self._S_save = [np.empty((2, N)) for _ in range(self.max_substep_depth + 1)]
        self._V_save = [np.empty((2, N)) for _ in range(self.max_substep_depth + 1)]
        self._ddofs = np.concatenate([np.arange(2 * self._kA), np.arange(nd - 2 * self._kB, nd)])
        self._drow_idx, self._ddiag_idx = dirichlet_indices(self._ddofs, nd)
        self._init_dirichlet(self._drow_idx, self._ddiag_idx)

    def step(self, poses: np.ndarray | None = None) -> None:
        """Advance one step h. ``poses`` (2, 3): where the end-effectors are at t + h (default:
        where they are now). A step whose linearisation fails visibly is split (deviation 10).
        Raises :class:`SolveFailure` if the linear solve fails."""
        p_end = self._poses if poses is None else np.array(poses, dtype=float)
        tol = self.substep_strain
        if tol is None:
            if poses is not None:
                self._set_poses(p_end)
            self._advance(self.h)
        else:
            self._split(self.h, self._poses, p_end, tol, 0)
        self.steps += 1

    def _split(self, h: float, p_start: np.ndarray, p_end: np.ndarray, tol: float, depth: int):
        """One step of length h with the poses going from p_start to p_end, redone as two half
        steps (recursively) if the longest segment grew, or the shortest shrank, by more than
        tol * l_s (deviation 10)."""
        self._ensure_geometry()
        S_save, V_save = self._S_save[depth], self._V_save[depth]
        np.copyto(S_save, self._S)
        np.copyto(V_save, self._V)
        lmax0, lmin0, t0 = self._lmax, self._lmin, self.time
        cg = self.solver == "cg"
        if cg:
            x0 = self._cg_x0.copy()
        if p_end is not p_start:
            self._set_poses(p_end)
        self._advance(h)
        dl = tol * self.l_s
        if depth >= self.max_substep_depth or (
            self._lmax - lmax0 <= dl and lmin0 - self._lmin <= dl  # NaN fails
        ):
            return
        np.copyto(self._S, S_save)
        np.copyto(self._V, V_save)
        self._geom_valid = False
        self.time = t0
        if cg:
            self._cg_x0[:] = x0
        if p_end is not p_start:
            self._set_poses(p_start)
        self.substeps += 1
        self.max_depth_seen = max(self.max_depth_seen, depth + 1)
        if p_end is p_start:
            p_mid = p_start
        else:
            dp = p_end - p_start
            dp[:, 2] = wrap_angle(dp[:, 2])  # the short way round
            p_mid = p_start + 0.5 * dp
        self._split(0.5 * h, p_start, p_mid, tol, depth + 1)
        self._split(0.5 * h, p_mid, p_end, tol, depth + 1)

    def _advance(self, h: float) -> None:
        """Eqs. 17-21 over h towards the driven targets already set."""
        S, V = self._S, self._V
        banded = self.solver == "banded"
        # banded: the Dirichlet rows are made in the assembly (CG never reads those rows)
        ab = self._kernel(1.0, h, h * h, h, True, dirichlet=banded)
        b = self._bvec
        if self._fext is not None:
            b += h * self._fext_il
        # known velocity change of the driven points (deviation 5)
        t2N = self._t2N
        np.subtract(self._Tfull, S, t2N)
        np.multiply(t2N, 1.0 / h, t2N)
        np.subtract(t2N, V, t2N)
        np.copyto(self._bT, t2N, where=self._Dmask)
        if banded:
            _, _, x, info = _dgbsv(BW, BW, ab.reshape(self._nd, self._nb).T, b, 1, 1)
            if info != 0:
                raise SolveFailure(f"banded LU: singular system matrix (dgbsv info {info})")
        else:
            x = self._cg(ab)
        np.add(V, x.reshape(self.n, 2).T, V)
        np.multiply(V, h, self._t2N)
        np.add(S, self._t2N, S)
        np.copyto(S, self._Tfull, where=self._Dmask)
        np.subtract(self._S1, self._S0, self._D)
        lens = self._l
        np.hypot(self._Dx, self._Dy, lens)
        self._lmax, self._lmin = np.maximum.reduce(lens), np.minimum.reduce(lens)
        self._geom_valid = True
        self.time += h
