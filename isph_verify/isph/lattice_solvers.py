"""Exact fast solvers for the constant PPE matrices of the frozen lattice (h = dx).

On the regular lattice with constant density every row of [16] carries the same stencil, and
the wall-pressure methods only decide how the stencil is closed at the boundary. With a stencil
that reaches one layer (h = dx):

* Methods 2 and 3 drop the explicit columns (walls, resp. dummies): zero values one layer
  outside the unknowns, the odd reflection of the sine transform DST-I;
* Method 1 folds each dummy onto its wall particle: p(-1) = p(0), the half-sample even
  reflection of the cosine transform DCT-II (the constant is its zero mode).

So the matrices are diagonalised exactly by 2-D transforms (``scipy.fft``), and a solve costs
two transforms instead of a sparse LU. Every solver checks itself on a random vector when it is
built and reports ``NotDiagonal`` otherwise, so callers fall back to LU (h = 1.2 dx, other
kernels). The gauge row (P_g = 0) is a rank-one change, handled exactly.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.fft import dctn, dstn, idctn, idstn

from ..threads import fft_workers


class NotDiagonal(Exception):
    """The matrix is not diagonalised by the transform (wider stencil, irregular closure)."""


def stencil_symbol(off: np.ndarray, weights: np.ndarray, ti: np.ndarray, tj: np.ndarray):
    """The eigenvalues sum_o w_o cos(o_i t_i) cos(o_j t_j) of a symmetric stencil (offsets
    ``off`` (k, 2), ``weights`` (k,)) at the transform's angles, indexed [i mode, j mode]: a
    loop over the stencil's entries (<= 25), not over particles."""
    lam = np.zeros((len(ti), len(tj)))
    for (oi, oj), w in zip(off, weights):
        lam += w * np.cos(oi * ti)[:, None] * np.cos(oj * tj)[None, :]
    return lam


