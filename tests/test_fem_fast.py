"""The fast pieces of the FEM reference (isph_verify.fem): the fast-diagonalisation inverse
of the refined P1 Laplacian, the tensor ordering of the P2 dofs, the rounding-zero drop."""

from __future__ import annotations

import numpy as np
import pytest
from skfem import Basis, ElementTriP1, ElementTriP2, asm

from isph_verify.fem.fast_diagonalisation import TensorLaplacianInverse, refined_line
from isph_verify.fem.mesh import cavity_mesh, graded_coordinates
from isph_verify.fem.stokes import _drop_rounding_zeros, _laplace, tensor_dofs


def _refined_p1_laplacian(n: int, grading: float):
    """skfem's P1 Laplacian of the refined mesh on the interior nodes, tensor-ordered."""
    mesh = cavity_mesh(n, grading)
    basis = Basis(mesh, ElementTriP2(), intorder=2)
    interior = tensor_dofs(basis, n, grading)[1:-1, 1:-1].ravel()
    lap = asm(_laplace, Basis(mesh.refined(), ElementTriP1(), intorder=2)).tocsr()
    return lap[interior][:, interior], graded_coordinates(n, grading)


@pytest.mark.parametrize("n, grading", [(6, 0.0), (8, 0.5), (5, 0.9)])
def test_fast_diagonalisation_inverts_the_refined_p1_laplacian(n, grading):
    """A^-1 is exact: ||A z - r|| / ||r|| at rounding level (measured <= 4e-15 here, 2e-14
    at n = 64; asserted 1e-12) for two right-hand sides at once, on the
    uniform grid (DST path) and on graded ones (dense eigenvector path)."""
    a, (xs, ys) = _refined_p1_laplacian(n, grading)
    inv = TensorLaplacianInverse(refined_line(xs), refined_line(ys))
    assert (inv.vx is None) == (grading == 0.0)
    r = np.random.default_rng(1).standard_normal((2, a.shape[0]))
    z = inv.solve(r)
    assert z.shape == r.shape
    for k in range(2):
        assert np.linalg.norm(a @ z[k] - r[k]) < 1e-12 * np.linalg.norm(r[k])


def test_tensor_dofs_are_the_refined_grid():
    """Every P2 dof sits on its grid node, each exactly once; the outer ring is the boundary."""
    n, g = 6, 0.4
    basis = Basis(cavity_mesh(n, g), ElementTriP2(), intorder=2)
    grid = tensor_dofs(basis, n, g)
    xf, yf = (refined_line(c) for c in graded_coordinates(n, g))
    assert grid.shape == (2 * n + 1, 2 * n + 1)
    assert np.array_equal(np.sort(grid.ravel()), np.arange(basis.N))
    x, y = basis.doflocs[:, grid]
    np.testing.assert_allclose(x, np.broadcast_to(xf, x.shape), rtol=0, atol=1e-15)
    np.testing.assert_allclose(y, np.broadcast_to(yf[:, None], y.shape), rtol=0, atol=1e-15)
    ring = np.setdiff1d(grid, grid[1:-1, 1:-1])
    assert np.array_equal(ring, np.sort(basis.get_dofs().flatten()))


@pytest.mark.parametrize("grading", [0.0, 0.9])
def test_dropped_entries_are_rounding_noise(grading):
    """The P2 Laplacian loses only entries below 1e-12 of their row (measured <= 3.4e-16 of
    the row maximum), 42-44 % of them, and keeps every symmetric pair together."""
    basis = Basis(cavity_mesh(8, grading), ElementTriP2(), intorder=2)
    full = asm(_laplace, basis).tocsr()
    kept = _drop_rounding_zeros(full.copy())
    diff = abs(full - kept).max(axis=1).toarray().ravel()
    rowmax = abs(full).max(axis=1).toarray().ravel()
    assert (diff <= 1e-12 * rowmax).all()
    assert 0.3 < 1.0 - kept.nnz / full.nnz < 0.6
    assert abs(kept - kept.T).max() < 1e-14 * rowmax.max()
    assert (kept != 0).sum() == kept.nnz  # no stored zeros left
