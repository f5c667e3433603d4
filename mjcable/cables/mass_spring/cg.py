"""The paper's conjugate gradient for eq. 17 (deviation 8): unpreconditioned, on the free DoFs
with the driven ones eliminated into the right-hand side, warm-started from the previous step,
raising :class:`~mjcable.cables.mass_spring.SolveFailure` on breakdown or no convergence."""

from __future__ import annotations

import math

import numpy as np

from mjcable.cables.mass_spring.band import BW, matvec_buffers
from mjcable.cables.mass_spring.errors import SolveFailure


class CGMixin:
    """The CG solver part of :class:`~mjcable.cables.mass_spring.MassSpringCable`."""

    n: int
    cg_tol: float
    cg_max_iter: int

    def _init_cg(self) -> None:
        """Work arrays: the band matrix-vector product as a strided diagonal sum, the full-size
        iterate and the warm start."""
        nd = 2 * self.n
        self._Zmid, self._Zdiag = matvec_buffers(nd)
        self._mv = np.empty(nd)
        self._xfull = np.zeros(nd)
        self._cg_x0 = np.zeros(2 * (self._f1 - self._f0))
        self.cg_iterations = 0  # total over all CG solves
        self.cg_solves = 0
        self.cg_max_iterations_seen = 0

    def _matvec(self, abR: np.ndarray, x: np.ndarray) -> np.ndarray:
        """A x for a band matrix given as abT[:, BW:] (A[j + k - BW, j] at [j, k])."""
        np.multiply(abR, x[:, None], self._Zmid)
        return np.sum(self._Zdiag, axis=1, out=self._mv)

    def _cg(self, ab: np.ndarray) -> np.ndarray:
        """The paper's CG on the free DoFs (deviation 8), warm-started from the previous step's
        solution. The driven DoFs' known dv (in _bvec) is moved to the right-hand side."""
        abR = ab.reshape(self._nd, self._nb)[:, BW:]
        fs = self._fs
        xf = self._xfull
        ddofs = self._ddofs
        xf[:] = 0.0
        xD = self._bvec[ddofs].copy()
        xf[ddofs] = xD
        rhs = self._bvec[fs] - self._matvec(abR, xf)[fs]
        xf[ddofs] = 0.0
        bnorm = math.sqrt(float(rhs @ rhs))
        x = self._cg_x0.copy() if bnorm > 0.0 else np.zeros_like(rhs)
        xp = xf[fs]
        xp[:] = x
        r = rhs - self._matvec(abR, xf)[fs]
        rr = float(r @ r)
        p = r.copy()
        self.cg_solves += 1
        it = 0
        tol2 = (self.cg_tol * bnorm) ** 2
        if rr > tol2:
            for it in range(1, self.cg_max_iter + 1):
                xp[:] = p
                Ap = self._matvec(abR, xf)[fs]
                pAp = float(p @ Ap)
                if not pAp > 0.0:
                    self._cg_count(it)
                    raise SolveFailure(
                        f"conjugate gradient broke down at iteration {it}: p.Ap = {pAp:.3g} <= 0 "
                        f"(system matrix not positive definite, e.g. compressed springs)",
                        it,
                        math.sqrt(rr) / bnorm,
                    )
                alpha = rr / pAp
                x += alpha * p
                r -= alpha * Ap
                rr_new = float(r @ r)
                if rr_new <= tol2:
                    break
                p *= rr_new / rr
                p += r
                rr = rr_new
            else:
                self._cg_count(it)
                res = math.sqrt(rr_new) / bnorm
                raise SolveFailure(
                    f"conjugate gradient did not converge in {it} iterations (relative residual "
                    f"{res:.3g} > {self.cg_tol:.3g})",
                    it,
                    res,
                )
        self._cg_count(it)
        self._cg_x0[:] = x
        out = self._bvec
        out[fs] = x
        out[ddofs] = xD
        return out

    def _cg_count(self, it: int) -> None:
        self.cg_iterations += it
        self.cg_max_iterations_seen = max(self.cg_max_iterations_seen, it)
