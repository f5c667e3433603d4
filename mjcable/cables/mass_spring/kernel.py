"""The force kernel of the mass-spring cable: at the current state, the internal forces, the
right-hand side of eq. 17 and the band matrix cm M + cv (-df/dv) + cc (-df/dc), exact (deviations
2 and 4), in one pass vectorised over segments.

Every internal force depends on the points only through the segment vectors d = D c, so the
forces are -D^T s and every Jacobian is D^T B D with B block-tridiagonal in 2x2 segment blocks.
The blocks are computed with about 80 small ufunc calls into preallocated outputs through views
made once (:meth:`KernelMixin._init_kernel`), and summed into band storage (:mod:`.band`) by one
weighted ``bincount``.
"""

from __future__ import annotations

import numpy as np

from mjcable.cables.mass_spring.band import NB, assembly_indices, dense_indices


class KernelMixin:
    """The kernel part of :class:`~mjcable.cables.mass_spring.MassSpringCable`: its work buffers
    (made by :meth:`_init_kernel` once the state arrays _S, _V exist) and the evaluation."""

    n: int
    l_s: float
    k_l: float
    k_d: float
    joint_stiffness: np.ndarray
    rest_angles: np.ndarray
    masses: np.ndarray
    _S: np.ndarray
    _V: np.ndarray

    def _init_kernel(self) -> None:
        self._init_views()
        self._init_work_buffers()
        self._init_band()

    def _init_views(self) -> None:
        """Views of the state the kernel reads: segment ends and the segment vectors padded with
        the two clamp directions, so that every joint has its beta and alpha."""
        N = self.n
        S, V = self._S, self._V
        self._S0, self._S1 = S[:, :-1], S[:, 1:]
        self._V0, self._V1 = V[:, :-1], V[:, 1:]
        self._Dext = np.zeros((2, N + 1))  # clamp direction 1, the N-1 segments, direction 2
        Dext = self._Dext
        self._D = Dext[:, 1:N]
        self._Dx, self._Dy = self._D[0], self._D[1]
        self._Db, self._Da = Dext[:, :-1], Dext[:, 1:]  # beta and alpha of every joint
        self._Da_sw = Dext[::-1, 1:]
        self._geom_valid = False

    def _init_work_buffers(self) -> None:
        """Every output and view the kernel writes through, so that it makes no temporaries."""
        N = self.n
        m = N - 1
        e = np.empty
        self._l, self._il, self._rho = e(m), e(m), e(m)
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
        self._ilk = e((3, m))  # il times (cc, cc k_l l_s, cc k_d): ilc, c3 and c6 in one product
        self._W = e((2, m))
        self._W_b = self._W[None, :, :]
        self._ome = np.zeros(m + 2)  # segment angular rates, zero-padded (clamps held)
        self._om = self._ome[1 : m + 1]
        self._ome0, self._ome2 = self._ome[:-2], self._ome[2:]
        self._sel = e((2, m))  # elastic segment force dE/dd
        self._cf = [e(m) for _ in range(7)]
        self._ilc, self._cf[3], self._cf[6] = self._ilk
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
        self._bvec = np.zeros(2 * N)  # the right-hand side, interleaved
        self._bT = self._bvec.reshape(N, 2).T  # (2, N) view of it
        self._consts_cache: dict[tuple, tuple] = {}
        kj = self.joint_stiffness
        self._kth = kj[:-1] + kj[1:]  # d2E/dtheta_j^2 per segment
        self._mkint = -kj[1:-1]  # -k of the joint between segments j and j+1
        self._klls = self.k_l * self.l_s

    def _init_band(self) -> None:
        """Segment-space B = cv (-df_d/dv) + cc (-df/dc) in segment blocks, stored flat with the
        masses: [Bd (2,2,m) | Bu (2,2,m-1) | Bl (2,2,m-1) | cm M (2N)], Bu_j = B_{j,j+1},
        Bl_j = B_{j+1,j} = Bu_j^T, and the index maps that assemble cm M + D^T B D from it."""
        N = self.n
        m = N - 1
        nBd, nBu = 4 * m, 4 * (m - 1)
        self._Ball = np.zeros(nBd + 2 * nBu + 2 * N + 1)
        self._Ball[-1] = 1.0  # the diagonal of the Dirichlet rows (see _init_dirichlet)
        self._Bd = self._Ball[:nBd].reshape(2, 2, m)
        self._Bd00, self._Bd11 = self._Bd[0, 0], self._Bd[1, 1]
        self._Bd_diag = self._Bd.reshape(4, m)[::3]  # (Bd00, Bd11) as one (2, m) view
        self._Bu = self._Ball[nBd : nBd + nBu].reshape(2, 2, m - 1)
        self._Bl = self._Ball[nBd + nBu : nBd + 2 * nBu].reshape(2, 2, m - 1)
        self._But = self._Bu.transpose(1, 0, 2)
        self._Bm = self._Ball[nBd + 2 * nBu : nBd + 2 * nBu + 2 * N]
        self._cm_set: float | None = None
        nd = 2 * N
        self._nd, self._nb = nd, NB
        src, dst, sgn = assembly_indices(m, N)
        # Bl_j = Bu_j^T: its entries are read from Bu, so Bl itself is never written
        lo, L = nBd + nBu, m - 1
        inbl = (src >= lo) & (src < lo + nBu)
        k = src[inbl] - lo
        ab, j = np.divmod(k, L)
        a, b = np.divmod(ab, 2)
        src[inbl] = nBd + (2 * b + a) * L + j
        self._asm_src, self._asm_dst, self._asm_sgn = src, dst, sgn
        self._asm_step: tuple | None = None  # the same with the Dirichlet rows (stepping)
        self._asm_w = np.empty(self._asm_src.size)
        self._band_size = nd * NB
        self._dense_i, self._dense_j, self._dense_src = dense_indices(nd)
        self._ab = np.zeros(self._band_size)  # the last assembled band (flat abT)

    def _init_dirichlet(self, drow_idx: np.ndarray, ddiag_idx: np.ndarray) -> None:
        """The assembly for a step with the driven DoFs' rows made identity rows (deviation 5):
        no contributions to those rows, and 1.0 (the last entry of _Ball) on their diagonal.
        The other entries are the same sums in the same order."""
        keep = ~np.isin(self._asm_dst, drow_idx)
        one = np.full(ddiag_idx.size, self._Ball.size - 1)
        src = np.concatenate([self._asm_src[keep], one])
        dst = np.concatenate([self._asm_dst[keep], ddiag_idx])
        sgn = np.concatenate([self._asm_sgn[keep], np.ones(ddiag_idx.size)])
        self._asm_step = (src, dst, sgn, np.empty(src.size))

    def _ensure_geometry(self) -> None:
        if not self._geom_valid:
            np.subtract(self._S1, self._S0, self._D)
            lens = self._l
            np.hypot(self._Dx, self._Dy, lens)
            self._lmax, self._lmin = np.maximum.reduce(lens), np.minimum.reduce(lens)
            self._geom_valid = True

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
                np.array([[cc], [cc * self._klls], [cc * self.k_d]]),
            )
            self._consts_cache[key] = out
        if self._cm_set != cm:
            self._Bm[:] = cm * np.repeat(self.masses, 2)
            self._cm_set = cm
        return out

    def _kernel(
        self,
        cm: float,
        cv: float,
        cc: float,
        hs: float,
        moving: bool,
        no_compression: bool = False,
        dirichlet: bool = False,
    ) -> np.ndarray:
        """At the current (_S, _V) and clamp directions, assemble

        - the band matrix cm M + cv (-df/dv) + cc (-df/dc) (point-block pentadiagonal, no
          Dirichlet rows yet), returned flat in LAPACK order (:mod:`.band`);
        - the right-hand side -D^T [hs dE/dd + B w] into _bvec (interleaved), B the segment-space
          matrix above and w = D v. For a step, (cm, cv, cc, hs) = (1, h, h^2, h), that is
          b = h f + h^2 (df/dc) v (eq. 19 at c(t), external force not included); for
          (0, 1, 0, 1) it is the internal force f; for (0, 0, 1, 1), -dE/dc and the Hessian.

        ``moving=False`` drops the velocity terms (v = 0). ``no_compression=True`` (Newton
        directions only, never the dynamics) replaces the negative transverse stiffness t/l of
        compressed springs by 0 in the matrix. ``dirichlet=True`` (a step, after
        :meth:`_init_dirichlet`) makes the driven DoFs' rows identity rows.
        """
        kthc, kllsc, kdc, cvkd, mcc, mkintc, kj1c, kj0c, ilk = self._consts(cm, cv, cc)
        self._segment_forces()
        self._segment_blocks(cc, kthc, kllsc, kdc, cvkd, mcc, mkintc, moving, no_compression, ilk)
        self._segment_rhs(hs, cc, kj1c, kj0c, moving)
        # band matrix cm M + D^T B D
        if dirichlet:
            src, dst, sgn, w = self._asm_step
        else:
            src, dst, sgn, w = self._asm_src, self._asm_dst, self._asm_sgn, self._asm_w
        self._Ball.take(src, out=w)
        np.multiply(w, sgn, w)
        ab = np.bincount(dst, w, self._band_size)
        self._ab = ab
        return ab

    def _segment_forces(self) -> None:
        """Segment frames (1/l, 1/l^2, u = d/l, perp(u)), signed joint angles and torques
        (deviation 2), spring tensions t, and the elastic segment force dE/dd into _sel."""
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
        c0 = self._cf[0]
        sel, t2m = self._sel, self._t2m
        mul(mseg, il, c0)
        mul(u, t, sel)
        mul(P, c0, t2m)
        add(sel, t2m, sel)

    def _segment_blocks(
        self,
        cc: float,
        kthc: np.ndarray,
        kllsc: float,
        kdc: float,
        cvkd: float,
        mcc: float,
        mkintc: np.ndarray,
        moving: bool,
        no_compression: bool,
        ilk: np.ndarray,
    ) -> None:
        """The segment blocks Bd, Bu, Bl of B from the frames of :meth:`_segment_forces`; with
        ``moving``, also w = D v into _W. The coefficients are those of :meth:`_consts`."""
        mul, add, sub = np.multiply, np.add, np.subtract
        il, rho, u, P, t, mseg = self._il, self._rho, self._u, self._P, self._t, self._mseg
        _, c1, c2, c3, c4, c5, c6 = self._cf
        t2m = self._t2m
        # Bd = c2 I + c3 UU + c5 SYM + c6 UW (stretch, bending, damping; deviation 4):
        # c2 = cc (t/l + kth/l^2) + cc kd q/l, c3 = cc (k_l l_s/l - kth/l^2) - 2 cc kd q/l + cv kd,
        # c5 = -cc m/l^2, c6 = cc kd / l, with q = u.w, kth the angle stiffness of segment j.
        UU, SYM, T22, Bd = self._UU, self._SYM, self._T22, self._Bd
        u_a = self._u_a
        mul(u_a, self._u_b, UU)
        mul(u_a, self._P_b, self._UP)
        add(self._UP, self._UPt, SYM)
        ilc = self._ilc
        both = moving and kdc
        if both:  # (ilc, c3, c6) = il (cc, kllsc, kdc) in one product
            mul(il, ilk, self._ilk)
        else:
            mul(il, cc, ilc)
            mul(il, kllsc, c3)
        mul(rho, kthc, c1)
        mul(t, ilc, c2)
        if no_compression:
            np.maximum(c2, 0.0, out=c2)
        add(c2, c1, c2)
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
        if both:
            mul(W, c6, t2m)
            mul(u_a, self._t2m_b, T22)
            add(Bd, T22, Bd)
        add(self._Bd_diag, c2, self._Bd_diag)  # Bd00 and Bd11
        # Bu_j = -cc k_{j+1} gt_j gt_{j+1}^T: the joint between segments j and j+1
        Gt, Bu = self._Gt, self._Bu
        mul(P, il, Gt)
        mul(self._Gt_a, self._Gt_b, Bu)
        mul(Bu, mkintc, Bu)
        # Bl = Bu^T is read from Bu by the assembly (_init_band)

    def _segment_rhs(
        self, hs: float, cc: float, kj1c: np.ndarray, kj0c: np.ndarray, moving: bool
    ) -> None:
        """The right-hand side in segment space, hs dE/dd + B w, mapped to the points as
        -D^T of it into _bvec (via its (2, N) view _bT)."""
        mul, add, sub = np.multiply, np.add, np.subtract
        bseg = self._bseg
        mul(self._sel, hs, bseg)
        if moving:
            r, T22, Gt, W, t2m = self._r, self._T22, self._Gt, self._W, self._t2m
            mul(self._Bd, self._W_b, T22)
            add(self._T22_0, self._T22_1, r)
            add(bseg, r, bseg)
            if cc:
                z, c0 = self._z, self._cf[0]
                mul(Gt, W, t2m)
                add(self._t2m0, self._t2m1, self._om)  # segment angular rates
                mul(kj1c, self._ome2, z)
                mul(kj0c, self._ome0, c0)
                add(z, c0, z)
                mul(Gt, z, r)
                sub(bseg, r, bseg)
        sub(self._bsegp1, self._bsegp0, self._bT)

    def _dense(self, ab: np.ndarray) -> np.ndarray:
        A = np.zeros((self._nd, self._nd))
        A[self._dense_i, self._dense_j] = ab[self._dense_src]
        return A
