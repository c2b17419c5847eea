"""The fast pieces of the FEM reference (isph_verify.fem): the fast-diagonalisation inverse
of the refined P1 Laplacian, the tensor ordering of the P2 dofs, the rounding-zero drop,
the closed-form element integrals and point values (against skfem's own)."""

from __future__ import annotations

import numpy as np
import pytest
from skfem import Basis, BilinearForm, ElementTriP1, ElementTriP2, LinearForm, asm

from isph_verify.fem import assembly
from isph_verify.fem.fast_diagonalisation import TensorLaplacianInverse, refined_line
from isph_verify.fem.mesh import cavity_mesh, graded_coordinates
from isph_verify.fem.spaces import lagrange_spaces
from isph_verify.fem.stokes import _drop_rounding_zeros, _laplace, solve_stokes, tensor_dofs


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


# ------------------------------------------------------- closed-form element integrals


@BilinearForm
def _minus_ddx(u, q, w):
    return -u.grad[0] * q


@BilinearForm
def _mass(u, v, w):
    return u * v


@LinearForm
def _vorticity(q, w):
    return (w["v"].grad[0] - w["u"].grad[1]) * q


@LinearForm
def _dpdy(q, w):
    return w["p"].grad[1] * q


def test_assembly_matches_skfem():
    """Every integral of ``assembly`` against skfem's quadrature of the same form (exact
    quadrature on both sides, so they agree to rounding: measured <= 5e-15 relative) on a
    graded mesh (every triangle different), with skfem's own dof numbering."""
    mesh = cavity_mesh(6, 0.7)
    b2 = Basis(mesh, ElementTriP2(), intorder=4)
    b1 = b2.with_element(ElementTriP1())
    n_p = mesh.p.shape[1]
    rng = np.random.default_rng(2)
    u, v, p = rng.standard_normal(b2.N), rng.standard_normal(b2.N), rng.standard_normal(n_p)

    def close(a, b):
        a, b = (x.toarray() if hasattr(x, "toarray") else x for x in (a, b))
        assert np.abs(a - b).max() <= 1e-13 * np.abs(b).max()

    close(assembly.p2_laplacian(mesh, b2.element_dofs, b2.N), asm(_laplace, b2))
    bx, _ = assembly.p1_p2_derivatives(mesh, mesh.t, b2.element_dofs, n_p, b2.N)
    close(-bx, asm(_minus_ddx, b2, b1))
    close(assembly.p1_mass(mesh), asm(_mass, b1))
    close(assembly.lumped_p1_mass(mesh), np.asarray(asm(_mass, b1).sum(axis=1)).ravel())
    close(
        assembly.p2_vorticity_load(mesh, b2.element_dofs, u, v),
        asm(_vorticity, b2, u=b2.interpolate(u), v=b2.interpolate(v)),
    )
    close(assembly.p1_gradient_load(mesh, p, 1), asm(_dpdy, b1, p=b1.interpolate(p)))


def test_point_values_match_skfem():
    """``probes`` / ``interpolate`` (closed-form shape functions) against skfem's basis
    evaluation at the same points: values and both first derivatives, P2 and P1."""
    sol = solve_stokes(6, grading=0.5, solver="direct")
    pts = np.random.default_rng(3).uniform(0.0, 1.0, (50, 2))
    pts[:4] = [[0.0, 0.0], [1.0, 1.0], [0.5, 0.5], [0.25, 1.0]]  # corners, nodes, edges
    b2 = Basis(sol.mesh, ElementTriP2(), intorder=1)
    for basis, f in ((b2, sol.u), (b2.with_element(ElementTriP1()), sol.p)):
        _, cells = sol.locate(pts)
        ref = basis.mapping.invF(pts.T[:, :, None], tind=cells)
        for derivative in (None, 0, 1):
            want = np.zeros(len(pts))
            for k in range(basis.Nbfun):
                phi = basis.elem.gbasis(basis.mapping, ref, k, tind=cells)[0]
                val = phi if derivative is None else phi.grad[derivative]
                want += np.asarray(val)[:, 0] * f[basis.element_dofs[k, cells]]
            got = sol.probes(basis, pts, derivative) @ f
            assert np.abs(got - want).max() <= 1e-12 * np.abs(want).max()
        (direct,) = sol.interpolate(basis, pts, f)
        assert np.abs(direct - sol.probes(basis, pts) @ f).max() <= 1e-14 * np.abs(f).max()


