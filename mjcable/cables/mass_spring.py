"""The paper's planar mass-spring cable (Section 4, eqs. 11-35): physics only, no plant logic.

N point masses c_1..c_N in the plane, joined by N-1 stretch springs and N-2 torsion springs at
the interior points, with damping along each spring (eq. 31), advanced by linearised backward
Euler (eqs. 17-21). Two end-effectors hold the ends; their poses g = (x, y, phi) drive some points
kinematically. :class:`MassSpringCable` holds the parameters and the state and offers
:meth:`~MassSpringCable.step`, :meth:`~MassSpringCable.equilibrium`,
:meth:`~MassSpringCable.forces`, :meth:`~MassSpringCable.jacobians` and
:meth:`~MassSpringCable.energy`.

Formulation
-----------
Every internal force depends on the points only through the segment vectors d_j = c_{j+1} - c_j
(j = 0..N-2), so with the difference operator D (d = D c) the forces are f = -D^T s and every
Jacobian is D^T B D with B block-tridiagonal in segment blocks (bending couples neighbouring
segments). In point blocks that is block-pentadiagonal (eq. 30), i.e. 5 scalar diagonals on each
side of the 2N x 2N system with the DoFs ordered (x_1, y_1, x_2, y_2, ...). The segment blocks
are computed vectorised over segments (about 80 small ufunc calls with preallocated outputs and
precomputed views, no Python loop over points) and summed into LAPACK band storage by one
weighted ``bincount`` with precomputed indices; the band system is solved by LAPACK directly
(``dgbsv``, not the ``solve_banded`` wrapper, whose checks cost more than the solve at N = 10).
Measured with :mod:`mjcable.tools.bench_mass_spring`.

Deviations from the paper (each one is made where the code says so)
--------------------------------------------------------------------
1. Masses. The paper gives none. Lumped masses from the linear density rho: rho*l_s for interior
   points and rho*l_s/2 at the ends, total rho*L (:meth:`MassSpringCable.from_cable`).
2. Bending angle. Eq. 25's gamma = atan(|a x b| / a.b) is unsigned, wrong past 90 degrees and its
   gradient (eqs. 28-29) is 0/0 for a straight cable. We use the signed angle
   gamma_i = atan2(beta_i x alpha_i, beta_i . alpha_i) (beta_i = c_i - c_{i-1},
   alpha_i = c_{i+1} - c_i), i.e. the difference of the segment directions theta, with exact
   gradient (d theta / d d = perp(d) / |d|^2) and exact Hessian. The energy is
   sum_i k_i/2 (gamma_i - gamma0_i)^2 with per-joint stiffness k_i and rest angle gamma0_i (the
   paper has one k_b and gamma0 = 0; both are kept general for plant mismatch).
3. Bending stiffness. ``bending_law="continuum"`` (default) uses k_b = E I / l_s, the stiffness
   for which the discrete energy converges to the continuum (E I / 2) int kappa^2 ds;
   ``"paper"`` uses eq. 35's k_b = 3 E I / l_s. Clamped shapes do not depend on the factor, time
   scales and reaction forces do.
4. Eq. 19 says df/dc "at v(t)"; it is evaluated at c(t). Eqs. 24 and 30 are block-tri- and
   block-pentadiagonal (not diagonal); eq. 33's first rows mean d/dv. All Jacobians are exact,
   including df_d/dc, which makes A non-symmetric.
5. Driven points. The paper does not say how the grippers enter eq. 17. Here they are Dirichlet
   conditions: their velocity change over the step is known from the commanded poses at t + h,
   so their rows of A dv = b are replaced by identity rows with that known dv (their columns
   stay, so they act on their neighbours through the implicit coupling), and after the step
   they sit exactly at the commanded positions. Their forces (reactions) are not needed. With
   ``held=(True, False)`` (etc.) an end is free: neither driven nor clamped (cantilevers).
6. Clamping. ``clamp="paper"`` (default): eqs. 6-7, the poses drive c_1, c_2 = c_1 + l_s e(phi1),
   c_{N-1} = c_N - l_s e(phi2) and c_N. ``clamp="corrected"``: only c_1 and c_N are driven; the
   clamp direction acts on the first (last) segment through a bending spring at the end point,
   gamma_1 = angle from e(phi1) to d_1, gamma_N = angle from d_{N-1} to e(phi2), with stiffness
   2 k (the end vertex carries half a Voronoi length: kappa ~ 2 gamma / l_s over l_s / 2) and rest
   angle gamma0 / 2 (the chord of a naturally curved cable turns by half a joint angle from the
   tangent at its end). These end springs take the stiffness factor of the adjacent interior
   joint (plant scatter is drawn per interior joint only). Within a step the clamp angle is the
   commanded one at t + h (the spring force is evaluated at (c(t), phi(t + h)) and linearised in
   c), so a rotating clamp acts at once, like the kinematic points of the paper clamp.
7. External point forces (N, 2) are optional (tip loads for validation, gravity if wanted); the
   default is none, as in the paper (a horizontal plane without gravity or friction).
8. Solvers. ``solver="banded"`` (default) solves eq. 17 directly with LAPACK's banded LU
   (dgbsv, 5 sub- and 5 super-diagonals, partial pivoting), exact and much faster than
   iterating. ``solver="cg"`` is the paper's conjugate gradient on the free DoFs (the driven
   ones eliminated into the right-hand side), unpreconditioned, warm-started from the previous
   step's dv, stopping at |b - A x| <= cg_tol |b| (default 1e-6, MATLAB pcg's default; on the
   benchmark motion the result then differs from the banded one by ~1e-11 m) or raising after
   cg_max_iter iterations. A is not symmetric (df_d/dc) and becomes indefinite when springs are
   compressed by ~1 %, so CG is not guaranteed to converge: when it breaks down (p.Ap <= 0) or
   misses the tolerance within the cap, :class:`SolveFailure` is raised with the iteration count
   and residual; nothing is returned silently. Iterations grow faster than N (~30 at N = 10,
   ~1900 at N = 200 on the benchmark motion; h^2 k_l / m is ~10^3 to ~10^6 there).
9. Statics. :meth:`MassSpringCable.equilibrium` (not in the paper) finds a static equilibrium by
   Newton's method on the total potential energy (stretch + bending - f_ext . c) over the free
   points: exact banded Hessian and banded Cholesky; if that fails (not positive definite), the
   Hessian without the negative transverse stiffness of compressed springs; if that fails too,
   a Levenberg shift. Armijo backtracking with a round-off slack (the energy decrease near
   convergence is below round-off), trying each trial point first projected onto the segment
   lengths the linearised step predicts (a second-order correction: stiff springs that must
   turn otherwise limit Newton to mm steps). Equilibria have branches: a large pose change in
   one solve can land on another (e.g. a looped cable); ``substeps`` continues along the path.
10. Step control. The paper's fixed step can fail as a linearisation: under compression A is
   indefinite and one linearised step can throw points sideways (10 % strain in one 0.01 s step
   for a 2 cm / 0.1 s end move that at h = 1 ms strains 0.3 %). A step in which the longest
   segment grows, or the shortest shrinks, by more than ``substep_strain`` (0.5 %) of l_s is
   redone as two half steps with the poses interpolated, recursively up to
   2^``max_substep_depth`` pieces; a legitimate step changes lengths by ~1e-5 l_s, so this costs
   nothing in normal runs. ``substep_strain=None`` gives the paper's fixed step.

Not in the paper but worth knowing: for a cable held at both ends (either clamp), a uniform rest
angle gamma0 and a uniform stiffness factor change no equilibrium shape. The joint angles sum to
phi2 - phi1, so sum k/2 (gamma_i - gamma0)^2 differs from sum k/2 gamma_i^2 by a constant (as for
a planar continuum rod, int kappa ds is fixed by the clamps). Only non-uniform stiffness
(``stiffness_scatter``) or a free end makes such plant mismatch visible in statics.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.lib.stride_tricks import as_strided
from scipy.linalg import lapack, solve_banded

from mjcable.core.geometry import poses_from_shape, wrap_angle

CLAMPS = ("paper", "corrected")
SOLVERS = ("banded", "cg")
BENDING_LAWS = ("continuum", "paper")

#: Band half-width in scalar DoFs: point blocks i +- 2 of 2x2 blocks.
_BW = 5

_dgbsv = lapack.dgbsv
_dpbsv = lapack.dpbsv


class SolveFailure(ArithmeticError):
    """A linear or nonlinear solve did not succeed (CG breakdown or no convergence, singular
    matrix, Newton stall). The message is one line; ``iterations`` and ``residual`` say how far it
    got (None where meaningless)."""

    def __init__(self, message: str, iterations: int | None = None, residual: float | None = None):
        self.iterations = iterations
        self.residual = residual
        super().__init__(message)


def bending_stiffness(cable: Any, bending_law: str = "continuum") -> float:
    """Joint stiffness k_b in N m / rad for a :class:`mjcable.core.task.Cable` (deviation 3)."""
    if bending_law not in BENDING_LAWS:
        raise ValueError(f"bending_law must be one of {BENDING_LAWS}, got {bending_law!r}")
    factor = 3.0 if bending_law == "paper" else 1.0
    return factor * cable.bending_rigidity / cable.segment_length


def stretch_stiffness(cable: Any) -> float:
    """k_l = Y A / l_s (eq. 34), N/m."""
    return cable.youngs_modulus * cable.area / cable.segment_length


class MassSpringCable:
    """Parameters and state of one mass-spring cable.

    n: number of points N (>= 5); segment_length: l_s; stretch_stiffness: k_l (N/m);
    bending_stiffness: k_b of the N-2 interior joints (scalar or (N-2,), N m/rad); damping: k_d
    (N s/m); masses: (N,) kg (or a scalar for all points); rest_angle: gamma0 of the interior
    joints (scalar or (N-2,), rad); clamp: "paper" | "corrected"; solver: "banded" | "cg";
    h: time step (s); cg_tol: relative residual |b - A x| / |b| for CG (default 1e-6, MATLAB
    pcg's); cg_max_iter: CG iteration cap (default max(100, 20 x free DoFs)); substep_strain,
    max_substep_depth: step splitting (deviation 10; None: the paper's fixed step); held: which
    ends the end-effectors hold (a free end, e.g. for a cantilever, is neither driven nor
    clamped; its pose is ignored).

    The state is at rest, straight along x, until :meth:`set_state`.
    """

    def __init__(
        self,
        n: int,
        segment_length: float,
        *,
        stretch_stiffness: float,
        bending_stiffness: float | np.ndarray,
        damping: float,
        masses: float | np.ndarray,
        rest_angle: float | np.ndarray = 0.0,
        clamp: str = "paper",
        solver: str = "banded",
        h: float = 0.01,
        cg_tol: float = 1e-6,
        cg_max_iter: int | None = None,
        substep_strain: float | None = 0.005,
        max_substep_depth: int = 6,
        held: tuple[bool, bool] = (True, True),
    ):
        if n < 5:
            raise ValueError(f"n must be >= 5, got {n}")
        if clamp not in CLAMPS:
            raise ValueError(f"clamp must be one of {CLAMPS}, got {clamp!r}")
        if solver not in SOLVERS:
            raise ValueError(f"solver must be one of {SOLVERS}, got {solver!r}")
        if not (h > 0 and math.isfinite(h)):
            raise ValueError(f"h must be a finite number > 0, got {h}")
        N = int(n)
        m = N - 1
        self.n = N
        self.l_s = float(segment_length)
        self.k_l = float(stretch_stiffness)
        self.k_d = float(damping)
        self.h = float(h)
        self.clamp = clamp
        self.solver = solver
        self.cg_tol = float(cg_tol)
        self.substep_strain = None if substep_strain is None else float(substep_strain)
        self.max_substep_depth = int(max_substep_depth)
        self.substeps = 0  # steps split in two (deviation 10)
        self.max_depth_seen = 0
        self.masses = np.broadcast_to(np.asarray(masses, float), (N,)).copy()
        k_int = np.broadcast_to(np.asarray(bending_stiffness, float), (N - 2,)).copy()
        g0_int = np.broadcast_to(np.asarray(rest_angle, float), (N - 2,)).copy()
        # Joints live at all N points; the end ones are the clamp springs of clamp="corrected"
        # (deviation 6) and have zero stiffness with clamp="paper".
        kj = np.zeros(N)
        kj[1:-1] = k_int
        g0 = np.zeros(N)
        g0[1:-1] = g0_int
        held = (bool(held[0]), bool(held[1]))
        self.held = held
        k = 1 if clamp == "corrected" else 2  # driven points at a held end
        kA, kB = (k if held[0] else 0), (k if held[1] else 0)
        if clamp == "corrected":
            if held[0]:
                kj[0], g0[0] = 2.0 * k_int[0], 0.5 * g0_int[0]
            if held[1]:
                kj[-1], g0[-1] = 2.0 * k_int[-1], 0.5 * g0_int[-1]
        self.driven = np.r_[np.arange(kA), np.arange(N - kB, N)].astype(np.intp)
        kj.setflags(write=False)  # fixed at construction (derived constants are cached)
        self.masses.setflags(write=False)
        self.joint_stiffness = kj
        self.rest_angles = g0
        self._kA, self._kB = kA, kB
        self._f0, self._f1 = kA, N - kB  # the free points f0 .. f1-1 (contiguous)
        self._tsel = (
            None
            if held == (True, True)
            else [i for i in range(2 * k) if (i < k and held[0]) or (i >= k and held[1])]
        )
        self.cg_max_iter = (
            int(cg_max_iter)
            if cg_max_iter is not None
            else max(100, 20 * 2 * (self._f1 - self._f0))
        )
        self._kth = kj[:-1] + kj[1:]  # d2E/dtheta_j^2 per segment
        self._mkint = -kj[1:-1]  # -k of the joint between segments j and j+1
        self._klls = self.k_l * self.l_s

        # --- state (2, N): rows x and y
        self._S = np.zeros((2, N))
        self._S[0] = np.arange(N) * self.l_s
        self._V = np.zeros((2, N))
        self._poses = poses_from_shape(self._S.T)
        self._fext: np.ndarray | None = None  # (2, N) or None
        self._targets = np.zeros((2, self.driven.size))
        self.time = 0.0
        self.steps = 0
        self.cg_iterations = 0  # total over all CG solves
        self.cg_solves = 0
        self.cg_max_iterations_seen = 0

        # --- work buffers. Every view the kernel uses is made once here: a step then costs
        # about 90 small ufunc calls with positional out= and no temporaries.
        S, V = self._S, self._V
        self._S0, self._S1 = S[:, :-1], S[:, 1:]
        self._V0, self._V1 = V[:, :-1], V[:, 1:]
        self._Tfull = np.zeros((2, N))  # driven targets at their columns
        self._Dmask = np.zeros((2, N), bool)
        self._Dmask[:, self.driven] = True
        self._Dext = np.zeros((2, N + 1))  # clamp direction 1, the N-1 segments, direction 2
        Dext = self._Dext
        self._D = Dext[:, 1:N]
        self._Dx, self._Dy = self._D[0], self._D[1]
        self._Db, self._Da = Dext[:, :-1], Dext[:, 1:]  # beta and alpha of every joint
        self._Da_sw = Dext[::-1, 1:]
        self._geom_valid = False
        e = np.empty
        self._l, self._il, self._rho, self._ilc = e(m), e(m), e(m), e(m)
        self._u, self._P, self._Gt = e((2, m)), e((2, m)), e((2, m))
        self._u_rev = self._u[::-1]
        self._u_a, self._u_b = self._u[:, None, :], self._u[None, :, :]
        self._P_b = self._P[None, :, :]
        self._Gt_a, self._Gt_b = self._Gt[:, None, :-1], self._Gt[None, :, 1:]
        self._t2m = e((2, m))
        self._t2m0, self._t2m1 = self._t2m[0], self._t2m[1]
        self._t2m_b = self._t2m[None, :, :]
        self._t2N = e((2, N))
        self._t2N0, self._t2N1 = self._t2N[0], self._t2N[1]
        self._gam, self._tau, self._dot = e(N), e(N), e(N)
        self._tau0, self._tau1 = self._tau[:-1], self._tau[1:]
        self._mseg, self._t, self._q, self._z = e(m), e(m), e(m), e(m)
        self._W = e((2, m))
        self._W_b = self._W[None, :, :]
        self._ome = np.zeros(m + 2)  # segment angular rates, zero-padded (clamps held)
        self._om = self._ome[1 : m + 1]
        self._ome0, self._ome2 = self._ome[:-2], self._ome[2:]
        self._sel = e((2, m))  # elastic segment force dE/dd
        self._cf = [e(m) for _ in range(7)]
        self._UU, self._UP, self._SYM, self._T22 = (
            e((2, 2, m)),
            e((2, 2, m)),
            e((2, 2, m)),
            e((2, 2, m)),
        )
        self._UPt = self._UP.transpose(1, 0, 2)
        self._T22_0, self._T22_1 = self._T22[:, 0], self._T22[:, 1]
        self._r = e((2, m))
        self._sgn = np.array([[-1.0], [1.0]])
        self._bsegp = np.zeros((2, m + 2))
        self._bseg = self._bsegp[:, 1 : m + 1]
        self._bsegp0, self._bsegp1 = self._bsegp[:, :-1], self._bsegp[:, 1:]
        # Segment-space B = cv (-df_d/dv) + cc (-df/dc) in segment blocks, stored flat with the
        # masses: [Bd (2,2,m) | Bu (2,2,m-1) | Bl (2,2,m-1) | cm M (2N)], Bu_j = B_{j,j+1},
        # Bl_j = B_{j+1,j} = Bu_j^T. The point-block matrix cm M + D^T B D is assembled from it
        # by one weighted bincount straight into LAPACK band storage.
        nBd, nBu = 4 * m, 4 * (m - 1)
        self._Ball = np.zeros(nBd + 2 * nBu + 2 * N)
        self._Bd = self._Ball[:nBd].reshape(2, 2, m)
        self._Bd00, self._Bd11 = self._Bd[0, 0], self._Bd[1, 1]
        self._Bu = self._Ball[nBd : nBd + nBu].reshape(2, 2, m - 1)
        self._Bl = self._Ball[nBd + nBu : nBd + 2 * nBu].reshape(2, 2, m - 1)
        self._But = self._Bu.transpose(1, 0, 2)
        self._Bm = self._Ball[nBd + 2 * nBu :]
        self._cm_set: float | None = None
        nd = 2 * N
        nb = 3 * _BW + 1  # LAPACK dgbsv rows: 2 kl + ku + 1
        self._nd, self._nb = nd, nb

        def band(i: np.ndarray, j: np.ndarray) -> np.ndarray:
            # AB[2 BW + i - j, j] = A[i, j], AB of shape (nb, nd) in Fortran order, i.e. the
            # C-ordered (nd, nb) array abT[j, 2 BW + i - j]; flat index into abT.
            return j * nb + 2 * _BW + i - j

        src, dst, sgn = [], [], []

        def contrib(base: int, length: int, seg_i: np.ndarray, seg_j: np.ndarray) -> None:
            # Block B_{seg_i, seg_j} enters A at points (p, q) with p in {i, i+1},
            # q in {j, j+1} and sign s(p) s(q), s(i) = -1, s(i+1) = +1 (d_i = c_{i+1} - c_i).
            for a in range(2):
                for b in range(2):
                    flat = base + (2 * a + b) * length + np.arange(length)
                    for dp, sp in ((0, -1.0), (1, 1.0)):
                        for dq, sq in ((0, -1.0), (1, 1.0)):
                            rows = 2 * (seg_i + dp) + a
                            cols = 2 * (seg_j + dq) + b
                            src.append(flat)
                            dst.append(band(rows, cols))
                            sgn.append(np.full(length, sp * sq))

        jm = np.arange(m)
        contrib(0, m, jm, jm)
        contrib(nBd, m - 1, jm[:-1], jm[:-1] + 1)
        contrib(nBd + nBu, m - 1, jm[:-1] + 1, jm[:-1])
        dofs = np.arange(nd)
        src.append(nBd + 2 * nBu + dofs)
        dst.append(band(dofs, dofs))
        sgn.append(np.ones(nd))
        self._asm_src = np.concatenate(src)
        self._asm_dst = np.concatenate(dst)
        self._asm_sgn = np.concatenate(sgn)
        self._asm_w = np.empty(self._asm_src.size)
        self._band_size = nd * nb
        self._dense_i = np.repeat(dofs, nd)  # for _dense(): A[i, j] from the band
        self._dense_j = np.tile(dofs, nd)
        inband = np.abs(self._dense_i - self._dense_j) <= _BW
        self._dense_i, self._dense_j = self._dense_i[inband], self._dense_j[inband]
        self._dense_src = band(self._dense_i, self._dense_j)
        self._ab = np.zeros(self._band_size)  # the last assembled band (flat abT)
        # Dirichlet rows of the driven DoFs (identity rows, deviation 5): all in-band entries
        # of those rows, and their diagonal.
        ddofs = np.concatenate([np.arange(2 * kA), np.arange(nd - 2 * kB, nd)])
        self._ddofs = ddofs
        rr, cc = [], []
        for i in ddofs:
            for j in range(max(0, i - _BW), min(nd, i + _BW + 1)):
                rr.append(i)
                cc.append(j)
        self._drow_idx = band(np.array(rr), np.array(cc))
        self._ddiag_idx = band(ddofs, ddofs)
        self._bvec = np.zeros(nd)
        self._bT = self._bvec.reshape(N, 2).T  # (2, N) view of the interleaved vector
        self._fext_il: np.ndarray | None = None
        self._S_save = [np.empty((2, N)) for _ in range(self.max_substep_depth + 1)]
        self._V_save = [np.empty((2, N)) for _ in range(self.max_substep_depth + 1)]
        # CG (deviation 8): band matrix-vector product as a strided diagonal sum.
        self._Zpad = np.zeros((nd + 2 * _BW, 2 * _BW + 1))
        self._Zmid = self._Zpad[_BW : _BW + nd]
        isz = self._Zpad.itemsize
        rs = self._Zpad.strides[0]
        self._Zdiag = as_strided(
            self._Zpad[2 * _BW :], shape=(nd, 2 * _BW + 1), strides=(rs, isz - rs), writeable=False
        )
        self._mv = np.empty(nd)
        self._xfull = np.zeros(nd)
        self._fs = slice(2 * self._f0, 2 * self._f1)
        self._cg_x0 = np.zeros(2 * (self._f1 - self._f0))
        self._consts_cache: dict[tuple, tuple] = {}
        # length projection for the Newton line search: segments that have a free end
        free = np.zeros(N, bool)
        free[self._f0 : self._f1] = True
        segs = np.flatnonzero(free[:-1] | free[1:])
        self._proj = (
            None
            if segs.size == 0
            else (segs, free[segs].astype(float), free[segs + 1].astype(float))
        )
        self.set_state(self._S.T)

    # -----------------------------------------------------------------------------------------
    @classmethod
    def from_cable(
        cls,
        cable: Any,
        *,
        bending_law: str = "continuum",
        clamp: str = "paper",
        solver: str = "banded",
        h: float = 0.01,
        joint_factors: np.ndarray | None = None,
        rest_angle: float | np.ndarray = 0.0,
        **options: Any,
    ) -> MassSpringCable:
        """Build from a :class:`mjcable.core.task.Cable`: k_l (eq. 34), k_b (deviation 3) times the
        per-joint ``joint_factors`` (N-2,), lumped masses (deviation 1), k_d = cable.damping."""
        N = cable.points
        l_s = cable.segment_length
        k_b = bending_stiffness(cable, bending_law)
        factors = np.ones(N - 2) if joint_factors is None else np.asarray(joint_factors, float)
        if factors.shape != (N - 2,):
            raise ValueError(f"joint_factors must have shape ({N - 2},), got {factors.shape}")
        masses = np.full(N, cable.linear_density * l_s)
        masses[[0, -1]] *= 0.5
        return cls(
            N,
            l_s,
            stretch_stiffness=stretch_stiffness(cable),
            bending_stiffness=k_b * factors,
            damping=cable.damping,
            masses=masses,
            rest_angle=rest_angle,
            clamp=clamp,
            solver=solver,
            h=h,
            **options,
        )

    # -----------------------------------------------------------------------------------------
    # State

    @property
    def points(self) -> np.ndarray:
        """(N, 2) copy of the positions."""
        return self._S.T.copy()

    @property
    def velocities(self) -> np.ndarray:
        """(N, 2) copy of the velocities."""
        return self._V.T.copy()

    @property
    def poses(self) -> np.ndarray:
        """(2, 3) copy of the poses the driven points are held at."""
        return self._poses.copy()

    @property
    def external_force(self) -> np.ndarray | None:
        return None if self._fext is None else self._fext.T.copy()

    def set_external_force(self, force: np.ndarray | None) -> None:
        """Constant point forces (N, 2) in N, or None (deviation 7)."""
        self._fext = None if force is None else self._as_2n(force, "force")
        self._fext_il = None if force is None else self._fext.T.ravel()  # interleaved

    def set_state(
        self,
        points: np.ndarray,
        velocities: np.ndarray | None = None,
        poses: np.ndarray | None = None,
    ) -> None:
        """Set positions (N, 2), velocities (default 0) and poses (default: implied by the
        points, geometry.poses_from_shape). The driven points are not moved to the poses."""
        self._S[:] = self._as_2n(points, "points")
        self._V[:] = 0.0 if velocities is None else self._as_2n(velocities, "velocities")
        p = poses_from_shape(self._S.T) if poses is None else np.array(poses, float)
        if p.shape != (2, 3):
            raise ValueError(f"poses must have shape (2, 3), got {p.shape}")
        self._set_poses(p)
        self._geom_valid = False

    def _as_2n(self, a: np.ndarray, what: str) -> np.ndarray:
        a = np.asarray(a, float)
        if a.shape != (self.n, 2):
            raise ValueError(f"{what} must have shape ({self.n}, 2), got {a.shape}")
        return np.ascontiguousarray(a.T)

    def _set_poses(self, poses: np.ndarray) -> None:
        """Store commanded poses, their driven-point targets and the clamp directions."""
        x1, y1, f1, x2, y2, f2 = poses.ravel().tolist()
        c1, s1, c2, s2 = math.cos(f1), math.sin(f1), math.cos(f2), math.sin(f2)
        Dext = self._Dext
        Dext[0, 0], Dext[1, 0], Dext[0, -1], Dext[1, -1] = c1, s1, c2, s2
        if self.clamp == "paper":
            ls = self.l_s
            t = ((x1, x1 + ls * c1, x2 - ls * c2, x2), (y1, y1 + ls * s1, y2 - ls * s2, y2))
        else:
            t = ((x1, x2), (y1, y2))
        if self._tsel is None:
            self._targets[:] = t
        else:
            self._targets[:] = np.array(t)[:, self._tsel]
        self._Tfull[:, self.driven] = self._targets
        self._poses = poses

    def driven_targets(self, poses: np.ndarray) -> np.ndarray:
        """(k, 2) positions the driven points take at these poses (k = 4 paper, 2 corrected)."""
        saved = self._poses
        self._set_poses(np.array(poses, float))
        out = self._targets.T.copy()
        self._set_poses(saved)
        return out

    def strain(self) -> np.ndarray:
        """(N-1,) l_i / l_s - 1 of the current state."""
        self._ensure_geometry()
        return self._l / self.l_s - 1.0

    def max_abs_strain(self) -> float:
        """max_i |l_i / l_s - 1| of the current state (NaN if the state is not finite)."""
        self._ensure_geometry()
        ls = self.l_s
        return float(max(self._lmax - ls, ls - self._lmin)) / ls

    def _ensure_geometry(self) -> None:
        if not self._geom_valid:
            np.subtract(self._S1, self._S0, self._D)
            lens = self._l
            np.hypot(self._Dx, self._Dy, lens)
            self._lmax, self._lmin = lens.max(), lens.min()
            self._geom_valid = True

    # -----------------------------------------------------------------------------------------
    # The kernel: forces, right-hand side and band matrix, vectorised over segments.

    def _consts(self, cm: float, cv: float, cc: float) -> tuple:
        key = (cm, cv, cc)
        out = self._consts_cache.get(key)
        if out is None:
            kj = self.joint_stiffness
            out = (
                cc * self._kth,
                cc * self._klls,
                cc * self.k_d,
                cv * self.k_d,
                -cc,
                cc * self._mkint,
                cc * kj[1:],
                cc * kj[:-1],
            )
            self._consts_cache[key] = out
        if self._cm_set != cm:
            self._Bm[:] = cm * np.repeat(self.masses, 2)
            self._cm_set = cm
        return out

    def _kernel(
        self, cm: float, cv: float, cc: float, hs: float, moving: bool, no_compression: bool = False
    ) -> np.ndarray:
        """At the current (_S, _V) and clamp directions, assemble

        - the band matrix cm M + cv (-df/dv) + cc (-df/dc) (point-block pentadiagonal, no
          Dirichlet rows yet), returned flat in LAPACK order (see ``band`` in __init__);
        - the right-hand side -D^T [hs dE/dd + B w] into _bvec (interleaved), B the segment-space
          matrix above and w = D v. For a step, (cm, cv, cc, hs) = (1, h, h^2, h), that is
          b = h f + h^2 (df/dc) v (eq. 19 at c(t), external force not included); for
          (0, 1, 0, 1) it is the internal force f; for (0, 0, 1, 1), -dE/dc and the Hessian.

        ``moving=False`` drops the velocity terms (v = 0). ``no_compression=True`` (Newton
        directions only, never the dynamics) replaces the negative transverse stiffness t/l of
        compressed springs by 0 in the matrix.
        """
        kthc, kllsc, kdc, cvkd, mcc, mkintc, kj1c, kj0c = self._consts(cm, cv, cc)
        mul, add, sub = np.multiply, np.add, np.subtract
        self._ensure_geometry()
        lens, il, rho, u, P = self._l, self._il, self._rho, self._u, self._P
        np.divide(1.0, lens, il)
        mul(il, il, rho)
        mul(self._D, il, u)
        mul(self._u_rev, self._sgn, P)  # perp(u)
        # signed joint angles (deviation 2) and torques
        t2N, t2N0, t2N1, gam, dot, tau = (
            self._t2N,
            self._t2N0,
            self._t2N1,
            self._gam,
            self._dot,
            self._tau,
        )
        mul(self._Db, self._Da, t2N)
        add(t2N0, t2N1, dot)
        mul(self._Db, self._Da_sw, t2N)
        sub(t2N0, t2N1, gam)  # beta x alpha
        np.arctan2(gam, dot, gam)
        sub(gam, self.rest_angles, tau)
        mul(tau, self.joint_stiffness, tau)
        mseg = self._mseg
        sub(self._tau0, self._tau1, mseg)  # dE_b / d theta_j
        t = self._t
        sub(lens, self.l_s, t)
        mul(t, self.k_l, t)  # spring tension
        # elastic segment force dE/dd = t u + (m_j / l) perp(u)
        c0, c1, c2, c3, c4, c5, c6 = self._cf
        sel, t2m = self._sel, self._t2m
        mul(mseg, il, c0)
        mul(u, t, sel)
        mul(P, c0, t2m)
        add(sel, t2m, sel)
        # Bd = c2 I + c3 UU + c5 SYM + c6 UW (stretch, bending, damping; deviation 4):
        # c2 = cc (t/l + kth/l^2) + cc kd q/l, c3 = cc (k_l l_s/l - kth/l^2) - 2 cc kd q/l + cv kd,
        # c5 = -cc m/l^2, c6 = cc kd / l, with q = u.w, kth the angle stiffness of segment j.
        UU, SYM, T22, Bd = self._UU, self._SYM, self._T22, self._Bd
        u_a = self._u_a
        mul(u_a, self._u_b, UU)
        mul(u_a, self._P_b, self._UP)
        add(self._UP, self._UPt, SYM)
        ilc = self._ilc
        mul(il, cc, ilc)
        mul(rho, kthc, c1)
        mul(t, ilc, c2)
        if no_compression:
            np.maximum(c2, 0.0, out=c2)
        add(c2, c1, c2)
        mul(il, kllsc, c3)
        sub(c3, c1, c3)
        W = self._W
        if moving:
            sub(self._V1, self._V0, W)
            mul(u, W, t2m)
            add(self._t2m0, self._t2m1, self._q)
            mul(self._q, il, c4)
            mul(c4, kdc, c4)
            add(c2, c4, c2)
            mul(c4, 2.0, c4)
            sub(c3, c4, c3)
        if cvkd:
            add(c3, cvkd, c3)
        mul(mseg, rho, c5)
        mul(c5, mcc, c5)
        mul(UU, c3, Bd)
        mul(SYM, c5, T22)
        add(Bd, T22, Bd)
        if moving and kdc:
            mul(il, kdc, c6)
            mul(W, c6, t2m)
            mul(u_a, self._t2m_b, T22)
            add(Bd, T22, Bd)
        add(self._Bd00, c2, self._Bd00)
        add(self._Bd11, c2, self._Bd11)
        # Bu_j = -cc k_{j+1} gt_j gt_{j+1}^T: the joint between segments j and j+1
        Gt, Bu = self._Gt, self._Bu
        mul(P, il, Gt)
        mul(self._Gt_a, self._Gt_b, Bu)
        mul(Bu, mkintc, Bu)
        np.copyto(self._Bl, self._But)
        # right-hand side in segment space: hs dE/dd + B w
        bseg = self._bseg
        mul(sel, hs, bseg)
        if moving:
            r = self._r
            mul(Bd, self._W_b, T22)
            add(self._T22_0, self._T22_1, r)
            add(bseg, r, bseg)
            if cc:
                z = self._z
                mul(Gt, W, t2m)
                add(self._t2m0, self._t2m1, self._om)  # segment angular rates
                mul(kj1c, self._ome2, z)
                mul(kj0c, self._ome0, c0)
                add(z, c0, z)
                mul(Gt, z, r)
                sub(bseg, r, bseg)
        sub(self._bsegp1, self._bsegp0, self._bT)
        # band matrix cm M + D^T B D
        w = self._asm_w
        self._Ball.take(self._asm_src, out=w)
        mul(w, self._asm_sgn, w)
        ab = np.bincount(self._asm_dst, w, self._band_size)
        self._ab = ab
        return ab

    def _dense(self, ab: np.ndarray) -> np.ndarray:
        A = np.zeros((self._nd, self._nd))
        A[self._dense_i, self._dense_j] = ab[self._dense_src]
        return A

    # -----------------------------------------------------------------------------------------
    # Time stepping (eqs. 17-21)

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
        ab = self._kernel(1.0, h, h * h, h, True)
        b = self._bvec
        if self._fext is not None:
            b += h * self._fext_il
        # known velocity change of the driven points (deviation 5)
        t2N = self._t2N
        np.subtract(self._Tfull, S, t2N)
        np.multiply(t2N, 1.0 / h, t2N)
        np.subtract(t2N, V, t2N)
        np.copyto(self._bT, t2N, where=self._Dmask)
        if self.solver == "banded":
            ab[self._drow_idx] = 0.0
            ab[self._ddiag_idx] = 1.0
            _, _, x, info = _dgbsv(_BW, _BW, ab.reshape(self._nd, self._nb).T, b, 1, 1)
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
        self._lmax, self._lmin = lens.max(), lens.min()
        self._geom_valid = True
        self.time += h

    def _matvec(self, abR: np.ndarray, x: np.ndarray) -> np.ndarray:
        """A x for a band matrix given as abT[:, BW:] (A[j + k - BW, j] at [j, k])."""
        np.multiply(abR, x[:, None], self._Zmid)
        return np.sum(self._Zdiag, axis=1, out=self._mv)

    def _cg(self, ab: np.ndarray) -> np.ndarray:
        """The paper's CG on the free DoFs (deviation 8), warm-started from the previous step's
        solution. The driven DoFs' known dv (in _bvec) is moved to the right-hand side."""
        abR = ab.reshape(self._nd, self._nb)[:, _BW:]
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
            for it in range(1, self.cg_max_iter + 1):  # noqa: B007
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

    # -----------------------------------------------------------------------------------------
    # Evaluation at arbitrary states (tests, validation, statics). These do not change the state.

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

    # -----------------------------------------------------------------------------------------
    # Statics (deviation 9)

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
        S = self._S
        f0, f1 = self._f0, self._f1
        fs = self._fs
        mu = 0.0
        diag_scale = 0.0
        gnorm = math.inf
        for it in range(1, max_iter + 1):
            abN = self._kernel(0.0, 0.0, 1.0, 1.0, False)
            grad = -self._bvec  # interleaved dE/dc
            if fext is not None:
                grad = grad - fext.T.ravel()
            g = grad[fs].copy()
            gnorm = float(np.abs(g).max())
            if gnorm <= gtol:
                return it - 1, gnorm
            E = self._potential(fext, parts=True)
            E_tot = E[0] + E[1] - E[2]
            slack = 8 * np.finfo(float).eps * (abs(E[0]) + abs(E[1]) + abs(E[2]) + 1e-300)
            # upper band for banded Cholesky, (BW + 1, nf)
            ab = abN.reshape(self._nd, self._nb)[fs, _BW : 2 * _BW + 1].T.copy(order="F")
            if diag_scale == 0.0:
                diag_scale = float(np.abs(ab[-1]).max())
            base = S.copy()
            lengths = None
            # Direction: exact Hessian if positive definite; else without the negative stiffness
            # of compressed springs; else that plus a Levenberg shift mu.
            projected = False
            while True:
                a2 = ab.copy(order="F")
                a2[-1] += mu
                _, dx, info = _dpbsv(a2, -g, lower=0, overwrite_ab=1, overwrite_b=0)
                if info == 0:
                    break
                if not projected:
                    projected = True
                    abP = self._kernel(0.0, 0.0, 1.0, 1.0, False, no_compression=True)
                    ab = abP.reshape(self._nd, self._nb)[fs, _BW : 2 * _BW + 1].T.copy(order="F")
                    continue
                mu = max(10.0 * mu, 1e-10 * diag_scale)
            dxp = dx.reshape(-1, 2).T
            if self._proj is not None:  # lengths and their linearised change along the step
                segs = self._proj[0]
                dfull = np.zeros((2, self.n))
                dfull[:, f0:f1] = dxp
                u = self._D[:, segs] / self._l[segs]
                lengths = (self._l[segs], (u * (dfull[:, segs + 1] - dfull[:, segs])).sum(axis=0))
            slope = float(g @ dx)
            alpha = 1.0
            accepted = False
            while alpha >= 1e-10 and not accepted:
                # the projected trial point first, then the plain one
                for proj in (lengths, None) if lengths is not None else (None,):
                    if not self._trial(base, dxp, alpha, proj) and proj is not None:
                        continue  # not projected: the plain point comes next anyway
                    self._geom_valid = False
                    En = self._potential(fext)
                    if En <= E_tot + 1e-4 * alpha * slope + slack:
                        accepted = True
                        break
                else:
                    alpha *= 0.5
            if not accepted:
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
                    grad = -self._bvec if fext is None else -self._bvec - fext.T.ravel()
                    return it, float(np.abs(grad[fs]).max())
        raise SolveFailure(
            f"equilibrium: no convergence in {max_iter} Newton iterations "
            f"(max |grad| {gnorm:.3g} N > {gtol:.3g} N)",
            max_iter,
            gnorm,
        )
