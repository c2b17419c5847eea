"""No wall method: the PPE of a particle set without walls (doubly periodic).

Every particle is fluid and carries an equation and an unknown (T = I). The periodic PPE
matrix [16] annihilates the constants, and with equal masses and the (uniform) summation
density it is symmetric, so its left null space is the constants too: the system L p = s is
solvable iff sum(s) = 0. The SPH divergence [15] of any velocity sums to zero over a periodic
set (the pair terms are antisymmetric), so the source is compatible up to rounding.

Solve (``compatible_solver``): project the source onto the range (subtract its mean: exact
compatibility), replace the gauge row by P_g = 0 (a pinned row: with a compatible source it
loses nothing), sparse LU, then shift to zero mean over the particles (the zero-mean gauge).
The transforms do not apply: a periodic stencil is diagonalised by the DFT, not by the
DCT/DST the lattice solvers use, so their self-check declines and LU is used.

Off the lattice the corrected operators (``operators = "corrected"``) give a matrix that still
annihilates the constants but is not symmetric: its left null vector y is then computed (by
``incompatibility.left_null_vector``'s construction) and the source projected along it,
b - y (y^T b) / (y^T y), instead of removing its mean (the march has already projected along
the same y, so this is a no-op to rounding there). The symmetric path is unchanged.

Not registered as a ``wall_method``: ``walls.system_for`` takes it when a set has no walls.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ...errors import NumericalError
from .base import WallMethod

SYMMETRY_TOL = 1e-12
CONSTANTS_TOL = 1e-11  # |A 1| / |A|: constants in the null space (rounding)


def compatible_solver(A: sp.csr_matrix, gauge: int):
    """Solver of the singular PPE with constant (right) null space: zero-mean solution of the
    projected (compatible) system; the projection removes the mean when A is symmetric, the
    component along the computed left null vector otherwise. Returns (solve, name)."""
    A = sp.csr_matrix(A)
    scale = abs(A).max()
    symmetric = abs(A - A.T).max() <= SYMMETRY_TOL * scale
    if not symmetric and not np.abs(A @ np.ones(A.shape[1])).max() <= CONSTANTS_TOL * scale:
        raise NumericalError(
            "periodic PPE: the matrix does not annihilate the constants "
            f"(|A 1| = {np.abs(A @ np.ones(A.shape[1])).max():.3g}); the zero-mean gauge "
            "needs them as its null space"
        )
    keep = np.ones(A.shape[0])
    keep[gauge] = 0.0
    Ag = sp.diags(keep) @ A + sp.csr_matrix(([1.0], ([gauge], [gauge])), shape=A.shape)
    lu = spla.splu(Ag.tocsc(), permc_spec="MMD_AT_PLUS_A")
    null = None
    if not symmetric:
        # A^T y = 0 with y_g = 1 is A_g^T y = e_g - a_g (a_g: the replaced row), one
        # transposed solve with the same factors (as isph.incompatibility.left_null_vector,
        # a layer above this one)
        rhs = -A[gauge].toarray().ravel()
        rhs[gauge] += 1.0
        null = lu.solve(rhs, trans="T")
        null = null + lu.solve(rhs - Ag.T @ null, trans="T")  # one refinement step

    def solve(b):
        # the projection onto the range of A (constants, or y, removed)
        bc = b - b.mean() if null is None else b - null * (float(null @ b) / float(null @ null))
        bc[gauge] = 0.0
        y = lu.solve(bc)
        return y - y.mean()

    return solve, "sparse-lu (zero mean)" if null is None else "sparse-lu (zero mean, projected)"


def implicit_map(d):
    return sp.eye(d.n, d.nF, format="csr")


NO_WALLS = WallMethod(
    key=0,
    name="none (no walls)",
    reference="periodic set: compatible source, zero-mean gauge",
    equations="fluid",
    gauge="mean",
    transform="dct",
    implicit_map=implicit_map,
)
