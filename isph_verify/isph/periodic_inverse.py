"""Inverse of the viscous block V_FF on the periodic channel (periodic in x, walls in y).

The channel's fluid grid (``lattice.channel_lattice``) is N rows j = 1..N by N + 1 columns
i = 0..N, row-major (i fastest), periodic in x. On the frozen lattice V_FF (closure included)
commutes with the shift along x, so the discrete Fourier transform along x splits it into
independent N x N operators along y, one per wavenumber k:

    A_k[j, j'] = sum_di V[(i0, j), (i0 + di, j')] cos(di theta_k),   theta_k = 2 pi k / (N + 1),

read off the rows of one central column i0 (the symbol is real: the lattice stencil is
symmetric in di, so the sine part cancels; the cosine is its symmetrisation). Each A_k is
banded (the stencil's reach in y) and holds the rows next to the walls exactly as they are,
whatever the wall-velocity closure (``copy``: the stencil truncated at the fluid's edge;
``mirror``: its odd reflection), so the inverse is one real FFT pair along x and banded solves
along y: exact on the lattice for any reach (h = dx and h > dx), which the sine transform
along y (DST-I, as ``steady.viscous_inverse`` does for the cavity) is only for the 9-point
stencil with the copy closure. The banded solves are one sparse LU (SuperLU, natural order:
no fill outside the band) of the block-diagonal matrix diag(A_k), factorised once.

Off the lattice (a disordered set) the same construction from the central column's rows is a
preconditioner. Exactness is not assumed: the inverse checks itself against V_FF on a random
vector (``steady._is_inverse``) and is declared exact only then.

References: the Fourier-along-one-axis reduction of a separable-in-one-direction stencil is
the classical fast Poisson solver (Hockney, J. ACM 12, 1965; Buzbee, Golub & Nielson, SIAM J.
Numer. Anal. 7, 1970).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.fft import irfft, rfft


def supports(d) -> bool:
    """True for the channel's particle set: periodic in x only, N x (N + 1) fluid grid in the
    lattice order (fluid index (j - 1) (N + 1) + i)."""
    ps = d.ps
    if ps.period is None or ps.period[1] != 0 or ps.period[0] == 0:
        return False
    N = ps.n_side
    M = N + 1
    if d.nF != N * M or N < 3:
        return False
    ij = ps.ij[: d.nF]
    k = np.arange(d.nF)
    return bool(np.array_equal(ij[:, 0], k % M) and np.array_equal(ij[:, 1], k // M + 1))


def _central_column(d) -> sp.coo_matrix:
    """The rows of V_FF (closure included) of the fluid column i0 = (N + 1) // 2, j = 1..N."""
    N = d.ps.n_side
    M = N + 1
    rows = np.arange(N) * M + M // 2
    V = d.V[rows]
    F = V[:, : d.nF]
    if d.Q is not None:
        F = F + V[:, d.nF :] @ d.Q
    return sp.coo_matrix(F)


def _mode_bands(d):
    """Band coefficients of the y-operators A_k: (bands (nk, 2 r + 1, N), r)."""
    N = d.ps.n_side
    M = N + 1
    C = _central_column(d)
    keep = C.data != 0.0
    row, col, w = C.row[keep], C.col[keep], C.data[keep]
    i0 = M // 2
    j, jc, ic = row, col // M, col % M
    di = (ic - i0 + M // 2) % M - M // 2  # minimum image along x
    dj = jc - j
    r = int(np.abs(dj).max())
    rx = int(np.abs(di).max())
    # coefficients per (row j, band dj, x offset di): <= 49 stencil offsets, summed once
    coef = np.zeros((N, 2 * r + 1, 2 * rx + 1))
    np.add.at(coef, (j, dj + r, di + rx), w)
    theta = 2.0 * np.pi * np.arange(M // 2 + 1) / M
    cos = np.cos(np.outer(theta, np.arange(-rx, rx + 1)))  # (nk, 2 rx + 1)
    bands = np.einsum("jbx,kx->kbj", coef, cos)  # A_k[j, j + b - r]
    return bands, r


class PeriodicChannelInverse:
    """V_FF^-1 on the channel's (N, N + 1) fluid grid: rfft along x, banded LU along y.

    Parameters
    ----------
    d : Discretisation
        The channel's discretisation (``supports(d)``).
    """

    def __init__(self, d):
        from scipy.sparse.linalg import splu

        N = d.ps.n_side
        self.N, self.M = N, N + 1
        bands, r = _mode_bands(d)
        nk = bands.shape[0]
        self.nk = nk
        # block-diagonal matrix of the A_k, mode-major: unknown (k, j) at k N + j
        k, b, j = np.meshgrid(np.arange(nk), np.arange(2 * r + 1), np.arange(N), indexing="ij")
        jj = j + b - r
        ok = (jj >= 0) & (jj < N)
        A = sp.csc_matrix((bands[ok], ((k * N + j)[ok], (k * N + jj)[ok])), shape=(nk * N, nk * N))
        # natural order: the band is kept (no fill outside it); V is diagonally dominant, so
        # the diagonal pivots are taken
        self._lu = splu(A, permc_spec="NATURAL")

    def solve(self, f: np.ndarray) -> np.ndarray:
        """u with V_FF u = f for f of shape (..., N, N + 1) (grid [row j, column i])."""
        N, M, nk = self.N, self.M, self.nk
        lead = f.shape[:-2]
        Y = rfft(f, axis=-1)  # (..., N, nk)
        Z = np.moveaxis(Y, -1, -2).reshape(-1, nk * N).T  # (nk N, batch), mode-major
        X = self._lu.solve(np.ascontiguousarray(np.concatenate([Z.real, Z.imag], axis=1)))
        nb = Z.shape[1]
        Xc = (X[:, :nb] + 1j * X[:, nb:]).T.reshape(lead + (nk, N))
        return irfft(np.moveaxis(Xc, -1, -2), n=M, axis=-1)


def periodic_viscous_inverse(d, check_tol: float = 1e-10):
    """(apply, exact) for the channel, as ``steady.viscous_inverse`` returns for the cavity:
    ``apply`` on (nF,) / (nF, k) fluid arrays with ``apply.stacked`` on (u then v) vectors;
    ``exact`` from the self-check (on the lattice only)."""
    from .steady import _is_inverse

    if not supports(d):
        raise ValueError("periodic_viscous_inverse: the channel only (periodic x, walls in y)")
    inv = PeriodicChannelInverse(d)
    N, M = inv.N, inv.M

    def apply(r):
        shape = r.shape
        R = np.moveaxis(r.reshape(N, M, -1), -1, 0) if r.ndim == 2 else r.reshape(N, M)
        out = inv.solve(R)
        return (np.moveaxis(out, 0, -1) if r.ndim == 2 else out).reshape(shape)

    apply.stacked = lambda z: inv.solve(z.reshape(-1, N, M)).ravel()  # type: ignore[attr-defined]
    if not d.on_lattice:
        return apply, False
    return apply, _is_inverse(apply, d, check_tol)
