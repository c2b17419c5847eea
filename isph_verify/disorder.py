"""Disordered particle sets: jitter, a particle-shifting relaxation, and a disorder measure.

Real SPH particles are never on a lattice. Three arrangements are built from the lattice of
``isph_verify.lattice``:

* ``jitter``: fluid particles displaced uniformly within +-amplitude dx per coordinate (walls
  and dummies stay on the lattice);
* ``relax``: a jittered set moved by k iterations of the Fickian particle shifting of Lind, Xu,
  Stansby & Rogers (J. Comput. Phys. 231, 2012), then frozen: the disorder that users who shift
  particles actually see;
* ``disorder_measure``: one headline number per set (the RMS deviation of the kernel sum from
  its lattice value) plus nearest-neighbour distance statistics.

All functions take and return plain arrays; the scene/solver integration is done elsewhere.
"""

from __future__ import annotations

import numpy as np

from .errors import InputError, check_finite_number, check_int
from .kernels import Kernel, get_kernel
from .operators import neighbour_list

JITTER_RANGE = (0.0, 0.5)
TENSILE_R, TENSILE_N = 0.2, 4  # Lind et al. (2012): R = 0.2, n = 4
DEFAULT_SHIFT_COEFFICIENT = 0.25  # D = c h^2, see relax()
MAX_STEP = 0.1  # largest shift per iteration, in dx, see relax()


def _mask(movable, n: int, name: str = "movable") -> np.ndarray:
    m = np.asarray(movable)
    if m.dtype != bool or m.shape != (n,):
        raise InputError(
            f"{name}: expected a boolean mask of length {n}, got dtype {m.dtype} shape {m.shape}"
        )
    return m


