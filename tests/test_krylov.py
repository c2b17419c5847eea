"""Right-preconditioned GMRES (``isph.krylov.right_gmres``) and its use by the steady solver.

Its stopping rule is the true relative residual, the rule of scipy's GMRES that it replaces on
the restarted (off-lattice) paths; the lattice paths keep scipy's GMRES bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from isph_verify.errors import NumericalError
from isph_verify.isph import steady
from isph_verify.isph.krylov import right_gmres


def _system(n=400, seed=0):
    """A nonsymmetric, diagonally dominant sparse system and its Jacobi preconditioner."""
    rng = np.random.default_rng(seed)
    A = sp.random(n, n, density=0.02, random_state=seed, format="csr")
    A = (A + sp.diags(4.0 + rng.random(n))).tocsr()
    b = rng.standard_normal(n)
    d = A.diagonal()
    return A, b, spla.LinearOperator((n, n), matvec=lambda r: r / d, dtype=float)


@pytest.mark.parametrize("restart", [5, 30])
def test_true_residual_meets_the_tolerance(restart):
    A, b, M = _system()
    for x0 in (None, np.ones(len(b))):
        x, its, history, ok = right_gmres(A, b, M, 1e-10, restart, 50, x0=x0)
        res = np.linalg.norm(b - A @ x) / np.linalg.norm(b)
        assert ok and res <= 1e-10
        assert 0 < its <= restart * 50
        assert len(history) == its + 1
        # the history ends on the residual recomputed from x (relative to ||b||)
        assert history[-1] == pytest.approx(res, rel=1e-6)


def test_unconverged_is_reported():
    A, b, M = _system()
    x, its, _, ok = right_gmres(A, b, M, 1e-14, 2, 1)
    assert not ok and its == 2
    assert np.linalg.norm(b - A @ x) > 1e-14 * np.linalg.norm(b)


def test_restarted_gmres_raises_with_its_residuals():
    A, b, M = _system()
    # rounding stops the residual far above 1e-20 (pyamg's stagnation exit or 2000 steps)
    with pytest.raises(NumericalError, match=r"test system did not converge: \d+ iterations"):
        steady._gmres(A, b, M, 1e-20, "test system", restart=10)


def test_unrestarted_gmres_is_scipys_bit_for_bit():
    """The lattice paths (restart 200): scipy's left-preconditioned GMRES, the same bits."""
    A, b, M = _system()
    z, its = steady._gmres(A, b, M, 1e-10, "test system")
    ref, info = spla.gmres(A, b, M=M, rtol=1e-10, atol=0.0, restart=200, maxiter=10)
    assert info == 0 and np.array_equal(z, ref)
    assert its > 0
