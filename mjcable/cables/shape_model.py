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

Two clamps (``ends``):

* ``"paper"`` (the default): eqs. 6-7 as printed, the first and last *segments* along the
  grippers' phi. It is the mass-spring cable's own statics, but as a model of a continuous rod
  it is first order: the rigid end segments stand for a clamp one cell long.
* ``"rod"``: a continuous rod's clamp, second order: the *tangent* at each end point is phi, so
  every segment angle is free, and each gripper's phi enters through a half-cell end joint,
  E += k/2 * 2 (theta_0 - phi_1)^2 (half the spacing of an inner joint, twice its stiffness:
  the midpoint rule on [0, L], as the MuJoCo chain's "corrected" end capsules). Internally the
  grippers' angles are two more entries of theta, of no length: theta = (phi_1, theta_0 ..
  theta_{N-2}, phi_2). A tested closed form: equal and opposite end tangents bend it into a
  circle; against the continuous elastica its error falls as the spacing squared, the paper
  clamp's as the spacing.

A model may have more points than are measured (``observed``): with n = k (N_obs - 1) + 1
points, the N_obs observed ones are every k-th, those at arc lengths j L / (N_obs - 1) where a
camera measures a cable. Equilibria report those (``points``, and the rows of
:meth:`ElasticaModel.jacobian`); a measured shape's chords, each split in k, are a warm start.

:meth:`ElasticaModel.solve` descends the potential from a warm start to the stable equilibrium a
quasi-static cable settles to (Newton with a line search, stepping off saddles); continuing from
the last equilibrium in small pose steps follows its branch, and snaps where the branch ends, as
the cable would. :meth:`ElasticaModel.jacobian` gives the exact d(points)/d(poses) on a branch by
the implicit function theorem, checked against finite differences in the tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack

from mjcable.core.geometry import segment_angles, wrap_angle_low
from mjcable.errors import EquilibriumNotFound


@dataclass
class Equilibrium:
    theta: np.ndarray  # (angle_count,) segment angles (and the grippers' phi on the "rod" clamp)
    mu: np.ndarray  # (2,) multiplier of the end constraint
    poses: np.ndarray  # (2, 3) the poses it is an equilibrium for
    points: np.ndarray  # (observed, 2)
    stable: bool  # Hessian of the potential positive definite (always, for what solve() returns)


#: The clamps an :class:`ElasticaModel` can have (see the module docstring).
ENDS = ("paper", "rod")