@pytest.mark.parametrize("grading", [0.0, 0.8])
def test_spaces_are_skfems(grading):
    """The light P2 / P1 spaces number and place the dofs exactly like skfem's ``Basis``
    (locations to rounding: measured equal at 0.0 and <= 1e-16 graded)."""
    mesh = cavity_mesh(5, grading)
    for space, elem in zip(lagrange_spaces(mesh), (ElementTriP2(), ElementTriP1())):
        basis = Basis(mesh, elem)
        assert np.array_equal(space.element_dofs, basis.element_dofs)
        assert space.N == basis.N and space.Nbfun == basis.Nbfun
        np.testing.assert_allclose(space.doflocs, basis.doflocs, rtol=0, atol=1e-15)


def test_vtu_reads_back(tmp_path):
    """The directly written VTU (raw appended binary) reads back bit for bit with meshio:
    points, triangles and the vertex fields."""
    meshio = pytest.importorskip("meshio")
    from isph_verify.fem import post, record

    sol = solve_stokes(8, grading=0.3, solver="direct")
    path = record.write_vtu(tmp_path / "f.vtu", sol)
    m = meshio.read(path)
    nv = sol.mesh.p.shape[1]
    assert np.array_equal(m.points, np.column_stack((sol.mesh.p.T, np.zeros(nv))))
    assert np.array_equal(m.cells_dict["triangle"], sol.mesh.t.T)
    want = np.column_stack((sol.u[:nv], sol.v[:nv], np.zeros(nv)))
    assert np.array_equal(m.point_data["velocity"], want)
    assert np.array_equal(m.point_data["p"], sol.p)
    assert np.array_equal(m.point_data["psi"], post.stream_function(sol)[:nv])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.vtu"]  # no temp file left


def test_previous_preconditioner_still_agrees():
    """``amg="p1_refined"`` (the Ruge-Stuben V-cycle used before issue 18) and the default
    fast diagonalisation solve the same system to the same true residual, so their fields
    differ by the algebraic error (measured 4e-8 in u, v at n = 16, graded; asserted 10x
    the tolerance) and the default needs fewer iterations (measured 65 vs 76)."""
    new = solve_stokes(16, grading=0.3)
    old = solve_stokes(16, grading=0.3, amg="p1_refined")
    assert new.residual <= 1e-8 and old.residual <= 1e-8
    assert np.abs(new.u - old.u).max() < 1e-7 and np.abs(new.v - old.v).max() < 1e-7
    assert new.iterations < old.iterations


def test_assemble_keeps_its_contract():
    """``stokes.assemble`` (used by verify.mms) still returns skfem bases and L, Bx, By, M_p
    in skfem's numbering, equal to skfem's own assembly up to the dropped rounding noise."""
    from isph_verify.fem.stokes import assemble

    mesh = cavity_mesh(6, 0.4)
    basis, pbasis, lap, bx, by, mp = assemble(mesh)
    assert isinstance(basis, Basis) and isinstance(pbasis, Basis)
    assert basis.N == lap.shape[0] == bx.shape[1] and pbasis.N == bx.shape[0] == len(mp)
    want = asm(_laplace, basis).toarray()
    assert np.abs(lap.toarray() - want).max() <= 1e-13 * np.abs(want).max()
    want = asm(_minus_ddx, basis, pbasis).toarray()
    assert np.abs(bx.toarray() - want).max() <= 1e-13 * np.abs(want).max()
    np.testing.assert_allclose(mp, np.asarray(asm(_mass, pbasis).sum(axis=1)).ravel(), rtol=1e-14)
