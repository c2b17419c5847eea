"""The capacitance-embedded sine-transform inverse (lattice_solvers.EmbeddedDirichletInverse)
is the exact inverse of the Dirichlet stencil operator: residuals at rounding, on a model
9-point operator and on the I-SPH viscous block at an N whose N + 1 is prime."""

import numpy as np
import pytest
import scipy.sparse as sp

from isph_verify.isph.lattice_solvers import (
    EmbeddedDirichletInverse,
    fast_dst_length,
    needs_embedding,
)


def test_fast_lengths():
    assert needs_embedding(400) and needs_embedding(22)  # 401, 23 prime
    assert not needs_embedding(399) and not needs_embedding(1000)  # 400, 7 11 13
    m = fast_dst_length(401)
    assert m >= 401
    rest = 2 * (m + 1)
    for p in (2, 3, 5):
        while rest % p == 0:
            rest //= p
    assert rest == 1


@pytest.mark.verification
@pytest.mark.parametrize("n", [7, 22, 40])
def test_model_operator_inverted_to_rounding(n):
    w0, w1, w2 = -3.0, 0.5, 0.25  # an anisotropy-free 9-point stencil, diagonally dominant

    def lam_of(tr, tc):
        cr, cc = np.cos(tr)[:, None], np.cos(tc)[None, :]
        return w0 + 2 * w1 * (cr + cc) + 4 * w2 * cr * cc

    I = sp.eye(n)
    T = sp.diags([np.ones(n - 1), np.ones(n - 1)], [-1, 1])
    A = w0 * sp.kron(I, I) + w1 * (sp.kron(T, I) + sp.kron(I, T)) + w2 * sp.kron(T, T)
    f = np.random.default_rng(n).standard_normal((2, n, n))
    u = EmbeddedDirichletInverse(lam_of, n).solve(f)
    for c in range(2):  # condition of A ~ 10 n^2 / pi^2: residual, not error, at rounding
        assert np.linalg.norm(A @ u[c].ravel() - f[c].ravel()) <= 1e-13 * np.linalg.norm(f[c])


@pytest.mark.verification
def test_viscous_block_inverted_exactly_at_a_prime_length():
    from isph_verify.isph.solve import discretise
    from isph_verify.isph.steady import viscous_inverse
    from isph_verify.scene import make_scene

    d = discretise(make_scene(n=22, mode="steady"))[0]  # 23 prime: the embedded path
    apply, exact = viscous_inverse(d)
    assert exact
    r = np.random.default_rng(0).standard_normal((d.nF, 2))
    x = apply(r)
    assert np.abs(d.VFF @ x - r).max() <= 1e-11 * np.abs(r).max()
    z = np.concatenate([r[:, 0], r[:, 1]])
    assert np.array_equal(apply.stacked(z), np.concatenate([x[:, 0], x[:, 1]]))


@pytest.mark.parametrize("n, reach", [(7, 1), (9, 2), (8, 2)])
def test_capacitance_is_the_green_function_on_the_lines(n, reach):
    # C = R B^-1 R^T from the dense B^-1 = (S x S) diag(1 / lam) (S x S) of the big grid,
    # against the transform-based formation
    def lam_of(tr, tc):
        cr, cc = np.cos(tr)[:, None], np.cos(tc)[None, :]
        return -4.0 + (cr + cc) + cr * cc + 0.2 * (np.cos(2 * tr)[:, None] + np.cos(2 * tc))

    E = EmbeddedDirichletInverse(lam_of, n, reach=reach)
    m, o, w = E.m, E.o, E.w
    S2 = np.kron(E.S, E.S)
    Binv = S2 @ np.diag(1.0 / E.lam.ravel()) @ S2
    pts = [a * m + j for a in E.rows for j in range(w)]
    pts += [i * m + b for b in E.cols for i in range(o, o + n)]
    C_ref = Binv[np.ix_(pts, pts)]
    assert np.abs(E._capacitance() - C_ref).max() <= 1e-13 * np.abs(C_ref).max()


def test_capacitance_factor_falls_back_from_cholesky_to_lu():
    from isph_verify.isph.lattice_solvers import _definite_factor

    rng = np.random.default_rng(5)
    Q = np.linalg.qr(rng.standard_normal((30, 30)))[0]
    for eig in (-np.linspace(1, 3, 30), np.linspace(1, 3, 30), np.linspace(-1, 3, 30) + 0.05):
        C = Q @ np.diag(eig) @ Q.T  # negative definite, positive definite, indefinite
        b = rng.standard_normal((30, 2))
        x = _definite_factor(C)(b)
        assert np.abs(C @ x - b).max() <= 1e-11 * np.abs(b).max() * np.abs(1 / eig).max()
    # a positive diagonal but indefinite (eigenvalues 3 and -1): Cholesky fails, LU solves
    C = np.eye(4) + np.diag([2.0, 0, 0], 1) + np.diag([2.0, 0, 0], -1)
    x = _definite_factor(C)(np.ones((4, 1)))
    assert np.abs(C @ x - 1.0).max() <= 1e-14


@pytest.mark.verification
@pytest.mark.parametrize(
    "keys, name",
    [
        ({"n": 45, "wall_method": 2}, "dst-embedded"),  # 46 = 2 x 23: a slow DST-I length
        ({"n": 43, "wall_method": 3}, "dst-embedded"),  # its grid holds the walls: 45, 46
        ({"n": 30, "wall_method": 2, "h_over_dx": 1.2}, "dst-embedded"),  # reach 2
        ({"n": 31, "wall_method": 2}, "dst-transform"),  # 32: the plain transform
    ],
)
def test_methods_2_and_3_ppe_by_the_embedded_sine_inverse(keys, name):
    """The PPE of Methods 2 and 3 (zero values outside the unknowns) solved by the embedded
    inverse where the DST-I length is slow or the stencil reaches two layers: the same
    solution as a sparse LU of the same gauged matrix."""
    from isph_verify.isph.lattice_solvers import gauged_solver
    from isph_verify.isph.solve import discretise
    from isph_verify.scene import make_scene

    d, system, _ = discretise(make_scene(mode="march", **keys))
    solve, got = system.solver(d)
    assert got == name
    gauge = None if system.shift_gauge else system.gauge
    lu, lu_name = gauged_solver(system.A, gauge, None, None)
    assert lu_name == "sparse-lu"
    b = np.random.default_rng(6).standard_normal(system.n_eq)
    x, y = solve(b), lu(b)
    assert np.abs(x - y).max() <= 1e-11 * np.abs(y).max()
