"""Fields on the fluid + wall lattice, sampled at arbitrary points (centrelines, FEM grids).

Fluid and wall particles form a regular (N + 2) x (N + 2) grid covering [0, 1]^2 exactly, so
sampling is the interpolating bicubic spline ``scipy.interpolate.RectBivariateSpline`` (s = 0,
exact at the particles to rounding) on it, with the prescribed wall velocities on the boundary;
computed by ``spline.bicubic_uniform`` (the same spline to rounding, without the ~0.5 s import
of ``scipy.interpolate`` on the run path).
(``RegularGridInterpolator(method="cubic")`` solves its spline system iteratively and misses
the particle values by ~1e-5 relative.) ``method="linear"`` gives bilinear interpolation.

Disordered sets (``scattered=True``: the fluid particles are off the lattice) are sampled by
the Clough-Tocher interpolant ``scipy.interpolate.CloughTocher2DInterpolator`` on Delaunay
triangulations of the fluid and wall particles: piecewise cubic, C1, exact at the particles,
with gradients estimated by Nielson's (1983) minimum-curvature condition as in Renka & Cline
(Rocky Mountain J. Math. 14, 1984). It is built per tile (``TILE`` spacings, with a halo of
``HALO``; ``scattered_interpolant``), so sampling two centrelines triangulates a band around
them, not the whole set (points on one axis-parallel line, as the centrelines: a band around
that line, ``BAND_HALO``); it differs from the interpolant on the whole set by the truncation of
the gradient estimate at the halo's edge, measured 1.5e-9 to 8.4e-9 on a smooth field of size 1
(N = 20..160, jitter 0.3) and 4.2e-10 to 1.4e-9 relative on the centrelines (bands) of
the 400 x 400 jittered (0.2) solution, the level at which the whole-set interpolant itself
depends on the order of its vertices. On a smooth field at jitter 0.3 its maximum error falls
from 8.4e-3 to 6.0e-4 from N = 20 to 80 (order 1.9, tests/test_disorder_solver.py) and to 1.3e-4 at
N = 160, below the SPH solution error (O(dx) against the FEM). It
is chosen over an SPH or MLS interpolant because it reproduces the particle values exactly
(as the lattice spline does), so sampling adds no smoothing of its own; the walls span the
boundary of the domain, so every clipped point lies inside its tile's hull.
``method="linear"`` gives the piecewise-linear interpolant on the same triangulations. The
scattered interpolators are imported only when a disordered set is sampled.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .spline import bicubic_uniform


def lattice_grid(ps, values_fw: np.ndarray) -> np.ndarray:
    """Arrange values on fluid + wall particles (first nF + nW) into an (N+2, N+2) array
    indexed [i, j] (x index first)."""
    N = ps.n_side
    nE = len(values_fw)
    ij = ps.ij[:nE]
    grid = np.full((N + 2, N + 2) + values_fw.shape[1:], np.nan)
    grid[ij[:, 0], ij[:, 1]] = values_fw
    return grid


def check_finite(values_fw: np.ndarray) -> None:
    """Refuse a field with NaN (a diverged run) before it is interpolated."""
    if np.isnan(values_fw).any():
        raise InputError("fields: NaN in the solution; the run diverged")


def sample(
    ps, values_fw: np.ndarray, points: np.ndarray, method: str = "cubic", scattered: bool = False
) -> np.ndarray:
    """Interpolate fluid + wall values (shape (nE,) or (nE, k)) at ``points`` (m, 2).

    Parameters
    ----------
    ps : ParticleSet
    values_fw : (nE,) or (nE, k) array
        Values at the fluid and wall particles (particle order).
    points : (m, 2) array
        Where to sample (clipped into the unit square).
    method : str
        ``"cubic"`` or ``"linear"``.
    scattered : bool
        The particles are off the lattice (a disordered set): scattered-data interpolation.

    Returns
    -------
    (m,) or (m, k) array
    """
    check_finite(values_fw)
    if scattered:
        return _sample_scattered(ps, values_fw, np.asarray(points, dtype=float), method)
    if getattr(ps, "period", None) is not None:
        return _sample_periodic(ps, values_fw, points, method)
    pts = np.clip(np.asarray(points, dtype=float), 0.0, 1.0)
    g = np.arange(ps.n_side + 2) * ps.dx
    grid = lattice_grid(ps, values_fw)
    if method == "linear":
        from scipy.interpolate import RegularGridInterpolator  # lazy: ~0.5 s import

        return RegularGridInterpolator((g, g), grid, method="linear")(pts)
    if len(g) >= 4:
        return bicubic_uniform(g, grid, pts[:, 0], pts[:, 1])
    # N = 1: only the quadratic spline fits the 3 points (FITPACK, lazily imported)
    from scipy.interpolate import RectBivariateSpline

    k = min(3, ps.n_side + 1)  # the spline degree the (N + 2) points allow
    cols = grid.reshape(len(g), len(g), -1)
    out = np.column_stack(
        [
            RectBivariateSpline(g, g, cols[:, :, c], kx=k, ky=k, s=0).ev(pts[:, 0], pts[:, 1])
            for c in range(cols.shape[2])
        ]
    )
    return out if values_fw.ndim > 1 else out[:, 0]


PAD = 3  # periodic images appended on each side: a cubic spline's reach and then some


def _sample_periodic(ps, values_fw, points, method):
    """The same interpolant on a periodic lattice (channel, Taylor-Green): the fluid + wall
    grid is extended by ``PAD`` wrapped columns (rows) in each periodic direction, points are
    wrapped into the period, non-periodic coordinates clipped to the grid."""
    from scipy.interpolate import RectBivariateSpline, RegularGridInterpolator  # lazy

    nE = len(values_fw)
    ij = ps.ij[:nE] - ps.ij[:nE].min(axis=0)
    shape = tuple(ij.max(axis=0) + 1)
    vals = values_fw.reshape(nE, -1)
    grid = np.full(shape + (vals.shape[1],), np.nan)
    grid[ij[:, 0], ij[:, 1]] = vals
    origin = ps.ij[:nE].min(axis=0) * ps.dx
    axes, pts = [], np.array(points, dtype=float)
    for c, length in enumerate(ps.period):
        g = origin[c] + np.arange(shape[c]) * ps.dx
        if length:
            pad = [(0, 0)] * 3
            pad[c] = (PAD, PAD)
            grid = np.pad(grid, pad, mode="wrap")
            g = origin[c] + np.arange(-PAD, shape[c] + PAD) * ps.dx
            pts[:, c] = origin[c] + np.mod(pts[:, c] - origin[c], length)
        else:
            pts[:, c] = np.clip(pts[:, c], g[0], g[-1])
        axes.append(g)
    if method == "linear":
        out = RegularGridInterpolator(tuple(axes), grid, method="linear")(pts)
    else:
        out = np.column_stack(
            [
                RectBivariateSpline(axes[0], axes[1], grid[:, :, c], kx=3, ky=3, s=0).ev(
                    pts[:, 0], pts[:, 1]
                )
                for c in range(grid.shape[2])
            ]
        )
    return out if values_fw.ndim > 1 else out[:, 0]


def _images(ps, nE: int, band_spacings: float = PAD):
    """The first ``nE`` particles and, on a periodic set, their images within a band of
    ``band_spacings`` spacings across each periodic boundary (so a triangulation covers the
    period). Returns (points, index of the particle each point copies)."""
    x, idx = ps.x[:nE], np.arange(nE)
    for c, length in enumerate(ps.period or ()):
        if not length:
            continue
        lo, hi = x[:, c].min(), x[:, c].max()
        band = band_spacings * ps.dx
        left, right = x[:, c] < lo + band, x[:, c] > hi - band
        shift = np.zeros(2)
        shift[c] = length
        x = np.vstack([x, x[left] + shift, x[right] - shift])
        idx = np.concatenate([idx, idx[left], idx[right]])
    return x, idx


# The scattered interpolant is built tile by tile: square tiles of TILE spacings, each
# triangulated with its particles and a halo of HALO spacings on every side. A point is
# evaluated by the interpolant of the tile it falls in, so its value depends on the set, the
# values and the point alone (never on the other points requested with it), and sampling two
# centrelines triangulates ~1/3 of the particles at 400 x 400 and ~1/7 at 1000 x 1000 instead
# of all of them. TILE = 4 HALO balances the halo's overhead on whole-domain grids
# ((TILE + 2 HALO)^2 / TILE^2 = 2.25x the global cost) against lines ((TILE + 2 HALO)^2 / TILE
# particles per unit length).
TILE = 48
HALO = 12
# Points on one axis-parallel line (the centrelines, the histories' line) are sampled on a
# band instead: the particles within BAND_HALO spacings of the line, its whole length, one
# triangulation. Every point of a line is then BAND_HALO from the band's edge (in a tile only
# the points at its edge are HALO from the halo's), hence 1.5 HALO. Measured on the
# centrelines of the 400 x 400 jittered (0.2) solution against the global interpolant:
# band max 4.2e-10 (u), 1.4e-9 (v), 5.6e-10 (p) relative to each field's maximum, tiles 1.7e-9,
# 1.8e-9, 4.1e-8 (N = 100: band 5.3e-10, 1.0e-8, 1.7e-9; tiles 1.3e-9, 5.0e-9, 1.0e-8); half
# the band of 12 spacings was 1.4e-7 (p, N = 100). 2 x 36 x 400 vertices for the two lines
# instead of ~17 tiles of 72^2: the centreline record 0.95 -> 0.45 s (in one process, N = 400).
BAND_HALO = 18


class _Tiles:
    """The tiling of a frozen set's fluid + wall particles (and their periodic images): the
    points sorted by x for strip selection, and each used tile's Delaunay triangulation with the
    particle indices of its vertices (built on first use, cached on the set)."""

    def __init__(self, ps, nE: int):
        # the halos' reach and then some
        pts, idx = _images(ps, nE, band_spacings=max(HALO, BAND_HALO) + 2)
        order = np.argsort(pts[:, 0], kind="stable")
        self.pts, self.idx = pts[order], idx[order]
        self.xs = self.pts[:, 0]
        self.lo = ps.x[:nE].min(axis=0)
        self.size, self.halo = TILE * ps.dx, HALO * ps.dx
        self.band_halo = BAND_HALO * ps.dx
        self.tri: dict = {}

    def of(self, pts: np.ndarray) -> np.ndarray:
        """(m, 2) integer tile coordinates of (wrapped, clipped) points."""
        return np.floor((pts - self.lo) / self.size).astype(np.int64)

    def triangulation(self, key: tuple):
        """Delaunay triangulation (scipy.spatial.Delaunay, Qhull) of the particles of ``key``
        and the particle each vertex is, cached: a tile's particles within its halo, or for
        ("band", axis, c) those within ``BAND_HALO`` of the line x_axis = c, whole length."""
        got = self.tri.get(key)
        if got is None:
            from scipy.spatial import Delaunay

            sel = self._band(*key[1:]) if key[0] == "band" else self._tile(key)
            got = (Delaunay(self.pts[sel]), self.idx[sel])
            self.tri[key] = got
        return got

    def _tile(self, key: tuple) -> np.ndarray:
        box_lo = self.lo + np.asarray(key) * self.size - self.halo
        box_hi = box_lo + self.size + 2 * self.halo
        a = np.searchsorted(self.xs, box_lo[0], side="left")
        b = np.searchsorted(self.xs, box_hi[0], side="right")
        y = self.pts[a:b, 1]
        return a + np.flatnonzero((y >= box_lo[1]) & (y <= box_hi[1]))

    def _band(self, axis: int, c: float) -> np.ndarray:
        if axis == 0:  # the points are sorted by x: a slice
            a = np.searchsorted(self.xs, c - self.band_halo, side="left")
            b = np.searchsorted(self.xs, c + self.band_halo, side="right")
            return np.arange(a, b)
        return np.flatnonzero(np.abs(self.pts[:, 1] - c) <= self.band_halo)


def _line_axis(pts: np.ndarray) -> int | None:
    """0 when (wrapped, clipped) points all share one x (a line x = c), 1 when they share one
    y, else None; a single point is not a line."""
    if len(pts) < 2:
        return None
    for axis in (0, 1):
        if np.all(pts[:, axis] == pts[0, axis]):
            return axis
    return None


def _tiles(ps, nE: int) -> _Tiles:
    cached = getattr(ps, "_tiles", None)
    if cached is None or cached[1] != nE:
        cached = (_Tiles(ps, nE), nE)
        ps._tiles = cached  # the set is frozen: its tiles never change
    return cached[0]


def _sample_scattered(ps, values_fw, pts, method):
    return scattered_interpolant(ps, values_fw, method)(pts)


def scattered_interpolant(ps, values_fw: np.ndarray, method: str = "cubic"):
    """The scattered-data interpolant of fluid + wall values on a disordered set, as a function of
    (m, 2) points (wrapped into a period, clipped to the unit square otherwise).

    Tiled (``TILE``, ``HALO``): a point is evaluated by the Clough-Tocher (or linear)
    interpolant on the Delaunay triangulation of the particles of its tile and their halo; a
    request whose points all lie on one line x = c or y = c (``_line_axis``) by the interpolant
    on the band of particles within ``BAND_HALO`` spacings of that line. Away
    from the halo's edge the triangles are those of the global triangulation (a Delaunay
    triangle is determined by its empty circumcircle, of size ~dx), up to Qhull's choice among
    cocircular points (the wall lattice); the estimated gradients differ from the
    global ones by the truncation of Nielson's minimum-curvature condition at the halo's edge
    (scipy solves it iteratively to tol 1e-6 in either case): measured max difference from the
    global interpolant on the centrelines of the 400 x 400 jittered (0.2) solution at TILE = 48,
    HALO = 12: 4.8e-10 (u), 2.8e-10 (v), 5.3e-10 (p) relative to each field's maximum (fourth
    pass; 1.7e-9, 1.8e-9, 4.1e-8 for the sixth pass's solution, whose lines take the band:
    4.2e-10, 1.4e-9, 5.6e-10) (TILE = 32, HALO = 8: 6e-8 to 4e-7; HALO = 4: 2e-5 to 8e-5).
    Exact at the particles (each is a vertex of its own tile's triangulation), walls on the
    boundary keep every clipped point inside a tile's hull.
    Triangulations are cached on the set, interpolants per tile in the returned function (the
    same values at several point sets: the same bits as one call per point set)."""
    from scipy.interpolate import CloughTocher2DInterpolator, LinearNDInterpolator

    from ..resources import one_blas_thread

    nE = len(values_fw)
    tiles = _tiles(ps, nE)
    cls = LinearNDInterpolator if method == "linear" else CloughTocher2DInterpolator
    lo = ps.x[:nE].min(axis=0)
    built: dict = {}

    def interpolant(key: tuple):
        """The interpolant of tile ``key`` or of the band ("band", axis, c), built once."""
        got = built.get(key)
        if got is None:
            tri, idx = tiles.triangulation(key)
            got = built[key] = cls(tri, values_fw[idx])
        return got

    def evaluate(points):
        pts = np.array(points, dtype=float)
        for c, length in enumerate(ps.period or ()):
            if length:  # wrap into the period of the particles' own coordinates
                pts[:, c] = lo[c] + np.mod(pts[:, c] - lo[c], length)
            else:
                pts[:, c] = np.clip(pts[:, c], 0.0, 1.0)
        if not ps.period:
            pts = np.clip(pts, 0.0, 1.0)
        axis = _line_axis(pts)
        # one BLAS thread: the barycentric transforms of a tile's simplices are one 2 x 2 LAPACK
        # factorisation each, and with OpenBLAS's threads each costs a thread hand-off
        # (measured in-process at 400 x 400 jittered: the two centrelines 6.8 s with two
        # threads, 1.0 s with one; the CLI already runs on one)
        with one_blas_thread():
            if axis is not None:  # one axis-parallel line: its band
                out = interpolant(("band", axis, float(pts[0, axis])))(pts)
            else:
                keys = tiles.of(pts)
                uniq, inverse = np.unique(keys, axis=0, return_inverse=True)
                inverse = inverse.ravel()
                out = np.empty((len(pts),) + values_fw.shape[1:])
                for t, key in enumerate(map(tuple, uniq.tolist())):  # tiles, not particles
                    at = inverse == t
                    out[at] = interpolant(key)(pts[at])
        if np.isnan(out).any():  # outside the hull: cannot happen with walls on the boundary
            raise InputError("points: outside the particle set's hull (no wall particles there)")
        return out

    return evaluate
