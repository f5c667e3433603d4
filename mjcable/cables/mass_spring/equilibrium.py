"""Statics of the mass-spring cable (deviation 9, not in the paper): Newton's method on the total
potential energy over the free points, with an exact banded Hessian, banded Cholesky, fallbacks
for indefinite Hessians and an Armijo line search whose trial points are projected onto the
segment lengths the linearised step predicts."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.linalg import lapack, solve_banded

from mjcable.cables.mass_spring.band import BW
from mjcable.cables.mass_spring.errors import SolveFailure
from mjcable.core.geometry import poses_from_shape, wrap_angle

_dpbsv = lapack.dpbsv


class StaticsMixin:
    """The statics part of :class:`~mjcable.cables.mass_spring.MassSpringCable`."""

    n: int
    l_s: float
    joint_stiffness: np.ndarray

    def _init_statics(self) -> None:
        """The length projection for the Newton line search: the segments that have a free end,
        and which of their ends are free."""
        N = self.n
        free = np.zeros(N, bool)
        free[self._f0 : self._f1] = True
        segs = np.flatnonzero(free[:-1] | free[1:])
        self._proj = (
            None
            if segs.size == 0
            else (segs, free[segs].astype(float), free[segs + 1].astype(float))
        )

    def equilibrium(
        self,
        c0: np.ndarray,
        poses: np.ndarray,
        external_force: np.ndarray | None = None,
        *,
        gtol: float | None = None,
        xtol: float | None = None,
        max_iter: int = 500,
        substeps: int = 1,
        return_info: bool = False,
    ):
        """Static equilibrium near ``c0`` (N, 2) with the driven points at ``poses`` (2, 3).

        Newton on the total potential energy (stretch + bending - f_ext . c) over the free points
        (deviation 9). With ``substeps`` > 1 the poses (and the load) are continued linearly
        from those implied by c0 (geometry.poses_from_shape), solving at each, which follows one
        branch of equilibria; use enough of them that no substep turns a clamp by much more than
        a joint angle of the result. Converged when max |grad| <= gtol (default 1e-9 x the
        force scale k_b l_s / L^2 + max|f_ext|, i.e. E I / L^2 for the continuum law) or a full
        Newton step moves no point by more than xtol (default 1e-12 L). ``max_iter`` is per
        substep. Returns the points (N, 2), or (points, info) with ``return_info`` (info:
        iterations, substeps, gradient_norm, energy). Raises :class:`SolveFailure` if it does
        not converge. Does not change the model's state."""
        c0 = np.asarray(c0, float)
        target = np.array(poses, float)
        fext_t = None if external_force is None else self._as_2n(external_force, "external_force")
        L = self.l_s * (self.n - 1)
        kb = float(np.mean(self.joint_stiffness[1:-1]))
        scale = kb * self.l_s / L**2 + (0.0 if fext_t is None else float(np.abs(fext_t).max()))
        gtol = 1e-9 * scale if gtol is None else float(gtol)
        xtol = 1e-12 * L if xtol is None else float(xtol)
        saved = self._at(c0, np.zeros((self.n, 2)), None)
        info: dict[str, Any] = {"iterations": 0, "substeps": int(substeps)}
        try:
            start = poses_from_shape(c0)
            dp = target - start
            dp[:, 2] = wrap_angle(dp[:, 2])
            for k in range(1, int(substeps) + 1):
                frac = k / substeps
                p = target if k == substeps else start + frac * dp
                self._set_poses(p)
                self._S[:, self.driven] = self._targets
                self._geom_valid = False
                fext = None if fext_t is None else frac * fext_t
                it, gnorm = self._newton(fext, gtol, xtol, max_iter)
                info["iterations"] += it
            info["gradient_norm"] = gnorm
            info["energy"] = self._potential(fext_t)
            out = self._S.T.copy()
        finally:
            self._restore(saved)
        return (out, info) if return_info else out

    def _trial(self, base: np.ndarray, dxp: np.ndarray, alpha: float, lengths) -> bool:
        """S = base with the free points moved by alpha * dxp; with ``lengths`` = (l, dl), then
        projected (two Gauss-Newton steps, minimum norm) onto the segment lengths l + alpha dl
        that the linearised step predicts. The projection changes the step at second order
        only, so the Armijo test stays valid; it removes the stretch that a straight step puts
        into turning segments, which otherwise makes Newton crawl where stiff springs must
        rotate. Returns False (S left unprojected) where the projection is ill-posed (nearly
        straight chains between fixed points cannot bow out at constant lengths) or not small
        next to the step."""
        f0, f1 = self._f0, self._f1
        S = self._S
        np.copyto(S, base)
        S[:, f0:f1] += alpha * dxp
        if lengths is None:
            return False
        segs, w_lo, w_hi = self._proj  # segments with a free end; which of their ends are free
        target = lengths[0] + alpha * lengths[1]
        P = S.copy()
        limit = 0.5 * alpha * float(np.abs(dxp).max())
        total = 0.0
        for _ in range(2):
            d = P[:, segs + 1] - P[:, segs]
            lens = np.hypot(d[0], d[1])
            u = d / lens
            # (J J^T) lam = C, J J^T tridiagonal over the listed (consecutive) segments
            off = -(u[:, :-1] * u[:, 1:]).sum(axis=0) * w_hi[:-1]  # through a shared free point
            ab = np.zeros((3, segs.size))
            ab[0, 1:] = off
            ab[1] = w_lo + w_hi
            ab[2, :-1] = off
            try:
                lam = solve_banded((1, 1), ab, lens - target, check_finite=False)
            except np.linalg.LinAlgError:
                return False
            g = u * lam
            total += float(np.abs(g).max())
            if not total <= limit:  # also NaN
                return False
            P[:, segs + 1] -= g * w_hi  # dc = -J^T lam
            P[:, segs] += g * w_lo
        np.copyto(S, P)
        return True

    def _newton(self, fext, gtol: float, xtol: float, max_iter: int) -> tuple[int, float]:
        """Newton iterations from the current state, the driven points fixed; returns (iterations,
        max |grad| over the free DoFs). ``mu`` is the Levenberg shift, kept between iterations."""
        S = self._S
        mu = 0.0
        diag_scale = 0.0
        gnorm = math.inf
        for it in range(1, max_iter + 1):
            abN = self._kernel(0.0, 0.0, 1.0, 1.0, False)
            g = self._free_gradient(fext)
            gnorm = float(np.abs(g).max())
            if gnorm <= gtol:
                return it - 1, gnorm
            E = self._potential(fext, parts=True)
            E_tot = E[0] + E[1] - E[2]
            slack = 8 * np.finfo(float).eps * (abs(E[0]) + abs(E[1]) + abs(E[2]) + 1e-300)
            ab = self._upper_band(abN)
            if diag_scale == 0.0:
                diag_scale = float(np.abs(ab[-1]).max())
            base = S.copy()
            dx, mu = self._newton_direction(ab, g, mu, diag_scale)
            dxp = dx.reshape(-1, 2).T
            lengths = self._predicted_lengths(dxp)
            slope = float(g @ dx)
            alpha = self._line_search(base, dxp, lengths, fext, E_tot, slope, slack)
            if alpha is None:
                S[:] = base
                self._geom_valid = False
                if mu < diag_scale:
                    mu = max(10.0 * mu, 1e-8 * diag_scale)
                    continue
                raise SolveFailure(
                    f"equilibrium: line search stalled after {it} Newton iterations "
                    f"(max |grad| {gnorm:.3g} N > {gtol:.3g} N)",
                    it,
                    gnorm,
                )
            step = alpha * float(np.abs(dx).max())
            if alpha == 1.0:
                mu = 0.1 * mu if mu > 1e-12 * diag_scale else 0.0
                if step <= xtol:
                    self._kernel(0.0, 0.0, 1.0, 1.0, False)
                    return it, float(np.abs(self._free_gradient(fext)).max())
        raise SolveFailure(
            f"equilibrium: no convergence in {max_iter} Newton iterations "
            f"(max |grad| {gnorm:.3g} N > {gtol:.3g} N)",
            max_iter,
            gnorm,
        )

    def _free_gradient(self, fext: np.ndarray | None) -> np.ndarray:
        """dE/dc over the free DoFs (interleaved) from the last kernel evaluation at
        (cm, cv, cc, hs) = (0, 0, 1, 1), the external force's work included."""
        grad = -self._bvec
        if fext is not None:
            grad = grad - fext.T.ravel()
        return grad[self._fs].copy()

    def _upper_band(self, ab: np.ndarray) -> np.ndarray:
        """The free DoFs' block of a flat band matrix as the upper band for banded Cholesky,
        (BW + 1, nf) in Fortran order."""
        return ab.reshape(self._nd, self._nb)[self._fs, BW : 2 * BW + 1].T.copy(order="F")

    def _newton_direction(
        self, ab: np.ndarray, g: np.ndarray, mu: float, diag_scale: float
    ) -> tuple[np.ndarray, float]:
        """The Newton step for gradient g and the Levenberg shift it took: with the exact Hessian
        ``ab`` if positive definite; else without the negative stiffness of compressed springs;
        else that plus a shift mu, raised tenfold until Cholesky succeeds."""
        projected = False
        while True:
            a2 = ab.copy(order="F")
            a2[-1] += mu
            _, dx, info = _dpbsv(a2, -g, lower=0, overwrite_ab=1, overwrite_b=0)
            if info == 0:
                return dx, mu
            if not projected:
                projected = True
                ab = self._upper_band(self._kernel(0.0, 0.0, 1.0, 1.0, False, no_compression=True))
                continue
            mu = max(10.0 * mu, 1e-10 * diag_scale)

    def _predicted_lengths(self, dxp: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """(l, dl) of the segments with a free end: their lengths and the change a step dxp
        (2, free points) makes to them to first order; None if no segment has a free end."""
        if self._proj is None:
            return None
        segs = self._proj[0]
        dfull = np.zeros((2, self.n))
        dfull[:, self._f0 : self._f1] = dxp
        u = self._D[:, segs] / self._l[segs]
        return self._l[segs], (u * (dfull[:, segs + 1] - dfull[:, segs])).sum(axis=0)

    def _line_search(
        self,
        base: np.ndarray,
        dxp: np.ndarray,
        lengths: tuple[np.ndarray, np.ndarray] | None,
        fext: np.ndarray | None,
        E_tot: float,
        slope: float,
        slack: float,
    ) -> float | None:
        """Armijo backtracking from ``base`` along dxp with a round-off slack (the energy decrease
        near convergence is below round-off), halving alpha down to 1e-10 and trying at each alpha
        the trial point projected onto the predicted lengths first, then the plain one. Leaves
        the accepted point in _S and returns its alpha, or None if none is accepted."""
        alpha = 1.0
        while alpha >= 1e-10:
            for proj in (lengths, None) if lengths is not None else (None,):
                if not self._trial(base, dxp, alpha, proj) and proj is not None:
                    continue  # not projected: the plain point comes next anyway
                self._geom_valid = False
                En = self._potential(fext)
                if En <= E_tot + 1e-4 * alpha * slope + slack:
                    return alpha
            alpha *= 0.5
        return None