def central_stencil(A: sp.csr_matrix, ij: np.ndarray):
    """(offsets (k, 2), weights (k,)) of the row of A at the unknown nearest the centre of its
    lattice (indices ``ij`` from 0): the interior stencil the transform solvers diagonalise."""
    Mi, Mj = ij.max(axis=0) + 1
    c = int(np.argmin(np.abs(ij[:, 0] - Mi // 2) + np.abs(ij[:, 1] - Mj // 2)))
    row = A[c]
    return ij[row.indices] - ij[c], row.data


def self_check(A: sp.csr_matrix, solve, singular: bool, check_tol: float) -> None:
    """``NotDiagonal`` unless ``solve`` inverts A on a seeded random vector (zero mean for a
    singular A) to the relative residual ``check_tol``: every transform solver's own test."""
    b = np.random.default_rng(1).standard_normal(A.shape[0])
    if singular:
        b -= b.mean()
    err = np.linalg.norm(A @ solve(b) - b) / np.linalg.norm(b)
    if not err < check_tol:
        raise NotDiagonal(f"self-check residual {err:.2e}")


class TransformSolver:
    """Solve A x = b for A diagonal in the 2-D DST-I (``kind='dst'``) or DCT-II (``'dct'``)
    basis of the lattice holding the unknowns (lattice indices ``ij``)."""

    def __init__(self, A: sp.csr_matrix, ij: np.ndarray, kind: str, check_tol: float = 1e-9):
        ij = ij - ij.min(axis=0)
        self.shape = tuple(ij.max(axis=0) + 1)  # (Mi, Mj)
        Mi, Mj = self.shape
        if Mi * Mj != A.shape[0]:
            raise NotDiagonal("unknowns do not fill a rectangle")
        self.flat = ij[:, 0] * Mj + ij[:, 1]  # grid position of unknown k
        self.kind = kind
        off, weights = central_stencil(A, ij)
        lam = stencil_symbol(off, weights, self._angles(Mi), self._angles(Mj))
        self.singular = kind == "dct"
        if self.singular:
            lam[0, 0] = np.inf  # the constant: dropped (zero-mean solution)
        if np.any(lam == 0.0):
            raise NotDiagonal("zero eigenvalue")
        self.lam = lam
        self_check(A, self.solve, self.singular, check_tol)

    def _angles(self, m):
        if self.kind == "dst":
            return np.arange(1, m + 1) * np.pi / (m + 1)
        return np.arange(m) * np.pi / m

    def solve(self, b: np.ndarray) -> np.ndarray:
        g = np.empty(self.shape[0] * self.shape[1])
        g[self.flat] = b
        g = g.reshape(self.shape)
        w = fft_workers(g.size)
        if self.kind == "dst":
            x = idstn(dstn(g, type=1, workers=w) / self.lam, type=1, workers=w)
        else:
            x = dctn(g, type=2, norm="ortho", workers=w) / self.lam
            x = idctn(x, type=2, norm="ortho", workers=w)
        return x.ravel()[self.flat]


def gauged_solver(A: sp.csr_matrix, gauge: int, ij: np.ndarray | None, kind: str | None):
    """A solver for A with row ``gauge`` replaced by P_gauge = b_gauge (``gauge=None``: A as
    it is, which must be regular).

    Tries the exact transform solver; otherwise a sparse LU of the gauged matrix (ordering
    MMD on A^T + A: the PPE matrices are structurally symmetric; measured 1.5x faster
    solves than COLAMD at 100 x 100). Returns (solve, name).
    """
    if ij is not None and kind is not None:
        ts, name = _transform_solver(A, ij, kind)
        if ts is not None and gauge is None:
            if ts.singular:
                raise ValueError("gauge: a singular matrix needs a gauge row")
            return ts.solve, name
        if ts is not None and ts.singular:

            def solve(b):  # compatible right-hand side: the gauge row absorbs the mean
                bt = b.copy()
                bt[gauge] = 0.0
                bt[gauge] = -bt.sum()
                y = ts.solve(bt)
                return y - (y[gauge] - b[gauge])

            return solve, name
        if ts is not None:
            # Sherman-Morrison for the replaced row: A' = A + e_g w^T, w = e_g - A^T e_g
            w = -A[gauge].toarray().ravel()
            w[gauge] += 1.0
            e = np.zeros(A.shape[0])
            e[gauge] = 1.0
            z = ts.solve(e)
            denom = 1.0 + w @ z

            def solve(b):
                y = ts.solve(b)
                return y - z * ((w @ y) / denom)

            return solve, name
    Ag = A
    if gauge is not None:
        keep = np.ones(A.shape[0])
        keep[gauge] = 0.0
        Ag = sp.diags(keep) @ A + sp.csr_matrix(([1.0], ([gauge], [gauge])), shape=A.shape)
    lu = spla.splu(Ag.tocsc(), permc_spec="MMD_AT_PLUS_A")
    return lu.solve, "sparse-lu"


def _transform_solver(A: sp.csr_matrix, ij: np.ndarray, kind: str):
    """(solver, name) of the exact transform solve of A, or (None, "") when A is not
    diagonal in it. A grid with a slow length is embedded in a fast one: the DCT-II's by
    ``cosine_embedding`` ("dct-embedded"), the DST-I's by ``EmbeddedSineSolver``
    ("dst-embedded"), which also inverts a stencil wider than one layer exactly."""
    if kind == "dst":
        n = int(ij[:, 0].max() - ij[:, 0].min() + 1)
        order = [
            (lambda: EmbeddedSineSolver(A, ij), "dst-embedded"),
            (lambda: TransformSolver(A, ij, kind), "dst-transform"),
        ]
        if not needs_embedding(n):
            order = order[::-1]  # a fast length: the plain transform first, then the embedding
        for make, name in order:
            try:
                return make(), name
            except NotDiagonal:
                continue
        return None, ""
    if kind == "dct":
        from .cosine_embedding import EmbeddedCosineSolver, slow_cosine_length

        shape = ij.max(axis=0) - ij.min(axis=0) + 1
        if any(slow_cosine_length(int(m)) for m in shape):
            try:
                return EmbeddedCosineSolver(A, ij), "dct-embedded"
            except NotDiagonal:
                pass  # the plain transform's own check decides
    try:
        return TransformSolver(A, ij, kind), f"{kind}-transform"
    except NotDiagonal:
        return None, ""


def _largest_prime_factor(m: int) -> int:
    p, big = 2, 1
    while p * p <= m:
        while m % p == 0:
            m //= p
            big = p
        p += 1
    return max(big, m)


def fast_dst_length(n: int) -> int:
    """The smallest n' >= n whose DST-I length 2 (n' + 1) is 5-smooth (``next_fast_len``)."""
    from scipy.fft import next_fast_len

    L = next_fast_len(2 * (n + 1), real=True)
    while L % 2:
        L = next_fast_len(L + 1, real=True)
    return L // 2 - 1


def needs_embedding(n: int) -> bool:
    """True when a DST-I of length n is slow: n + 1 has a prime factor > 13, so pocketfft
    falls back to Bluestein's algorithm (measured 4-6x a 5-smooth length at n = 400)."""
    return n >= 16 and _largest_prime_factor(n + 1) > 13


class EmbeddedDirichletInverse:
    """Exact inverse of a 2-D stencil operator of reach r on an n x n grid with zero values
    everywhere outside it, by the sine transform of a larger m x m grid whose length factors
    well and a capacitance correction (Buzbee, Dorr, George & Golub, SIAM J. Numer. Anal. 8,
    1971; Proskurowski & Widlund, Math. Comp. 30, 1976).

    The n x n grid Omega is the block [o, o + n)^2 of the big grid, o = r - 1, so that its
    stencil reaches at most the big grid's own zero layer at index -1 (the odd reflection of
    DST-I) on the near sides. With the operator B of the big grid diagonal in DST-I, the
    operator on Omega is the principal block of B, so u = A^-1 f is the restriction of
    u' = B^-1 (f + R^T s), where the sources s on the band Gamma of big-grid points outside
    Omega that its stencil reaches make u' vanish there: C s = -R B^-1 f, with the capacitance
    matrix C = R B^-1 R^T. Gamma is a union of grid lines (2 r - 1 rows and as many columns,
    fewer when m = n + 2 r - 2), so C is formed in closed form from the eigenvectors (O(m^3),
    no solves) and factorised once.

    A solve costs one forward and one inverse 2-D transform on the big grid: R B^-1 f is
    evaluated on the lines from the spectral coefficients, and the transform of R^T s (a
    field on a few lines) is a sum of outer products, both O(m^2) per line.

    Parameters
    ----------
    lam_of : callable
        ``lam_of(theta_rows, theta_cols) -> (m, m) eigenvalues`` of the stencil at the sine
        angles k pi / (m + 1), k = 1..m (the same symbol as on the small grid).
    n : int
        Size of the grid holding the unknowns.
    m : int, optional
        Size of the big grid (default: ``fast_dst_length(n + 2 r - 2)``, at least n + 1).
    reach : int, optional
        Largest |offset| of the stencil along either axis (1: 9 points; 2: up to 25).
    """

    def __init__(self, lam_of, n: int, m: int | None = None, reach: int = 1):
        r = int(reach)
        o = r - 1
        m = fast_dst_length(max(n + 1, n + 2 * r - 2)) if m is None else m
        if m < n + 2 * r - 2:
            raise ValueError(f"big grid {m} too small for n = {n}, reach {r}")
        far = min(r, m - o - n)  # far band; m - o - n = r - 1: the zero layer at m closes it
        self.n, self.m, self.o = n, m, o
        self.rows = np.r_[0:o, o + n : o + n + far]  # horizontal lines of Gamma (big rows)
        self.cols = self.rows.copy()  # vertical lines (big columns), rows o .. o + n - 1
        self.w = o + n + far  # the horizontal lines span columns 0 .. w - 1 (they hold corners)
        theta = np.arange(1, m + 1) * np.pi / (m + 1)
        self.lam = lam_of(theta, theta)
        k = np.arange(1, m + 1)
        S = np.sqrt(2.0 / (m + 1)) * np.sin(np.outer(k, k) * np.pi / (m + 1))  # symmetric
        self.S = S
        Minv = 1.0 / self.lam  # [row mode, column mode]
        self.Minv = Minv
        C = self._capacitance()
        self._factor = _definite_factor(C) if C.size else None

    def _capacitance(self) -> np.ndarray:
        """C = R B^-1 R^T on the lines of Gamma, B^-1[(i, j), (i', j')] =
        sum_kl S[i, k] S[j, l] Minv[k, l] S[i', k] S[j', l]. Each product with S along a
        whole axis is a DST-I (S is the orthonormal DST-I matrix), so a block costs
        O(m^2 log m) instead of the O(m^3) of the dense products (those took 1.6 s at
        N = 1000, reach 2; the same matrix to 1e-14, tests/test_embedding.py)."""
        from scipy.fft import dst

        n, m, o, w, S, Minv = self.n, self.m, self.o, self.w, self.S, self.Minv
        A, B = self.rows, self.cols
        SA, SB = S[A], S[B]  # [line, mode]
        workers = fft_workers(m * m)

        def times_S(X, axis):  # S applied along ``axis`` (the transform of that index)
            return dst(X, type=1, norm="ortho", axis=axis, workers=workers)

        # rows a, b: sum_l S[j, l] g[a, b, l] S[j', l], g = sum_k S[a, k] S[b, k] Minv[k, l]
        g = (SA[:, None, :] * SA[None, :, :]) @ Minv  # [a, b, column mode]
        C_HH = times_S(S[:w] * g[:, :, None, :], -1)[..., :w].transpose(0, 2, 1, 3)
        hh = (SB[:, None, :] * SB[None, :, :]) @ Minv.T  # [a, b, row mode]: column lines
        Sn = S[o : o + n]
        C_VV = times_S(Sn * hh[:, :, None, :], -1)[..., o : o + n].transpose(0, 2, 1, 3)
        # (row a, column j) with (row i, column b): sum_k S[i, k] S[a, k] X_b[k, j],
        # X_b[k, j] = sum_l Minv[k, l] S[b, l] S[l, j]
        X = times_S(Minv[None, :, :] * SB[:, None, :], -1)[..., :w]  # [b, k, j]
        Y = times_S(SA[:, None, :, None] * X[None], 2)[:, :, o : o + n, :]  # [a, b, i, j]
        C_HV = Y.transpose(0, 3, 1, 2)  # [a, j, b, i]
        nh = len(A) * w  # the blocks copied into place (np.block: 0.8 s at N = 1000)
        C = np.empty((nh + len(B) * n,) * 2)
        C[:nh, :nh].reshape(C_HH.shape, copy=False)[...] = C_HH  # views: never a copy
        C[nh:, nh:].reshape(C_VV.shape, copy=False)[...] = C_VV
        C[:nh, nh:].reshape(C_HV.shape, copy=False)[...] = C_HV
        C[nh:, :nh] = C[:nh, nh:].T
        return C

    def solve(self, f: np.ndarray) -> np.ndarray:
        """u with A u = f for f of shape (..., n, n) (grid [row, column])."""
        n, m, o, w = self.n, self.m, self.o, self.w
        S, A, B = self.S, self.rows, self.cols
        lead = f.shape[:-2]
        F = np.zeros(lead + (m, m))
        F[..., o : o + n, o : o + n] = f
        workers = fft_workers(F.size)
        Y = dstn(F, type=1, axes=(-2, -1), norm="ortho", overwrite_x=True, workers=workers)
        Y *= self.Minv
        if self._factor is not None:
            # B^-1 f on Gamma: rows A (columns < w), then columns B (rows o .. o + n - 1)
            yH = S[A] @ Y @ S[:, :w]
            yV = S[o : o + n] @ (Y @ S[:, B])
            rhs = np.concatenate(
                [yH.reshape(lead + (-1,)), np.swapaxes(yV, -1, -2).reshape(lead + (-1,))], -1
            )
            # the factors were formed here from finite eigenvalues: no finiteness scan per call
            # (it cost 1 ms of 3.6 at N = 400)
            rhs = rhs.reshape(-1, rhs.shape[-1]).T
            s = -self._factor(rhs).T.reshape(lead + (-1,))
            sH = s[..., : len(A) * w].reshape(lead + (len(A), w))
            sV = s[..., len(A) * w :].reshape(lead + (len(B), n))
            # transform of R^T s (the field sH on rows A, sV^T on columns B) as one product
            # of rank len(A) + len(B): [S[:, A], S[:, rows] sV^T] [sH S[:w]; S[B]], then
            # Y += G * Minv in place (one m x m temporary instead of three passes of two)
            P = np.concatenate(
                [
                    np.broadcast_to(S[:, A], lead + S[:, A].shape),
                    S[:, o : o + n] @ np.swapaxes(sV, -1, -2),
                ],
                -1,
            )
            Q = np.concatenate([sH @ S[:w], np.broadcast_to(S[B], lead + S[B].shape)], -2)
            G = np.matmul(P, Q)
            G *= self.Minv
            Y += G
        return dstn(Y, type=1, axes=(-2, -1), norm="ortho", overwrite_x=True, workers=workers)[
            ..., o : o + n, o : o + n
        ]


def _definite_factor(C: np.ndarray):
    """``solve(rhs) = C^-1 rhs`` for the symmetric capacitance matrix C: Cholesky of -C or C
    when C is definite (B^-1 of a negative definite stencil, the viscous block: half the
    flops of LU), else LU. Definiteness is not assumed: a failed Cholesky falls back."""
    from scipy.linalg import LinAlgError, cho_factor, cho_solve, lu_factor, lu_solve

    diag = np.diagonal(C)
    sign = -1.0 if np.all(diag < 0) else 1.0 if np.all(diag > 0) else 0.0
    if sign != 0.0:
        try:
            cf = cho_factor(sign * C, check_finite=False)
        except LinAlgError:
            pass
        else:
            return lambda rhs: sign * cho_solve(cf, rhs, check_finite=False)
    lu = lu_factor(C, check_finite=False)
    return lambda rhs: lu_solve(lu, rhs, check_finite=False)


class EmbeddedSineSolver:
    """A x = b for the A of Methods 2 and 3 on the lattice (the stencil with zero values
    outside the unknowns: DST-I-diagonal at one layer) by the capacitance-embedded inverse of
    its stencil (``EmbeddedDirichletInverse``), for a square grid whose DST-I length is slow
    (measured at 100 x 100: 0.44 ms a solve against the plain pair's 1.41 ms; 400 x 400:
    6.7 against 27 ms) or a stencil of reach 2, which the plain transform cannot invert. The
    interface of ``TransformSolver``; it checks itself against A when built."""

    singular = False

    def __init__(self, A: sp.csr_matrix, ij: np.ndarray, check_tol: float = 1e-9):
        ij = ij - ij.min(axis=0)
        Mi, Mj = (int(v) for v in ij.max(axis=0) + 1)
        if Mi != Mj or Mi * Mj != A.shape[0]:
            raise NotDiagonal("the embedding needs a square grid of unknowns")
        self.n = n = Mi
        self.shape = (n, n)
        self.flat = ij[:, 0] * n + ij[:, 1]
        A = sp.csr_matrix(A)
        off, weights = central_stencil(A, ij)
        reach = int(np.abs(off).max())
        if not 1 <= reach <= 2 or n < 2 * reach + 2:
            raise NotDiagonal("stencil reach outside 1..2, or too few unknowns")
        self.inv = EmbeddedDirichletInverse(
            lambda tr, tc: stencil_symbol(off, weights, tr, tc), n, reach=reach
        )
        self_check(A, self.solve, False, check_tol)

    def solve(self, b: np.ndarray) -> np.ndarray:
        g = np.empty(self.n * self.n)
        g[self.flat] = b
        return self.inv.solve(g.reshape(self.n, self.n)).ravel()[self.flat]
