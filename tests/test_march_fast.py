"""The march's fast paths change no bit: diagonal (DIA) products of the lattice blocks summed in
the CSR's order, Method 1's transform solve with its grid kept, and the growth guard that
computes max|u| only when its running bound reaches the limit (isph/banded.py, isph/march.py)."""

import numpy as np
import pytest
import scipy.sparse as sp

from isph_verify.errors import NumericalError
from isph_verify.isph import march as mm
from isph_verify.isph.banded import BandedMatrix, banded
from isph_verify.isph.solve import discretise
from isph_verify.scene import make_scene


def _blocks(d, system):
    """The three operators of a step with the blocks ``banded`` gets in MarchOperators."""
    nF, n_eq = d.nF, system.n_eq
    D = sp.hstack([d.DxF[:n_eq], d.DyF[:n_eq]], format="csr")
    GT = sp.vstack([d.Gx @ system.T, d.Gy @ system.T], format="csr")
    return [(d.VFF, nF, nF), (D, nF, 2 * nF), (GT, 2 * nF, min(nF, n_eq))]


@pytest.mark.parametrize(
    "params, diagonals",
    [
        (dict(n=12, wall_method=1), True),
        (dict(n=12, wall_method=2), True),
        (dict(n=12, wall_method=3), True),
        (dict(n=30, h_over_dx=1.2), True),  # a two-layer stencil: fewer interior rows
        (dict(n=12, arrangement="jittered", jitter=0.2), False),  # off the lattice: CSR
    ],
)
@pytest.mark.parametrize("kernels", ["private", "public"])
def test_banded_products_are_the_csr_products_bit_for_bit(params, diagonals, kernels, monkeypatch):
    """With scipy's private y += A x kernels, and with the public products a scipy without
    them falls back to: the same bits either way."""
    import isph_verify.isph.banded as bm

    if kernels == "public":
        monkeypatch.setattr(bm, "dia_matvec", None)
        monkeypatch.setattr(bm, "csr_matvec", None)
    d, system, _ = discretise(make_scene(mode="march", **params))
    rng = np.random.default_rng(0)
    for M, rows, cols in _blocks(d, system):
        B = banded(M, rows, cols)
        assert (B.band is not None) == diagonals
        x = rng.standard_normal(M.shape[1])
        out = np.full(M.shape[0], np.nan)  # overwritten, not accumulated into
        assert np.array_equal(B.matvec(x, out=out), M @ x)
        assert np.array_equal(B @ x, M @ x)


