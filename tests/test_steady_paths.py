"""The fast paths of the steady solve: the capacitance-embedded sine-transform inverse for
stencils wider than 9 points (h > dx), the Schur path it enables on the lattice, and the
left null vector of the PPE by algebraic multigrid off the lattice, each against a direct
computation."""

import numpy as np
import pytest
import scipy.sparse as sp

from isph_verify.isph import incompatibility as inc
from isph_verify.isph import steady
from isph_verify.isph.lattice_solvers import EmbeddedDirichletInverse
from isph_verify.isph.solve import discretise
from isph_verify.scene import make_scene


def _model(n, r):
    """A symmetric, diagonally dominant stencil of reach r on an n x n grid, truncated (zero
    values outside), as a sparse matrix and its DST-I symbol."""
    offs = [
        (a, b) for a in range(-r, r + 1) for b in range(-r, r + 1) if a * a + b * b <= r * r + 1
    ]
    w = {o: 0.3 / (1 + o[0] ** 2 + o[1] ** 2) for o in offs if o != (0, 0)}
    w[(0, 0)] = -sum(w.values()) - 0.1
    I, J = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    rows, cols, vals = [], [], []
    for (a, b), v in w.items():
        i2, j2 = I + a, J + b
        ok = (i2 >= 0) & (i2 < n) & (j2 >= 0) & (j2 < n)
        rows.append((I * n + J)[ok])
        cols.append((i2 * n + j2)[ok])
        vals.append(np.full(ok.sum(), v))
    A = sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n * n, n * n)
    )

    def lam_of(tr, tc):
        return sum(v * np.cos(a * tr)[:, None] * np.cos(b * tc)[None, :] for (a, b), v in w.items())

    return A, lam_of


@pytest.mark.parametrize(
    "n, r, m",
    [(7, 2, None), (22, 2, None), (20, 2, 22), (21, 3, None), (16, 3, 20), (9, 1, 9)],
)
def test_embedded_inverse_of_a_wide_stencil_to_rounding(n, r, m):
    """Any reach, big grid chosen (default) or tight (m = n + 2 r - 2: the far band has r - 1
    lines; m = n at reach 1: no capacitance, the plain transform)."""
    A, lam_of = _model(n, r)
    f = np.random.default_rng(n + r).standard_normal((2, n, n))
    u = EmbeddedDirichletInverse(lam_of, n, m=m, reach=r).solve(f)
    for c in range(2):  # condition ~ n^2: the residual, not the error, is at rounding
        assert np.linalg.norm(A @ u[c].ravel() - f[c].ravel()) <= 1e-13 * np.linalg.norm(f[c])


def test_embedded_inverse_refuses_a_grid_too_small():
    _, lam_of = _model(10, 2)
    with pytest.raises(ValueError, match="too small"):
        EmbeddedDirichletInverse(lam_of, 10, m=11, reach=2)


@pytest.mark.verification
@pytest.mark.parametrize("h_over_dx, n", [(1.2, 22), (1.5, 24), (1.0, 24)])
def test_viscous_block_inverted_exactly_by_the_transforms(h_over_dx, n):
    """The viscous block V_FF on the lattice is the stencil truncated at the fluid's edge, so
    the embedded inverse is exact at h > dx (reach 2) as at h = dx; it says so only after
    checking itself."""
    d = discretise(make_scene(n=n, h_over_dx=h_over_dx, mode="steady"))[0]
    apply, exact = steady.viscous_inverse(d)
    assert exact
    r = np.random.default_rng(0).standard_normal((d.nF, 2))
    x = apply(r)
    assert np.abs(d.VFF @ x - r).max() <= 1e-11 * np.abs(r).max()
    assert np.array_equal(apply.stacked(r.T.ravel()), x.T.ravel())


def test_an_inverse_that_is_not_exact_is_not_declared_exact():
    d = discretise(make_scene(n=22, h_over_dx=1.2, mode="steady"))[0]
    apply, _ = steady.viscous_inverse(d)
    assert not steady._is_inverse(lambda b: 1.001 * apply(b), d, 1e-10)


