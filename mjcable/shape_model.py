"""Quasi-static shape model of a planar cable held at both ends: the discrete inextensible elastica.

The cable is N points l_s apart, parametrised by its N-1 segment angles theta. The grippers fix
the first and last angles and the end points, exactly as the paper's eqs. 6-7 do:

    theta_0 = phi_1,  theta_{N-2} = phi_2,  c_1 = p_1,  c_{k+1} = c_k + l_s e(theta_k),
    constraint:  h(theta) = l_s * sum_k e(theta_k) - (p_2 - p_1) = 0.

Its bending energy is the mass-spring model's (Section 4.2) with the signed joint angle:
E = sum_j k_j/2 (theta_j - theta_{j-1} - gamma0_j)^2. An equilibrium is a stationary point of E
under h = 0 (Lagrange multipliers mu, the force the grippers transmit, divided by k).

Only shapes are needed: scaling every k_j scales E and mu alike, so the equilibrium shape depends
on no stiffness, mass or damping magnitude, just on the N, l_s and the poses. That is the
"no cable parameters" claim of the paper, made exact. The stretch springs are taken as rigid
(their strain is ~1e-6 for the paper's cable). To keep a straight, taut cable solvable (there the
constraint Jacobian loses rank), the end constraint is a very stiff spring, h = compliance * mu,
with compliance = 1e-6 l_s^2 (N-1) / mean(k): stiffer than the paper's cable (whose stretch
compliance is about 1.6e-4 in these units) and shape-only, like the rest of the model.

:meth:`ElasticaModel.solve` descends the potential from a warm start to the stable equilibrium a
quasi-static cable settles to (Newton with a line search, stepping off saddles); continuing from
the last equilibrium in small pose steps follows its branch, and snaps where the branch ends, as
the cable would. :meth:`ElasticaModel.jacobian` gives the exact d(points)/d(poses) on a branch by
the implicit function theorem, checked against finite differences in the tests.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjcable.geometry import segment_angles


class EquilibriumNotFound(RuntimeError):
    """Newton's method did not converge (the poses are out of reach, or the branch ended)."""


@dataclass
class Equilibrium:
    theta: np.ndarray  # (N-1,) segment angles
    mu: np.ndarray  # (2,) multiplier of the end constraint
    poses: np.ndarray  # (2, 3) the poses it is an equilibrium for
    points: np.ndarray  # (N, 2)
    stable: bool  # Hessian of the potential positive definite (always, for what solve() returns)


