"""Branch following for the route planner: a fail-fast Newton on the shape model's equations."""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

from mjcable.cables.shape_model import ElasticaModel, Equilibrium


class Follower:
    """Newton's method on the shape model's KKT system from a warm start, failing fast: the
    branch-following step of every edge check. :meth:`ElasticaModel.solve` falls back on a
    globalised descent where Newton fails, which finds where a snapping cable lands (what a
    plant needs) but costs 10-30 ms; for a path search a failure only means "not this way".
    The equations are the model's (its weights, rest angles, l_s and end compliance)."""

    def __init__(self, model: ElasticaModel, tol: float = 1e-10, max_iter: int = 12):
        self.model, self.tol, self.max_iter = model, tol, max_iter
        self.real = model._real  # the entries of theta that are segments
        # The model's own constant blocks: the bending Hessian in the free angles, and the KKT
        # matrix with it and the end spring's compliance.
        self.h_ff = model._h_ff
        self.m = model._m
        self.template = model._kkt_template

    def margin(self, eq: Equilibrium, least: float) -> bool:
        """True when the softest mode (``ElasticaModel.softest_mode``) is at least `least`
        (> 0: stable): a Cholesky factorisation of the shifted Hessian, no eigenvalues."""
        ls, comp = self.model.l_s, self.model.compliance
        s, c = np.sin(eq.theta[1:-1]), np.cos(eq.theta[1:-1])
        hess = self.h_ff + (ls * ls / comp) * (np.outer(s, s) + np.outer(c, c))
        hess[np.diag_indices(self.m)] += ls * (-c * eq.mu[0] - s * eq.mu[1]) - least
        _, info = _dpotrf(hess, lower=1)
        return info == 0

    def __call__(self, eq: Equilibrium, poses: np.ndarray) -> Equilibrium | None:
        model, m, ls, comp = self.model, self.m, self.model.l_s, self.model.compliance
        k, gamma0, real = model.k, model.gamma0, self.real
        theta = eq.theta.copy()
        theta[0], theta[-1] = poses[0, 2], poses[1, 2]
        mu0, mu1 = float(eq.mu[0]), float(eq.mu[1])
        dx, dy = float(poses[1, 0] - poses[0, 0]), float(poses[1, 1] - poses[0, 1])
        f = np.empty(m + 2)
        for _ in range(self.max_iter):
            s, c = np.sin(theta), np.cos(theta)
            sf, cf = s[1:-1], c[1:-1]
            bend = k * (theta[1:] - theta[:-1] - gamma0)
            f[:m] = (bend[:-1] - bend[1:]) + ls * (cf * mu1 - sf * mu0)  # dE/du + C^T mu
            f[m] = ls * c[real].sum() - dx - comp * mu0
            f[m + 1] = ls * s[real].sum() - dy - comp * mu1
            af = np.abs(f)
            if af[:m].max(initial=0.0) + af[m:].max() / ls < self.tol:
                mu = np.array([mu0, mu1])
                points = model.points(theta, poses[0, :2])
                return Equilibrium(theta, mu, np.array(poses, float), points, True)
            kkt = self.template.copy()
            kkt.reshape(-1)[: m * (m + 3) : m + 3] += ls * (-cf * mu0 - sf * mu1)
            kkt[:m, m] = kkt[m, :m] = -ls * sf
            kkt[:m, m + 1] = kkt[m + 1, :m] = ls * cf
            _, _, step, info = _dgesv(kkt, f)
            if info != 0 or not np.isfinite(step).all():
                return None
            biggest = np.abs(step[:m]).max(initial=0.0)
            if biggest > 0.25:  # stay near the warm start's branch
                step *= 0.25 / biggest
            theta[1:-1] -= step[:m]
            mu0, mu1 = mu0 - float(step[m]), mu1 - float(step[m + 1])
        return None


_dpotrf = lapack.dpotrf
_dgesv = lapack.dgesv
