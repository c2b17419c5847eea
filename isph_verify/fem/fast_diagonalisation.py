"""Exact inverse of the P1 Laplacian of the once refined cavity mesh (fast diagonalisation).

Refining ``cavity_mesh`` splits every axis-aligned right triangle into four axis-aligned
right triangles, whose nodes form the tensor grid x_f, y_f of the vertices and the cell
midpoints: exactly the P2 dofs of the coarse mesh. On a right triangle with legs along the
axes the P1 coupling across the hypotenuse is -cot(90 deg) / 2 = 0, so the Dirichlet P1
stiffness matrix on the interior nodes is the separable 5-point operator

    A = D_y (x) K_x + K_y (x) D_x        (row-major (j, i) ordering, i along x),

with K the 1-D P1 stiffness and D the 1-D lumped mass (diag of (h_{i-1} + h_i) / 2) of the
node coordinates. With the generalised eigenvectors K V = D V Lambda, V^T D V = I of each
direction (Lynch, Rice & Thomas 1964),

    A^-1 = (V_y (x) V_x) (Lambda_y (+) Lambda_x)^-1 (V_y (x) V_x)^T,

i.e. four dense (N x N) products per field for N^2 unknowns. On a uniform grid V is the
orthonormal DST-I up to a scale, and the transform is an FFT (``scipy.fft.dstn``).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla


def refined_line(c: np.ndarray) -> np.ndarray:
    """The 2 m + 1 nodes of the once refined 1-D grid of m + 1 nodes ``c`` (midpoints added)."""
    f = np.empty(2 * len(c) - 1)
    f[::2] = c
    f[1::2] = 0.5 * (c[:-1] + c[1:])
    return f


def _stiffness_mass(f: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Diagonal and off-diagonal of the 1-D Dirichlet P1 stiffness, and the lumped mass."""
    h = np.diff(f)
    return 1.0 / h[:-1] + 1.0 / h[1:], -1.0 / h[1:-1], 0.5 * (h[:-1] + h[1:])


def _uniform(f: np.ndarray) -> bool:
    h = np.diff(f)
    return bool(np.ptp(h) <= 1e-12 * h.max())


class TensorLaplacianInverse:
    """x -> A^-1 x for the separable 5-point P1 Laplacian on the interior nodes of the
    tensor grid ``xf`` x ``yf`` (see the module docstring); symmetric positive definite."""

    def __init__(self, xf: np.ndarray, yf: np.ndarray):
        self.nx, self.ny = len(xf) - 2, len(yf) - 2
        self.size = self.nx * self.ny
        if _uniform(xf) and _uniform(yf):
            hx, hy = xf[1] - xf[0], yf[1] - yf[0]
            mux = 2.0 - 2.0 * np.cos(np.pi * np.arange(1, self.nx + 1) / (self.nx + 1))
            muy = 2.0 - 2.0 * np.cos(np.pi * np.arange(1, self.ny + 1) / (self.ny + 1))
            self.vx = self.vy = None
            self.inv_eig = 1.0 / ((hy / hx) * mux[None, :] + (hx / hy) * muy[:, None])
        else:
            (lx, self.vx), (ly, self.vy) = self._eig(xf), self._eig(yf)
            self.inv_eig = 1.0 / (ly[:, None] + lx[None, :])

    @staticmethod
    def _eig(f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """K V = D V Lambda with V^T D V = I (symmetric scaling by D^-1/2 keeps it tridiagonal)."""
        d, off, m = _stiffness_mass(f)
        s = 1.0 / np.sqrt(m)
        lam, q = sla.eigh_tridiagonal(d * s * s, off * s[:-1] * s[1:])
        return lam, s[:, None] * q

    def solve(self, r: np.ndarray) -> np.ndarray:
        """A^-1 applied to each row of ``r`` (shape (m, nx * ny), row-major (j, i) order)."""
        r = np.asarray(r, dtype=np.float64)
        grid = r.reshape(-1, self.ny, self.nx)
        if self.vx is None:
            from scipy.fft import dstn

            z = dstn(grid, type=1, axes=(1, 2), norm="ortho")
            z *= self.inv_eig  # z is ours: transform it in place (half the time of a copy)
            return dstn(z, type=1, axes=(1, 2), norm="ortho", overwrite_x=True).reshape(r.shape)
        z = np.matmul(self.vy.T, grid @ self.vx) * self.inv_eig
        return np.matmul(self.vy, z @ self.vx.T).reshape(r.shape)
