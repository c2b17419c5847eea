"""Exact solve of the cosine-diagonal PPE (Method 1 on the lattice) when its grid length is
slow for the DCT-II: the grid embedded in one of a fast length, with a capacitance correction.

The Method 1 PPE matrix A on the Mi x Mj grid of fluid and wall particles is the 9-point
stencil closed by the half-sample even reflection (each dummy folded onto its wall
particle, p(-1) = p(0), p(M) = p(M - 1)): diagonal in the 2-D DCT-II of that grid
(``lattice_solvers.TransformSolver``). A length with a large prime factor is slow for
pocketfft: 202 = 2 x 101 (N = 200) goes to Bluestein's algorithm, measured 2.8 ms a
transform pair against 1.1 ms at 210 (the whole embedded solve 1.4-1.6 ms against the plain
one's 2.2 ms; at N = 400, 402 = 2 x 3 x 67: 5.4 against 9.0 ms).

Here the grid is the corner block of a Bi x Bj grid B of a fast length along each slow axis,
carrying the same stencil with the same reflection at its own edges, so its operator (also
called B) is diagonal in the big grid's DCT-II. The near edges coincide with A's. Along a far
edge the rows of A fold the first line outside onto the last line inside; B's rows read that
line instead. So u = A^-1 f is the restriction of u' = B^+ (f + R^T s), where the sources s on
the set Gamma of the first line outside each embedded far edge (and the corner beyond both)
make u' equal its mirror image there: u'(Mi, j) = u'(Mi - 1, j), u'(i, Mj) = u'(i, Mj - 1),
u'(Mi, Mj) = u'(Mi - 1, Mj - 1). Then every row of B on the small grid reads the values A's
row reads, B u' = f there, and the restriction solves A u = f (B's constant null space: the
pseudo-inverse B^+ drops the constant, and a compatible f makes the sources' sum vanish,
because A's range is orthogonal to the constants; Buzbee, Dorr, George & Golub, SIAM J.
Numer. Anal. 8, 1971, for the capacitance method with Dirichlet data, which
``lattice_solvers.EmbeddedDirichletInverse`` implements for the viscous block).

The capacitance matrix C (|Gamma|^2: 2 M + 1 at most) is formed in closed form from the
DCT matrices and the eigenvalues (``_capacitance``) and inverted once. A solve then costs
the big grid's forward and inverse DCT-II, the four lines of B^+ f that the mirror
conditions read (evaluated from the spectral coefficients, O(M^2)) and a rank-3 update of
the coefficients. The solver checks itself against A when built (``NotDiagonal``
otherwise), as the plain transform solver does.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.fft import dct, dctn, idctn, next_fast_len

from ..threads import fft_workers
from .lattice_solvers import (
    NotDiagonal,
    _largest_prime_factor,
    central_stencil,
    self_check,
    stencil_symbol,
)

# a DCT-II length whose largest prime factor exceeds this is embedded. Measured, a transform
# pair against the next fast length: 202 (101) 2.8 / 1.1 ms, 302 (151) 9.8 / 2.3 ms, 141 (47)
# 0.44 / 0.19 ms, 122 (61) 0.45 / 0.16 ms, but 102 (17) 0.27 ms plain against 0.31-0.35 ms
# embedded (the capacitance work costs more than the length saves) and 152 (19) 0.31 / 0.24 ms
SLOW_FACTOR = 31


def slow_cosine_length(m: int) -> bool:
    """A DCT-II of length m is slow enough to embed (``SLOW_FACTOR``)."""
    return m >= 16 and _largest_prime_factor(m) > SLOW_FACTOR


def fast_cosine_length(m: int) -> int:
    """The big grid's length for an embedded axis: the first 11-smooth length beyond m (one
    line outside is needed; ``scipy.fft.next_fast_len``)."""
    return int(next_fast_len(m + 1))


class EmbeddedCosineSolver:
    """A particular solution u of A u = b (b with zero sum) for the cosine-diagonal A of the
    lattice holding the unknowns at indices ``ij``; the interface of ``TransformSolver``
    (``solve``, ``singular``, ``shape``), built only where an axis is slow.

    Parameters
    ----------
    A : scipy.sparse matrix
        The PPE matrix with constant null space (before the gauge row is set).
    ij : (n, 2) int array
        Lattice indices of the unknowns (a full rectangle).
    check_tol : float
        Relative residual the self-check must reach (as ``TransformSolver``).

    Raises
    ------
    NotDiagonal
        The stencil reaches beyond one layer, the unknowns do not fill a rectangle, or the
        self-check fails.
    """

    singular = True

    def __init__(self, A: sp.csr_matrix, ij: np.ndarray, check_tol: float = 1e-9):
        ij = ij - ij.min(axis=0)
        self.shape = tuple(int(v) for v in ij.max(axis=0) + 1)
        Mi, Mj = self.shape
        if Mi * Mj != A.shape[0]:
            raise NotDiagonal("unknowns do not fill a rectangle")
        A = sp.csr_matrix(A)
        off, weights = central_stencil(A, ij)
        if np.abs(off).max() > 1:
            raise NotDiagonal("the mirror lines assume a stencil of one layer")
        self.big = tuple(fast_cosine_length(m) if slow_cosine_length(m) else m for m in (Mi, Mj))
        Bi, Bj = self.big
        lam = stencil_symbol(off, weights, np.arange(Bi) * np.pi / Bi, np.arange(Bj) * np.pi / Bj)
        lam[0, 0] = np.inf  # the constant: dropped (B^+)
        if np.any(lam == 0.0):
            raise NotDiagonal("zero eigenvalue")
        self.lam_inv = 1.0 / lam
        self.flat = ij[:, 0] * Bj + ij[:, 1]  # position of unknown k in the big grid
        # the orthonormal DCT-II matrices (x_hat = C x) of each axis
        self.Ci = dct(np.eye(Bi), type=2, norm="ortho", axis=0)
        self.Cj = dct(np.eye(Bj), type=2, norm="ortho", axis=0)
        # Gamma: the row line i = Mi, the column line j = Mj, the corner; each point's mirror
        gi, gj, mi, mj = [], [], [], []
        if Bi > Mi:
            gi += [Mi] * Mj
            gj += list(range(Mj))
            mi += [Mi - 1] * Mj
            mj += list(range(Mj))
        if Bj > Mj:
            gi += list(range(Mi))
            gj += [Mj] * Mi
            mi += list(range(Mi))
            mj += [Mj - 1] * Mi
        if Bi > Mi and Bj > Mj:
            gi, gj, mi, mj = gi + [Mi], gj + [Mj], mi + [Mi - 1], mj + [Mj - 1]
        self.rows_on = Bi > Mi
        self.cols_on = Bj > Mj
        self.gamma = (np.array(gi, dtype=np.intp), np.array(gj, dtype=np.intp))
        self.mirror = (np.array(mi, dtype=np.intp), np.array(mj, dtype=np.intp))
        k = len(gi)
        # C^-1 itself (|Gamma| <= 2 M + 1: 1.3 MB at N = 200): one product a solve
        self._cinv = np.linalg.inv(self._capacitance(k)) if k else None
        # the lines the mirror conditions read, as contiguous blocks of the DCT matrices
        self._ci_rows = np.ascontiguousarray(self.Ci[:, [Mi, Mi - 1]].T) if self.rows_on else None
        self._cj_cols = np.ascontiguousarray(self.Cj[:, [Mj, Mj - 1]]) if self.cols_on else None
        self._ci_in = np.ascontiguousarray(self.Ci[:, :Mi])
        self._cj_in = np.ascontiguousarray(self.Cj[:, :Mj])
        self_check(A, self.solve, True, check_tol)

    def _capacitance(self, k: int) -> np.ndarray:
        """C[p, q] = (B^+ e_q)(gamma_p) - (B^+ e_q)(mirror_p) in closed form.

        B^+[(i, j), (i', j')] = sum_kl Ci[k, i] Cj[l, j] L[k, l] Ci[k, i'] Cj[l, j'] with
        L = lam^+; between two points of the row line the sum over k is a vector over the
        column modes (alpha), between two of the column line the sum over l one over the row
        modes (beta), and the cross blocks sum one index against a product of the other, so
        every block is an O(M^3) matrix product (N = 1000: about 1 s), not |Gamma| solves."""
        Mi, Mj = self.shape
        Ci, Cj, L = self.Ci, self.Cj, self.lam_inv
        ci_in, cj_in = Ci[:, :Mi], Cj[:, :Mj]

        def alpha(a, a2):  # sum_k Ci[k, a] Ci[k, a2] L[k, l], over l
            return (Ci[:, a] * Ci[:, a2]) @ L

        def beta(b, b2):  # sum_l Cj[l, b] Cj[l, b2] L[k, l], over k
            return L @ (Cj[:, b] * Cj[:, b2])

        rows, cols = self.rows_on, self.cols_on
        blocks: list[list[np.ndarray]] = []
        if rows:  # p on the row line (Mi, j) minus its mirror (Mi - 1, j)
            da = alpha(Mi, Mi) - alpha(Mi - 1, Mi)
            line = [cj_in.T @ (da[:, None] * cj_in)]
            if cols:  # q = (i', Mj): sum_k dCi[k] X[k, j] Ci[k, i']
                X = L @ (Cj[:, Mj][:, None] * cj_in)
                dci = Ci[:, Mi] - Ci[:, Mi - 1]
                line.append((dci[:, None] * X).T @ ci_in)
                line.append((cj_in.T @ (Cj[:, Mj] * da))[:, None])  # q = the corner
            blocks.append(line)
        if cols:  # p on the column line (i, Mj) minus its mirror (i, Mj - 1)
            db = beta(Mj, Mj) - beta(Mj - 1, Mj)
            line = []
            if rows:  # q = (Mi, j'): sum_l dCj[l] Z[l, i] Cj[l, j']
                Z = L.T @ (Ci[:, Mi][:, None] * ci_in)
                dcj = Cj[:, Mj] - Cj[:, Mj - 1]
                line.append((dcj[:, None] * Z).T @ cj_in)
            line.append(ci_in.T @ (db[:, None] * ci_in))
            if rows:
                line.append((ci_in.T @ (Ci[:, Mi] * db))[:, None])  # q = the corner
            blocks.append(line)
        if rows and cols:  # p = the corner (Mi, Mj) minus (Mi - 1, Mj - 1)
            a1, a0 = alpha(Mi, Mi), alpha(Mi - 1, Mi)
            to_row = cj_in.T @ (Cj[:, Mj] * a1 - Cj[:, Mj - 1] * a0)
            b1, b0 = beta(Mj, Mj), beta(Mj - 1, Mj)
            to_col = ci_in.T @ (Ci[:, Mi] * b1 - Ci[:, Mi - 1] * b0)
            corner = Cj[:, Mj] @ (Cj[:, Mj] * a1) - Cj[:, Mj - 1] @ (Cj[:, Mj] * a0)
            blocks.append([to_row[None, :], to_col[None, :], np.array([[corner]])])
        C = np.block(blocks)
        assert C.shape == (k, k)
        return C

    def solve(self, b: np.ndarray) -> np.ndarray:
        """A particular solution of A u = b (the sum of ``b`` must vanish)."""
        Mi, Mj = self.shape
        Bi, Bj = self.big
        F = np.zeros(Bi * Bj)
        F[self.flat] = b
        w = fft_workers(F.size)
        Y = dctn(F.reshape(Bi, Bj), type=2, norm="ortho", overwrite_x=True, workers=w)
        Y *= self.lam_inv
        if self._cinv is not None:
            Ci, Cj = self.Ci, self.Cj
            # B^+ b on the lines the mirror conditions read (u0 = Ci^T Y Cj)
            d = []
            if self.rows_on:
                rows_y = self._ci_rows @ Y  # rows Mi, Mi - 1 of Ci^T Y
                two = rows_y @ self._cj_in
                d.append(two[0] - two[1])
            if self.cols_on:
                two = self._ci_in.T @ (Y @ self._cj_cols)  # columns Mj, Mj - 1
                d.append(two[:, 0] - two[:, 1])
            if self.rows_on and self.cols_on:
                u = rows_y @ self._cj_cols  # (Mi, Mj), (Mi - 1, Mj - 1) on the diagonal
                d.append(np.array([u[0, 0] - u[1, 1]]))
            s = -(self._cinv @ np.concatenate(d))
            # the coefficients of R^T s, one product of rank <= 3, times lam^+, added to Y
            P, Q, at = [], [], 0
            if self.rows_on:
                P.append(Ci[:, Mi])
                Q.append(self._cj_in @ s[at : at + Mj])
                at += Mj
            if self.cols_on:
                P.append(self._ci_in @ s[at : at + Mi])
                Q.append(Cj[:, Mj])
                at += Mi
            if self.rows_on and self.cols_on:
                P.append(s[at] * Ci[:, Mi])
                Q.append(Cj[:, Mj])
            G = np.column_stack(P) @ np.vstack(Q)
            G *= self.lam_inv
            Y += G
        x = idctn(Y, type=2, norm="ortho", overwrite_x=True, workers=w)
        return x.ravel()[self.flat]