@pytest.mark.parametrize("method", [1, 2])
def test_schur_and_coupled_paths_agree_at_h_above_dx(method):
    """On the lattice at 1.2 dx the Schur path (exact elimination of the velocity) and the
    coupled GMRES (the same inverse as preconditioner) solve the same system to 1e-10."""
    d, system, _ = discretise(make_scene(n=42, h_over_dx=1.2, mode="steady", wall_method=method))
    inverse = steady.viscous_inverse(d)
    u1, p1, res1, _ = steady.solve_schur(d, system, 1e-10, inverse)
    u2, p2, res2, _ = steady.solve_coupled(d, system, 1e-10, None, inverse)
    assert res1 < 1e-10 and res2 < 1e-10
    assert np.abs(u1 - u2).max() <= 1e-8 * np.abs(u2).max()
    assert np.abs(p1 - p2).max() <= 1e-8 * np.abs(p2).max()


@pytest.mark.parametrize("operators", ["sph", "corrected"])
def test_null_vector_by_multigrid_matches_the_lu(monkeypatch, operators):
    """Above ``LU_MAX`` unknowns the left null vector is computed by AMG-preconditioned GMRES:
    the same vector as the LU's (A^T y = 0 to rounding, y_g = 1) at a size where both run."""
    sc = make_scene(
        n=30, arrangement="jittered", jitter=0.2, seed=3, operators=operators, mode="steady"
    )
    d, s, _ = discretise(sc)
    A = (d.L[: s.n_eq] @ s.steady_unknowns(d)[0]).tocsr()
    y_lu = inc.left_null_vector(A, s.gauge)
    monkeypatch.setattr(inc, "LU_MAX", 10)
    y_mg = inc.left_null_vector(A, s.gauge)
    assert inc.null_vector_report(A, y_mg)["residual"] < 1e-9
    assert y_mg[s.gauge] == 1.0
    # y ~ 1 + O(1e-3): a relative residual 1e-13 of the gauged system pins it to ~1e-11
    assert np.abs(y_mg - y_lu).max() < 1e-9


@pytest.mark.parametrize(
    "keys, ordering",
    [
        ({"n": 20}, "COLAMD"),
        ({"n": 20, "wall_method": 2}, "COLAMD"),
        ({"n": 20, "h_over_dx": 1.2}, "MMD_ATA"),
        ({"n": 16, "h_over_dx": 1.5, "wall_method": 2}, "MMD_ATA"),
        ({"n": 16, "arrangement": "jittered", "jitter": 0.2, "seed": 1}, "MMD_ATA"),
    ],
)
def test_direct_solve_ordering(keys, ordering):
    """The direct steady solve keeps scipy's default ordering (COLAMD) on the 9-point
    lattice stencils, the same bits; with MMD on K^T K for wider supports and disordered
    sets it is the default-ordering solution up to rounding (measured <= 1.4e-13 of the
    field at 35 x 35 - 40 x 40; 1e-12 allows for the conditioning of smaller sets)."""
    import scipy.sparse.linalg as spla

    d, system, _ = discretise(make_scene(**keys))
    assert steady.direct_ordering(d) == ordering
    y = steady.bordering(d, system)
    S = steady.steady_system(d, system, y)
    u_ref, p_ref = steady._unpack(d, S, spla.spsolve(S.K.tocsc(), S.rhs))
    res = steady.solve_steady(d, system, "direct")
    assert res.solver == "direct" and res.residual < 1e-13
    if ordering == "COLAMD":
        assert np.array_equal(res.u, u_ref) and np.array_equal(res.p, p_ref)
    else:
        for a, b in ((res.u, u_ref), (res.p, p_ref)):
            assert np.abs(a - b).max() <= 1e-12 * np.abs(b).max()


@pytest.mark.parametrize(
    "solver, kw",
    [
        ("direct", {}),
        ("krylov", {}),  # the Schur path
        ("krylov", {"h_over_dx": 1.2}),  # the coupled path
        ("krylov", {"arrangement": "jittered", "jitter": 0.2}),  # bordered, off the lattice
    ],
)
def test_a_problem_without_forcing_has_the_zero_solution_and_residual(solver, kw):
    """Walls at rest and no body force (the Python API allows it: ``d.u_b`` is assignable):
    the right-hand side is exactly zero, the solution zero and its relative residual reported
    as 0, not 0 / 0 = NaN (which every check would refuse)."""
    d, system, _ = discretise(make_scene(n=24, **kw))
    d.u_b = np.zeros_like(d.u_b)
    res = steady.solve_steady(d, system, solver=solver)
    assert res.residual == 0.0
    assert not np.any(res.u) and not np.any(res.p)
