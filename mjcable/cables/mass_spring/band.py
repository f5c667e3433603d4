"""LAPACK band storage of the 2N x 2N system and the index maps into it.

The DoFs are ordered (x_1, y_1, x_2, y_2, ...); point blocks i +- 2 couple, so the matrix has
:data:`BW` = 5 scalar diagonals on each side. It is kept as the flat C-ordered (nd, nb) array
abT with abT[j, 2 BW + i - j] = A[i, j], i.e. dgbsv's (nb, nd) Fortran-ordered AB with room for
the LU fill-in (nb = 3 BW + 1 = 2 kl + ku + 1).
"""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import as_strided

#: Band half-width in scalar DoFs: point blocks i +- 2 of 2x2 blocks.
BW = 5
#: Rows of LAPACK dgbsv band storage: 2 kl + ku + 1.
NB = 3 * BW + 1


def band_index(i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Flat index of A[i, j] in abT."""
    return j * NB + 2 * BW + i - j


def assembly_indices(m: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(src, dst, sgn) such that ``bincount(dst, sgn * B_all[src], nd * NB)`` is the band of
    cm M + D^T B D, for the segment-space matrix stored flat as
    [Bd (2,2,m) | Bu (2,2,m-1) | Bl (2,2,m-1) | cm M (2N)] (m = N - 1 segments)."""
    nBd, nBu = 4 * m, 4 * (m - 1)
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
                        dst.append(band_index(rows, cols))
                        sgn.append(np.full(length, sp * sq))

    jm = np.arange(m)
    contrib(0, m, jm, jm)
    contrib(nBd, m - 1, jm[:-1], jm[:-1] + 1)
    contrib(nBd + nBu, m - 1, jm[:-1] + 1, jm[:-1])
    dofs = np.arange(2 * n)
    src.append(nBd + 2 * nBu + dofs)
    dst.append(band_index(dofs, dofs))
    sgn.append(np.ones(2 * n))
    return np.concatenate(src), np.concatenate(dst), np.concatenate(sgn)


def dense_indices(nd: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(i, j, src) of every in-band entry: A[i, j] = abT[src]."""
    dofs = np.arange(nd)
    di = np.repeat(dofs, nd)
    dj = np.tile(dofs, nd)
    inband = np.abs(di - dj) <= BW
    di, dj = di[inband], dj[inband]
    return di, dj, band_index(di, dj)


def dirichlet_indices(ddofs: np.ndarray, nd: int) -> tuple[np.ndarray, np.ndarray]:
    """(all in-band entries of the rows ``ddofs``, their diagonal entries) in abT: the rows made
    identity rows for the driven DoFs (deviation 5)."""
    rr, cc = [], []
    for i in ddofs:
        for j in range(max(0, i - BW), min(nd, i + BW + 1)):
            rr.append(i)
            cc.append(j)
    return band_index(np.array(rr), np.array(cc)), band_index(ddofs, ddofs)


def matvec_buffers(nd: int) -> tuple[np.ndarray, np.ndarray]:
    """(Zmid, Zdiag) for A x as a strided diagonal sum: with Zmid = abT[:, BW:] * x[:, None]
    (A[j + k - BW, j] x_j at [j, k]), Zdiag.sum(axis=1) is A x."""
    Zpad = np.zeros((nd + 2 * BW, 2 * BW + 1))
    isz = Zpad.itemsize
    rs = Zpad.strides[0]
    Zdiag = as_strided(
        Zpad[2 * BW :], shape=(nd, 2 * BW + 1), strides=(rs, isz - rs), writeable=False
    )
    return Zpad[BW : BW + nd], Zdiag
