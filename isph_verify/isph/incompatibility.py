"""The PPE's compatibility condition off the lattice: its left null vector and a projection.

With dP/dn = 0 closed implicitly at every wall (the pin-gauge methods) the PPE matrix
A = L T annihilates constants (every row of [16] is a sum of differences P_a - P_b), so A is
singular and A x = b is solvable only if y^T b = 0 for the left null vector y (A^T y = 0).
On the regular lattice y is uniform and the SPH source satisfies the condition to rounding
(the README's "compatible"), so replacing the gauge row by P_g = 0 loses nothing. Off the
lattice y is not uniform ([16] is symmetric only after weighting by the masses, and the
dummy folding breaks even that) and the source of a jittered set is not compatible: replacing
a row would put the incompatible part into a point source at the gauge particle (the README's
Method 2 measurement: a pressure spike and a 4x larger velocity error). Instead the
incompatible part is projected out explicitly,

    b' = b - y (y^T b) / (y^T y),

the orthogonal projection onto the range of A (the least-squares compatible source), and its
relative size |y^T b| / (|y| |b|) is reported. Then A x = b' is solvable, and fixing the
constant by P_g = 0 gives up no equation (the gauge row holds by compatibility).

y is computed, not assumed: with A_g the matrix whose gauge row g is replaced by e_g^T
(A_g = A + e_g (e_g - a_g)^T, a_g the row), A^T y = 0 with y_g = 1 is equivalent to
A_g^T y = e_g - a_g, one transposed solve: a sparse LU of A_g up to ``LU_MAX`` unknowns,
GMRES beyond, preconditioned by the cosine transform of the mean lattice stencil where it
applies (``coupled_preconditioner``), else (or when that does not converge) by algebraic
multigrid (tests check A^T y = 0).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

SINGULAR_TOL = 1e-12  # |A 1| / |A|: the matrix annihilates constants (a pin-gauge closure)


def annihilates_constants(A: sp.spmatrix) -> bool:
    """True when A 1 = 0 to rounding (relative to the largest entry of A)."""
    scale = float(abs(A).max())
    return bool(np.abs(A @ np.ones(A.shape[1])).max() <= SINGULAR_TOL * scale * 10)


def left_null_vector(A: sp.spmatrix, gauge: int, transform=None) -> np.ndarray:
    """The left null vector y of the singular PPE matrix A (A^T y = 0), scaled to y_g = 1.

    Parameters
    ----------
    A : (m, m) sparse matrix
        Singular with A 1 = 0 (one-dimensional null space).
    gauge : int
        A row whose replacement by e_g^T makes A regular (the gauge particle).
    transform : callable, optional
        Above ``LU_MAX`` unknowns: an approximate inverse of A^T by a fast transform
        (``coupled_preconditioner.ppe_transpose_preconditioner``), tried before the
        algebraic multigrid (which remains the fallback).

    Returns
    -------
    (m,) array
    """
    A = sp.csr_matrix(A)
    m = A.shape[0]
    a_g = A[gauge].toarray().ravel()
    keep = np.ones(m)
    keep[gauge] = 0.0
    Ag = sp.diags(keep) @ A + sp.csr_matrix(([1.0], ([gauge], [gauge])), shape=A.shape)
    rhs = -a_g
    rhs[gauge] += 1.0
    if m > LU_MAX:
        At = Ag.T.tocsr()
        y = None if transform is None else _transform_solve(At, rhs, np.ones(m), transform)
        if y is None:
            y = _amg_solve(At, rhs, x0=np.ones(m))
        return y / y[gauge]  # y_g = 1 holds to the solve's tolerance only: exactly here
    # COLAMD: measured 0.24 s against MMD_AT_PLUS_A's 2.7 s for this transposed matrix at
    # 100 x 100 (the replaced row makes A_g^T's pattern unsymmetric)
    lu = spla.splu(Ag.T.tocsc(), permc_spec="COLAMD")
    y = lu.solve(rhs)
    return y + lu.solve(rhs - Ag.T @ y)  # one step of iterative refinement


# Above this many unknowns the transposed solve is GMRES with an algebraic multigrid
# preconditioner: the LU's fill grows like m^1.5 (measured 5.6 s CPU at 400 x 400 jittered,
# 4 GB and minutes at 1000 x 1000), the AMG cost like m (2.4 s at 400 x 400, ~25 iterations)
LU_MAX = 40_000
AMG_RTOL = 1e-13  # relative residual of A_g^T y = e_g - a_g: y within ~1e-11 of the LU's


def _amg_solve(A: sp.csr_matrix, b: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """A x = b by GMRES preconditioned with smoothed aggregation (pyamg, A nonsymmetric);
    the tolerance is on the true residual (scipy's GMRES checks it at each restart)."""
    import pyamg

    from ..errors import NumericalError
    from ..resources import one_blas_thread, seeded_legacy_rng

    # small dense kernels throughout: one BLAS thread (resources.one_blas_thread)
    limit = one_blas_thread()
    its: list = []
    with limit:
        with seeded_legacy_rng():  # its spectral-radius estimates draw np.random.rand
            ml = pyamg.smoothed_aggregation_solver(A, symmetry="nonsymmetric", max_coarse=500)
        x, _ = spla.gmres(
            A,
            b,
            x0=x0,
            M=ml.aspreconditioner(),
            rtol=AMG_RTOL,
            atol=0.0,
            restart=100,
            maxiter=5,
            callback=its.append,
            callback_type="pr_norm",
        )
    rel = float(np.linalg.norm(b - A @ x) / np.linalg.norm(b))
    if not rel <= AMG_RTOL:
        raise NumericalError(
            f"solver: the PPE's left null vector did not converge ({len(its)} AMG-GMRES "
            f"iterations, relative residual {rel:.2e})"
        )
    return x


# GMRES iterations allowed with the transform preconditioner before the multigrid takes over
# (measured 29 at 400 x 400, jitter 0.2)
TRANSFORM_MAXITER = 200
# Relative residual of the transform-preconditioned solve. y enters the steady solve only
# through the incompatible part sigma y of the PPE source (the bordered system, ``steady``),
# |sigma| ~ 7.6e-4 |s| at 400 x 400, jitter 0.2 (``ppe_incompatibility``), so an error e in y
# moves that source by |sigma| |e|: at 1e-10 (y within 1.2e-11 of the 1e-13 solve's at N = 30,
# 100, 400) the source moves by ~1e-14 relative, far below the coupled solve's own tolerance
# (1e-10).
# Measured at 400 x 400, jitter 0.2, against 1e-13: 29 instead of 35 iterations, the steady
# fields within 3.2e-15 (u) and 1.7e-15 (p) relative; at 1e-8, 25 iterations and 4.5e-13.
TRANSFORM_RTOL = 1e-10


def _transform_solve(A: sp.csr_matrix, b: np.ndarray, x0: np.ndarray, transform):
    """A x = b by GMRES preconditioned with ``transform`` to ``TRANSFORM_RTOL`` on the true
    residual, or None when it does not get there within ``TRANSFORM_MAXITER`` iterations.

    On a disordered set the lattice Laplacian of the mean stencil is spectrally close to the
    PPE matrix (the jitter perturbs each row, not the operator's scale), so the transform
    inverse is a preconditioner like the multigrid, without its set-up: measured at
    400 x 400, jitter 0.2, 35 iterations (to 1e-13) and 0.5 s CPU against the multigrid's 27
    iterations and 1.5 s (0.45 s of set-up), y within 9e-9 of the multigrid's (the two differ
    by 3e-9 between pyamg settings at the same tolerance)."""
    from ..resources import one_blas_thread

    m = A.shape[0]
    with one_blas_thread():
        x, _ = spla.gmres(
            A,
            b,
            x0=x0,
            M=spla.LinearOperator((m, m), matvec=transform, dtype=float),
            rtol=TRANSFORM_RTOL,
            atol=0.0,
            restart=100,
            maxiter=TRANSFORM_MAXITER // 100,
        )
    rel = float(np.linalg.norm(b - A @ x) / np.linalg.norm(b))
    return x if rel <= TRANSFORM_RTOL else None


def ppe_null_vector(d, ps_sys):
    """The left null vector of the steady PPE matrix L T_s of a disordered set, or None.

    T_s is the steady parametrisation of the wall method (``PressureSystem.steady_unknowns``:
    Method 3's explicit dummies fold onto their walls, so it shares Method 1's matrix). None
    on the lattice (its path is unchanged), for the shift gauge (Method 2: no row is given
    up, the offset absorbs the level) and when the matrix does not annihilate constants.

    Parameters
    ----------
    d : Discretisation
    ps_sys : PressureSystem

    Returns
    -------
    (n_eq,) array or None
    """
    if d.on_lattice or ps_sys.shift_gauge:
        return None
    T, coupled = ps_sys.steady_unknowns(d)
    if coupled:
        return None
    # the pressure system's own matrix when the steady map is its own (``walls``: the same
    # product, bit for bit), else formed
    A = ps_sys.A if T is ps_sys.T else (d.L[: ps_sys.n_eq] @ T).tocsr()
    if not annihilates_constants(A):
        return None
    transform = None
    if A.shape[0] > LU_MAX:
        from .coupled_preconditioner import ppe_transpose_preconditioner

        transform = ppe_transpose_preconditioner(d, ps_sys.n_eq)
    return left_null_vector(A, ps_sys.gauge, transform)


def project(b: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, float]:
    """``b`` with its incompatible part removed, and that part's relative size.

    Returns
    -------
    (b', size) with b' = b - y (y^T b) / (y^T y) and size = |y^T b| / (|y| |b|) (0 for b = 0).
    """
    yb = float(y @ b)
    yy = float(y @ y)
    nb = float(np.linalg.norm(b))
    size = float(abs(yb) / (np.sqrt(yy) * nb)) if nb > 0 else 0.0
    return b - y * (yb / yy), size


def null_vector_report(A: sp.spmatrix, y: np.ndarray, masses: np.ndarray | None = None) -> dict:
    """How good y is and how far it is from uniform (and from the masses, if given)."""
    yn = y / np.abs(y).max()
    out = {
        "residual": float(np.abs(A.T @ y).max() / (abs(A).max() * np.abs(y).max())),
        "nonuniformity": float(yn.std() / abs(yn.mean())),
    }
    if masses is not None:
        w = masses / masses.mean() * yn.mean()
        out["distance_from_masses"] = float(np.abs(yn - w).max() / abs(yn.mean()))
    return out
