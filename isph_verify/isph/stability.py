"""Exact linear stability of the frozen scheme: the spectral radius of one step.

With frozen particles one step [6]-[11] (predictor, PPE [9] with the wall method's explicit
closure of the previous step's pressures, correction) is an affine map of the state
(u_F, and for methods with an explicit closure the explicit pressures pe the next step uses).
Its linear part S (lid at rest, no body force: ``march.step(..., homogeneous=True)``) decides
stability: the march is stable iff the spectral radius rho(S) <= 1.

Structure used: with pressures scaled to impulses (phi = dt p) the PPE solve and the
correction do not depend on dt, so S(C) = Pi (I + C dx^2 V) with Pi the dt-independent
projection (and lag) of the wall method. The relation between the eigenvalues of Pi, V and
S(C) is not a simple one (Pi and V do not commute; Pi is not a projection, because the
compact Laplacian [16] is not D G), so the largest stable C is found by a safeguarded secant
(Illinois regula falsi) on rho(C) = 1, not from the eigenvalues of the pieces.

Spectral radius: ARPACK (``scipy.sparse.linalg.eigs``, implicitly restarted Arnoldi;
Lehoucq, Sorensen & Yang, ARPACK Users' Guide, SIAM 1998) on a ``LinearOperator`` whose
matvec is one homogeneous step. Two runs, each k = 1: which="LM" on S (the largest
eigenvalue; at small C the slow Stokes modes near +1) and which="LM" on S - I/2 (the left
end of the spectrum, where the forward-Euler instability of the predictor crosses -1; the
shift separates it from the slow modes, which ARPACK otherwise has to resolve against).
rho = the larger of the two moduli. ``v0`` is seeded: for the left end the checkerboard mode
(-1)^(i+j) under a sine envelope (the most amplified wavenumber of the von Neumann symbol,
``verify.vonneumann``), for the right end the slowest Stokes mode of the cavity, each plus a
seeded random part of 30% (generic: a start vector inside one symmetry class of the cavity
never sees the other classes; the old prediction's v0 = ones missed the largest eigenvalue of
the viscous block this way, 0.3749 instead of 0.3716 at N = 20). If ARPACK does not
converge on a state of at most ``DENSE_FALLBACK_MAX`` unknowns, the whole spectrum is computed
densely instead (below); beyond that a power iteration of ``POWER_STEPS`` steps estimates rho,
and the result says so (``converged = False``, ``method = "power"``): its estimate
(||S^k v|| / ||v||)^(1/k) is a lower estimate of rho for a generic v, not a bound, and the guard
then treats C as unverified.

Small states (at most ``DENSE_MAX`` unknowns, N = 10 with any wall method) take the dense path
from the start: S is formed column by column (one step per unit vector) and LAPACK's
``geev`` (``numpy.linalg.eig``) gives every eigenvalue, so rho and the left end are exact to
rounding and need no start vector (``method = "dense"``). Found by measurement: at N = 10,
h = 2.5 dx, Method 3, the limit search's left end is a near-degenerate cluster on which
ARPACK took 33,071 matvecs and converged or not depending on the last bits of its input (the
serial atlas failed the point where a worker process passed it); the dense spectrum costs
about 250 matvecs per evaluation there.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse.linalg as spla

from ..errors import InputError, NumericalError
from ..resources import one_blas_thread

ARPACK_TOL = 1e-8  # relative accuracy of the Ritz values
ARPACK_NCV = 40
ARPACK_MAXITER = 400  # restarts
ARPACK_SHORT_MAXITER = 60  # restarts when the dense spectrum is the fallback
POWER_STEPS = 400
DENSE_MAX = 600  # states up to this size: the whole spectrum by LAPACK from the start
DENSE_FALLBACK_MAX = 3000  # ... and up to this size when ARPACK does not converge
RHO_TOL = 1e-6  # rho <= 1 + RHO_TOL counts as stable (ARPACK_TOL with a margin)
LIMIT_RTOL = 1e-4  # relative width of the bracket of the stable limit
LEFT_SHIFT = 0.5
VISCOUS_DENSE_MAX = 1600  # fluid particles up to this (N = 40): V_FF's spectrum densely


class StepOperator:
    """The linear part of one frozen step as a ``LinearOperator`` over (u_F, dt pe).

    Parameters
    ----------
    d : Discretisation
    system : PressureSystem
    ops, solve : optional
        ``march.MarchOperators(d, system)`` and ``march.step_solver(d, system)[0]``, reused
        if given.
    """

    def __init__(self, d, system, ops=None, solve=None):
        from .march import MarchOperators, step_solver

        self.d, self.system = d, system
        self.ops = MarchOperators(d, system) if ops is None else ops
        self.solve = step_solver(d, system)[0] if solve is None else solve
        self.n2 = 2 * d.nF
        self.ne = d.n - system.n_eq if self.ops.explicit else 0
        self.size = self.n2 + self.ne
        self.matvecs = 0
        self._affine = None  # (S_0, S_1) of the dense path, formed on first use
        self.arpack_failed = False  # set by spectral_radius: later Courant numbers go dense
        self.spectra: dict = {}  # C -> every eigenvalue of S(C) (the dense path)

    def apply(self, z: np.ndarray, courant: float) -> np.ndarray:
        """One homogeneous step of the state ``z`` = (u, v, dt pe) at Courant number C."""
        from .march import closure, step

        self.matvecs += 1
        dt = courant * self.d.ps.dx**2
        z = np.asarray(z, dtype=float).ravel()
        u, pe = z[: self.n2], z[self.n2 :] / dt
        u1, x, pe1 = step(self.ops, self.solve, u, pe, dt, homogeneous=True)
        if not self.ops.explicit:
            return u1
        return np.concatenate([u1, dt * closure(self.ops, x, pe1, homogeneous=True)])

    def dense(self, courant: float) -> np.ndarray:
        """S(C) as a dense array (small states only: ``DENSE_FALLBACK_MAX``).

        S is affine in C (module docstring: S(C) = Pi (I + C dx^2 V) with the pressures as
        impulses), so the first call forms it at C and 2 C (one step per unit vector each)
        and every later C costs no step: S(C) = S_0 + C S_1. The affinity is checked on a
        seeded random vector at a third C (relative 1e-10); if it does not hold, S(C) is formed
        directly every time."""
        if self._affine is None:
            eye = np.eye(self.size)
            c1, c2 = courant, 2.0 * courant
            s_a = np.column_stack([self.apply(e, c1) for e in eye])
            s_b = np.column_stack([self.apply(e, c2) for e in eye])
            s1 = (s_b - s_a) / (c2 - c1)
            s0 = s_a - c1 * s1
            v = np.random.default_rng(99).standard_normal(self.size)
            c3 = 0.37 * courant
            w = self.apply(v, c3)
            ok = np.linalg.norm(w - (s0 + c3 * s1) @ v) <= 1e-10 * np.linalg.norm(w)
            self._affine = (s0, s1) if ok else False
        if self._affine is False:
            return np.column_stack([self.apply(e, courant) for e in np.eye(self.size)])
        s0, s1 = self._affine
        return s0 + courant * s1

    def linear_operator(self, courant: float, shift: float = 0.0) -> spla.LinearOperator:
        """S(C) - shift I as a ``scipy.sparse.linalg.LinearOperator``."""

        def mv(z):
            return self.apply(z, courant) - shift * np.asarray(z, dtype=float).ravel()

        return spla.LinearOperator((self.size, self.size), matvec=mv, dtype=float)

    def seed(self) -> np.ndarray:
        """v0: the checkerboard under a sine envelope plus a seeded random part."""
        d = self.d
        ij, x = d.ps.ij[: d.nF], d.ps.x[: d.nF]
        cb = (-1.0) ** (ij[:, 0] + ij[:, 1])
        if getattr(d.ps, "period", None) is None:  # walls: the envelope of the lowest mode
            cb = cb * np.sin(np.pi * x[:, 0]) * np.sin(np.pi * x[:, 1])
        rng = np.random.default_rng(12345)
        v = np.concatenate([cb, cb, np.zeros(self.ne)])
        # the random part must be generic: a start vector inside one symmetry class of the
        # cavity (v0 = ones was the old prediction's) never sees the other classes' modes
        v = v / np.linalg.norm(v) + 0.3 * rng.standard_normal(self.size) / np.sqrt(self.size)
        return v

    def smooth_seed(self) -> np.ndarray:
        """v0 of the right end: the cavity's slowest Stokes mode, approximately
        (psi = sin^2(pi x) sin^2(pi y)), plus a seeded random part (measured at N = 100:
        181 matvecs instead of 301 from ``seed``)."""
        x = self.d.ps.x[: self.d.nF]
        sx, sy = np.sin(np.pi * x[:, 0]), np.sin(np.pi * x[:, 1])
        cx, cy = np.cos(np.pi * x[:, 0]), np.cos(np.pi * x[:, 1])
        v = np.concatenate([sx**2 * sy * cy, -(sy**2) * sx * cx, np.zeros(self.ne)])
        nv = np.linalg.norm(v)
        rng = np.random.default_rng(54321)
        v = (v / nv if nv > 0 else v) + 0.3 * rng.standard_normal(self.size) / np.sqrt(self.size)
        return v


def _largest(A, v0, shift):
    """(eigenvalue of S, eigenvector, converged) of the largest |lambda - shift|.

    ARPACK with ``ARPACK_NCV`` Lanczos/Arnoldi vectors, retried once with twice as many; if
    both fail, a power iteration on S itself (not on S - shift) estimates rho(S). A state
    small enough for the dense fallback (``spectral_radius``) gets one short ARPACK run
    instead (``ARPACK_SHORT_MAXITER`` restarts): measured, the full atlas's hard cases spent
    up to 60,000 matvecs (40 s) in ARPACK before the dense spectrum took 1-2 s."""
    short = A.shape[0] <= DENSE_FALLBACK_MAX
    for ncv in (ARPACK_NCV,) if short else (ARPACK_NCV, 2 * ARPACK_NCV):
        try:
            with one_blas_thread():
                lam, vec = spla.eigs(
                    A,
                    k=1,
                    which="LM",
                    ncv=min(ncv, A.shape[0] - 1),
                    tol=ARPACK_TOL,
                    v0=v0,
                    maxiter=ARPACK_SHORT_MAXITER if short else ARPACK_MAXITER,
                )
            return complex(lam[0]) + shift, np.real(vec[:, 0]) + np.imag(vec[:, 0]), True
        except spla.ArpackNoConvergence:
            continue
    v = v0 / np.linalg.norm(v0)
    log_growth, steps = 0.0, 0
    for steps in range(1, POWER_STEPS + 1):  # noqa: B007 - the count is used after the loop
        w = A.matvec(v) + shift * v  # S v
        nw = np.linalg.norm(w)
        if not (np.isfinite(nw) and nw > 0):
            break
        log_growth += np.log(nw)
        v = w / nw
    return complex(np.exp(log_growth / max(steps, 1))), v, False


def _dense_ends(op: StepOperator, courant: float):
    """Every eigenvalue of S(C) by LAPACK (``StepOperator.dense``):
    (the eigenvalue farthest from ``LEFT_SHIFT``, a generic start vector, the largest in
    modulus)."""
    lam = op.spectra.get(courant)
    if lam is None:  # the limit search asks again at its final C: computed once (same bits)
        with one_blas_thread():
            lam = np.linalg.eigvals(op.dense(courant))  # no eigenvectors: 2-3x cheaper
        op.spectra[courant] = lam
    i_left = int(np.argmax(np.abs(lam - LEFT_SHIFT)))
    # the vector only warm-starts ARPACK; the dense path needs none
    return complex(lam[i_left]), op.seed(), complex(lam[np.argmax(np.abs(lam))])


def spectral_radius(op: StepOperator, courant: float, v0=None, left_only: bool = False) -> dict:
    """rho(S(C)) by ARPACK (module docstring).

    Parameters
    ----------
    op : StepOperator
    courant : float
        C in dt = C dx^2 / nu.
    v0 : ndarray, optional
        Start vector (default ``op.seed()``).
    left_only : bool
        Only the left end (the one that crosses -1 as C grows; used by the limit search).

    Returns
    -------
    dict
        ``rho``, ``rho_left`` (left end), ``rho_lm`` (which="LM" on S; None if not computed),
        ``eigenvalue`` [re, im]
        of the largest modulus, ``converged``, ``method`` (arpack|power), ``matvecs``,
        ``seconds``, and ``vector`` (the left eigenvector, for warm starts; not JSON).
    """
    t0, m0 = time.perf_counter(), op.matvecs
    method = "arpack"
    if op.size <= DENSE_MAX or (op.arpack_failed and op.size <= DENSE_FALLBACK_MAX):
        # (once ARPACK has failed on this operator, its other Courant numbers go dense too)
        lam_l, vec, lam_r = _dense_ends(op, courant)
        ok, method = True, "dense"
    else:
        v0 = op.seed() if v0 is None else v0
        lam_l, vec, ok = _largest(op.linear_operator(courant, LEFT_SHIFT), v0, LEFT_SHIFT)
        lam_r = None
        if not left_only and ok:
            lam_r, _, ok = _largest(op.linear_operator(courant), op.smooth_seed(), 0.0)
        if not ok and op.size <= DENSE_FALLBACK_MAX:
            op.arpack_failed = True
            lam_l, vec, lam_r = _dense_ends(op, courant)
            ok, method = True, "dense"
        elif not ok:
            method = "power"
    lam = lam_l
    rho_lm = None
    if not left_only and lam_r is not None:
        rho_lm = abs(lam_r)
        if abs(lam_r) > abs(lam_l):
            lam = lam_r
    return {
        "courant": float(courant),
        "rho": abs(lam),
        "rho_left": abs(lam_l),
        "rho_lm": rho_lm,
        "eigenvalue": [lam.real, lam.imag],
        "converged": ok,
        "method": method,
        "matvecs": op.matvecs - m0,
        "seconds": time.perf_counter() - t0,
        "vector": vec,
    }


def max_stable_courant(
    op: StepOperator, c_hi: float | None = None, rtol: float = LIMIT_RTOL
) -> dict:
    """The largest C with rho(S(C)) <= 1 + RHO_TOL: Illinois regula falsi on
    rho_left(C) - 1 with a bracket [lo stable, hi unstable] kept throughout (returned lo).

    Parameters
    ----------
    op : StepOperator
    c_hi : float, optional
        A Courant number known to be unstable (the search stays below it).
    rtol : float
        Relative width of the final bracket.

    Returns
    -------
    dict
        ``max_courant`` (the stable end of the bracket), ``unstable_courant`` (the other end),
        ``evaluations``, ``matvecs``, ``seconds``, ``converged`` (every ARPACK run converged),
        ``rho_at_max`` (the full rho at ``max_courant``); when the whole spectrum is unstable
        where the left end is not, a scan of the full rho below it (``SCAN``) and a bisection
        give the largest stable C (0 if none). ``rho_small_courant`` (rho at
        ``small_courant`` = ``SMALL_COURANT`` x the viscous limit), ``stable_to_zero`` and
        ``min_courant``: the stable set is [``min_courant``, ``max_courant``] (0 when stable
        to zero), the lower end bisected to ``WINDOW_RTOL``.
    """
    t0, m0 = time.perf_counter(), op.matvecs
    evals, ok_all = [], True
    vec = None

    def f(c):
        nonlocal vec, ok_all
        r = spectral_radius(op, c, v0=vec, left_only=True)
        vec = r["vector"] + 1e-3 * op.seed()  # warm start, kept generic
        ok_all &= r["converged"]
        evals.append((c, r["rho_left"]))
        return r["rho_left"] - 1.0

    # bracket: start from the viscous block's forward-Euler limit (a good first guess)
    c0 = viscous_courant(op.d)
    hi = c_hi if c_hi is not None else 1.05 * c0
    f_hi = f(hi)
    while f_hi <= 0:
        hi *= 1.5
        f_hi = f(hi)
        if hi > 1e3 * c0:
            raise NumericalError(f"stability: no unstable C found up to {hi:.3g}")
    top = hi  # unstable on the left end: the scan for a window starts below it
    lo = min(0.9 * c0, 0.9 * hi)
    f_lo = f(lo)
    while f_lo > 0:
        hi, f_hi = lo, f_lo
        lo *= 0.25
        f_lo = f(lo)
        if lo < 1e-4 * c0:  # no stable left end below hi: a window elsewhere, or none
            window = _scan_stable(op, top, c0, evals)
            if window is not None:
                return _window_result(op, window, c0, evals, t0, m0, ok_all, rtol)
            out = _no_stable(evals, op, m0, t0, ok_all, rtol, lo, f_lo + 1.0)
            out["method"] = "no stable C found down to 1e-4 of the viscous limit"
            return out
    side = 0
    while hi - lo > rtol * lo:
        c = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
        if not (lo < c < hi) or (hi - lo) < 4 * rtol * lo:
            c = 0.5 * (lo + hi)
        elif c - lo < 0.5 * rtol * lo < hi - lo - 0.5 * rtol * lo:
            # the root is within half the tolerance of the stable end: probe past it, which
            # closes the bracket in one evaluation (a secant step would land on lo's side
            # again: measured, one dense spectrum of 1.2 s saved at N = 20, h = 2.5 dx)
            c = lo * (1.0 + 0.5 * rtol)
        elif hi - c < 0.5 * rtol * lo < hi - lo - 0.5 * rtol * lo:
            c = hi - 0.5 * rtol * lo
        # keep both ends moving: after a one-sided secant step, probe just beyond the root
        fc = f(c)
        if fc <= 0:
            lo, f_lo = c, fc
            if side == -1:
                f_hi *= 0.5
            side = -1
        else:
            hi, f_hi = c, fc
            if side == 1:
                f_lo *= 0.5
            side = 1
    final = spectral_radius(op, lo)
    ok_all &= final["converged"]
    if final["rho"] > 1.0 + RHO_TOL:
        # another part of the spectrum grows where the left end is stable: the stable set is
        # not [0, C_left]; look for the stable C below it with the whole spectral radius
        window = _scan_stable(op, lo, c0, evals)
        if window is None:
            out = _no_stable(evals, op, m0, t0, ok_all, rtol, lo, final["rho"])
            out["method"] = "no C with rho <= 1 below the left end's limit (full-rho scan)"
            return out
        return _window_result(op, window, c0, evals, t0, m0, ok_all, rtol)
    out = {
        "max_courant": lo,
        "unstable_courant": hi,
        "rho_at_max": final["rho"],
        "evaluations": [[c, r] for c, r in evals],
        "matvecs": op.matvecs - m0,
        "seconds": time.perf_counter() - t0,
        "converged": bool(ok_all),
        "method": "illinois regula falsi on rho_left(C) = 1 (ARPACK)",
        "rtol": rtol,
    }
    out.update(_lower_end(op, lo, c0, evals))
    out["evaluations"] = [[c, r] for c, r in evals]
    out["matvecs"], out["seconds"] = op.matvecs - m0, time.perf_counter() - t0
    return out


# The stable set of C need not be an interval [0, C_max]: with the paper's operators on a
# jittered set the projection alone amplifies (rho(S) -> 6.4 as C -> 0 at N = 100, jitter
# 0.2, h = 1.2 dx) and only the viscous damping of the amplified grid-scale modes makes a
# window of C near the viscous limit stable. Hence every limit also reports rho at
# SMALL_COURANT x the viscous limit, and when that is above 1 the window's lower end.
SMALL_COURANT = 1e-3
SCAN = (0.97, 0.93, 0.88, 0.8, 0.7, 0.55, 0.4, 0.25, 0.1, 0.03, 0.01, 0.001)  # x the top
WINDOW_RTOL = 0.01  # relative width of a window edge found by bisection on the full rho
LOWER_RTOL = 0.05  # ... of the lower end (a log-scale bisection over up to three decades)


def _stable(op, c, evals) -> bool:
    """rho(S(C)) <= 1 + RHO_TOL; an unconverged eigen-solve counts as unstable (unverified)."""
    r = spectral_radius(op, c)
    evals.append((c, r["rho"]))
    return bool(r["converged"] and r["rho"] <= 1.0 + RHO_TOL)


def _bisect_edge(op, stable_c, unstable_c, evals, log=False, rtol=WINDOW_RTOL):
    """The stable end of a bracket [stable_c, unstable_c] (either order) narrowed on the full
    rho to ``rtol`` (on a log scale when the bracket spans decades)."""
    a, b = stable_c, unstable_c
    while abs(b - a) > rtol * min(a, b):
        m = np.sqrt(a * b) if log else 0.5 * (a + b)
        if _stable(op, m, evals):
            a = m
        else:
            b = m
    return a, b


def _scan_stable(op, top, c0, evals):
    """The largest stable C below ``top`` on the ``SCAN`` grid and its refined upper edge,
    (stable C, unstable C above it), or None when no grid point is stable."""
    prev = top
    for f in SCAN:
        c = f * top
        if c < SMALL_COURANT * c0 * 0.999:
            break
        if _stable(op, c, evals):
            return _bisect_edge(op, c, prev, evals)
        prev = c
    return None


def _lower_end(op, c_max, c0, evals) -> dict:
    """rho as C -> 0 (at ``SMALL_COURANT`` x the viscous limit) and, when that is unstable,
    the lower end of the stable window below ``c_max``."""
    c_small = SMALL_COURANT * c0
    r = spectral_radius(op, c_small)
    evals.append((c_small, r["rho"]))
    out = {
        "small_courant": float(c_small),
        "rho_small_courant": float(r["rho"]),
        "stable_to_zero": bool(r["rho"] <= 1.0 + RHO_TOL),
        "min_courant": 0.0,
    }
    if not out["stable_to_zero"] and c_max > c_small:
        lo_stable, _ = _bisect_edge(op, c_max, c_small, evals, log=True, rtol=LOWER_RTOL)
        out["min_courant"] = float(lo_stable)
    return out


def _window_result(op, window, c0, evals, t0, m0, ok_all, rtol) -> dict:
    c_max, c_unstable = window
    out = {
        "max_courant": c_max,
        "unstable_courant": c_unstable,
        "rho_at_max": [r for c, r in evals if c == c_max][-1],
        "converged": bool(ok_all),
        "method": "full-rho scan and bisection (the left end's limit is not the whole "
        f"spectrum's); edge to {WINDOW_RTOL:g}",
        "rtol": WINDOW_RTOL,
    }
    out.update(_lower_end(op, c_max, c0, evals))
    out["evaluations"] = [[c, r] for c, r in evals]
    out["matvecs"], out["seconds"] = op.matvecs - m0, time.perf_counter() - t0
    return out


def _no_stable(evals, op, m0, t0, ok_all, rtol, c_unstable, rho) -> dict:
    return {
        "max_courant": 0.0,
        "unstable_courant": c_unstable,
        "rho_at_max": rho,
        "evaluations": [[c, r] for c, r in evals],
        "matvecs": op.matvecs - m0,
        "seconds": time.perf_counter() - t0,
        "converged": bool(ok_all),
        "rtol": rtol,
    }


def viscous_courant(d) -> float:
    """Forward-Euler limit of the viscous block alone, 2 / (dx^2 |lambda_max(V_FF)|): the
    first guess of the limit search (the old, non-conservative prediction of issue 11)."""
    V = d.VFF
    if V.shape[0] <= VISCOUS_DENSE_MAX:
        # every eigenvalue by LAPACK: measured at N = 20, quintic, h = 2.5 dx (clustered
        # largest eigenvalues), 0.05 s against ARPACK's 1.2 s (18,000 matvecs) for the same
        # value to 1.4e-13; eigvalsh when V is exactly symmetric (the lattice), else eigvals
        A = V.toarray()
        with one_blas_thread():
            lam = np.linalg.eigvalsh(A) if np.array_equal(A, A.T) else np.linalg.eigvals(A)
        return 2.0 / (float(np.abs(lam).max()) * d.ps.dx**2)
    v0 = 1.0 + 0.1 * np.random.default_rng(7).standard_normal(V.shape[0])  # not a null vector
    try:
        with one_blas_thread():
            lam = spla.eigs(
                V,
                k=1,
                which="LM",
                tol=1e-8,
                return_eigenvectors=False,
                v0=v0,
                maxiter=20 * V.shape[0],
            )
        rad = float(abs(lam[0]))
    except (spla.ArpackNoConvergence, spla.ArpackError):  # Gershgorin bound: safe
        rad = float(abs(V).sum(axis=1).max())
    return 2.0 / (rad * d.ps.dx**2)


def predicted_max_courant(d, system=None) -> float:
    """The largest stable Courant number of the whole frozen step (``max_stable_courant``)."""
    from .walls import system_for

    op = StepOperator(d, system_for(d) if system is None else system)
    return max_stable_courant(op)["max_courant"]


def check_time_step(d, courant: float, system=None) -> dict:
    """Refuse (InputError) a march whose step operator grows: rho(S(C)) > 1 + RHO_TOL.

    The refusal names the limit, which is searched below the given C (so it is always
    below the value refused). An unconverged eigen-solve is not a pass: C is refused as
    unverified.

    Returns
    -------
    dict
        ``courant``, ``spectral_radius`` (and its parts, method, matvecs, seconds); JSON-able.
    """
    from .walls import system_for

    system = system_for(d) if system is None else system
    op = StepOperator(d, system)
    r = spectral_radius(op, courant)
    rec = {k: v for k, v in r.items() if k != "vector"}
    rec["spectral_radius"] = rec.pop("rho")
    if not r["converged"]:
        raise NumericalError(
            f"courant: the spectral radius at C = {courant:g} did not "
            f"converge (power-iteration estimate {r['rho']:.6g}); stability "
            "is unverified"
        )
    if r["rho"] > 1.0 + RHO_TOL:
        lim = max_stable_courant(op, c_hi=courant)
        c_max = lim["max_courant"]
        if c_max == 0.0:
            above = max_stable_courant(op)  # a window of stable steps above the given C?
            if above["max_courant"] > courant:
                raise InputError(
                    f"courant: C = {courant:g} is unstable (spectral radius of the step "
                    f"operator {r['rho']:.6g} > 1) and so is every smaller C: this set's "
                    f"stable steps are C in [{above['min_courant']:.4g}, "
                    f"{above['max_courant']:.6g}] (the step amplifies as C -> 0: spectral "
                    f"radius {above['rho_small_courant']:.4g} at C = "
                    f"{above['small_courant']:.3g})"
                )
            raise InputError(
                f"courant: no time step is stable for this scene (spectral "
                f"radius of the step operator {r['rho']:.6g} > 1 at C = "
                f"{courant:g} and above 1 down to C = {lim['unstable_courant']:.3g})"
                "; use --mode steady"
            )
        window = (
            f"C <= {c_max:.6g}"
            if lim.get("stable_to_zero", True)
            else f"C in [{lim['min_courant']:.4g}, {c_max:.6g}] only"
        )
        raise InputError(
            f"courant: C = {courant:g} exceeds the stable limit of the step "
            f"operator, {window} (spectral radius {r['rho']:.6g} > 1 at "
            f"C = {courant:g}; dt <= {c_max * d.ps.dx**2:.6g} L^2/nu at "
            f"n = {d.ps.n_side})"
        )
    return rec


def observed_max_courant(
    build_fn, c_lo: float, c_hi: float, steps: int = 400, rtol: float = 0.01
) -> float:
    """Bisect the largest C whose march does not grow: start from a random field with the
    lid at rest (the homogeneous problem), march ``steps`` steps, and call it unstable when the
    velocity norm over the second half of the march grows. ``build_fn(C)`` returns
    (discretisation, pressure system)."""
    from .march import march

    rng = np.random.default_rng(0)

    def grows(c):
        d, system = build_fn(c)
        d.u_b[:] = 0.0
        u0 = rng.standard_normal((d.nF, 2))
        try:
            with np.errstate(all="ignore"):
                half = march(d, system, t_end=(steps // 2) * d.dt, steady_tol=0.0, u0=u0)
                m = march(
                    d, system, t_end=(steps // 2) * d.dt, steady_tol=0.0, u0=half.u, p0=half.p
                )
        except NumericalError:  # the march's own divergence guard fired
            return True
        n0, n1 = np.linalg.norm(half.u), np.linalg.norm(m.u)
        return not np.isfinite(n1) or n1 > n0

    lo, hi = c_lo, c_hi
    if grows(lo):
        raise NumericalError(f"courant: C = {lo:g} is already unstable")
    if not grows(hi):
        raise NumericalError(f"courant: C = {hi:g} is still stable (raise c_hi)")
    while hi - lo > rtol * lo:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if grows(mid) else (mid, hi)
    return lo
