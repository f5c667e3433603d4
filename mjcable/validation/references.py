"""Reference solutions for the physics validation, computed independently of every cable model.

Everything is for an inextensible, unshearable planar rod (Euler's elastica) of length L and
bending rigidity E I, arc length s in [0, L], tangent angle theta(s), curvature theta'(s) and
bending moment m = E I theta'. With no distributed load the internal force n (the force that the
part beyond s exerts on the part before it) is constant, and moment balance reads::

    E I theta'' = -(r' x n) = -(cos(theta) n_y - sin(theta) n_x),   r' = (cos theta, sin theta)

* :func:`cantilever_tip_deflection`: linear beam theory, delta = P L^3 / (3 E I).
* :class:`CantileverElastica`: clamped at s = 0 along +x, a dead tip load F at s = L (n = F,
  m(L) = 0), solved by ``scipy.integrate.solve_bvp`` on (theta, theta', x, y) with load
  continuation from the linear solution. :func:`cantilever_elliptic` is the classical closed
  form (elliptic integrals) of the same problem for a transverse load, used to check it.
* :class:`BuckledElastica`: both ends clamped along +x, their distance (1 - compression) L, the
  first (symmetric) buckled mode; ``solve_bvp`` with the end force (n_x, n_y) as unknown
  parameters. :func:`buckled_elliptic` is its closed form: chord / L = 2 E(k) / K(k) - 1,
  P L^2 / (E I) = 16 K(k)^2, height = k L / K(k) (k = sin(alpha / 2), alpha the tangent angle at
  the inflection points s = L/4, 3L/4; K, E complete elliptic integrals of parameter k^2).
* :func:`cantilever_frequencies`: Euler-Bernoulli cantilever, omega_n = beta_n^2 sqrt(EI / (rho
  L^4)) with cos(beta L) cosh(beta L) = -1 (beta_1 L = 1.8751, beta_2 L = 4.6941).

All the BVPs are solved in units of L and E I / L^2 (dimensionless load p = P L^2 / (E I)) to a
relative tolerance of 1e-10, so they are far more accurate than any model they judge.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from scipy.integrate import solve_bvp
from scipy.optimize import brentq
from scipy.special import ellipe, ellipeinc, ellipk, ellipkinc

#: beta_n L of the first two cantilever modes, as printed in the issue (four decimals).
BETA_L = (1.8751, 4.6941)

_BVP_TOL = 1e-10


def cantilever_tip_deflection(load: float, length: float, ei: float) -> float:
    """Linear beam theory: tip deflection P L^3 / (3 E I) of a cantilever under a tip load P."""
    return load * length**3 / (3.0 * ei)


def cantilever_beta_l(n: int) -> float:
    """beta_n L, the n-th root (n >= 1) of cos(x) cosh(x) = -1, to round-off."""
    if n < 1:
        raise ValueError("n must be >= 1")
    # cos x cosh x + 1 = 0  <=>  cos x + 1 / cosh x = 0 (better scaled): the n-th root lies
    # within 1 / cosh of (n - 1/2) pi, inside ((n - 1) pi + pi/4, n pi) where cos changes sign once.
    lo, hi = (n - 1) * math.pi + 0.25 * math.pi, n * math.pi
    return brentq(lambda x: math.cos(x) + 1.0 / math.cosh(x), lo, hi, xtol=1e-15, rtol=1e-15)


def cantilever_frequencies(ei: float, rho: float, length: float, modes: int = 2) -> np.ndarray:
    """(modes,) Euler-Bernoulli natural frequencies omega_n (rad/s) of a uniform cantilever with
    bending rigidity ``ei``, linear density ``rho`` and length ``length``."""
    scale = math.sqrt(ei / (rho * length**4))
    return np.array([cantilever_beta_l(n) ** 2 * scale for n in range(1, modes + 1)])


# ---------------------------------------------------------------------------------------------
# Cantilever elastica


class CantileverElastica:
    """The large-deflection cantilever: clamped at the origin along +x, dead tip load
    ``load`` = (F_x, F_y) in units of E I / L^2 (e.g. (0, -3) for a downward P = 3 E I / L^2).

    ``shape(s)`` gives the points (K, 2) at dimensionless arc lengths s in [0, 1] (multiply by L);
    ``tip`` and ``tip_angle`` are the tip position (in units of L) and tangent angle (rad)."""

    def __init__(self, load: tuple[float, float], *, steps: int = 8):
        fx, fy = float(load[0]), float(load[1])
        s = np.linspace(0.0, 1.0, 201)
        # linear solution for the transverse part as the first guess
        guess = _cantilever_linear_guess(s, fy / steps)
        sol = None
        for k in range(1, steps + 1):
            nx, ny = fx * k / steps, fy * k / steps

            def rhs(_s, y, nx=nx, ny=ny):
                th, m = y[0], y[1]
                c, sn = np.cos(th), np.sin(th)
                return np.vstack([m, -(c * ny - sn * nx), c, sn])

            def bc(ya, yb):
                return np.array([ya[0], ya[2], ya[3], yb[1]])

            sol = solve_bvp(rhs, bc, s, guess, tol=_BVP_TOL, max_nodes=200000)
            if not sol.success:
                raise RuntimeError(f"cantilever elastica: solve_bvp failed ({sol.message})")
            s = sol.x
            guess = sol.y
        self.load = (fx, fy)
        self._sol = sol
        tip = sol.sol(1.0)
        self.tip = np.array([tip[2], tip[3]])
        self.tip_angle = float(tip[0])
        self.root_moment = float(sol.sol(0.0)[1])  # m(0) / (E I / L)

    def shape(self, s: np.ndarray) -> np.ndarray:
        y = self._sol.sol(np.clip(np.asarray(s, float), 0.0, 1.0))
        return np.stack([y[2], y[3]], axis=-1)

    def angle(self, s: np.ndarray) -> np.ndarray:
        return self._sol.sol(np.clip(np.asarray(s, float), 0.0, 1.0))[0]


def _cantilever_linear_guess(s: np.ndarray, fy: float) -> np.ndarray:
    # theta' = fy (s - 1) (linear), theta = fy (s^2/2 - s), y = fy (s^3/6 - s^2/2)
    th = fy * (0.5 * s**2 - s)
    return np.vstack([th, fy * (s - 1.0), s, fy * (s**3 / 6.0 - 0.5 * s**2)])


@lru_cache(maxsize=16)
def cantilever_elastica(load_y: float, load_x: float = 0.0) -> CantileverElastica:
    """Cached :class:`CantileverElastica` for the load (load_x, load_y) in E I / L^2."""
    return CantileverElastica((load_x, load_y))


def cantilever_elliptic(p: float) -> tuple[float, float, float]:
    """Closed form of the cantilever under a transverse dead tip load p = P L^2 / (E I):
    (horizontal tip position / L, tip deflection / L, tip angle in rad), all positive.

    With theta_0 the tip angle, k^2 = (1 + sin theta_0) / 2 and phi_1 = asin(1 / (sqrt(2) k)):
    sqrt(p) = K(k) - F(phi_1, k); x_tip / L = sqrt(2 sin theta_0) / sqrt(p);
    y_tip / L = 1 - 2 (E(k) - E(phi_1, k)) / sqrt(p) (Bisshopp and Drucker, 1945)."""
    if p <= 0:
        return 1.0, 0.0, 0.0

    def parts(theta0):
        m = 0.5 * (1.0 + math.sin(theta0))  # parameter k^2
        phi1 = math.asin(min(1.0, 1.0 / math.sqrt(2.0 * m)))
        return m, phi1, ellipk(m) - ellipkinc(phi1, m)

    theta0 = brentq(lambda t: parts(t)[2] - math.sqrt(p), 1e-12, 0.5 * math.pi - 1e-12, xtol=1e-15)
    m, phi1, _ = parts(theta0)
    sp = math.sqrt(p)
    x = math.sqrt(2.0 * math.sin(theta0)) / sp
    y = 1.0 - 2.0 * (ellipe(m) - ellipeinc(phi1, m)) / sp
    return x, y, theta0


# ---------------------------------------------------------------------------------------------
# Clamped-clamped buckling


class BuckledElastica:
    """First buckled mode of a rod clamped at both ends along +x, ends (1 - compression) L apart,
    bulging towards +y. Units of L; ``force`` = (n_x, n_y) in E I / L^2 (n_x < 0: compression)."""

    def __init__(self, compression: float):
        c = 1.0 - float(compression)
        if not 0.0 < compression < 1.0:
            raise ValueError("compression must be in (0, 1)")
        k, _, p, height = buckled_elliptic(compression)
        s = np.linspace(0.0, 1.0, 401)
        # guess: y = h/2 (1 - cos 2 pi s), theta from its slope, x = c s
        h = height
        th = np.arctan(h * math.pi / c * np.sin(2 * math.pi * s))
        m = np.gradient(th, s)
        guess = np.vstack([th, m, c * s, 0.5 * h * (1 - np.cos(2 * math.pi * s))])

        def rhs(_s, y, par):
            th, mm = y[0], y[1]
            nx, ny = par
            cth, sth = np.cos(th), np.sin(th)
            return np.vstack([mm, -(cth * ny - sth * nx), cth, sth])

        def bc(ya, yb, par):
            return np.array([ya[0], ya[2], ya[3], yb[0], yb[2] - c, yb[3]])

        sol = solve_bvp(rhs, bc, s, guess, p=[-p, 0.0], tol=_BVP_TOL, max_nodes=200000)
        if not sol.success:
            raise RuntimeError(f"buckled elastica: solve_bvp failed ({sol.message})")
        self.compression = float(compression)
        self._sol = sol
        self.force = (float(sol.p[0]), float(sol.p[1]))
        self.height = float(sol.sol(0.5)[3])
        self.k = k

    def shape(self, s: np.ndarray) -> np.ndarray:
        y = self._sol.sol(np.clip(np.asarray(s, float), 0.0, 1.0))
        return np.stack([y[2], y[3]], axis=-1)

    def angle(self, s: np.ndarray) -> np.ndarray:
        return self._sol.sol(np.clip(np.asarray(s, float), 0.0, 1.0))[0]


@lru_cache(maxsize=8)
def buckled_elastica(compression: float) -> BuckledElastica:
    return BuckledElastica(compression)


def buckled_elliptic(compression: float) -> tuple[float, float, float, float]:
    """Closed form of the first clamped-clamped buckled mode with ends (1 - compression) L apart:
    (k, alpha in rad, P L^2 / (E I), height / L)."""
    c = 1.0 - compression

    def chord(k):
        m = k * k
        return 2.0 * ellipe(m) / ellipk(m) - 1.0 - c

    k = brentq(chord, 1e-9, 1.0 - 1e-12, xtol=1e-15)
    m = k * k
    big_k = float(ellipk(m))
    return k, 2.0 * math.asin(k), 16.0 * big_k**2, k / big_k
