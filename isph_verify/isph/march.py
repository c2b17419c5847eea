"""Time marching of the frozen-particle I-SPH scheme, equations [6]-[12].

Per step: explicit viscous predictor [6]-[7] (no position update [8]: particles are frozen),
PPE [9] for P at t + dt with the divergence [15] of u* as source, curl-free correction [10]-[11]
with the gradient [14]. Every operator block is sliced once and the PPE matrix is factorised
(or transformed, see ``lattice_solvers``) once; a step is a handful of sparse products (on
the lattice as diagonals, ``banded``) into work arrays kept from step to step, with the same
bits as the plain CSR products (tests/test_march_fast.py).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ..errors import NumericalError
from .banded import TwoBlocks, banded
from .discretisation import Discretisation
from .walls import PressureSystem


@dataclass
class MarchResult:
    u: np.ndarray  # (nF, 2)
    p: np.ndarray  # (n,) all particle pressures
    steps: int
    t_end: float
    converged: bool
    rate: float  # final max |du|/dt
    history: list = field(default_factory=list)  # (t, u_f) snapshots for Figure 3
    timings: dict = field(default_factory=dict)
    ppe_solver: str = ""
    ppe_incompatibility: dict | None = None  # off the lattice: the projected part's size


class MarchOperators:
    """The constant blocks one step needs, sliced and multiplied out once."""

    def __init__(self, d: Discretisation, system: PressureSystem):
        n_eq, nF = system.n_eq, d.nF
        # velocities are stacked (u then v, length 2 nF) so each operator is one product; on
        # the lattice the fluid blocks are applied as diagonals, bit for bit (``banded``)
        self.V = TwoBlocks(banded(d.VFF, nF, nF))  # the same V_FF for u and v
        self.forcing = d.forcing.T.ravel()
        self.D = banded(sp.hstack([d.DxF[:n_eq], d.DyF[:n_eq]], format="csr"), nF, 2 * nF)
        self.div_wall = d.div_wall[:n_eq]
        # pressure gradient [14] of the implicit unknowns (p_all = T x) and of explicit values
        GT = sp.vstack([d.Gx @ system.T, d.Gy @ system.T], format="csr")
        self.GT = banded(GT, 2 * nF, min(nF, n_eq))
        self.explicit = system.explicit
        if self.explicit:
            B = slice(n_eq, d.n)
            self.L_exp = d.L[:n_eq, B].tocsr()  # PPE columns of the explicit particles
            self.G_exp = sp.vstack([d.Gx[:, B], d.Gy[:, B]], format="csr")
            self.E, self.b = system.E, system.b  # explicit pressures <- all pressures of time t
        self.n_eq = n_eq
        self.gauge = system.gauge  # the gauge unknown
        self.gauge_mode = system.method.gauge  # pin | shift | mean (walls/base.py)
        # Off the lattice a singular (pin-gauge) PPE's source is not compatible: its
        # incompatible part is projected out along the computed left null vector of the steady
        # PPE matrix (``incompatibility``; Method 3's explicit dummies fold into it at the
        # fixed point) instead of letting the gauge row absorb it. None on the lattice.
        from . import incompatibility as inc

        self.null = inc.ppe_null_vector(d, system)
        self.incompatibility: list = []  # relative size of the projected part, per step
        # the walls' and body force's few nonzeros: adding the zeros elsewhere changes no bit
        self._f_at = np.flatnonzero(self.forcing)
        self._w_at = np.flatnonzero(self.div_wall)
        self._f_val, self._w_val = self.forcing[self._f_at], self.div_wall[self._w_at]
        # work arrays of ``step`` (a step allocates only what it returns)
        self._t = np.empty(2 * nF)
        self._us = np.empty(2 * nF)
        self._rhs = np.empty(n_eq)
        self._grad = np.empty(2 * nF)


class CosinePPE:
    """Method 1's pin-gauged cosine-transform PPE solve (the singular branch of
    ``lattice_solvers.gauged_solver``: the gauge row absorbs the mean, then the level is fixed
    at the gauge) with its grid kept and the transforms in place. It overwrites the
    right-hand side (the step's work array). ``step_solver`` uses it only where it
    reproduces the gauged solver bit for bit.

    The grid is held transposed (rows = the lattice's second index), where the fluid
    unknowns, numbered row by row, are one rectangle: copied as a block instead of scattered
    one by one; the transforms run over the axes in the gauged solver's order (1, 0), which
    gives the same bits.
    """

    def __init__(self, ts, gauge: int, n_block: int):
        self.ts, self.gauge = ts, gauge
        Mi, Mj = ts.shape
        self.grid = np.empty((Mj, Mi))
        self.lam = np.ascontiguousarray(ts.lam.T)
        flat = (ts.flat % Mj) * Mi + ts.flat // Mj  # positions in the transposed grid
        self.block, self.m = None, 0
        if n_block > 0:  # the first n_block unknowns one rectangle, row by row?
            (j0, i0), (j1, i1) = divmod(int(flat[0]), Mi), divmod(int(flat[n_block - 1]), Mi)
            rect = ((j0 + np.arange(j1 - j0 + 1))[:, None] * Mi + np.arange(i0, i1 + 1)).ravel()
            if np.array_equal(flat[:n_block], rect):
                self.block, self.m = (slice(j0, j1 + 1), slice(i0, i1 + 1)), n_block
                self.block_shape = (j1 - j0 + 1, i1 - i0 + 1)
        self.rest = flat[self.m :]
        try:  # the kernel behind scipy.fft.dctn (private API; same bits: ``step_solver``)
            from scipy.fft._pocketfft.pypocketfft import dct
        except ImportError:  # a scipy without it: the public transforms
            dct = None
        self._kernel = dct

    def _dct(self, grid: np.ndarray, kind: int) -> np.ndarray:
        """The orthonormal DCT of ``kind`` (2, or 3 = the inverse of 2) of the grid, in place,
        over axes (1, 0): pocketfft's kernel, which ``scipy.fft.dctn`` calls with these
        arguments after its dispatch and argument checks (20 us of a 75 us transform at
        102 x 102, twice a step); the public call where the kernel is not importable."""
        if self._kernel is None:
            from scipy.fft import dctn, idctn

            f = dctn if kind == 2 else idctn
            return f(grid, type=2, norm="ortho", axes=(1, 0), overwrite_x=True)
        return self._kernel(grid, kind, (1, 0), 1, grid, 1)  # inorm 1: "ortho"

    def __call__(self, b: np.ndarray) -> np.ndarray:
        g, level, m = self.gauge, b[self.gauge], self.m
        b[g] = 0.0
        b[g] = -b.sum()
        grid = self.grid
        if self.block is not None:
            grid[self.block] = b[:m].reshape(self.block_shape)
        grid.reshape(-1)[self.rest] = b[m:]
        xh = self._dct(grid, 2)
        np.divide(xh, self.lam, out=xh)
        x = self._dct(xh, 3)  # the inverse of the orthonormal DCT-II
        y = np.empty_like(b)
        if self.block is not None:
            y[:m].reshape(self.block_shape)[...] = x[self.block]
        y[m:] = x.reshape(-1)[self.rest]
        y -= y[g] - level
        return y


def step_solver(d: Discretisation, system: PressureSystem):
    """The PPE solve of a step, ``(solve, name)``: ``system.solver(d)``, or on the lattice for
    Method 1 the same solve with its work arrays kept (``CosinePPE``), once it is checked to
    give the same bits on a random right-hand side."""
    solve, name = system.solver(d)
    if name != "dct-transform" or system.method.gauge != "pin" or system.explicit:
        return solve, name
    from .lattice_solvers import NotDiagonal, TransformSolver

    try:
        ts = TransformSolver(system.A, d.ps.ij[: system.n_eq], "dct")
        fast = CosinePPE(ts, system.gauge, min(d.nF, system.n_eq))
    except NotDiagonal:
        return solve, name
    b = np.random.default_rng(3).standard_normal(system.n_eq)
    b[system.gauge] = 0.0  # as the step gives it
    return (fast, name) if np.array_equal(fast(b.copy()), solve(b)) else (solve, name)


def closure(
    ops: MarchOperators, x: np.ndarray, pe: np.ndarray, homogeneous: bool = False
) -> np.ndarray:
    """The wall method's explicit closure: the explicit pressures a step uses, from the
    implicit unknowns ``x`` and explicit pressures ``pe`` of the previous step."""
    q = ops.E @ np.concatenate([x, pe])
    if ops.b is not None and not homogeneous:
        q += ops.b
    return q


def step(
    ops: MarchOperators,
    solve,
    u: np.ndarray,
    pe: np.ndarray,
    dt: float,
    homogeneous: bool = False,
    out: np.ndarray | None = None,
):
    """One step [6]-[11] of the frozen scheme.

    Parameters
    ----------
    ops : MarchOperators
    solve : callable
        The gauged PPE solver (``PressureSystem.solver``).
    u : ndarray (2 nF,)
        Fluid velocities, u then v.
    pe : ndarray
        The explicit pressures this step uses (``closure`` of the previous step; empty for
        methods without an explicit closure).
    dt : float
        Time step in L^2/nu.
    homogeneous : bool
        Drop every term that does not depend on the state (walls, body force, the closure's
        affine part): the linear part of the affine step map (``stability.step_operator``).
    out : ndarray (2 nF,), optional
        Where to write the new velocities (not ``u``); a new array by default.

    Returns
    -------
    u_new, x, pe : ndarray
        Velocities at t + dt, the PPE unknowns and the (shifted) explicit pressures.
    """
    # in place, in the order of u + dt * (V u + f) and (D u* + div_wall) / dt: same bits
    t = ops.V.matvec(u, out=ops._t)
    if not homogeneous:
        t[ops._f_at] += ops._f_val
    np.multiply(t, dt, out=t)
    us = np.add(u, t, out=ops._us)  # [6]-[7]
    rhs = ops.D.matvec(us, out=ops._rhs)
    if not homogeneous:
        rhs[ops._w_at] += ops._w_val
    np.divide(rhs, dt, out=rhs)  # [9] source
    if ops.null is not None:
        from .incompatibility import project

        rhs, size = project(rhs, ops.null)
        if not homogeneous:
            ops.incompatibility.append(size)
    if ops.explicit:
        rhs -= ops.L_exp @ pe
    if ops.gauge_mode == "shift":
        x = solve(rhs)
        level = x[ops.gauge]  # fix the level by a uniform shift (walls/base.py)
        x -= level
        pe = pe - level
    elif ops.gauge_mode == "mean":  # no walls: the solver projects and gauges (walls/periodic.py)
        x = solve(rhs)
    else:
        rhs[ops.gauge] = 0.0
        x = solve(rhs)
    grad = ops.GT.matvec(x, out=ops._grad)  # [14]
    if ops.explicit:
        grad += ops.G_exp @ pe
    np.multiply(grad, dt, out=grad)
    return np.subtract(us, grad, out=out), x, pe  # [10]-[11]


# the march stops (NumericalError) when max|u| exceeds this multiple of the largest velocity
# it was given (lid, initial field, body force): a Stokes flow stays below the lid speed
GROWTH_LIMIT = 10.0


def march(
    d: Discretisation,
    system: PressureSystem,
    t_end: float = np.inf,
    steady_tol: float = 1e-6,
    max_steps: int = 10_000_000,
    snapshots=(),
    u0=None,
    p0=None,
    stable_courant=None,
) -> MarchResult:
    """March from rest until max|u^{n+1} - u^n| / dt < ``steady_tol`` (units U nu / L^2) or
    ``t_end`` (units L^2 / nu) is reached.

    Parameters
    ----------
    d, system : Discretisation, PressureSystem
    t_end, steady_tol, max_steps : float, float, int
    snapshots : sequence of float
        Times at which to keep the fluid velocities.
    u0, p0 : ndarray, optional
        Initial fluid velocities (nF, 2) and pressures (n,).
    stable_courant : float or callable, optional
        The predicted stable limit (or a function returning it, called only if the march
        diverges), named in the divergence message.

    Returns
    -------
    MarchResult

    Raises
    ------
    NumericalError
        When the field grows (non-finite, or max|u| above ``GROWTH_LIMIT`` times the largest
        velocity of the data): nothing is returned, so nothing is written.
    """
    t0 = time.perf_counter()
    ops = MarchOperators(d, system)
    solve, solver_name = step_solver(d, system)
    t_fact = time.perf_counter() - t0
    dt, nF, n_eq = d.dt, d.nF, system.n_eq
    u = np.zeros(2 * nF) if u0 is None else u0.T.ravel().copy()
    x = np.zeros(n_eq) if p0 is None else p0[:n_eq].copy()
    pe = np.zeros(d.n - n_eq)  # explicit pressures (Methods 2, 3)
    if p0 is not None and ops.explicit:
        pe = p0[n_eq:].copy()
    snaps = sorted(snapshots)
    history = []
    t, rate, step_no = 0.0, np.inf, 0
    scale = max(
        float(np.abs(d.u_b).max(initial=0.0)),
        float(np.abs(u).max(initial=0.0)),
        0.0 if d.g is None else float(np.abs(d.g).max(initial=0.0)),
    )
    bound = GROWTH_LIMIT * (scale if scale > 0 else 1.0)
    u_next, w = np.empty_like(u), np.empty_like(u)  # the other state buffer, |u_new - u|
    # an upper bound of max|u| (max|u_new| <= max|u| + max|u_new - u|, with a margin for
    # rounding): max|u_new| itself is computed only when the bound reaches the limit
    umax_bound = float(np.max(np.abs(u), initial=0.0))
    while step_no < max_steps and t < t_end - 0.5 * dt:
        if ops.explicit:  # the method's explicit closure, from the pressures of time t
            pe = closure(ops, x, pe)
        u_new, x, pe = step(ops, solve, u, pe, dt, out=u_next)
        dmax = float(np.abs(np.subtract(u_new, u, out=w), out=w).max())
        rate = dmax / dt
        umax_bound = (umax_bound + dmax) * (1.0 + 1e-12)
        if umax_bound > bound and np.isfinite(rate):
            umax_bound = float(np.max(np.abs(u_new, out=w)))  # exact
        if not (np.isfinite(rate) and umax_bound <= bound):
            umax = float(np.max(np.abs(u_new)))
            c = dt / d.ps.dx**2
            limit = stable_courant() if callable(stable_courant) else stable_courant
            lim = "unknown" if limit is None else f"{limit:.6g}"
            raise NumericalError(
                f"march: diverged at step {step_no + 1} (t = {t:.3g} L^2/nu, max|u| = "
                f"{umax:.3g} > {bound:.3g}): C = {c:.6g}, predicted stable limit C <= {lim}; "
                "the step operator grows, nothing was written"
            )
        u, u_next = u_new, u
        step_no += 1
        t = step_no * dt
        while snaps and t >= snaps[0] - 0.5 * dt:
            history.append((t, u.reshape(2, nF).T.copy()))
            snaps.pop(0)
        if rate < steady_tol:
            break
    p = system.T @ x
    if ops.explicit:
        p[n_eq:] += pe
    incompat, y = None, ops.null
    if y is not None and ops.incompatibility:
        sizes = ops.incompatibility
        incompat = {
            "relative_final": sizes[-1],
            "relative_max": max(sizes),
            "null_vector_nonuniformity": float(
                np.std(y / np.abs(y).max()) / abs(np.mean(y / np.abs(y).max()))
            ),
        }
    return MarchResult(
        u=u.reshape(2, nF).T.copy(),
        p=p,
        steps=step_no,
        t_end=t,
        converged=rate < steady_tol,
        rate=rate,
        history=history,
        ppe_solver=solver_name,
        ppe_incompatibility=incompat,
        timings={"factorise_s": t_fact, "march_s": time.perf_counter() - t0 - t_fact},
    )