def test_banded_keeps_a_descending_row_order_and_refuses_a_mixed_one():
    rng = np.random.default_rng(1)
    n = 30
    dense = np.zeros((n, n + 4))
    for i in range(n):  # a 3-point band; the last three rows also read a far column (a wall)
        lo, hi = max(i - 1, 0), min(i + 2, n)
        dense[i, lo:hi] = rng.standard_normal(hi - lo)
        if i >= n - 3:
            dense[i, n + i % 4] = rng.standard_normal()
    M = sp.csr_matrix(dense)
    x = rng.standard_normal(n + 4) * 10.0 ** rng.integers(-8, 8, n + 4)  # order matters
    order = np.lexsort((-M.indices, np.repeat(np.arange(n), np.diff(M.indptr))))
    desc = sp.csr_matrix((M.data[order], M.indices[order], M.indptr), shape=M.shape)
    for A in (M, desc):
        B = banded(A, n, n)  # the rows that read the far columns stay CSR
        assert B.band is not None and B.rest.nnz == A[n - 3 :].nnz
        assert np.array_equal(B @ x, A @ x)
        B = banded(A, n // 2, n)  # the lower half in the rest
        assert B.band is not None and B.rest.nnz == A[n // 2 :].nnz
        assert np.array_equal(B @ x, A @ x)
    mixed = desc.copy()
    mixed.indices[:2], mixed.data[:2] = mixed.indices[1::-1].copy(), mixed.data[1::-1].copy()
    B = banded(mixed, n, n)
    assert B.band is None and np.array_equal(B @ x, mixed @ x)


def test_banded_out_must_be_contiguous():
    B = banded(sp.eye(6, format="csr"), 6, 6)
    with pytest.raises(ValueError, match="contiguous"):
        B.matvec(np.ones(6), out=np.empty(12)[::2])


def test_method_1_solve_is_the_gauged_solver_bit_for_bit():
    d, system, _ = discretise(make_scene(n=16, mode="march"))
    fast, name = mm.step_solver(d, system)
    assert isinstance(fast, mm.CosinePPE) and name == "dct-transform"
    solve = system.solver(d)[0]
    rng = np.random.default_rng(2)
    for level in (0.0, 0.7):
        b = rng.standard_normal(system.n_eq)
        b[system.gauge] = level
        assert np.array_equal(fast(b.copy()), solve(b))
    scattered = mm.CosinePPE(fast.ts, system.gauge, 0)  # no block: every unknown scattered
    assert scattered.block is None
    b = rng.standard_normal(system.n_eq)
    assert np.array_equal(scattered(b.copy()), solve(b))
    d2, system2, _ = discretise(make_scene(n=16, mode="march", wall_method=2))
    assert not isinstance(mm.step_solver(d2, system2)[0], mm.CosinePPE)


def test_method_1_solve_without_the_private_dct_kernel_is_the_same_bits():
    """CosinePPE calls pocketfft's kernel directly (scipy.fft.dctn's dispatch was 20 us of a
    75 us transform at 102 x 102); a scipy without that private name gets the public dctn:
    the same bits either way, and the same as the gauged solver."""
    d, system, _ = discretise(make_scene(n=22, mode="march"))
    fast, _ = mm.step_solver(d, system)
    assert isinstance(fast, mm.CosinePPE) and fast._kernel is not None
    public = mm.CosinePPE(fast.ts, system.gauge, min(d.nF, system.n_eq))
    public._kernel = None
    solve = system.solver(d)[0]
    b = np.random.default_rng(4).standard_normal(system.n_eq)
    b[system.gauge] = 0.3
    want = solve(b)
    assert np.array_equal(fast(b.copy()), want) and np.array_equal(public(b.copy()), want)


@pytest.mark.parametrize(
    "params", [dict(n=12), dict(n=12, wall_method=2), dict(n=10, h_over_dx=1.2)]
)
def test_fast_paths_change_no_bit_of_the_march(params, monkeypatch):
    scene = make_scene(mode="march", steady_tol=1e-3, **params)
    d, system, _ = discretise(scene)
    fast = mm.march(d, system, snapshots=(0.01,))
    monkeypatch.setattr(mm, "banded", lambda M, rows, cols: BandedMatrix(None, sp.csr_matrix(M)))
    monkeypatch.setattr(mm, "step_solver", lambda d, system: system.solver(d))
    plain = mm.march(d, system, snapshots=(0.01,))
    assert fast.steps == plain.steps > 10
    assert np.array_equal(fast.u, plain.u) and np.array_equal(fast.p, plain.p)
    assert fast.rate == plain.rate
    assert np.array_equal(fast.history[0][1], plain.history[0][1])


def _exact_guard_step(d, system, u0):
    """The step at which the growth guard fires when max|u| is computed at every step."""
    ops = mm.MarchOperators(d, system)
    solve = system.solver(d)[0]
    u, pe = u0.T.ravel().copy(), np.zeros(0)
    bound = mm.GROWTH_LIMIT * max(float(np.abs(d.u_b).max()), float(np.abs(u).max()))
    for k in range(1, 100_000):
        u_new, _, pe = mm.step(ops, solve, u, pe, d.dt)
        rate = float(np.max(np.abs(u_new - u))) / d.dt
        if not (np.isfinite(rate) and float(np.max(np.abs(u_new))) <= bound):
            return k
        u = u_new
    raise AssertionError("no growth")


def test_growth_guard_fires_at_the_step_of_the_exact_check():
    scene = make_scene(n=10, h_over_dx=1.2, mode="march", courant=0.53)
    d, system, _ = discretise(scene)
    u0 = np.random.default_rng(3).standard_normal((d.nF, 2))
    k = _exact_guard_step(d, system, u0)
    with pytest.raises(NumericalError, match=rf"diverged at step {k} "):
        mm.march(d, system, t_end=50.0, steady_tol=0.0, u0=u0)
