"""The steady state of the marched scheme, solved directly.

At a steady state of [6]-[12] the correction cancels the viscous increment, (V u)_F = (G P)_F,
so u* = u + dt G P and the PPE [9] becomes D u = dt (L - D G) P. With T the implicit map from
pressure unknowns to all particle pressures this is the saddle-point system

    [ V_FF    0      -Gx T          ] [u]   [-V_FB u_B - g_x]
    [ 0       V_FF   -Gy T          ] [v] = [-V_FB v_B - g_y]
    [ Dx_EF   Dy_EF  -dt (L - D G) T] [p]   [-D_EB u_B]

(plus, for Method 2, the rows p_B - M p = 0). The term dt (L - D G) is the difference between
the compact PPE Laplacian [16] and the wide Laplacian D G built from [15] and [14]: it is why
the SPH projection is inexact and why the steady state depends on dt (it acts like a
Rhie-Chow pressure stabilisation of size C dx^2). Same dt and same gauge as the march
(walls.py).

Off the lattice (a disordered set) the pin-gauge PPE's source is not compatible with the
singular matrix L T (``incompatibility``): the march projects the incompatible part out along
the left null vector y, so its fixed point satisfies the PPE rows up to y sigma, sigma a
scalar unknown, with P_g = 0 as an extra equation. The steady solve is that bordered system
(no PPE row is given up); sigma's relative size is reported as ``ppe_incompatibility``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.fft import dstn, idstn

from ..errors import NumericalError
from ..resources import one_blas_thread
from ..threads import both, fft_workers
from .auto_solver import auto_solver
from .discretisation import Discretisation
from .lattice_solvers import EmbeddedDirichletInverse, needs_embedding, stencil_symbol
from .walls import PressureSystem


@dataclass
class SteadySystem:
    K: sp.csr_matrix
    rhs: np.ndarray
    nF: int
    T: sp.csr_matrix  # (n x np) all pressures from pressure unknowns
    n_p: int  # pressure unknowns (Method 2's wall offset c follows them)


def bordering(d: Discretisation, ps_sys: PressureSystem):
    """The left null vector y of the steady PPE matrix off the lattice, else None
    (``incompatibility.ppe_null_vector``): the lattice path is unchanged."""
    from .incompatibility import ppe_null_vector

    return ppe_null_vector(d, ps_sys)


def incompatibility_report(d: Discretisation, ps_sys: PressureSystem, y, u, p) -> dict:
    """Relative size |y^T s| / (|y| |s|) of the PPE source s = D u* (+ walls) of the steady
    state, u* = u + dt G p: the part the march and the bordered system project out."""
    from . import incompatibility as inc

    us = u + d.dt * np.column_stack([d.Gx @ p, d.Gy @ p])
    src = d.divergence(us, ps_sys.n_eq)
    return {
        "relative": inc.project(src, y)[1],
        "null_vector_nonuniformity": float(
            np.std(y / np.abs(y).max()) / abs(np.mean(y / np.abs(y).max()))
        ),
    }


def steady_system(d: Discretisation, ps_sys: PressureSystem, y=None) -> SteadySystem:
    """The steady saddle system; with ``y`` (``bordering``) the bordered system: unknown
    sigma (last), PPE rows minus y sigma, and the extra row P_g = 0."""
    nF, n = d.nF, d.n
    n_eq = ps_sys.n_eq
    T, coupled = ps_sys.steady_unknowns(d)
    GxT, GyT = (d.Gx @ T).tocsr(), (d.Gy @ T).tocsr()
    DxF, DyF = d.DxF[:n_eq], d.DyF[:n_eq]
    LT = d.L[:n_eq] @ T
    stab = -d.dt * (LT - DxF @ GxT - DyF @ GyT)
    blocks = [[d.VFF, None, -GxT], [None, d.VFF, -GyT], [DxF, DyF, stab]]
    f = d.forcing
    rhs = [-f[:, 0], -f[:, 1], -d.div_wall[:n_eq]]
    if coupled:
        # The explicit closure joins the system as rows p_B - E p (+ c) = b. With the shift
        # gauge no PPE row is given up: the march's fixed point lets the explicit pressures
        # lag their closure by a uniform offset c, p_B = E p + b - c, with P_g = 0 fixing the
        # level (see march.py). Unknowns (u, v, p, c): one extra column and row (gauge).
        nB = n - n_eq
        extra = 1 if ps_sys.shift_gauge else 0
        coupling = sp.hstack(
            [sp.csr_matrix((nB, 2 * nF)), sp.eye(nB, n, k=n_eq) - ps_sys.E]
            + ([sp.csr_matrix(np.ones((nB, 1)))] if extra else [])
        )
        top = sp.bmat(blocks)
        if extra:
            top = sp.hstack([top, sp.csr_matrix((2 * nF + n_eq, 1))])
        b_rows = np.zeros(nB) if ps_sys.b is None else np.asarray(ps_sys.b, float)
        parts = [top, coupling]
        rhs += [b_rows]
        if extra:
            parts.append(
                sp.csr_matrix(([1.0], ([0], [2 * nF + ps_sys.gauge])), shape=(1, 2 * nF + n + 1))
            )
            rhs.append(np.zeros(1))
        K = sp.vstack(parts).tocsr()
        if extra:
            return SteadySystem(K=K, rhs=np.concatenate(rhs), nF=nF, T=T, n_p=n)
    else:
        K = sp.bmat(blocks, format="csr")
    if y is not None:
        m = 2 * nF + n_eq
        col = sp.csr_matrix(np.concatenate([np.zeros(2 * nF), -y])[:, None])
        row = sp.csr_matrix(([1.0], ([0], [2 * nF + ps_sys.gauge])), shape=(1, m + 1))
        K = sp.vstack([sp.hstack([K, col]), row]).tocsr()
        return SteadySystem(
            K=K, rhs=np.concatenate(rhs + [np.zeros(1)]), nF=nF, T=T, n_p=T.shape[1]
        )
    rhs = np.concatenate(rhs)
    # gauge: the same row the march pins, P_g = 0 (the pin-gauge methods are compatible:
    # giving up this row loses nothing, tests/test_isph_solver.py)
    row = 2 * nF + ps_sys.gauge
    keep = np.ones(K.shape[0])
    keep[row] = 0.0
    K = (sp.diags(keep) @ K + sp.csr_matrix(([1.0], ([row], [row])), shape=K.shape)).tocsr()
    rhs[row] = 0.0
    return SteadySystem(K=K, rhs=rhs, nF=nF, T=T, n_p=T.shape[1])


@dataclass
class SteadyResult:
    u: np.ndarray
    p: np.ndarray
    residual: float  # ||K z - b|| / ||b||
    iterations: int
    solver: str
    timings: dict
    ppe_incompatibility: dict | None = None


def viscous_inverse(d: Discretisation, check_tol: float = 1e-10):
    """Inverse of the fluid viscous block V_FF by the 2-D sine transform (DST-I).

    On the frozen lattice every fluid row of [17] carries the same stencil truncated at the
    fluid's edge (the wall and dummy velocities are prescribed: their columns are in the
    forcing), so V_FF is the stencil operator with zero values outside the fluid grid. A
    stencil that reaches one layer (h = dx: 9 points) sees only the wall row, which is exactly
    the odd reflection DST-I assumes, so one transform pair inverts it. A wider stencil
    (h = 1.2 dx, 1.5 dx: reach 2) is inverted exactly by the capacitance embedding
    (``EmbeddedDirichletInverse``), as is the 9-point one when N + 1 has a large prime factor.
    Exactness is not assumed: the inverse checks itself against V_FF on a random vector when
    built (``check_tol``, relative residual) and is declared a preconditioner only otherwise.
    Off the lattice (a disordered set) the interior stencil of reach 1 with the odd reflection
    is a preconditioner. Returns (apply, exact).
    """
    if d.ps.period is not None:  # the channel: Fourier along x, banded along y
        from .periodic_inverse import periodic_viscous_inverse

        return periodic_viscous_inverse(d, check_tol)
    N = d.ps.n_side
    ij = d.ps.ij[: d.nF]
    c = (N // 2) * N + N // 2  # a central fluid particle: its row is the interior stencil
    row = d.V[c]
    off = d.ps.ij[row.indices] - ij[c]

    def lam_of(theta_j, theta_i):  # indexed [j, i]: fluid particles are row-major, i fastest
        return stencil_symbol(off[:, ::-1], row.data, theta_j, theta_i)

    reach = int(np.abs(off).max())
    if d.on_lattice and (reach > 1 or needs_embedding(N)):
        # N + 1 with a large prime factor (N = 400: 401): pocketfft's Bluestein DST-I is
        # 4-6x slower than a 5-smooth length, so the 9-point inverse embeds too (3x faster at
        # N = 400)
        apply = _grid_apply(EmbeddedDirichletInverse(lam_of, N, reach=reach).solve, N)
        return apply, _is_inverse(apply, d, check_tol)
    if needs_embedding(N):
        from .coupled_preconditioner import fast_length, viscous_inverse_dst2

        if fast_length(N):
            # off the lattice with a slow DST-I but a fast DST-II (N = 400): the mean interior
            # stencil by the DST-II, half the embedding's cost (coupled_preconditioner)
            return _grid_apply(viscous_inverse_dst2(d), N), False
        # off the lattice: the inverse of the interior stencil of reach 1 with zero values from
        # the first layer outside (for a wider stencil the odd reflection is not exact
        # either; measured 33 instead of 31 coupled GMRES iterations at N = 100,
        # h = 1.2 dx, each preconditioner application 3x cheaper)
        return _grid_apply(EmbeddedDirichletInverse(lam_of, N).solve, N), False
    theta = np.arange(1, N + 1) * np.pi / (N + 1)
    lam = lam_of(theta, theta)

    def apply(r):
        shape = r.shape
        R = r.reshape(N, N, -1) if r.ndim == 2 else r.reshape(N, N)
        lam_b = lam[:, :, None] if r.ndim == 2 else lam
        w = fft_workers(R.size)
        Z = dstn(R, type=1, axes=(0, 1), workers=w) / lam_b
        return idstn(Z, type=1, axes=(0, 1), workers=w).reshape(shape)

    def apply_stacked(z):
        """The same on stacked components (u then v, each fluid-ordered): the (k, N, N) view
        needs no transposed copies."""
        w = fft_workers(z.size)
        Z = dstn(z.reshape(-1, N, N), type=1, axes=(1, 2), workers=w)
        Z /= lam  # in place, and the inverse overwrites its input: no temporaries
        return idstn(Z, type=1, axes=(1, 2), overwrite_x=True, workers=w).ravel()

    apply.stacked = apply_stacked
    if not (d.on_lattice and reach == 1):
        return apply, False
    return apply, _is_inverse(apply, d, check_tol)


def _grid_apply(solve, N: int):
    """``apply`` on (nF,) / (nF, k) fluid arrays and ``apply.stacked`` on (u then v) vectors
    for a solver of (..., N, N) grids."""

    def apply(r):
        shape = r.shape
        R = r.reshape(N, N, -1) if r.ndim == 2 else r.reshape(N, N)
        R = np.moveaxis(R, -1, 0) if r.ndim == 2 else R
        out = solve(R)
        return (np.moveaxis(out, 0, -1) if r.ndim == 2 else out).reshape(shape)

    apply.stacked = lambda z: solve(z.reshape(-1, N, N)).ravel()
    return apply


def _is_inverse(apply, d: Discretisation, tol: float) -> bool:
    """``apply`` inverts V_FF: relative residual below ``tol`` on a random vector (the
    transform solvers' self-check, as in ``lattice_solvers.TransformSolver``), through
    ``fluid_product`` (V_FF itself is not formed for it)."""
    b = np.random.default_rng(1).standard_normal(d.nF)
    return bool(np.linalg.norm(d.fluid_product("V", apply(b)) - b) <= tol * np.linalg.norm(b))


class SaddleOperator:
    """The steady system applied matrix-free (no sparse products such as D G are formed).

    Unknowns z = (u, v, q): fluid velocities (stacked, u then v) and pressure unknowns q, with
    p_all = T q. The blocks are multiplied out once: GT = [Gx T; Gy T], LT = L T; the divergence
    D = [Dx Dy] is applied as its two halves (``div``: stacking them costs more than it saves).
    """

    def __init__(self, d: Discretisation, ps_sys: PressureSystem):
        self.d, self.sys = d, ps_sys
        self.n_eq = ps_sys.n_eq
        self.T, self.coupled = ps_sys.steady_unknowns(d)
        self.nq = self.T.shape[1]
        self.offset = self.coupled and ps_sys.shift_gauge  # the explicit offset c (see above)
        self.nz = self.nq + (1 if self.offset else 0)
        n_eq = self.n_eq
        # without a closure D_F u is the full rows of D on (u, 0) (``fluid_product``: the same
        # values), so D's fluid blocks (0.18 GB at N = 1000) are not formed
        self.Dx = self.Dy = None
        if d.Q is not None:
            self.Dx, self.Dy = _rows(d.DxF, n_eq), _rows(d.DyF, n_eq)
        # GT = [Gx T; Gy T] as its two halves (``forces``: one product each, on two threads)
        self.GxT, self.GyT = (sp.csr_matrix(G @ self.T) for G in (d.Gx, d.Gy))
        if self.T is ps_sys.T:
            # the pressure system's own matrix A = L[:n_eq] T: the same product, formed once
            # (a second copy was 0.1 GB and a sparse product at N = 1000)
            self.LT = ps_sys.A
        else:
            self.LT = (_rows(d.L, n_eq) @ self.T).tocsr()
        self.g = ps_sys.gauge
        self.b_mom = -d.forcing.T.ravel()  # wall velocities and body force, viscous rows
        self.b_ppe = -d.div_wall[: self.n_eq].copy()

    def viscous(self, uv):
        """blockdiag(V_FF, V_FF) uv, as two products (the coupled path only; stacking the
        blocks costs seconds at 10^6 particles and saves nothing: the same rows, the same
        bits)."""
        nF, VFF = self.d.nF, self.d.VFF
        return np.concatenate(both(lambda: VFF @ uv[:nF], lambda: VFF @ uv[nF:], nF))

    def ppe_rows(self, uv, gp, q):
        """D u - dt (L p - D G p) = D (u + dt G p) - dt L p on the equation rows."""
        dt = self.d.dt
        w = np.multiply(gp, dt)  # in place from here: the same operations as written above
        w += uv
        out = self.div(w)
        del w
        lp = self.LT @ q[: self.nq]
        lp *= dt
        out -= lp
        return out

    def div(self, uv):
        """D u on the equation rows for stacked velocities (u then v)."""
        d, nF, n_eq = self.d, self.d.nF, self.n_eq
        if self.Dx is None:
            dx, dy = both(
                lambda: d.fluid_product("Dx", uv[:nF], n_eq),
                lambda: d.fluid_product("Dy", uv[nF:], n_eq),
                n_eq,
            )
        else:
            dx, dy = both(lambda: self.Dx @ uv[:nF], lambda: self.Dy @ uv[nF:], n_eq)
        return dx + dy

    def forces(self, q):
        """G p on fluid rows (stacked), from the pressure-block vector."""
        p = q[: self.nq]
        return np.concatenate(both(lambda: self.GxT @ p, lambda: self.GyT @ p, self.d.nF))

    def pressure_rows(self, q, ppe):
        """Assemble the q-rows: PPE rows and the closure's coupling rows.

        Pin gauge (Methods 1 and 3): no gauge row; the Krylov paths solve the singular but
        compatible system (its source sums to rounding, see ``walls``) and fix the constant
        afterwards, P_g = 0. GMRES from zero stays in the range; measured 28 instead of 40
        iterations at N = 400, because a replaced row off the cavity's mirror line breaks the
        symmetry. Coupled closures (Method 2): rows p_B - E p (+ c) and, with the shift gauge,
        the gauge row P_g = 0 (``steady_system``); their right-hand side is in ``b_rows``."""
        out = np.empty(self.nz)
        out[: self.n_eq] = ppe
        if self.coupled:
            n_eq, nq = self.n_eq, self.nq
            p = q[:nq]
            out[n_eq:nq] = p[n_eq:] - self.sys.E @ p
            if self.offset:
                out[n_eq:nq] += q[nq]
                out[nq] = p[self.g]
        return out

    @property
    def b_rows(self) -> np.ndarray:
        """Right-hand side of the q-rows that is not PPE: the closure's affine part."""
        out = np.zeros(self.nz)
        if self.coupled and self.sys.b is not None:
            out[self.n_eq : self.nq] = self.sys.b
        return out

    def vinv(self, apply_grid):
        """Stacked (u then v) application of a per-component V^-1 on (nF, 2) arrays."""
        stacked = getattr(apply_grid, "stacked", None)
        if stacked is not None:
            return stacked
        nF = self.d.nF
        return lambda z: apply_grid(z.reshape(2, nF).T).T.ravel()


def _rows(A: sp.csr_matrix, k: int) -> sp.csr_matrix:
    """The first k rows of A, without a copy when that is all of them."""
    return A if k == A.shape[0] else A[:k]


def _gmres(A, b, M, rtol, what, restart=200):
    """scipy's GMRES(``restart``, default 200; at most 2000 iterations). Measured and rejected: a
    hand-written right-preconditioned GMRES with classical Gram-Schmidt on the basis as one
    array (BLAS level 2, reorthogonalised when needed) took the same CPU time at 1.6e5 to 1e6
    unknowns (111 iterations): the orthogonalisation is memory-bound either way. So was scipy's
    GCROT(20, 10) for the coupled path off the lattice (26% less CPU at 400 x 400 jittered): it
    stops on the true residual, where GMRES's left-preconditioned test is stricter, and its
    solutions were 2e-9 from the direct solve's instead of 3e-12 (outside the regression rule).
    Also rejected (fifth pass): right-preconditioned GMRES(30) with pyamg's BLAS modified
    Gram-Schmidt off the lattice, stopping on the true residual: 52 instead of 53 iterations
    at 400 x 400, jitter 0.2, and 2.15 s against 2.24 s as a fresh process's solve, but at the
    same tolerance its fields were 2.5 x farther from the direct solve's (1.7e-10 against
    6.8e-11 at 100 x 100) and 8.5e-10 from these at 1000 x 1000: a 4 % gain for accuracy;
    pyamg's Householder variant doubles the Arnoldi traffic."""
    history = []

    def cb(pr_norm):
        history.append(float(pr_norm))

    with one_blas_thread():  # (also when called directly)
        z, info = spla.gmres(
            A,
            b,
            M=M,
            rtol=rtol,
            atol=0.0,
            restart=restart,
            maxiter=2000 // restart,
            callback=cb,
            callback_type="pr_norm",
        )
    if info != 0:
        res = np.linalg.norm(A @ z - b) / np.linalg.norm(b)
        shown = history[:: max(1, len(history) // 6)][:6] + history[-1:]
        raise NumericalError(
            f"solver: GMRES on the {what} did not converge: {len(history)} iterations, true "
            f"relative residual {res:.3g} > {rtol:g} (preconditioned residuals "
            + ", ".join(f"{r:.2e}" for r in shown)
            + "); try --solver direct"
        )
    return z, len(history)


def relative_residual(r: np.ndarray, b: np.ndarray) -> float:
    """|r| / |b|, and |r| itself for b = 0 (a problem with no forcing: its solution is zero,
    which GMRES returns at once, so the residual is 0 instead of 0 / 0)."""
    nb = float(np.linalg.norm(b))
    nr = float(np.linalg.norm(r))
    return nr / nb if nb > 0.0 else nr


def _schur_diagonal(op: SaddleOperator) -> np.ndarray:
    """S_hat = 1 + |diag(dt L T)| ~ diagonal of the pressure Schur complement (its projection
    part D V^-1 G is near the identity; the stabilisation -dt (L - D G) is O(1) on grid-scale
    modes). Unit rows for the Method-2 coupling."""
    s = np.ones(op.nz)
    s[: op.n_eq] = 1.0 + op.d.dt * np.abs(op.LT.diagonal()[: op.n_eq])
    return s


def _gauge(op: SaddleOperator, q: np.ndarray) -> np.ndarray:
    """All particle pressures in the gauge of the march and the direct solve (P_g = 0)."""
    p = op.T @ q[: op.nq]
    return p if op.offset else p - p[op.g]  # the shift gauge carries P_g = 0 as an equation


def solve_schur(d: Discretisation, ps_sys: PressureSystem, rtol: float, inverse=None):
    """Eliminate the velocity exactly (DST inverse of V_FF) and solve the pressure Schur
    complement with GMRES: unknowns only q; per iteration two sine transforms and three
    sparse products. ``inverse``: the ``viscous_inverse(d)`` pair if already built."""
    op = SaddleOperator(d, ps_sys)
    grid_inv, exact = viscous_inverse(d) if inverse is None else inverse
    if not exact:
        raise ValueError("solve_schur needs the exact sine-transform inverse (h = dx)")
    Vinv = op.vinv(grid_inv)
    u_forced = Vinv(op.b_mom)  # velocity of the wall forcing and body force alone

    def S(q):
        gp = op.forces(q)
        return op.pressure_rows(q, op.ppe_rows(Vinv(gp), gp, q))

    rhs = op.pressure_rows(np.zeros(op.nz), op.b_ppe - op.div(u_forced)) + op.b_rows
    shat = _schur_diagonal(op)
    A = spla.LinearOperator((op.nz, op.nz), matvec=S, dtype=float)
    P = spla.LinearOperator((op.nz, op.nz), matvec=lambda r: r / shat, dtype=float)
    q, its = _gmres(A, rhs, P, rtol, "pressure Schur complement")
    res = relative_residual(S(q) - rhs, rhs)
    uv = Vinv(op.forces(q)) + u_forced  # the constant is in G's null space
    return uv.reshape(2, -1).T, _gauge(op, q), float(res), its


# Off the lattice the coupled GMRES needs 70-85 iterations (N = 400-1000, jitter 0.2): its
# Krylov basis of 3 N^2 unknowns per vector was the run's memory peak at N = 1000 (82 vectors,
# 82 x 3e6 x 8 bytes = 2.0 GB of the measured 3.6 GB peak, sampled inside the GMRES).
# GMRES(50) bounds it to 51 vectors; measured at N = 400: 74 iterations (one restart) instead
# of 76, in-process solve 3.15-5.08 s against 4.32-4.67 s (less orthogonalisation per
# iteration); GMRES(30) stagnates more (86 iterations). A deliberate change of the Krylov
# method: results move within the tolerance (regression rule).
RESTART_OFF_LATTICE = 50
# With the spectral S_hat (``coupled_preconditioner``) the iterations cluster better and a
# shorter restart loses almost none: at 400 x 400, jitter 0.2, GMRES(20), (30), (40), (50)
# took 57, 53, 54, 54 iterations; (30) orthogonalises against 40 % fewer basis vectors than
# (50) (the Arnoldi step on 3 N^2 unknowns is as dear as a preconditioned product there)
RESTART_SPECTRAL = 30


def solve_coupled(d: Discretisation, ps_sys: PressureSystem, rtol: float, y=None, inverse=None):
    """GMRES on the whole saddle system, block lower-triangular preconditioner
    [[V_hat, 0], [C, S_hat]] with V_hat^-1 the sine-transform inverse of the interior stencil.
    With ``y`` (off the lattice, ``bordering``): the bordered system, unknown sigma last and
    the row P_g = 0 (preconditioned by the identity). ``inverse``: the ``viscous_inverse(d)``
    pair if already built.

    S_hat is the diagonal 1 + |diag(dt L T)| on the lattice; off the lattice its fluid and
    wall block is the cosine-transform inverse of the lattice Schur symbol of the mean
    stencils (``coupled_preconditioner``; the diagonal where that grid's DCT-II is slow or
    the PPE rows are not that grid). A deliberate change of the preconditioner off the
    lattice: 74 -> 54 iterations at 400 x 400, jitter 0.2; results move within the
    tolerance (regression rule)."""
    op = SaddleOperator(d, ps_sys)
    grid_inv, _ = viscous_inverse(d) if inverse is None else inverse
    Vinv = op.vinv(grid_inv)
    nF, nq = d.nF, op.nz
    m = 2 * nF
    nb = 0 if y is None else 1

    def K(z):
        uv, q = z[:m], z[m : m + nq]
        gp = op.forces(q)
        rows = op.pressure_rows(q, op.ppe_rows(uv, gp, q))
        if y is None:
            return np.concatenate([op.viscous(uv) - gp, rows])
        rows[: op.n_eq] -= y * z[-1]
        return np.concatenate([op.viscous(uv) - gp, rows, q[op.g : op.g + 1]])

    shat = _schur_diagonal(op)
    s_inv, restart = None, 200
    if not d.on_lattice:
        from .coupled_preconditioner import spectral_schur

        s_inv = spectral_schur(d, op.n_eq, shat)  # None: the diagonal S_hat
        restart = RESTART_OFF_LATTICE if s_inv is None else RESTART_SPECTRAL
    if s_inv is None:
        s_inv = lambda r: r / shat  # noqa: E731 (the lattice path: the same operations)

    def prec(r):
        uv = Vinv(r[:m])
        div = np.zeros(nq)
        div[: op.n_eq] = op.div(uv)
        return np.concatenate([uv, s_inv(r[m : m + nq] - div), r[m + nq :]])

    b = np.concatenate(
        [op.b_mom, op.pressure_rows(np.zeros(nq), op.b_ppe) + op.b_rows, np.zeros(nb)]
    )
    n = m + nq + nb
    A = spla.LinearOperator((n, n), matvec=K, dtype=float)
    z, its = _gmres(
        A,
        b,
        spla.LinearOperator((n, n), matvec=prec, dtype=float),
        rtol,
        "coupled steady system",
        restart=restart,
    )
    res = relative_residual(K(z) - b, b)
    return z[:m].reshape(2, nF).T, _gauge(op, z[m : m + nq]), float(res), its


def direct_ordering(d: Discretisation) -> str:
    """SuperLU's column ordering for the direct steady solve.

    COLAMD (scipy's default) for the 9-point lattice stencils (h = dx: at most 9 pairs per
    particle, self included), whose results stay the same bits; MMD on the pattern of
    K^T K for wider supports (h > dx, the quintic kernel, disordered sets), where COLAMD's
    factors fill in more.
    Measured (one BLAS thread, loaded 2-core machine, fastest of 4): 25 x 25 at h = 1.2 dx
    153 -> 68 ms, 35 x 35 at 1.2 dx 402 -> 137 ms (Method 1), 264 -> 211 ms (2), 232 ->
    171 ms (4), at 1.5 dx 468 -> 147 ms; 40 x 40 at 1.2 dx 604 -> 350 ms, 35 x 35 jittered
    (0.2 dx) 147 -> 129 ms. A different pivot order: the solutions move by rounding only
    (max |dz| / max |z| 1.5e-14 - 1.4e-13 in those cases; residuals ~3e-15 either way).
    """
    return "COLAMD" if d.nnz <= 9 * d.n else "MMD_ATA"


def solve_steady(
    d: Discretisation, ps_sys: PressureSystem, solver: str = "auto", rtol: float = 1e-10
) -> SteadyResult:
    """Steady state by sparse LU (``direct``) or GMRES (``krylov``: the pressure Schur
    complement when the sine-transform inverse of V is exact, h = dx; otherwise the coupled
    system). ``auto``: ``auto_solver.auto_solver`` (LU up to 19 x 19 fluid particles on the
    lattice, 40 x 40 off it; GMRES beyond; measurements there)."""
    if solver == "auto":
        solver = auto_solver(d.ps.n_side, d.on_lattice)
    if d.ps.period is not None:  # transforms: walls all round or the channel (periodic x)
        from .periodic_inverse import supports

        solver = solver if supports(d) else "direct"
    t0 = time.perf_counter()
    y = bordering(d, ps_sys)
    if solver == "direct":
        S = steady_system(d, ps_sys, y)
        t1 = time.perf_counter()
        z = spla.spsolve(S.K.tocsc(), S.rhs, permc_spec=direct_ordering(d))
        u, p = _unpack(d, S, z)
        res = relative_residual(S.K @ z - S.rhs, S.rhs)
        its, name = 0, "direct"
    else:
        t1 = t0
        with one_blas_thread():
            # built once, used by either path
            inverse = viscous_inverse(d) if d.ps.n_side >= 5 else None
            # the channel (periodic x) takes the coupled path even with the exact inverse: its
            # Schur right-hand side is rounding (divergence-free forcing, p = 0 on the
            # lattice), so a relative tolerance on it cannot be met (periodic_inverse.py)
            if inverse is not None and inverse[1] and d.ps.period is None:
                u, p, res, its = solve_schur(d, ps_sys, rtol, inverse)
                name = "krylov-schur"
            else:
                u, p, res, its = solve_coupled(d, ps_sys, rtol, y, inverse)
                name = "krylov-coupled"
    t2 = time.perf_counter()
    return SteadyResult(
        u=u,
        p=p,
        residual=res,
        iterations=its,
        solver=name,
        timings={"assemble_s": t1 - t0, "solve_s": t2 - t1},
        ppe_incompatibility=None if y is None else incompatibility_report(d, ps_sys, y, u, p),
    )


def _unpack(d, S, z):
    nF = d.nF
    return np.column_stack([z[:nF], z[nF : 2 * nF]]), S.T @ z[2 * nF : 2 * nF + S.n_p]
