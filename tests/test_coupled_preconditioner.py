"""The transform preconditioners off the lattice (``isph.coupled_preconditioner``): the mean
stencil is the lattice stencil where there is no disorder, the spectral S_hat and the DST-II
V_hat are taken where their transforms are fast and cut the coupled GMRES iterations without
moving the fields beyond the regression rule, and the transform-preconditioned left null
vector is the LU's."""

import numpy as np
import pytest

from isph_verify.isph import coupled_preconditioner as cp
from isph_verify.isph import incompatibility as inc
from isph_verify.isph import steady
from isph_verify.isph.solve import discretise
from isph_verify.scene import make_scene

pytestmark = pytest.mark.verification


def _jit(**kw):
    return make_scene(arrangement="jittered", jitter=0.2, mode="steady", **kw)


def test_mean_stencil_of_the_lattice_is_its_interior_row():
    """On the lattice every interior row is the same stencil: the mean is that row (to the
    rounding of the average, 1e-15 relative), and it sums to zero (a Laplacian)."""
    d, _, _ = discretise(make_scene(n=40))
    off, w = cp.mean_stencil(d.V, d)
    c = 20 * 40 + 20
    row = d.V[c]
    row_off = d.ps.ij[row.indices] - d.ps.ij[c]
    got = {tuple(o): x for o, x in zip(off.tolist(), w)}
    want = {tuple(o): x for o, x in zip(row_off.tolist(), row.data)}
    assert got.keys() == want.keys()
    scale = np.abs(row.data).max()
    assert max(abs(got[k] - want[k]) for k in want) < 1e-14 * scale
    assert abs(w.sum()) < 1e-13 * scale


def test_mean_stencil_off_the_lattice_keeps_the_row_sum():
    """Each jittered row of V sums to zero, so does their mean (the smooth modes keep their
    symbol); the mean is symmetric under the lattice's reflections to the sampling noise
    (measured 8e-4 of the diagonal at N = 60)."""
    d, _, _ = discretise(_jit(n=60, seed=1))
    off, w = cp.mean_stencil(d.V, d)
    centre = w[(off == 0).all(axis=1)][0]
    assert abs(w.sum()) < 1e-12 * abs(centre)
    e = {tuple(o): x for o, x in zip(off.tolist(), w)}
    for (oi, oj), x in e.items():
        assert abs(x - e.get((-oi, oj), 0.0)) < 1e-2 * abs(centre)


def test_spectral_schur_applies_only_where_the_grid_does():
    d, s, _ = discretise(_jit(n=60, seed=1))
    op = steady.SaddleOperator(d, s)
    shat = steady._schur_diagonal(op)
    assert cp.spectral_schur(d, op.n_eq, shat) is not None  # 62 = 2 31: a fast DCT-II
    assert cp.spectral_schur(d, op.n_eq - 1, shat[:-1]) is None  # not the (N + 2)^2 grid
    d2, s2, _ = discretise(_jit(n=101, seed=1))  # 103 is prime: the DCT-II is slow
    op2 = steady.SaddleOperator(d2, s2)
    assert cp.spectral_schur(d2, op2.n_eq, steady._schur_diagonal(op2)) is None


@pytest.mark.parametrize("n", [60, 100])
def test_spectral_preconditioner_cuts_iterations_within_the_regression_rule(n, monkeypatch):
    """Against the diagonal S_hat (and GMRES(50)): fewer iterations (measured 52-55 against
    67-76 at N = 60, 100, seeds 1, 3), fields within 1e-9 of the direct solve (the regression
    rule for rtol 1e-10; measured 2e-11 - 7e-11)."""
    d, s, _ = discretise(_jit(n=n, seed=3))
    y = steady.bordering(d, s)
    ref = steady.solve_steady(d, s, "direct")
    u, p, res, its = steady.solve_coupled(d, s, 1e-10, y)
    assert res < 1e-10
    assert np.abs(u - ref.u).max() <= 1e-9 * np.abs(ref.u).max()
    assert np.abs(p - ref.p).max() <= 1e-9 * np.abs(ref.p).max()
    monkeypatch.setattr(cp, "spectral_schur", lambda d, n_eq, shat: None)
    _, _, _, its_diag = steady.solve_coupled(d, s, 1e-10, y)
    assert its < 0.85 * its_diag


def test_dst2_viscous_preconditioner_off_the_lattice():
    """N = 60: 61 is prime (slow DST-I), 60 is smooth: V_hat is the DST-II of the mean
    stencil, declared a preconditioner (not exact); it inverts the lattice-stencil operator
    with the half-sample odd reflection exactly, so V_hat^-1 V is near the identity on a
    smooth field (measured 2.6 % at N = 60, the jitter's share)."""
    d, _, _ = discretise(_jit(n=60, seed=1))
    apply, exact = steady.viscous_inverse(d)
    assert not exact
    N = 60
    x = (np.arange(1, N + 1) - 0.5) / N
    f = np.outer(np.sin(np.pi * x), np.sin(np.pi * x)).ravel()
    back = apply(d.VFF @ f)
    assert np.linalg.norm(back - f) < 0.1 * np.linalg.norm(f)


def test_transform_null_vector_is_the_lus(monkeypatch):
    """Above LU_MAX (lowered here) the left null vector is GMRES preconditioned by the cosine
    transform of the mean PPE stencil: the LU's vector to the solve's tolerance (y ~ 1 +
    O(1e-3): 1e-13 relative residual pins it to ~1e-11) and A^T y = 0."""
    d, s, _ = discretise(_jit(n=30, seed=3))
    y_lu = inc.ppe_null_vector(d, s)
    monkeypatch.setattr(inc, "LU_MAX", 10)
    calls = []
    real = inc._transform_solve

    def spy(*args):
        out = real(*args)
        calls.append(out is not None)
        return out

    monkeypatch.setattr(inc, "_transform_solve", spy)
    y = inc.ppe_null_vector(d, s)
    assert calls == [True]  # converged with the transform, no multigrid
    assert y[s.gauge] == 1.0
    assert inc.null_vector_report(s.A, y)["residual"] < 1e-9
    assert np.abs(y - y_lu).max() < 1e-9


def test_transform_null_vector_falls_back_to_multigrid(monkeypatch):
    """A preconditioner that does not converge within TRANSFORM_MAXITER hands over to the
    multigrid: the same bits as the multigrid alone."""
    d, s, _ = discretise(_jit(n=30, seed=3))
    monkeypatch.setattr(inc, "LU_MAX", 10)
    monkeypatch.setattr(inc, "TRANSFORM_MAXITER", 100)
    y_amg = inc.left_null_vector(s.A, s.gauge)
    y = inc.left_null_vector(s.A, s.gauge, transform=lambda r: r)  # no preconditioning
    assert np.array_equal(y, y_amg)