class ElasticaModel:
    """Discrete inextensible elastica with N points, spacing l_s and per-joint stiffness weights."""

    def __init__(
        self,
        n: int,
        l_s: float,
        weights: np.ndarray | None = None,
        rest_angles: np.ndarray | None = None,
        ends: str = "paper",
        observed: int | None = None,
    ):
        if n < 5:
            raise ValueError(f"the elastica model needs at least 5 points, got {n}")
        observed = n if observed is None else int(observed)
        if observed < 2 or (n - 1) % (observed - 1):
            raise ValueError(
                f"observed: {observed} points cannot be every k-th of {n} (n - 1 must be a "
                "multiple of observed - 1)"
            )
        #: The points an equilibrium reports (its `points`, the rows of :meth:`jacobian`): every
        #: `stride`-th of the n, those at arc lengths j L / (observed - 1).
        self.observed = observed
        self.stride = (n - 1) // (observed - 1)
        if ends not in ENDS:
            raise ValueError(f"ends: expected one of {', '.join(ENDS)}, got {ends!r}")
        self.n = n
        self.l_s = float(l_s)
        self.ends = ends
        rod = ends == "rod"
        #: Entries of theta: the N-1 segment angles, with the grippers' phi before and after
        #: them on the "rod" clamp.
        self.angle_count = angles = n + 1 if rod else n - 1
        joints = angles - 1
        if weights is None:
            self.k = np.ones(joints)
            if rod:  # the half-cell end joints
                self.k[0] = self.k[-1] = 2.0
        else:
            self.k = np.asarray(weights, float).copy()
        self.gamma0 = np.zeros(joints) if rest_angles is None else np.asarray(rest_angles, float)
        if self.k.shape != (joints,) or self.gamma0.shape != (joints,):
            raise ValueError(f"weights and rest_angles must have {joints} entries")
        # The entries of theta that are segments of the cable (the rest have no length).
        self._real = slice(1, -1) if rod else slice(0, None)
        # Energy Hessian in theta: D^T diag(k) D with D the (joints, angles) difference operator.
        d = np.zeros((joints, angles))
        d[np.arange(joints), np.arange(joints)] = -1.0
        d[np.arange(joints), np.arange(1, joints + 1)] = 1.0
        self._d = d
        self._h_theta = d.T @ (self.k[:, None] * d)
        self._free = np.arange(1, angles - 1)  # every entry but the grippers' phi
        # Cumulative-sum operator: c_k - c_1 = l_s * sum_{i<k} e(theta_i), k = 0..N-1, the
        # observed rows only.
        self._lower = np.tril(np.ones((n, n - 1)), -1)[:: self.stride].copy()
        self.compliance = 1e-6 * self.l_s**2 * (n - 1) / float(np.mean(self.k))
        self._m = angles - 2
        self._h_ff = self._h_theta[1:-1, 1:-1].copy()
        template = np.zeros((self._m + 2, self._m + 2))
        template[: self._m, : self._m] = self._h_ff
        template[self._m :, self._m :] = -self.compliance * np.eye(2)
        self._kkt_template = template
        # Unit weights and no rest angles (the planner's model): the energy gradient needs no
        # multiplications (they would be exact anyway, so both paths agree to the bit).
        self._unit = bool(np.all(self.k == 1.0) and not np.any(self.gamma0))
        # The last converged Newton point: (theta, mu, kkt, trig, diag) with trig = (sin theta,
        # cos theta) as (2, angle_count) rows and diag the multipliers' part of the KKT diagonal.
        self._kkt_cache: tuple | None = None
        # _kkt_system's one broadcast product: rows (-mu0, mu1), (mu1, mu0), (-l_s, l_s) times
        # (sin, cos) of the free angles; then row sums times (l_s, -l_s).
        self._kkt_w = np.empty((3, 2, 1))
        self._kkt_w[2, :, 0] = (-self.l_s, self.l_s)
        self._kkt_ls = np.array([[self.l_s], [-self.l_s]])
        self._ls2c = self.l_s * self.l_s / self.compliance
        # jacobian(): -l_s L and l_s L (L the cumulative-sum operator) times sin / cos.
        self._nls_lower = -self.l_s * self._lower
        self._ls_lower = self.l_s * self._lower
        self._stretch_cache: tuple | None = None
        # The constant parts of jacobian()'s dF/dg and d(theta)/dg.
        dfdg = np.zeros((self._m + 2, 6))
        dfdg[: self._m, 2] = self._h_theta[self._free, 0]
        dfdg[: self._m, 5] = self._h_theta[self._free, -1]
        dfdg[self._m, 0], dfdg[self._m + 1, 1] = 1.0, 1.0  # h = ... - (p2 - p1)
        dfdg[self._m, 3], dfdg[self._m + 1, 4] = -1.0, -1.0
        self._dfdg_template = dfdg
        dtheta = np.zeros((angles, 6))
        dtheta[0, 2] = 1.0
        dtheta[-1, 5] = 1.0
        self._dtheta_template = dtheta

    # ------------------------------------------------------------------------------------------
    def points(self, theta: np.ndarray, p1: np.ndarray) -> np.ndarray:
        cached = self._kkt_cache
        real = self._real
        if cached is not None and cached[0] is theta:  # sin and cos kept by the last solve
            e = cached[3][::-1, real].T.copy()
        else:
            segments = theta[real]
            e = np.empty((segments.size, 2))
            e[:, 0] = np.cos(segments)
            e[:, 1] = np.sin(segments)
        return p1 + self.l_s * (self._lower @ e)

    def angles(self, points: np.ndarray) -> np.ndarray:
        """theta of a shape (a warm start for :meth:`solve`), given as its n points or its
        observed ones (each chord then split in `stride`): its segment angles, on the "rod"
        clamp with the first and last repeated where the grippers' phi go."""
        theta = segment_angles(points)
        if len(points) == self.observed and self.stride > 1:  # every observed chord, split
            theta = np.repeat(theta, self.stride)
        if self.ends == "rod":
            theta = np.concatenate([theta[:1], theta, theta[-1:]])
        return theta

    def split_angles(self, theta: np.ndarray, split: int) -> np.ndarray:
        """`theta` for the same clamp with every segment split in `split` (a warm start on
        the finer model)."""
        if self.ends == "rod":
            return np.concatenate([theta[:1], np.repeat(theta[1:-1], split), theta[-1:]])
        return np.repeat(theta, split)

    def energy(self, theta: np.ndarray) -> float:
        """Bending energy with unit-free weights k (E / k_b for a uniform cable)."""
        g = self._d @ theta - self.gamma0
        return 0.5 * float(np.sum(self.k * g * g))

    def _residual(self, theta: np.ndarray, mu: np.ndarray, poses: np.ndarray):
        """KKT residual F = (dE/du + C^T mu, h) and its Jacobian K in (u, mu)."""
        return self._kkt_system(
            theta,
            float(mu[0]),
            float(mu[1]),
            float(poses[1, 0] - poses[0, 0]),
            float(poses[1, 1] - poses[0, 1]),
        )

    def _kkt_system(self, theta: np.ndarray, mu0: float, mu1: float, dx: float, dy: float):
        """:meth:`_residual` with the multipliers and the end offset p2 - p1 as floats."""
        f, kkt, _, _ = self._kkt_parts(theta, mu0, mu1, dx, dy)
        return f, kkt

    def _kkt_parts(self, theta: np.ndarray, mu0: float, mu1: float, dx: float, dy: float):
        """(f, kkt, trig, diag) of :meth:`_kkt_system`, trig the (2, angle_count) rows sin, cos
        of theta and diag l_s (-cos mu0 - sin mu1) of the free angles, the multipliers' part of
        the KKT diagonal (kept for :meth:`_stable`, :meth:`points` and :meth:`jacobian`).

        The hot path of the planner (a few calls per control step): no fancy indexing, no
        matrix products with the difference operator D (D theta is a difference of
        neighbours), the constant blocks come from a template, and the products with the
        multipliers in one broadcast multiplication. Every entry is the same IEEE operation
        sequence as the plain formulas (negations and commuted operands are exact)."""
        ls, m = self.l_s, self._m
        trig = np.empty((2, theta.size))
        np.sin(theta, out=trig[0])
        np.cos(theta, out=trig[1])
        w = self._kkt_w
        w[0, 0, 0], w[0, 1, 0], w[1, 0, 0], w[1, 1, 0] = -mu0, mu1, mu1, mu0
        # rows: (-sin mu0, cos mu1), (sin mu1, cos mu0), (-l_s sin, l_s cos)
        prod = trig[:, 1:-1] * w
        # (cos mu1 - sin mu0, cos mu0 + sin mu1) times (l_s, -l_s)
        lin = np.add(prod[:2, 1], prod[:2, 0])
        lin *= self._kkt_ls
        bend = theta[1:] - theta[:-1]
        if not self._unit:
            bend = self.k * (bend - self.gamma0)
        f = np.empty(m + 2)
        fm = f[:m]
        # dE/du = (D^T k (D theta - gamma0))[1:-1]
        np.subtract(bend[:-1], bend[1:], out=fm)
        fm += lin[0]
        sums = np.add.reduce(trig[:, self._real], axis=1).tolist()
        f[m] = ls * sums[1] - dx - self.compliance * mu0
        f[m + 1] = ls * sums[0] - dy - self.compliance * mu1
        kkt = self._kkt_template.copy()
        diag = lin[1]
        # The first m diagonal entries, as a strided view of the flat matrix.
        kkt.reshape(-1)[: m * (m + 3) : m + 3] += diag
        cols = prod[2]
        kkt[m:, :m] = cols
        kkt[:m, m:] = cols.T
        return f, kkt, trig, diag

    # ------------------------------------------------------------------------------------------
    def _newton_kkt(self, poses, theta, mu, tol, max_iter, max_step):
        """Newton's method on the KKT system (fast, local). Returns (theta, mu) or None.

        The KKT matrix at the returned point is kept for :meth:`jacobian` (see _kkt_at), with
        the sines and cosines for :meth:`points` and the stability check."""
        m, ls = self._m, self.l_s
        theta = theta.copy()
        mu = mu.copy()
        p = poses.ravel().tolist()
        dx, dy = p[3] - p[0], p[4] - p[1]
        maxreduce = np.maximum.reduce
        for _ in range(max_iter):
            mu0, mu1 = mu.tolist()
            f, kkt, trig, diag = self._kkt_parts(theta, mu0, mu1, dx, dy)
            af = np.abs(f)
            # f[m:] is finite where f[:m] is (both see theta and mu): Python's max is enough.
            if maxreduce(af[:m]) + max(af[m], af[m + 1]) / ls < tol:
                self._kkt_cache = (theta, mu, kkt, trig, diag)
                return theta, mu
            # LAPACK directly: np.linalg.solve's checks cost more than this tiny solve.
            _, _, step, info = _dgesv(kkt, f)
            if info != 0:
                return None
            big = np.abs(step)
            if not math.isfinite(maxreduce(big)):  # max propagates NaN
                return None
            biggest = float(maxreduce(big[:m]))
            if biggest > max_step:  # stay on the branch: limit the angle change
                step *= max_step / biggest
            theta[1:-1] -= step[:m]  # x - s is x + (-s) exactly
            mu -= step[m:]
        return None

    def _kkt_at(self, theta: np.ndarray, mu: np.ndarray) -> np.ndarray:
        """The KKT matrix at (theta, mu): the one the last Newton solve ended on when these are
        its very arrays (the planner's Jacobian follows every solve), else rebuilt. An
        Equilibrium's arrays are never modified in place, so the identity check is enough."""
        cached = self._kkt_cache
        if cached is not None and cached[0] is theta and cached[1] is mu:
            return cached[2]
        return self._kkt_system(theta, float(mu[0]), float(mu[1]), 0.0, 0.0)[1]

    def _reduced_hessian(self, theta, mu, compliance):
        ls, m = self.l_s, self._m
        s, c = np.sin(theta[1:-1]), np.cos(theta[1:-1])
        hess = self._h_ff + (ls * ls / compliance) * (s[:, None] * s + c[:, None] * c)
        hess.reshape(-1)[:: m + 1] += ls * (-c * float(mu[0]) - s * float(mu[1]))
        return hess

    def _descend(self, poses, theta, compliance, max_iter=200, max_step=0.3):
        """Globalised descent of E + |h|^2 / (2 compliance): Newton with an Armijo line search,
        stepping along negative curvature on saddles. Returns theta at a local minimum."""
        ls, free, real = self.l_s, self._free, self._real
        d_ends = poses[1, :2] - poses[0, :2]
        theta = theta.copy()

        def potential(th):
            bend = self._d @ th - self.gamma0
            h = ls * np.array([np.cos(th[real]).sum(), np.sin(th[real]).sum()]) - d_ends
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
        `theta0` (:attr:`angle_count` angles, see :meth:`angles`; the first and last are
        replaced by the poses' phi).

        Newton's method on the KKT system first (fast and exact where the warm start is on a
        stable branch). If that fails or lands on an unstable equilibrium (a straight cable pushed
        together), a globalised descent of a softened potential (compliance x 1e4) finds the
        minimum the shape falls into, and Newton polishes it. Raises EquilibriumNotFound."""
        poses = np.asarray(poses, float)
        p = poses.ravel().tolist()
        theta = np.empty(self.angle_count)  # the poses' phi at the ends, theta0 between
        theta[0] = p[2]
        theta[-1] = p[5]
        theta[1:-1] = np.asarray(theta0, float)[1:-1]
        # A finite sum has finite terms; only a non-finite one needs the elementwise check.
        if not math.isfinite(sum(p) + float(np.add.reduce(theta))) and not (
            np.isfinite(poses).all() and np.isfinite(theta).all()
        ):
            raise EquilibriumNotFound("non-finite poses or warm start")
        mu = np.zeros(2) if mu0 is None else np.asarray(mu0, float)
        found = self._newton_kkt(poses, theta, mu, tol, max_iter, max_step)
        stable = found is not None and self._stable(*found)
        if not stable:
            soft = self._descend(poses, theta, 1e4 * self.compliance)
            found = self._newton_kkt(poses, soft, np.zeros(2), tol, max_iter, max_step)
            if found is None or not self._stable(*found):
                firm = self._descend(poses, soft, self.compliance)
                found = self._newton_kkt(poses, firm, np.zeros(2), tol, max_iter, max_step)
            if found is None:
                raise EquilibriumNotFound("no equilibrium found (Newton and descent failed)")
            stable = self._stable(*found)
        theta, mu = found
        return Equilibrium(theta, mu, poses.copy(), self.points(theta, poses[0, :2]), stable)

    def _stable(self, theta: np.ndarray, mu: np.ndarray) -> bool:
        """The reduced Hessian is positive definite (its Cholesky factorisation exists)."""
        cached = self._kkt_cache
        if cached is not None and cached[0] is theta and cached[1] is mu:
            # :meth:`_reduced_hessian` from the kept sines, cosines and diagonal term
            sc = cached[3][:, 1:-1]
            outer = sc[:, :, None] * sc[:, None, :]
            hess = np.add(outer[0], outer[1], out=outer[0])
            hess *= self._ls2c
            hess += self._h_ff
            hess.reshape(-1)[:: self._m + 1] += cached[4]
        else:
            hess = self._reduced_hessian(theta, mu, self.compliance)
        _, info = _dpotrf(hess.T, 1, 0, 1)  # symmetric: its transpose is itself, no copy
        return info == 0

    def solve_from_points(self, poses: np.ndarray, points: np.ndarray) -> Equilibrium:
        """Continue from a measured shape: the equilibrium it settles to at `poses`."""
        theta0 = self.angles(points)
        # Put the clamp angles on the same 2*pi sheet as the measured chord angles.
        poses = np.array(poses, float)
        poses[0, 2] = theta0[0] + wrap_angle_low(poses[0, 2] - theta0[0])
        poses[1, 2] = theta0[-1] + wrap_angle_low(poses[1, 2] - theta0[-1])
        return self.solve(poses, theta0)

    def continue_to(self, eq: Equilibrium, poses: np.ndarray) -> Equilibrium:
        """Follow the branch of `eq` to new poses, in substeps small enough (0.1 l_s, 0.1 rad)
        that each one starts in the basin of the branch. Where the branch ends (a fold) the
        cable snaps, as a quasi-static cable would, to the minimum it falls into."""
        poses = np.asarray(poses, float)
        start = eq.poses  # never modified in place
        change = poses - start
        dx1, dy1, df1, dx2, dy2, df2 = change.ravel().tolist()
        if math.isfinite(dx1 + dy1 + df1 + dx2 + dy2 + df2):  # the same maxima on floats
            substeps = math.ceil(
                max(
                    max(abs(dx1), abs(dy1), abs(dx2), abs(dy2)) / (0.1 * self.l_s),
                    max(abs(df1), abs(df2)) / 0.1,
                    1.0,
                )
            )
        else:  # NaN: numpy's maxima propagate it, as they always did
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
            target = start + change * (k / substeps) if k < substeps else poses
            eq = self.solve(target, eq.theta, eq.mu)  # the last multipliers: fewer Newton steps
        return eq

    def softest_mode(self, eq: Equilibrium) -> float:
        """Smallest eigenvalue of the potential's Hessian in the free angles (unit-free, for
        unit joint stiffness): how far the equilibrium is from a fold, where it goes to 0."""
        hess = self._reduced_hessian(eq.theta, eq.mu, self.compliance)
        return float(np.linalg.eigvalsh(hess)[0])

    def stretch(self, eq: Equilibrium) -> float:
        """How far the end constraint is pulled beyond the cable's length, m (> 0: taut and
        pulled; the stiff end spring is then stretched by this much)."""
        cached = self._stretch_cache
        if cached is not None and cached[0] is eq and cached[1] is eq.poses and cached[2] is eq.mu:
            return cached[3]
        d = eq.poses[1, :2] - eq.poses[0, :2]
        u = d / max(math.sqrt(float(d @ d)), 1e-12)
        return float(-self.compliance * eq.mu @ u)

    def jacobian(self, eq: Equilibrium, with_stretch: bool = False):
        """Exact d(points)/d(poses) at an equilibrium: (2 observed, 6), points flattened row-major
        (x1, y1, x2, ...), poses (x1, y1, phi1, x2, y2, phi2). With `with_stretch`, also the
        gradient (6,) of :meth:`stretch`."""
        theta, mu, ls = eq.theta, eq.mu, self.l_s
        m = self._m
        cached = self._kkt_cache
        if cached is not None and cached[0] is theta and cached[1] is mu:
            kkt, (s, c) = cached[2], cached[3]
        else:
            kkt = self._kkt_at(theta, mu)
            s, c = np.sin(theta), np.cos(theta)
        # dF/dg: only phi1 = theta_0, phi2 = theta_{-1} and the end points enter F (phi in the
        # end constraint only where the end segments are along it, the paper's clamp).
        dfdg = self._dfdg_template.copy()
        if self.ends == "paper":
            s0, s1, c0, c1 = float(s[0]), float(s[-1]), float(c[0]), float(c[-1])
            dfdg[m, 2], dfdg[m + 1, 2] = -ls * s0, ls * c0
            dfdg[m, 5], dfdg[m + 1, 5] = -ls * s1, ls * c1
        _, _, dz, info = _dgesv(kkt, dfdg)
        if info != 0:
            raise np.linalg.LinAlgError("singular KKT matrix: the equilibrium is at a fold")
        dtheta = self._dtheta_template.copy()
        np.negative(dz[:m], out=dtheta[1:-1])
        real = self._real
        # c_k = p1 + l_s sum_{i<k} e(theta_i): (-l_s L sin) @ dtheta, (l_s L cos) @ dtheta
        jx = np.multiply(self._nls_lower, s[real]) @ dtheta[real]
        jy = np.multiply(self._ls_lower, c[real]) @ dtheta[real]
        jx[:, 0] += 1.0
        jy[:, 1] += 1.0
        jac = np.empty((2 * self.observed, 6))
        jac[0::2] = jx
        jac[1::2] = jy
        if not with_stretch:
            return jac
        poses = eq.poses
        d = poses[1, :2] - poses[0, :2]
        dist = max(math.sqrt(float(d @ d)), 1e-12)
        u = d / dist
        dmu = -dz[m:]  # (2, 6)
        # stretch = -compliance mu.u ; du/dp2 = (I - u u^T)/dist = -du/dp1
        du = np.zeros((2, 6))
        proj = (_EYE2 - u[:, None] * u) / dist
        du[:, 3:5] = proj
        du[:, 0:2] = -proj
        grad = -self.compliance * (u @ dmu + mu @ du)
        # stretch(eq) from the same u, kept for the planner's call right after this one
        self._stretch_cache = (eq, poses, mu, float(-self.compliance * mu @ u))
        return jac, grad


# Bound once: the LAPACK wrappers' attribute look-ups show up in the planner's step time.
_dgesv = lapack.dgesv
_dpotrf = lapack.dpotrf
_EYE2 = np.eye(2)
