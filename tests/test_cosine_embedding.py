"""The cosine-transform PPE solve embedded in a grid of fast length (isph/cosine_embedding.py)
is exact: residuals at rounding against the operator itself, and the plain DCT-II solve's
solution to rounding, on a model Neumann 9-point operator and on the cavity's PPE."""

import numpy as np
import pytest
import scipy.sparse as sp

from isph_verify.isph.cosine_embedding import EmbeddedCosineSolver, slow_cosine_length
from isph_verify.isph.lattice_solvers import NotDiagonal, TransformSolver, gauged_solver

pytestmark = pytest.mark.verification


def neumann_1d(m):
    """Second difference with the half-sample reflection p(-1) = p(0), p(m) = p(m - 1)."""
    T = sp.diags([np.ones(m - 1), -2.0 * np.ones(m), np.ones(m - 1)], [-1, 0, 1]).tolil()
    T[0, 0] = T[m - 1, m - 1] = -1.0
    return T.tocsr()


def model(mi, mj, seed=0):
    """A 9-point operator, diagonal in the 2-D DCT-II, its unknowns in a shuffled order."""
    Ti, Tj = neumann_1d(mi), neumann_1d(mj)
    A = sp.kron(Ti, sp.eye(mj)) + sp.kron(sp.eye(mi), Tj) + 0.25 * sp.kron(Ti, Tj)
    ij = np.array([(i, j) for i in range(mi) for j in range(mj)])
    perm = np.random.default_rng(seed).permutation(mi * mj)
    return sp.csr_matrix(A)[perm][:, perm], ij[perm]


@pytest.mark.parametrize("shape", [(47, 24), (24, 47), (47, 41), (101, 61)])
def test_embedded_solve_is_exact(shape):
    A, ij = model(*shape)
    E = EmbeddedCosineSolver(A, ij)
    assert E.big != E.shape  # at least one axis embedded
    b = np.random.default_rng(3).standard_normal(A.shape[0])
    b -= b.mean()  # compatible: A's range is orthogonal to the constants
    u = E.solve(b)
    assert np.linalg.norm(A @ u - b) <= 1e-12 * np.linalg.norm(b)
    ref = TransformSolver(A, ij, "dct").solve(b)  # the plain transform, an exact solver
    assert np.abs((u - u.mean()) - ref).max() <= 1e-11 * np.abs(ref).max()


def test_wider_stencil_is_declined():
    A, ij = model(47, 20)
    wide = A @ A  # reach 2: the mirror lines do not close it
    with pytest.raises(NotDiagonal):
        EmbeddedCosineSolver(wide, ij)


def test_cavity_ppe_at_a_slow_length_is_solved_embedded():
    from isph_verify.isph.solve import discretise
    from isph_verify.scene import make_scene

    d, system, _ = discretise(make_scene(n=45, mode="march"))  # 47 x 47 PPE grid, 47 prime
    assert slow_cosine_length(47) and not slow_cosine_length(102) and not slow_cosine_length(18)
    solve, name = system.solver(d)
    assert name == "dct-embedded"
    A = system.A.tolil()
    g = system.gauge
    A[g, :] = 0.0
    A[g, g] = 1.0  # the gauged system the march solves (P_g = b_g)
    b = np.random.default_rng(4).standard_normal(system.n_eq)
    x = solve(b)
    assert np.linalg.norm(A.tocsr() @ x - b) <= 1e-11 * np.linalg.norm(b)
    plain, _ = gauged_solver(system.A, g, None, None)  # sparse LU of the same gauged matrix
    assert np.abs(x - plain(b)).max() <= 1e-10 * np.abs(x).max()


@pytest.mark.parametrize("shape", [(47, 24), (24, 47), (47, 41)])
def test_capacitance_is_the_mirror_difference_of_unit_source_solves(shape):
    from scipy.fft import dctn, idctn

    A, ij = model(*shape)
    E = EmbeddedCosineSolver(A, ij)
    (gi, gj), (mi, mj) = E.gamma, E.mirror
    F = np.zeros((len(gi),) + E.big)
    F[np.arange(len(gi)), gi, gj] = 1.0  # a unit source on each point of Gamma
    U = idctn(
        dctn(F, type=2, norm="ortho", axes=(1, 2)) * E.lam_inv, type=2, norm="ortho", axes=(1, 2)
    )
    C_ref = (U[:, gi, gj] - U[:, mi, mj]).T
    assert np.abs(E._capacitance(len(gi)) - C_ref).max() <= 1e-12 * np.abs(C_ref).max()
