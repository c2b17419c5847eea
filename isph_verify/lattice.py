"""Frozen particle sets: the lid-driven cavity lattice with wall and dummy layers.

Geometry (lengths in units of the cavity side L = 1):

* N x N fluid particles on a regular lattice of spacing dx = 1/(N + 1), at (i dx, j dx) for
  i, j = 1..N. The walls sit exactly on the cavity boundary x = 0, x = 1, y = 0, y = 1, one
  lattice spacing from the outermost fluid particles, so fluid, wall and dummy particles form one
  regular lattice (every particle has the same spacing to its neighbours).
* Wall particles on the boundary lines (i or j equal to 0 or N + 1), corners included.
* ``n_dummy`` layers of dummy particles outside each wall, continuing the lattice; a dummy is
  associated with the wall particle obtained by clamping its lattice index to the wall
  (a dummy on the outward normal of a side wall particle belongs to it; dummies in the corner
  blocks belong to the corner wall particle). Method 1 and 3 give a dummy its wall particle's
  pressure.
* The lid is the top wall row (j = N + 1) and the dummies above it; whether the two top corner
  columns move with the lid is the ``corner`` convention: ``"static"`` (corner wall particles and
  their dummies at rest; the default) or ``"lid"`` (they move with the lid).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from math import ceil

import numpy as np

from .errors import InputError

FLUID, WALL, DUMMY = 0, 1, 2
CORNER_CONVENTIONS = ("static", "lid")


def dummy_layers(support_radius_over_dx: float) -> int:
    """Dummy layers a wall particle needs for a full kernel support.

    The kernel is zero for r >= support (the cubic's W and dW/dr both vanish at q = 2), so a
    layer at k dx contributes only if k dx < support: ceil(support/dx) - 1 layers.
    With the cubic spline: 1 layer at h = dx, 2 layers at h = 1.2 dx.
    """
    return max(1, ceil(support_radius_over_dx - 1e-9) - 1)


@dataclass
class ParticleSet:
    """Arrays describing a frozen particle configuration (no per-particle objects)."""

    x: np.ndarray  # (n, 2) positions
    kind: np.ndarray  # (n,) FLUID / WALL / DUMMY
    ij: np.ndarray  # (n, 2) integer lattice indices (fluid i, j in 1..N)
    dx: float
    n_side: int  # N fluid particles per side
    n_dummy: int
    wall_of: np.ndarray  # (n,) index of the associated wall particle (itself for walls, -1 fluid)
    normal: np.ndarray  # (n, 2) inward unit normal for wall particles (0 elsewhere)
    lid: np.ndarray  # (n,) bool: moves with the lid velocity
    mass: np.ndarray = field(default=None)
    # periods (Lx, Ly) for cKDTree ``boxsize``: 0 where not periodic; None: no periodicity
    period: tuple | None = None

    @property
    def n(self) -> int:
        return len(self.x)

    @property
    def fluid(self) -> np.ndarray:
        return np.flatnonzero(self.kind == FLUID)

    @property
    def wall(self) -> np.ndarray:
        return np.flatnonzero(self.kind == WALL)

    @property
    def dummy(self) -> np.ndarray:
        return np.flatnonzero(self.kind == DUMMY)


def cavity_lattice(
    n_side: int, n_dummy: int, corner: str = "static", rho0: float = 1.0
) -> ParticleSet:
    """The cavity lattice: N x N fluid, one wall row per side, ``n_dummy`` dummy layers.

    Particle order is fluid first (row-major: i fastest, then j), then walls, then dummies,
    so solvers can slice contiguous blocks. Masses are rho0 dx^2.
    """
    N, L = n_side, n_dummy
    dx = 1.0 / (N + 1)
    idx = np.arange(-L, N + 2 + L)
    I, J = np.meshgrid(idx, idx, indexing="xy")
    I, J = I.ravel(), J.ravel()
    inside = (I >= 1) & (I <= N) & (J >= 1) & (J <= N)
    on_wall = (~inside) & (I >= 0) & (I <= N + 1) & (J >= 0) & (J <= N + 1)
    kind = np.where(inside, FLUID, np.where(on_wall, WALL, DUMMY))
    order = np.argsort(kind, kind="stable")  # fluid, wall, dummy; row-major within each
    I, J, kind = I[order], J[order], kind[order]
    ij = np.column_stack([I, J])
    x = ij * dx

    # associated wall particle: clamp the lattice index onto the wall ring
    Iw, Jw = np.clip(I, 0, N + 1), np.clip(J, 0, N + 1)
    wall_ids = np.flatnonzero(kind == WALL)
    key = (I + L) * (N + 2 + 2 * L) + (J + L)
    pos_of_key = np.full((N + 2 + 2 * L) ** 2, -1)
    pos_of_key[key] = np.arange(len(I))
    wall_of = np.where(kind == FLUID, -1, pos_of_key[(Iw + L) * (N + 2 + 2 * L) + (Jw + L)])

    normal = np.zeros((len(I), 2))
    nw = np.column_stack(
        [
            (I[wall_ids] == 0).astype(float) - (I[wall_ids] == N + 1),
            (J[wall_ids] == 0).astype(float) - (J[wall_ids] == N + 1),
        ]
    )
    normal[wall_ids] = nw / np.linalg.norm(nw, axis=1)[:, None]

    top = (kind != FLUID) & (J >= N + 1)
    if corner == "static":
        lid = top & (I >= 1) & (I <= N)
    elif corner == "lid":
        lid = top
    else:
        raise InputError(
            f"corner: unknown convention {corner!r}; valid: {', '.join(CORNER_CONVENTIONS)}"
        )
    ps = ParticleSet(
        x=x, kind=kind, ij=ij, dx=dx, n_side=N, n_dummy=L, wall_of=wall_of, normal=normal, lid=lid
    )
    ps.mass = np.full(len(I), rho0 * dx * dx)
    return ps


def jittered_lattice(
    n_side: int, jitter: float, rng: np.random.Generator, rho0: float = 1.0
) -> tuple[np.ndarray, np.ndarray, float]:
    """A periodic-free square patch of (n_side x n_side) points on [0, 1]^2 with uniform random
    displacements of amplitude ``jitter * dx`` per coordinate. Returns (x, mass, dx)."""
    dx = 1.0 / (n_side - 1)
    g = np.arange(n_side) * dx
    X, Y = np.meshgrid(g, g, indexing="xy")
    x = np.column_stack([X.ravel(), Y.ravel()])
    x = x + jitter * dx * rng.uniform(-1.0, 1.0, size=x.shape)
    return x, np.full(len(x), rho0 * dx * dx), dx


def _assemble(I, J, kind, dx, n_side, n_dummy, wall_of, normal, period, rho0):
    """A ``ParticleSet`` on the lattice indices (I, J), sorted fluid, wall, dummy."""
    order = np.argsort(kind, kind="stable")
    inv = np.empty_like(order)
    inv[order] = np.arange(len(order))
    wall_of = np.where(wall_of[order] >= 0, inv[np.maximum(wall_of[order], 0)], -1)
    ij = np.column_stack([I[order], J[order]])
    ps = ParticleSet(
        x=ij * dx,
        kind=kind[order],
        ij=ij,
        dx=dx,
        n_side=n_side,
        n_dummy=n_dummy,
        wall_of=wall_of,
        normal=normal[order],
        lid=np.zeros(len(I), dtype=bool),
        period=period,
    )
    ps.mass = np.full(len(I), rho0 * dx * dx)
    return ps


def channel_lattice(n_side: int, n_dummy: int, rho0: float = 1.0) -> ParticleSet:
    """Plane channel between walls y = 0 and y = 1, periodic in x with period 1.

    N fluid rows j = 1..N and N + 1 columns i = 0..N at spacing dx = 1/(N + 1) (the same in x
    and y), wall rows j = 0 and j = N + 1, ``n_dummy`` dummy rows beyond each wall; a dummy
    belongs to the wall particle of its column. ``period = (1, 0)``: periodic in x only.
    """
    N, L = n_side, n_dummy
    dx = 1.0 / (N + 1)
    I, J = np.meshgrid(np.arange(N + 1), np.arange(-L, N + 2 + L), indexing="xy")
    I, J = I.ravel(), J.ravel()
    kind = np.where((J >= 1) & (J <= N), FLUID, np.where((J == 0) | (J == N + 1), WALL, DUMMY))
    # wall particle of a boundary particle: same column, row clamped onto the wall
    Jw = np.clip(J, 0, N + 1)
    pos = (Jw + L) * (N + 1) + I
    wall_of = np.where(kind == FLUID, -1, pos)
    normal = np.zeros((len(I), 2))
    normal[kind == WALL, 1] = np.where(J[kind == WALL] == 0, 1.0, -1.0)
    return _assemble(I, J, kind, dx, N, L, wall_of, normal, (1.0, 0.0), rho0)


def periodic_lattice(n_side: int, rho0: float = 1.0) -> ParticleSet:
    """The doubly periodic box of period 1: N x N fluid particles at (i dx, j dx),
    i, j = 0..N-1, dx = 1/N; no walls, no dummies; ``period = (1, 1)``."""
    N = n_side
    dx = 1.0 / N
    I, J = np.meshgrid(np.arange(N), np.arange(N), indexing="xy")
    I, J = I.ravel(), J.ravel()
    kind = np.full(len(I), FLUID)
    return _assemble(
        I, J, kind, dx, N, 0, np.full(len(I), -1), np.zeros((len(I), 2)), (1.0, 1.0), rho0
    )


def lattice_sites(x: np.ndarray) -> tuple[np.ndarray, float] | None:
    """``(ij, dx)`` when every position is exactly ``ij * dx`` (bit for bit) with integer
    ``ij``, else None.

    The spacing tried is the smallest nonzero |coordinate| (it is dx on every lattice of
    ``lattice.py``: some site has i or j = +-1); a set that is not exactly such a lattice
    (jittered, relaxed, shifted) fails the check and is None."""
    if x.ndim != 2 or x.shape[1] != 2 or len(x) == 0:
        return None
    a = np.abs(x)
    nonzero = a[a > 0.0]
    if len(nonzero) == 0:
        return None
    dx = float(nonzero.min())
    ij = np.rint(x / dx)
    if not np.isfinite(dx) or not np.array_equal(ij * dx, x):
        return None
    return ij.astype(np.int64), dx


def site_table(ij: np.ndarray, lo, ext, reach, cells=(0, 0), dtype=np.int64):
    """The lookup table from lattice site to particle of the box [lo, lo + ext) of sites,
    padded by ``reach[c]`` along axis c (the periodic images along a periodic axis,
    ``cells[c]`` > 0; -1 elsewhere and at sites without a particle): ``(flat, site, width)``,
    the table flattened row-major (rows j, columns i; ``dtype``), each particle's own
    position in it, and the padded row length. None when two particles share a site."""
    n = len(ij)
    table = np.full((ext[1], ext[0]), -1, dtype=np.int64)
    table[ij[:, 1] - lo[1], ij[:, 0] - lo[0]] = np.arange(n)
    if np.count_nonzero(table >= 0) != n:
        return None
    for axis, c in ((0, 1), (1, 0)):  # table axis 0 is j, axis 1 is i
        pad = [(0, 0), (0, 0)]
        pad[axis] = (reach[c], reach[c])
        if cells[c]:
            table = np.pad(table, pad, mode="wrap")
        else:
            table = np.pad(table, pad, mode="constant", constant_values=-1)
    width = int(ext[0]) + 2 * int(reach[0])
    site = (ij[:, 1] - lo[1] + reach[1]) * width + (ij[:, 0] - lo[0] + reach[0])
    return table.ravel().astype(dtype), site, width


def lattice_pattern(ij: np.ndarray, offsets: np.ndarray, cells=(0, 0), with_offsets=False):
    """CSR pattern of the site pairs: row a holds every b with ij_b - ij_a among ``offsets``
    (taken modulo ``cells[c]`` along a periodic axis c, 0: not periodic), columns sorted.

    Index arithmetic in place of a tree search: a lookup table from lattice site to particle
    (padded by the reach of the offsets, with -1 off the set or the periodic images along a
    periodic axis) is read at site + offset for every particle and offset, and the rows are
    sorted. Returns ``(indptr, indices)`` (with ``with_offsets``: ``(indptr, indices,
    offset)``, the row of ``offsets`` that each pair is, as int8 / int16), or None when it
    does not apply: two particles on one site, a periodic axis the set does not fill (sites
    outside [0, cells) or a reach of half a period or more, where images would repeat), or a
    set too sparse in its bounding box for a table.
    """
    n = len(ij)
    reach = np.abs(offsets).max(axis=0)
    lo, ext = ij.min(axis=0), ij.max(axis=0) - ij.min(axis=0) + 1
    for c in (0, 1):
        if cells[c]:
            if lo[c] < 0 or ij[:, c].max() >= cells[c] or 2 * reach[c] >= cells[c]:
                return None
            lo[c], ext[c] = 0, cells[c]
    width, height = ext + 2 * reach
    if width * height > 8 * n + 4096:
        return None
    small = np.int32 if max(n, n * len(offsets)) < 2**31 - 1 else np.int64
    found = site_table(ij, lo, ext, reach, cells, small)
    if found is None:
        return None
    flat, site, width = found
    shift = offsets[:, 1] * width + offsets[:, 0]
    order = np.argsort(shift, kind="stable")
    if not with_offsets:
        cand = flat[site[:, None] + shift[order][None, :]]
        cand.sort(axis=1)  # off-set sites (-1) first, then increasing particle index
        valid = cand >= 0
        indptr = np.zeros(n + 1, dtype=small)
        np.cumsum(np.count_nonzero(valid, axis=1), out=indptr[1:])
        return indptr, cand[valid]
    # the offset rides along in the low bits of the sort key: (particle << bits) | column,
    # so one sort orders both (off-set sites, -1, stay negative and first)
    bits = max(1, int(len(offsets) - 1).bit_length())
    key_t = np.int32 if (n << bits) < 2**31 - 1 else np.int64
    cand = flat.astype(key_t, copy=False)[site[:, None] + shift[order][None, :]]
    cand <<= bits
    cand |= np.arange(len(offsets), dtype=key_t)[None, :]
    cand.sort(axis=1)
    valid = cand >= 0
    indptr = np.zeros(n + 1, dtype=small)
    np.cumsum(np.count_nonzero(valid, axis=1), out=indptr[1:])
    keys = cand[valid]
    del cand, valid
    off_t = np.int8 if len(offsets) <= 127 else np.int16
    column = (keys & ((1 << bits) - 1)).astype(np.intp)
    offset = order.astype(off_t)[column]
    del column
    keys >>= bits
    return indptr, keys.astype(small, copy=False), offset
