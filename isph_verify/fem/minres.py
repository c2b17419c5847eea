"""Preconditioned MINRES (Paige & Saunders 1975) for the symmetric indefinite Stokes system.

The recurrences, scalar for scalar, and the stagnation tests are those of
``scipy.sparse.linalg.minres`` (SciPy 1.17, ``rtol`` = machine epsilon, ``shift`` = 0), so
the iterates are SciPy's up to the rounding of the vector updates, which are done in place
here (BLAS axpy): SciPy makes about a dozen passes with temporaries of the system size per
iteration, ~10 ms of the ~45 ms an iteration took at n = 256. What differs is the stopping
test, which is the caller's: ``stop(x, k, estimate)`` is offered every iterate with the
free estimate ``||r_k||_{M^-1} / ||b||_{M^-1}`` (``phibar / beta1``) and returns True to
stop, so the caller can test the true residual only when it may have converged.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

STAGNATED = "stagnated"  # SciPy's own tests fired: rounding, ill-conditioning (istop -1 ... 4)


def minres(matvec, psolve, b: np.ndarray, maxiter: int, stop: Callable) -> tuple:
    """MINRES from x = 0 for K x = b with the SPD preconditioner ``psolve`` ~ M^-1.

    Returns ``(x, iterations, reason)``, reason ``"stop"`` (``stop`` returned True),
    ``"maxiter"`` or ``STAGNATED``.
    """
    from scipy.linalg.blas import daxpy as axpy  # y += a x in one pass, in place

    eps = np.finfo(np.float64).eps
    x = np.zeros_like(b)
    r1 = b.copy()
    y = psolve(r1)
    beta1 = float(np.inner(r1, y))
    if beta1 < 0:
        raise ValueError("indefinite preconditioner")
    if beta1 == 0:
        return x, 0, "stop"
    beta1 = math.sqrt(beta1)
    oldb, beta, dbar, epsln, phibar = 0.0, beta1, 0.0, 0.0, beta1
    tnorm2, gmax, gmin, cs, sn = 0.0, 0.0, np.finfo(np.float64).max, -1.0, 0.0
    w, w2 = np.zeros_like(b), np.zeros_like(b)
    r2 = r1
    v = np.empty_like(b)
    for itn in range(1, maxiter + 1):
        np.multiply(y, 1.0 / beta, out=v)
        y = matvec(v)
        if itn >= 2:
            axpy(r1, y, a=-beta / oldb)
        alfa = float(np.inner(v, y))
        axpy(r2, y, a=-alfa / beta)
        r1, r2 = r2, y
        y = psolve(r2)
        oldb, beta = beta, float(np.inner(r2, y))
        if beta < 0:
            raise ValueError("indefinite preconditioner")
        beta = math.sqrt(beta)
        tnorm2 += alfa**2 + oldb**2 + beta**2
        exact = itn == 1 and beta / beta1 <= 10 * eps  # b lies in a 1-D invariant subspace
        # previous rotation, then the next one (SciPy's names)
        oldeps = epsln
        delta = cs * dbar + sn * alfa
        gbar = sn * dbar - cs * alfa
        epsln = sn * beta
        dbar = -cs * beta
        root = math.hypot(gbar, dbar)
        gamma = max(math.hypot(gbar, beta), eps)
        cs, sn = gbar / gamma, beta / gamma
        phi, phibar = cs * phibar, sn * phibar
        # w_k = (v - oldeps w_{k-2} - delta w_{k-1}) / gamma, in the buffer of w_{k-2}
        w1, w2 = w2, w
        w1 *= -oldeps
        w1 += v
        axpy(w2, w1, a=-delta)
        w1 *= 1.0 / gamma
        w = w1
        axpy(w, x, a=phi)
        if stop(x, itn, phibar / beta1):
            return x, itn, "stop"
        # SciPy's stagnation tests (rtol = eps)
        gmax, gmin = max(gmax, gamma), min(gmin, gamma)
        anorm = math.sqrt(tnorm2)
        ynorm = float(np.linalg.norm(x))
        test1 = math.inf if ynorm == 0 or anorm == 0 else phibar / (anorm * ynorm)
        test2 = math.inf if anorm == 0 else root / anorm
        if (
            exact
            or 1 + test1 <= 1
            or 1 + test2 <= 1
            or gmax / gmin >= 0.1 / eps
            or anorm * ynorm * eps >= beta1
            or test1 <= eps
            or test2 <= eps
        ):
            return x, itn, STAGNATED
    return x, maxiter, "maxiter"
