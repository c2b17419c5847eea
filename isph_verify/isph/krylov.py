"""Right-preconditioned restarted GMRES on pyamg's modified Gram-Schmidt Arnoldi process.

``right_gmres`` solves A x = b as (A M) u = b, x = x0 + M u, with pyamg's GMRES(m)
(``pyamg.krylov.gmres``, ``orthog="mgs"``: the Arnoldi vectors orthogonalised one at a time by
BLAS dot and axpy, in place). With the preconditioner on the right the residual GMRES
minimises is the true one, b - A x, so its stopping rule is the true relative residual
||b - A x|| <= rtol ||b|| (the estimate inside a cycle, and the residual recomputed from x at the
end of every cycle: pyamg returns success only on the recomputed one), the rule scipy's
left-preconditioned GMRES reaches by adapting its inner tolerance to the true residual after
each cycle. Saad, Iterative Methods for Sparse Linear Systems, 2nd ed. (SIAM 2003), sec. 9.3.2.

Measured against ``scipy.sparse.linalg.gmres`` (left-preconditioned, MGS by numpy dot and a
temporary per axpy) on the coupled steady system of 400 x 400 jittered (0.2) particles
(481,605 unknowns, GMRES(30), one BLAS thread, loaded 2-core machine, five runs each,
alternating): 52 instead of 53 iterations, 1.96-2.47 s against 2.32-2.93 s (mean 2.23 against
2.65 s); scipy's GMRES on the same right-preconditioned operator: 2.36 s. The Arnoldi step's own
time (the solve less its products) 0.40-0.45 s against 0.58-0.63 s.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse.linalg as spla


def right_gmres(A, b, M, rtol: float, restart: int, maxiter: int, x0=None):
    """Solve A x = b to ||b - A x|| <= rtol ||b|| by right-preconditioned GMRES(``restart``).

    Parameters
    ----------
    A, M : LinearOperator or sparse matrix
        The operator and the preconditioner (an approximate inverse of A), applied as A (M v).
    b : (n,) array
    rtol : float
        Relative tolerance on the true residual.
    restart : int
        Arnoldi vectors per cycle (GMRES(m)).
    maxiter : int
        Cycles at most (so at most ``restart * maxiter`` iterations).
    x0 : (n,) array, optional
        Initial guess (zero if not given).

    Returns
    -------
    x : (n,) array
    iterations : int
        Arnoldi steps taken (products with A M, not counting the residuals recomputed at the
        end of each cycle).
    history : list of float
        Residual norms relative to ||b|| (estimates within a cycle, recomputed at its end).
    converged : bool
        The true relative residual is at most ``rtol`` (from pyamg's own recomputed residual,
        or recomputed here when pyamg stops for another reason).
    """
    from pyamg.krylov import gmres  # lazy: 80 ms of imports the lattice path never needs

    A = spla.aslinearoperator(A)
    M = spla.aslinearoperator(M)
    n = len(b)
    nb = float(np.linalg.norm(b))
    if nb == 0.0:
        return (np.zeros(n) if x0 is None else np.array(x0, dtype=float)), 0, [], True
    r0 = b if x0 is None else b - A.matvec(x0)
    nr0 = float(np.linalg.norm(r0))
    if nr0 <= rtol * nb:  # the guess already meets the tolerance
        return np.array(x0, dtype=float), 0, [nr0 / nb], True

    def am(v):
        # pyamg forms b - (A M) u0 with u0 = 0 before its first cycle: no products for that
        return np.zeros(n) if not v.any() else A.matvec(M.matvec(v))

    residuals: list = []
    u, info = gmres(
        spla.LinearOperator((n, n), matvec=am, dtype=float),
        r0,
        tol=rtol * nb / nr0,  # relative to ||r0|| in pyamg: ||b|| when x0 = 0
        restart=restart,
        maxiter=maxiter,
        orthog="mgs",
        residuals=residuals,
    )
    x = M.matvec(u)
    if x0 is not None:
        x = x + x0
    history = [r / nb for r in residuals]
    # ``residuals``: the initial residual, then one entry per Arnoldi step (a cycle's last
    # step enters as the residual recomputed at its end)
    iterations = max(len(residuals) - 1, 0)
    converged = info == 0
    if info != 0:  # pyamg's stagnation exit (-1) or the cycles exhausted: check the residual
        converged = bool(np.linalg.norm(b - A.matvec(x)) <= rtol * nb)
    return x, iterations, history, converged