def _points(x, name: str = "x") -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim != 2 or x.shape[1] != 2:
        raise InputError(f"{name}: expected an (n, 2) array of positions, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise InputError(f"{name}: positions must be finite (NaN or inf found)")
    return x


def jitter(x, movable, dx: float, amplitude: float, seed: int) -> np.ndarray:
    """Displace the movable particles uniformly within +-amplitude dx per coordinate.

    Parameters
    ----------
    x : (n, 2) array
        Positions (not modified).
    movable : (n,) bool array
        Particles that move (the fluid); the others are left exactly where they are.
    dx : float
        Lattice spacing, > 0.
    amplitude : float
        Jitter as a fraction of dx, in [0, 0.5] (0.5 keeps neighbouring cells from
        overlapping: two particles can at most touch).
    seed : int
        Seed of ``np.random.default_rng``; the same seed gives bit-identical positions.

    Returns
    -------
    (n, 2) array
        The jittered positions; for ``amplitude == 0`` the input array itself (bit for bit, no
        random numbers drawn), so the lattice path is unchanged.
    """
    amp = check_finite_number("jitter", amplitude, *JITTER_RANGE)
    dx = check_finite_number("dx", dx, 0.0, None, low_open=True)
    seed = check_int("seed", int(seed) if isinstance(seed, np.integer) else seed, 0)
    if amp == 0.0:
        return x
    x = _points(x)
    mov = _mask(movable, len(x))
    rng = np.random.default_rng(seed)
    # one draw for every movable particle in index order: independent of anything but the
    # seed and the number of movable particles
    d = rng.uniform(-1.0, 1.0, size=(int(mov.sum()), 2))
    out = x.copy()
    out[mov] += (amp * dx) * d
    return out


def shifting_gradient(x, kernel: Kernel, h: float, dx: float, tensile: bool = True, period=None):
    """The concentration gradient of Lind et al. (2012) at every particle,

        grad C_a = sum_b V_b (1 + R (W_ab / W(dx))^n) grad_a W_ab,   V_b = dx^2,

    with the tensile-instability term R = 0.2, n = 4 of the same paper (``tensile``). The
    nominal volume dx^2 is used: relaxing a set is a geometric operation. ``period``
    ((Lx, Ly), 0 where not periodic): minimum-image pairs (``operators.neighbour_list``).
    Returns (n, 2).
    """
    nl = neighbour_list(x, kernel, h, period=period)
    fac = dx * dx * nl.F
    if tensile:
        w_dx = float(kernel.W(dx, h))
        fac = fac * (1.0 + TENSILE_R * (nl.W / w_dx) ** TENSILE_N)
    return np.column_stack([nl.row_sum(fac * nl.rx), nl.row_sum(fac * nl.ry)])


def relax(
    x,
    movable,
    kernel,
    h: float,
    dx: float,
    iterations: int = 50,
    fixed_points=None,
    coefficient: float = DEFAULT_SHIFT_COEFFICIENT,
    A: float | None = None,
    U: float | None = None,
    dt: float | None = None,
    bounds=((0.0, 1.0), (0.0, 1.0)),
    margin: float = 0.5,
    tensile: bool = True,
    max_step: float = MAX_STEP,
    period=None,
) -> np.ndarray:
    """Relax a (jittered) set by the Fickian particle shifting of Lind, Xu, Stansby & Rogers
    (J. Comput. Phys. 231, 2012), ``iterations`` times, and return it frozen.

    Each iteration moves the movable particles by

        delta r_a = -D grad C_a   (``shifting_gradient``: Lind et al.'s eqs. with the tensile
                                   correction R = 0.2, n = 4),

    with the Fickian coefficient D of Lind et al., D = A h U dt, when ``A``, ``U`` and ``dt``
    are all given, and otherwise the velocity-free (purely geometric) form D = c h^2,
    c = ``coefficient``. With a CFL-limited step U dt = C h the two agree for c = A C.
    The default c = 0.25 is our choice from a linear stability estimate: a single particle
    displaced by delta in a complete lattice feels grad C ~ k delta with
    k = -dx^2 W''(0) (the self term missing from sum_b grad grad W = 0), k = 1.36 dx^2 / h^4
    for the cubic spline, and the explicit iteration is stable for D k < 2, optimal at
    D k = 1; c = 0.25 gives D k = 0.24 (h = 1.2 dx), a damped, monotone relaxation.
    The lattice itself (with its walls and dummies) is a fixed point (grad C = 0 by symmetry).
    Each step is capped at ``max_step`` dx (default 0.1): the tensile term makes close pairs
    much stiffer than the single-particle estimate (at h = dx, R (W(0)/W(dx))^4 = 51), and
    without the cap the explicit iteration diverged there in our runs (kernel-sum RMS 0.1 ->
    0.57 in 50 passes at jitter 0.3); with it the set settles, from any jitter, at a
    kernel-sum RMS of about 0.015 (h = dx), 0.006-0.009 (1.2 dx), 0.002-0.003 (1.5 dx)
    (N = 32, cubic spline).

    Walls: after each step the movable particles are clipped into the box ``bounds`` shrunk
    by ``margin`` dx on each side (0.5 dx: the cell of the outermost fluid row), so no fluid
    particle crosses or touches a wall; clipping rather than reflecting keeps the update a
    projection (no particle is thrown further than the shift that the gradient asked for).

    Periodic sets (``period``): the pairs are minimum images and after each step the periodic
    coordinates are wrapped back into [0, L); ``bounds`` then clips the other coordinates only
    (the channel: y between its walls).

    Parameters
    ----------
    x : (n, 2) array
        Positions, e.g. from ``jitter`` (not modified).
    movable : (n,) bool array
        Particles that shift (the fluid); the others are fixed but act as neighbours.
    kernel : Kernel or str
    h, dx : float
        Smoothing length and lattice spacing.
    iterations : int
        Number of shifting passes, >= 0 (0 returns the input unchanged).
    fixed_points : (m, 2) array, optional
        Extra fixed neighbours that are not part of ``x`` (e.g. a wall outside the set).
    coefficient : float
        c in D = c h^2 (velocity-free form), in (0, 2].
    A, U, dt : float, optional
        Lind et al.'s D = A h U dt (A in [1, 6] in the paper); used when all three are given.
    bounds : ((xmin, xmax), (ymin, ymax))
        The domain; ``None`` disables the clipping.
    margin : float
        Distance kept from ``bounds``, in units of dx, in [0, 1].
    tensile : bool
        Include Lind et al.'s tensile-instability term.
    max_step : float
        Largest shift of one particle per iteration, in units of dx, in (0, 1].
    period : (Lx, Ly), optional
        Periods (0 where not periodic); None: not periodic (the non-periodic path bit for bit).

    Returns
    -------
    (n, 2) array
        Relaxed positions; the fixed particles are bit-identical to the input.
    """
    k = kernel if isinstance(kernel, Kernel) else get_kernel(kernel)
    iterations = check_int("iterations", iterations, 0, 100000)
    h = check_finite_number("h", h, 0.0, None, low_open=True)
    dx = check_finite_number("dx", dx, 0.0, None, low_open=True)
    if A is not None and U is not None and dt is not None:
        D = (
            check_finite_number("A", A, 0.0, None, low_open=True)
            * h
            * check_finite_number("U", U, 0.0)
            * check_finite_number("dt", dt, 0.0)
        )
    else:
        D = check_finite_number("coefficient", coefficient, 0.0, 2.0, low_open=True) * h * h
    margin = check_finite_number("margin", margin, 0.0, 1.0)
    cap = check_finite_number("max_step", max_step, 0.0, 1.0, low_open=True) * dx
    if iterations == 0:
        return x
    x = _points(x)
    mov = _mask(movable, len(x))
    extra = np.empty((0, 2)) if fixed_points is None else _points(fixed_points, "fixed_points")
    pos = np.concatenate([x, extra])
    idx = np.flatnonzero(mov)
    per = np.zeros(2) if period is None else np.asarray(period, dtype=float)
    wrap = None if period is None else per > 0
    if bounds is not None:
        lo = np.array([bounds[0][0], bounds[1][0]], dtype=float) + margin * dx
        hi = np.array([bounds[0][1], bounds[1][1]], dtype=float) - margin * dx
        if wrap is not None:  # a periodic coordinate is wrapped, not clipped
            lo[wrap], hi[wrap] = -np.inf, np.inf
    for _ in range(iterations):
        g = shifting_gradient(pos, k, h, dx, tensile, period)
        step = -D * g[idx]
        norm = np.hypot(step[:, 0], step[:, 1])
        big = norm > cap
        step[big] *= (cap / norm[big])[:, None]
        new = pos[idx] + step
        if bounds is not None:
            new = np.clip(new, lo, hi)
        if wrap is not None:
            w = np.mod(new[:, wrap], per[wrap])
            # mod of a tiny negative number rounds to L itself: outside the tree's [0, L)
            new[:, wrap] = np.where(w >= per[wrap], 0.0, w)
        pos[idx] = new
    return pos[: len(x)]


def lattice_kernel_sum(kernel, h_over_dx: float) -> float:
    """dx^2 sum_b W_ab on the infinite lattice (self included): the value a complete-support
    particle of the regular set sees (``taylor.taylor_factors(...).density_ratio``)."""
    from .moments import taylor_factors

    return taylor_factors(kernel, h_over_dx).density_ratio


def _list_nearest(nl, sel):
    """Nearest-neighbour distances of the particles ``sel`` from their neighbour list
    (non-periodic), else None.

    On the lattice every pair's distance is its lattice offset's (``operators._lattice_list``),
    so the nearest neighbour is the closest offset present in the support: the smallest
    offset distance over the row, the self pair left out. These are the tree's distances to
    the rounding of the coordinates (the tree's |fl(x_a) - fl(x_b)| of an axis neighbour is
    dx within a few ulps; tested). Off the lattice the smallest pair distance ``r`` of the
    row, its diagonal slot left out (a coincident particle counts, at 0, as in the tree):
    the list's hypot(rx, ry) against the tree's root of the summed squares, a rounding-level
    difference (at most 4e-19 dx at 400 x 400, jitter 0.2), for 0.01 s instead of the
    tree's 0.19-0.26 s there. None for a periodic list (the tree of ``disorder_measure`` is
    not periodic) or when a particle has no neighbour in its support."""
    if nl.periodic:
        return None
    r = np.array(nl.r, dtype=float)  # on the lattice its offset's distance, gathered
    r[nl.diag] = np.inf
    # every row holds its self pair (``diag``), so no row is empty for reduceat
    nearest = np.minimum.reduceat(r, nl.indptr[:-1])[sel]
    return nearest if np.isfinite(nearest).all() else None


def disorder_measure(x, kernel, h: float, dx: float, where=None, mass=None, nl=None) -> dict:
    """How far a set is from the lattice: one headline number and supporting statistics.

    Headline (``kernel_sum_rms``): the RMS over the measured particles of

        dx^2 sum_b W_ab - S_lattice,   S_lattice = the same sum on the infinite lattice,

    i.e. the zeroth-moment error that every SPH sum on the set inherits (it is 0 to rounding
    on the lattice, and grows linearly with the jitter amplitude). It is chosen over the
    nearest-neighbour spread because the SPH consistency errors are kernel moments: two sets
    with the same neighbour distances can differ in it, and it is what particle shifting
    (which follows grad of the kernel sum) reduces. Nearest-neighbour statistics are reported
    alongside, in units of dx.

    Parameters
    ----------
    x : (n, 2) array
        All positions (fluid, wall, dummy): the sums use every particle as a neighbour.
    kernel : Kernel or str
    h, dx : float
    where : (n,) bool array or index array, optional
        The particles measured (default all; use the fluid particles with complete support).
    mass : (n,) array, optional
        Masses; if given, also the Shepard sum sum_b (m_b / rho_b) W_ab - 1 with the summation
        density [13] (``shepard_rms``).
    nl : NeighbourList, optional
        The neighbour list of ``x`` with this kernel and h, if already built (saves a build).

    Returns
    -------
    dict
        ``kernel_sum_rms`` (headline), ``kernel_sum_max_abs``, ``kernel_sum_lattice``,
        ``nn_min``, ``nn_mean``, ``nn_std`` (nearest-neighbour distance / dx), ``n_measured``,
        and ``shepard_rms`` when ``mass`` is given.
    """
    k = kernel if isinstance(kernel, Kernel) else get_kernel(kernel)
    x = _points(x)
    sel = np.arange(len(x)) if where is None else np.asarray(where)
    if sel.dtype == bool:
        sel = np.flatnonzero(_mask(sel, len(x), "where"))
    if len(sel) == 0:
        raise InputError("where: no particles selected for the disorder measure")
    if nl is None:
        nl = neighbour_list(x, k, h)
    ksum = dx * dx * nl.row_sum(nl.W)
    lat = lattice_kernel_sum(k, h / dx)
    dev = ksum[sel] - lat
    nn = _list_nearest(nl, sel)
    if nn is None:
        from scipy.spatial import cKDTree  # lazy: a list's measure needs no tree

        dist, _ = cKDTree(x).query(x[sel], k=2)
        nn = dist[:, 1]
    nn = nn / dx
    out = {
        "headline": "kernel_sum_rms",
        "kernel_sum_rms": float(np.sqrt(np.mean(dev**2))),
        "kernel_sum_max_abs": float(np.abs(dev).max()),
        "kernel_sum_lattice": float(lat),
        "nn_min": float(nn.min()),
        "nn_mean": float(nn.mean()),
        "nn_std": float(nn.std()),
        "n_measured": len(sel),
    }
    if mass is not None:
        m = np.asarray(mass, dtype=float)
        rho = nl.row_sum(m[nl.indices] * nl.W)
        shep = nl.row_sum(m[nl.indices] / rho[nl.indices] * nl.W)
        out["shepard_rms"] = float(np.sqrt(np.mean((shep[sel] - 1.0) ** 2)))
    for key, v in out.items():
        if isinstance(v, float) and not np.isfinite(v):
            raise InputError(f"x: the disorder measure {key} is not finite")
    return out
