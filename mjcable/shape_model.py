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

:meth:`ElasticaModel.solve` follows one equilibrium branch by Newton's method from a warm start
(continuation); :meth:`ElasticaModel.jacobian` gives the exact d(points)/d(poses) on that branch
by the implicit function theorem, checked against finite differences in the tests.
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
    stable: bool  # reduced Hessian positive definite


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
        """KKT residual F = (dE/du + C^T mu, h) and its Jacobian K in (u, mu)."""
        ls = self.l_s
        free = self._free
        s, c = np.sin(theta), np.cos(theta)
        grad = self._d.T @ (self.k * (self._d @ theta - self.gamma0))
        f_u = grad[free] + ls * (-s[free] * mu[0] + c[free] * mu[1])
        d = poses[1, :2] - poses[0, :2]
        f_mu = ls * np.array([c.sum(), s.sum()]) - d - self.compliance * mu
        m = free.size
        kkt = np.zeros((m + 2, m + 2))
        kkt[:m, :m] = self._h_theta[np.ix_(free, free)]
        kkt[np.arange(m), np.arange(m)] += ls * (-c[free] * mu[0] - s[free] * mu[1])
        cons = ls * np.stack([-s[free], c[free]])  # (2, m) dh/du
        kkt[:m, m:] = cons.T
        kkt[m:, :m] = cons
        kkt[m:, m:] = -self.compliance * np.eye(2)
        return np.concatenate([f_u, f_mu]), kkt

    def _is_stable(self, theta: np.ndarray, mu: np.ndarray) -> bool:
        free = self._free
        s, c = np.sin(theta[free]), np.cos(theta[free])
        hess = self._h_theta[np.ix_(free, free)] + np.diag(self.l_s * (-c * mu[0] - s * mu[1]))
        cons = self.l_s * np.stack([-s, c])
        # Hessian of E + |h|^2 / (2 compliance) in the free angles must be positive definite.
        total = hess + cons.T @ cons / self.compliance
        scale = np.abs(hess).max()
        return bool(np.linalg.eigvalsh(total).min() > -1e-9 * scale)

    # ------------------------------------------------------------------------------------------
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
        """Newton's method on the KKT system from the warm start `theta0` (N-1 angles, whose
        first and last are replaced by the poses' phi). Raises :class:`EquilibriumNotFound`."""
        poses = np.asarray(poses, float)
        theta = self._full_theta(np.asarray(theta0, float)[1:-1], poses)
        mu = np.zeros(2) if mu0 is None else np.asarray(mu0, float).copy()
        m = self._free.size
        scale = max(self.l_s, 1e-12)
        for _ in range(max_iter):
            f, kkt = self._residual(theta, mu, poses)
            norm = np.abs(f[:m]).max(initial=0.0) + np.abs(f[m:]).max() / scale
            if norm < tol:
                return Equilibrium(
                    theta,
                    mu,
                    poses.copy(),
                    self.points(theta, poses[0, :2]),
                    self._is_stable(theta, mu),
                )
            try:
                step = np.linalg.solve(kkt, -f)
            except np.linalg.LinAlgError:
                raise EquilibriumNotFound("singular KKT system (cable fully taut?)") from None
            biggest = np.abs(step[:m]).max(initial=0.0)
            if biggest > max_step:  # keep Newton on its branch: limit the angle change
                step *= max_step / biggest
            theta[1:-1] += step[:m]
            mu += step[m:]
        raise EquilibriumNotFound(
            f"no equilibrium after {max_iter} Newton steps (residual {norm:.2e})"
        )

    def solve_from_points(self, poses: np.ndarray, points: np.ndarray) -> Equilibrium:
        """Continue from a measured shape: warm start at its segment angles."""
        theta0 = segment_angles(points)
        # Put the clamp angles on the same 2*pi sheet as the measured chord angles.
        poses = np.array(poses, float)
        poses[0, 2] = theta0[0] + _wrap(poses[0, 2] - theta0[0])
        poses[1, 2] = theta0[-1] + _wrap(poses[1, 2] - theta0[-1])
        return self.solve(poses, theta0)

    def continue_to(
        self, eq: Equilibrium, poses: np.ndarray, max_substeps: int = 64
    ) -> Equilibrium:
        """Follow the branch of `eq` to new poses, splitting the pose change if Newton fails."""
        poses = np.asarray(poses, float)
        start = eq
        fraction, step = 0.0, 1.0
        for _ in range(max_substeps):
            goal = min(1.0, fraction + step)
            target = eq.poses + (poses - eq.poses) * goal
            try:
                nxt = self.solve(target, start.theta, start.mu)
            except EquilibriumNotFound:
                step *= 0.5
                continue
            start, fraction = nxt, goal
            if fraction >= 1.0:
                return start
            step = min(2.0 * step, 1.0 - fraction)
        raise EquilibriumNotFound("branch continuation failed (a fold, or out of reach)")

    def stretch(self, eq: Equilibrium) -> float:
        """How far the end constraint is pulled beyond the cable's length, m (> 0: taut and
        pulled; the stiff end spring is then stretched by this much)."""
        d = eq.poses[1, :2] - eq.poses[0, :2]
        u = d / max(float(np.linalg.norm(d)), 1e-12)
        return float(-self.compliance * eq.mu @ u)

    def stable_near(
        self, poses: np.ndarray, guess: Equilibrium, reference: np.ndarray
    ) -> Equilibrium:
        """A stable equilibrium at `poses` near `guess`: where the guess's branch is unstable
        (a straight cable pushed together), try the buckled branches on either side and keep the
        one closest to `reference` points. Raises EquilibriumNotFound if there is none."""
        if guess.stable:
            return guess
        arc = np.linspace(0.0, 1.0, self.n - 1)
        found = []
        for k in (1, 2):
            for a in (0.05, -0.05):
                try:
                    eq = self.solve(poses, guess.theta + a * np.sin(k * np.pi * arc))
                except EquilibriumNotFound:
                    continue
                if eq.stable:
                    found.append(eq)
        if not found:
            raise EquilibriumNotFound("no stable equilibrium near these poses")
        return min(found, key=lambda e: float(np.abs(e.points - reference).max()))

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


def model_for(n: int, l_s: float) -> ElasticaModel:
    """The planner's nominal model: uniform stiffness, straight at rest."""
    return ElasticaModel(n, l_s)