class ElasticaModel:
    """Discrete inextensible elastica with N points, spacing l_s and per-joint stiffness weights."""

    def __init__(
        self,
        n: int,
        l_s: float,
        weights: np.ndarray | None = None,
        rest_angles: np.ndarray | None = None,
    ):
        if n < 5:
            raise ValueError(f"the elastica model needs at least 5 points, got {n}")
        self.n = n
        self.l_s = float(l_s)
        joints = n - 2
        self.k = np.ones(joints) if weights is None else np.asarray(weights, float).copy()
        self.gamma0 = np.zeros(joints) if rest_angles is None else np.asarray(rest_angles, float)
        if self.k.shape != (joints,) or self.gamma0.shape != (joints,):
            raise ValueError(f"weights and rest_angles must have {joints} entries")
        # Energy Hessian in theta: D^T diag(k) D with D the (N-2, N-1) difference operator.
        d = np.zeros((joints, n - 1))
        d[np.arange(joints), np.arange(joints)] = -1.0
        d[np.arange(joints), np.arange(1, joints + 1)] = 1.0
        self._d = d
        self._h_theta = d.T @ (self.k[:, None] * d)
        self._free = np.arange(1, n - 2)  # theta_1 .. theta_{N-3}
        # Cumulative-sum operator: c_k - c_1 = l_s * sum_{i<k} e(theta_i), k = 0..N-1.
        self._lower = np.tril(np.ones((n, n - 1)), -1)
        self.compliance = 1e-6 * self.l_s**2 * (n - 1) / float(np.mean(self.k))
        self._m = n - 3
        self._diag_m = np.arange(self._m)
        self._h_ff = self._h_theta[1:-1, 1:-1].copy()
        template = np.zeros((self._m + 2, self._m + 2))
        template[: self._m, : self._m] = self._h_ff
        template[self._m :, self._m :] = -self.compliance * np.eye(2)
        self._kkt_template = template

    # ------------------------------------------------------------------------------------------
    def points(self, theta: np.ndarray, p1: np.ndarray) -> np.ndarray:
        e = np.stack([np.cos(theta), np.sin(theta)], axis=1)
        return p1 + self.l_s * (self._lower @ e)

    def energy(self, theta: np.ndarray) -> float:
        """Bending energy with unit-free weights k (E / k_b for a uniform cable)."""
        g = self._d @ theta - self.gamma0
        return 0.5 * float(np.sum(self.k * g * g))

    def _full_theta(self, u: np.ndarray, poses: np.ndarray) -> np.ndarray:
        theta = np.empty(self.n - 1)
        theta[0] = poses[0, 2]
        theta[-1] = poses[1, 2]
        theta[1:-1] = u
        return theta

    def _residual(self, theta: np.ndarray, mu: np.ndarray, poses: np.ndarray):
        """KKT residual F = (dE/du + C^T mu, h) and its Jacobian K in (u, mu).

        The hot path of the planner (a few calls per control step): no fancy indexing, the
        constant blocks come from a template."""
        ls, m = self.l_s, self._m
        s, c = np.sin(theta), np.cos(theta)
        sf, cf = s[1:-1], c[1:-1]
        grad = self._d.T @ (self.k * (self._d @ theta - self.gamma0))
        f = np.empty(m + 2)
        f[:m] = grad[1:-1] + ls * (cf * mu[1] - sf * mu[0])
        f[m] = ls * c.sum() - (poses[1, 0] - poses[0, 0]) - self.compliance * mu[0]
        f[m + 1] = ls * s.sum() - (poses[1, 1] - poses[0, 1]) - self.compliance * mu[1]
        kkt = self._kkt_template.copy()
        kkt[self._diag_m, self._diag_m] += ls * (-cf * mu[0] - sf * mu[1])
        kkt[:m, m] = kkt[m, :m] = -ls * sf
        kkt[:m, m + 1] = kkt[m + 1, :m] = ls * cf
        return f, kkt

    # ------------------------------------------------------------------------------------------
    def _newton_kkt(self, poses, theta, mu, tol, max_iter, max_step):
        """Newton's method on the KKT system (fast, local). Returns (theta, mu) or None."""
        m = self._free.size
        theta = theta.copy()
        mu = mu.copy()
        for _ in range(max_iter):
            f, kkt = self._residual(theta, mu, poses)
            if np.abs(f[:m]).max(initial=0.0) + np.abs(f[m:]).max() / self.l_s < tol:
                return theta, mu
            try:
                step = np.linalg.solve(kkt, -f)
            except np.linalg.LinAlgError:
                return None
            biggest = np.abs(step[:m]).max(initial=0.0)
            if biggest > max_step:  # stay on the branch: limit the angle change
                step *= max_step / biggest
            theta[1:-1] += step[:m]
            mu += step[m:]
        return None

    def _reduced_hessian(self, theta, mu, compliance):
        ls = self.l_s
        s, c = np.sin(theta[1:-1]), np.cos(theta[1:-1])
        hess = self._h_ff + (ls * ls / compliance) * (np.outer(s, s) + np.outer(c, c))
        hess[self._diag_m, self._diag_m] += ls * (-c * mu[0] - s * mu[1])
        return hess

    def _descend(self, poses, theta, compliance, max_iter=200, max_step=0.3):
        """Globalised descent of E + |h|^2 / (2 compliance): Newton with an Armijo line search,
        stepping along negative curvature on saddles. Returns theta at a local minimum."""
        ls, free = self.l_s, self._free
        d_ends = poses[1, :2] - poses[0, :2]
        theta = theta.copy()

        def potential(th):
            bend = self._d @ th - self.gamma0
            h = ls * np.array([np.cos(th).sum(), np.sin(th).sum()]) - d_ends
            return 0.5 * float(np.sum(self.k * bend * bend)) + 0.5 * float(h @ h) / compliance, h

        phi, h = potential(theta)
        for _ in range(max_iter):
            mu = h / compliance
            s, c = np.sin(theta[free]), np.cos(theta[free])
            grad = (self._d.T @ (self.k * (self._d @ theta - self.gamma0)))[free]
            grad = grad + ls * (-s * mu[0] + c * mu[1])
            hess = self._reduced_hessian(theta, mu, compliance)
            try:
                w, v = np.linalg.eigh(hess)
            except np.linalg.LinAlgError:
                break
            if w[0] > 0 and np.abs(grad).max() < 1e-10:
                break
            step = -v @ ((v.T @ grad) / np.maximum(np.abs(w), 1e-8 * np.abs(w).max()))
            if w[0] < 0:  # a saddle or a maximum along v0: leave it
                side = -np.sign(v[:, 0] @ grad) or 1.0
                step += side * 0.5 * max_step * v[:, 0]
            biggest = np.abs(step).max()
            if biggest > max_step:
                step *= max_step / biggest
            slope = min(float(grad @ step), 0.0)
            alpha = 1.0
            for _ in range(40):
                trial = theta.copy()
                trial[1:-1] += alpha * step
                t_phi, t_h = potential(trial)
                if t_phi <= phi + 1e-4 * alpha * slope:
                    break
                alpha *= 0.5
            else:
                break
            theta, phi, h = trial, t_phi, t_h
        return theta

    def solve(
        self,
        poses: np.ndarray,
        theta0: np.ndarray,
        mu0: np.ndarray | None = None,
        *,
        tol: float = 1e-11,
        max_iter: int = 60,
        max_step: float = 0.25,
    ) -> Equilibrium:
        """The stable equilibrium at `poses` that the cable settles to from the warm start
        `theta0` (N-1 angles; the first and last are replaced by the poses' phi).

        Newton's method on the KKT system first (fast and exact where the warm start is on a
        stable branch). If that fails or lands on an unstable equilibrium (a straight cable pushed
        together), a globalised descent of a softened potential (compliance x 1e4) finds the
        minimum the shape falls into, and Newton polishes it. Raises EquilibriumNotFound."""
        poses = np.asarray(poses, float)
        theta = self._full_theta(np.asarray(theta0, float)[1:-1], poses)
        if not (np.all(np.isfinite(poses)) and np.all(np.isfinite(theta))):
            raise EquilibriumNotFound("non-finite poses or warm start")
        mu = np.zeros(2) if mu0 is None else np.asarray(mu0, float)
        found = self._newton_kkt(poses, theta, mu, tol, max_iter, max_step)
        if found is None or not self._stable(*found):
            soft = self._descend(poses, theta, 1e4 * self.compliance)
            found = self._newton_kkt(poses, soft, np.zeros(2), tol, max_iter, max_step)
            if found is None or not self._stable(*found):
                firm = self._descend(poses, soft, self.compliance)
                found = self._newton_kkt(poses, firm, np.zeros(2), tol, max_iter, max_step)
            if found is None:
                raise EquilibriumNotFound("no equilibrium found (Newton and descent failed)")
        theta, mu = found
        return Equilibrium(
            theta, mu, poses.copy(), self.points(theta, poses[0, :2]), self._stable(theta, mu)
        )

    def _stable(self, theta: np.ndarray, mu: np.ndarray) -> bool:
        hess = self._reduced_hessian(theta, mu, self.compliance)
        try:
            np.linalg.cholesky(hess)
        except np.linalg.LinAlgError:
            return False
        return True

    def solve_from_points(self, poses: np.ndarray, points: np.ndarray) -> Equilibrium:
        """Continue from a measured shape: the equilibrium it settles to at `poses`."""
        theta0 = segment_angles(points)
        # Put the clamp angles on the same 2*pi sheet as the measured chord angles.
        poses = np.array(poses, float)
        poses[0, 2] = theta0[0] + _wrap(poses[0, 2] - theta0[0])
        poses[1, 2] = theta0[-1] + _wrap(poses[1, 2] - theta0[-1])
        return self.solve(poses, theta0)

    def continue_to(self, eq: Equilibrium, poses: np.ndarray) -> Equilibrium:
        """Follow the branch of `eq` to new poses, in substeps small enough (0.1 l_s, 0.1 rad)
        that each one starts in the basin of the branch. Where the branch ends (a fold) the
        cable snaps, as a quasi-static cable would, to the minimum it falls into."""
        poses = np.asarray(poses, float)
        start = eq.poses.copy()
        change = poses - start
        substeps = int(
            np.ceil(
                max(
                    np.abs(change[:, :2]).max() / (0.1 * self.l_s),
                    np.abs(change[:, 2]).max() / 0.1,
                    1.0,
                )
            )
        )
        for k in range(1, substeps + 1):
            eq = self.solve(start + change * (k / substeps) if k < substeps else poses, eq.theta)
        return eq

    def softest_mode(self, eq: Equilibrium) -> float:
        """Smallest eigenvalue of the potential's Hessian in the free angles (unit-free, for
        unit joint stiffness): how far the equilibrium is from a fold, where it goes to 0."""
        hess = self._reduced_hessian(eq.theta, eq.mu, self.compliance)
        return float(np.linalg.eigvalsh(hess)[0])

    def stretch(self, eq: Equilibrium) -> float:
        """How far the end constraint is pulled beyond the cable's length, m (> 0: taut and
        pulled; the stiff end spring is then stretched by this much)."""
        d = eq.poses[1, :2] - eq.poses[0, :2]
        u = d / max(float(np.linalg.norm(d)), 1e-12)
        return float(-self.compliance * eq.mu @ u)

    def jacobian(self, eq: Equilibrium, with_stretch: bool = False):
        """Exact d(points)/d(poses) at an equilibrium: (2N, 6), points flattened row-major
        (x1, y1, x2, ...), poses (x1, y1, phi1, x2, y2, phi2). With `with_stretch`, also the
        gradient (6,) of :meth:`stretch`."""
        theta, mu, ls = eq.theta, eq.mu, self.l_s
        free = self._free
        m = free.size
        _, kkt = self._residual(theta, mu, eq.poses)
        s, c = np.sin(theta), np.cos(theta)
        # dF/dg: only phi1 = theta_0, phi2 = theta_{N-2} and the end points enter F.
        dfdg = np.zeros((m + 2, 6))
        dfdg[:m, 2] = self._h_theta[free, 0]
        dfdg[:m, 5] = self._h_theta[free, -1]
        dfdg[m:, 2] = ls * np.array([-s[0], c[0]])
        dfdg[m:, 5] = ls * np.array([-s[-1], c[-1]])
        dfdg[m, 0], dfdg[m + 1, 1] = 1.0, 1.0  # h = ... - (p2 - p1)
        dfdg[m, 3], dfdg[m + 1, 4] = -1.0, -1.0
        dz = np.linalg.solve(kkt, -dfdg)
        dtheta = np.zeros((self.n - 1, 6))
        dtheta[0, 2] = 1.0
        dtheta[-1, 5] = 1.0
        dtheta[1:-1] = dz[:m]
        # c_k = p1 + l_s sum_{i<k} e(theta_i)
        jx = -ls * (self._lower * s) @ dtheta
        jy = ls * (self._lower * c) @ dtheta
        jx[:, 0] += 1.0
        jy[:, 1] += 1.0
        jac = np.empty((2 * self.n, 6))
        jac[0::2] = jx
        jac[1::2] = jy
        if not with_stretch:
            return jac
        d = eq.poses[1, :2] - eq.poses[0, :2]
        dist = max(float(np.linalg.norm(d)), 1e-12)
        u = d / dist
        dmu = dz[m:]  # (2, 6)
        # stretch = -compliance mu.u ; du/dp2 = (I - u u^T)/dist = -du/dp1
        du = np.zeros((2, 6))
        proj = (np.eye(2) - np.outer(u, u)) / dist
        du[:, 3:5] = proj
        du[:, 0:2] = -proj
        grad = -self.compliance * (u @ dmu + eq.mu @ du)
        return jac, grad


def _wrap(angle: float) -> float:
    return float((angle + np.pi) % (2.0 * np.pi) - np.pi)
