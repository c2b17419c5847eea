"""SPH operators [13]-[17] of the paper as ``scipy.sparse`` matrices over one neighbour list.

The particles are frozen, so every operator is a constant matrix: it is built once from one
neighbour list and reused every step. All matrices are (n x n) over the whole particle set
(fluid, wall and dummy); solvers take the rows and columns they need.

Notation: for the ordered pair (a, b), r_ab = r_a - r_b, r = |r_ab|, and
grad_a W_ab = F_ab r_ab with F_ab = (dW/dr)/r <= 0, so r_ab . grad_a W_ab = F_ab r^2.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from .kernels import Kernel


@dataclass(frozen=True)
class NeighbourList:
    """All ordered pairs (a, b) with r_ab < support, the self pairs (a, a) included, in CSR
    order (grouped by a).

    ``indptr`` and ``indices`` are the sparsity pattern that every operator matrix shares, with
    the diagonal slot of row a at ``diag[a]``; building an operator is one vectorised expression
    over the pair arrays, with no sparse additions. Self pairs have r = 0, W = W(0) and F = 0.
    """

    indptr: np.ndarray
    indices: np.ndarray  # b for each pair
    rows: np.ndarray  # a for each pair
    diag: np.ndarray  # slot of (a, a) in row a
    rx: np.ndarray  # x_a - x_b
    ry: np.ndarray
    pair_r: np.ndarray | None  # |r_ab|; None on a lattice, where ``r`` gathers it on first use
    W: np.ndarray  # W(r_ab, h)
    F: np.ndarray  # (dW/dr) / r, 0 for self pairs
    n: int
    h: float
    on_lattice: bool = False  # every position exactly on a lattice site (the pattern's path)
    periodic: bool = False  # built with a period (pair vectors are minimum images)
    # on a lattice: each pair's lattice offset (row of ``offset_r``) and the offsets' distances
    offset: np.ndarray | None = None
    offset_r: np.ndarray | None = None

    @cached_property
    def r(self) -> np.ndarray:
        """|r_ab| for every pair. On a lattice the operators need only the offsets' distances
        (``offset_r``), so the per-pair array (8 bytes a pair, 72 MB at N = 1000) is gathered
        only when asked for (the disorder measures, the corrected operators)."""
        if self.pair_r is not None:
            return self.pair_r
        assert self.offset is not None and self.offset_r is not None
        return np.take(self.offset_r, self.offset.astype(np.intp))

    def matrix(self, data: np.ndarray) -> sp.csr_matrix:
        """The (n x n) CSR matrix with ``data`` on the pair pattern."""
        return sp.csr_matrix((data, self.indices, self.indptr), shape=(self.n, self.n))

    def row_values(self, v: np.ndarray) -> np.ndarray:
        """v_a for every pair (a, b): ``v[rows]``, by repetition (rows are sorted; faster than
        the gather)."""
        return np.repeat(v, np.diff(self.indptr))

    def row_sum(self, data: np.ndarray) -> np.ndarray:
        """sum_b data_ab for every a (rows are never empty: the self pair is always there)."""
        return np.add.reduceat(data, self.indptr[:-1])

    @property
    def nnz(self) -> int:
        return len(self.indices)


def neighbour_list(x: np.ndarray, kernel: Kernel, h: float, period=None) -> NeighbourList:
    """Build the neighbour list: all pairs closer than the support, in CSR order.

    The sparsity pattern comes from lattice index arithmetic when the set is exactly a
    lattice (``_lattice_pattern``; every frozen set before any jitter) and from
    ``cKDTree.query_pairs`` otherwise (``_tree_pattern``); both give the same pattern. Off
    the lattice the pair geometry and kernel values are computed in CSR order from the
    coordinates; on the lattice once per lattice offset (``_lattice_list``: the same values
    to the rounding of the coordinates, not the same bits). Mirrored pairs stay bitwise
    consistent either way: fl(x_a - x_b) = -fl(x_b - x_a) exactly, so r, W and F of (a, b)
    and (b, a) are identical. Pairs at exactly the
    support radius are dropped (W and dW/dr vanish there), which on a lattice with h = dx
    keeps the operators at 9 points.

    ``period`` (optional, (Lx, Ly) with 0 where not periodic) makes the set periodic: the tree
    gets ``boxsize`` and the pair vectors are minimum images, r_ab - L round(r_ab / L)
    (still exactly antisymmetric). Without it the code path is the non-periodic one, bit for
    bit.
    """
    x = np.ascontiguousarray(x, dtype=float)
    n = len(x)
    radius = kernel.radius(h) * (1.0 - 1e-9)
    pattern = _lattice_pattern(x, radius, period)
    if pattern is not None:
        return _lattice_list(n, kernel, h, period, *pattern)
    near = None if period is not None else _near_lattice_pattern(x, radius)
    if near is not None:
        indptr, indices, rows, rx, ry = near
    else:
        indptr, indices = _tree_pattern(x, radius, period)
        rows = np.repeat(np.arange(n, dtype=indices.dtype), np.diff(indptr))
        # contiguous coordinate columns: gathers from them are twice as fast as from x[:, c]
        x0, x1 = x[:, 0].copy(), x[:, 1].copy()
        rx = x0[rows]
        rx -= x0[indices]
        ry = x1[rows]
        ry -= x1[indices]
        del x0, x1
    if period is not None:
        rx, ry = minimum_image(rx, period[0]), minimum_image(ry, period[1])
    r = np.hypot(rx, ry)
    W, F = _kernel_values(kernel, h, r)
    diag = np.flatnonzero(rows == indices)
    return NeighbourList(
        indptr=indptr,
        indices=indices,
        rows=rows,
        diag=diag,
        rx=rx,
        ry=ry,
        pair_r=r,
        W=W,
        F=F,
        n=n,
        h=h,
        periodic=period is not None,
    )


def _kernel_values(kernel: Kernel, h: float, r: np.ndarray):
    """W(r, h) and F = (dW/dr) / r (0 where r = 0) for the pair distances ``r``."""
    q = r / h
    W = _own(kernel.w(q), q)
    W /= h**2
    F = _own(kernel.dw(q), q)  # (dW/dr) / r from here on, in place
    den = np.multiply(r, h**3, out=q)  # q is not needed any more
    pos = r > 0.0
    np.divide(F, den, out=F, where=pos)
    np.copyto(F, 0.0, where=~pos)  # self pairs (and coincident points): 0, not 0/0
    return W, F


def _lattice_list(n, kernel, h, period, indptr, indices, offset, offsets, dx):
    """The list of an exact lattice: the pair geometry and kernel values depend only on the
    lattice offset, so they are computed once per offset (9 at h = dx with the cubic, 21 or
    25 at h = 1.2 dx, 1.5 dx) and gathered by each pair's offset.

    A deliberate change of arithmetic from the coordinates' differences: x_a - x_b =
    fl(i_a dx) - fl(i_b dx) differs from the offset's -(i_b - i_a) dx by the rounding of the
    coordinates (a few ulps of |x|), so the values are not the tree path's bits (they agree
    to ~1e-13 relative, tested) but are exactly antisymmetric (rx of -o is -rx of o) and
    exactly equal for every pair of an offset (the lattice's translation invariance, which
    the coordinates' rounding broke). A period is a whole number of cells here
    (``_lattice_pattern``), so the offsets are already the minimum images."""
    # r_ab = x_a - x_b = -(offset) dx; float products of small integers by dx
    rx_k = -offsets[:, 0] * dx
    ry_k = -offsets[:, 1] * dx
    r_k = np.hypot(rx_k, ry_k)
    W_k, F_k = _kernel_values(kernel, h, r_k)
    rows = np.repeat(np.arange(n, dtype=indices.dtype), np.diff(indptr))
    self_k = int(np.flatnonzero((offsets[:, 0] == 0) & (offsets[:, 1] == 0))[0])
    at = offset.astype(np.intp)  # once: a gather converts a small-integer index every time
    rx, ry, W, F = (np.take(v, at) for v in (rx_k, ry_k, W_k, F_k))
    del at
    return NeighbourList(
        indptr=indptr,
        indices=indices,
        rows=rows,
        diag=np.flatnonzero(offset == self_k),
        rx=rx,
        ry=ry,
        pair_r=None,
        W=W,
        F=F,
        n=n,
        h=h,
        on_lattice=True,
        periodic=period is not None,
        offset=offset,
        offset_r=r_k,
    )


def _own(values, work) -> np.ndarray:
    """A kernel's output as a float array of its own (safe to update in place)."""
    values = np.asarray(values, dtype=float)
    if not values.flags.writeable or np.may_share_memory(values, work):
        values = values.copy()
    return values


def _tree_pattern(x, radius, period):
    """(indptr, indices) of the pairs closer than ``radius`` from ``cKDTree.query_pairs``
    (each unordered pair once), mirrored and with the self pairs, through an int8 COO -> CSR
    conversion (O(nnz), scipy's compiled code, sorted columns)."""
    from scipy.spatial import cKDTree  # lazy: 0.1 s of imports the lattice path never needs

    n = len(x)
    tree = cKDTree(x) if period is None else cKDTree(x, boxsize=_boxsize(period))
    pairs = tree.query_pairs(radius, output_type="ndarray").astype(np.int32)
    selfs = np.arange(n, dtype=np.int32)
    a = np.concatenate([pairs[:, 0], pairs[:, 1], selfs])
    b = np.concatenate([pairs[:, 1], pairs[:, 0], selfs])
    del pairs
    pattern = sp.csr_matrix((np.ones(len(a), dtype=np.int8), (a, b)), shape=(n, n))
    return pattern.indptr, pattern.indices


# Largest deviation from the lattice sites, in spacings per coordinate, for which the
# near-lattice pattern is tried: the jitter's own bound (``disorder.JITTER_RANGE``), beyond which
# two particles can round to one site (the index table then declines anyway).
NEAR_LATTICE_MAX = 0.5
_NEAR_CHUNK = 1 << 17  # particles per block of the candidates' distance filter (its memory)


def _near_lattice_pattern(x, radius):
    """The tree's pattern for a set near a square lattice, by index arithmetic, else None:
    ``(indptr, indices, rows, rx, ry)``, with the kept pairs' vectors x_a - x_b.

    A jittered set (``disorder.jitter``: fluid within +-jitter dx per coordinate of its site,
    walls and dummies on theirs) is a k x k lattice moved by at most ``dev`` spacings per
    coordinate. The lattice is read off the set itself (k^2 particles, the bounding box's
    side over k - 1 as the spacing, the nearest site of each particle) and ``dev`` is
    measured, so nothing is assumed of where the set came from: a set for which it does not
    hold (not k^2 particles, not square, ``dev`` above ``NEAR_LATTICE_MAX``, two particles on
    one site) is None and goes to the tree. Two particles at lattice offset o are at least
    max(|o_c| - 2 dev, 0) dx apart along each axis c, so the offsets whose bound is inside the
    radius (21 at h = dx and jitter 0.2) give every pair closer than the radius
    (``lattice.lattice_pattern``: sorted columns, self pairs included); the candidates are
    then filtered by the tree's own test, |x_a - x_b|^2 <= radius^2 with the squared distance
    summed as cKDTree sums it (its brute-force leaf test for p = 2, eps = 0), so the pattern
    is the tree's pair for pair (tested bit for bit). Measured at 400 x 400, jitter 0.2 (the
    pattern and the pair vectors, one process, five times): 0.087-0.096 s against the tree's
    0.136-0.156 s (0.34 s the first time); the whole list at 1000 x 1000 2.88 s against
    3.17 s, peak memory +14 MB (0.91 GB).
    """
    from math import isqrt

    n = len(x)
    k = isqrt(n)
    if n < 4 or k * k != n:
        return None
    lo = x.min(axis=0)
    ext = x.max(axis=0) - lo
    dx = float(ext[0]) / (k - 1)
    if not dx > 0.0 or abs(float(ext[1]) - float(ext[0])) > 1e-9 * float(ext[0]):
        return None
    ij = np.rint((x - lo) / dx)
    dev = float(np.abs(x - (lo + ij * dx)).max()) / dx
    if not dev <= NEAR_LATTICE_MAX:
        return None
    # 2 dev with a margin far above the rounding of the sites and of dev itself: a wider
    # candidate set costs only memory, the filter below decides
    spread = 2.0 * dev + 1e-6
    reach = radius / dx
    m = int(np.ceil(reach + spread))
    di, dj = np.meshgrid(np.arange(-m, m + 1), np.arange(-m, m + 1), indexing="xy")
    bound = np.hypot(np.maximum(np.abs(di) - spread, 0.0), np.maximum(np.abs(dj) - spread, 0.0))
    inside = bound.ravel() < reach
    offsets = np.column_stack([di.ravel()[inside], dj.ravel()[inside]])
    # the index table of ``lattice.lattice_pattern`` (walls all round: no periodic images),
    # read at site + offset with the candidates kept in an (n, offsets) array, so that the
    # distance filter runs before the sort and the pair vectors ride along with the pairs
    from .lattice import site_table

    ij = ij.astype(np.int64)
    ext = ij.max(axis=0) + 1
    if ij.min() < 0 or int(ext[0]) * int(ext[1]) != n:
        return None
    small = np.int32 if n * len(offsets) < 2**31 - 1 else np.int64
    found = site_table(ij, (0, 0), ext, (m, m), dtype=small)
    if found is None:  # two particles on one site
        return None
    flat, site, width = found
    del ij
    bits = max(1, int(len(offsets) - 1).bit_length())
    key_t = np.int32 if (n << bits) < 2**31 - 1 else np.int64
    x0, x1 = x[:, 0].copy(), x[:, 1].copy()
    r2 = radius * radius  # cKDTree's upper bound for p = 2
    counts = np.empty(n, dtype=small)
    kept: list = []
    for s in range(0, n, _NEAR_CHUNK):  # blocks of particles, not a loop over particles
        e = min(n, s + _NEAR_CHUNK)
        cand = flat[site[s:e, None] + (offsets[:, 1] * width + offsets[:, 0])[None, :]]
        rx = x0[s:e, None] - x0[cand]  # (off-set sites, -1, are dropped below)
        ry = x1[s:e, None] - x1[cand]
        d2 = rx * rx
        d2 += ry * ry  # (0 + dx^2) + dy^2 in cKDTree: the same two roundings
        key = cand.astype(key_t, copy=False) << bits
        key |= np.arange(len(offsets), dtype=key_t)[None, :]
        key[(cand < 0) | ~(d2 <= r2)] = -1
        del cand, d2
        key.sort(axis=1)  # dropped candidates (-1) first, then increasing particle index
        valid = key >= 0
        counts[s:e] = np.count_nonzero(valid, axis=1)
        keys = key[valid]
        del key, valid
        at = np.repeat(np.arange(e - s, dtype=np.intp) * len(offsets), counts[s:e])
        at += keys & ((1 << bits) - 1)
        keys >>= bits
        kept.append((keys.astype(small, copy=False), rx.ravel()[at], ry.ravel()[at]))
        del rx, ry, at, keys
    indptr = np.zeros(n + 1, dtype=small)
    np.cumsum(counts, out=indptr[1:])
    indices, rx, ry = (np.concatenate([part[c] for part in kept]) for c in range(3))
    rows = np.repeat(np.arange(n, dtype=small), counts)
    return indptr, indices, rows, rx, ry


# rounding of a float pair distance on a lattice, in units of eps * (largest |index| + reach):
# far more than the few ulps of the coordinates and of the tree's distance arithmetic
_ROUNDING = 16.0


def _lattice_pattern(x, radius, period):
    """The tree's pattern by index arithmetic when ``x`` is exactly a lattice, else None:
    ``(indptr, indices, offset, offsets, dx)``, each pair's row of the integer ``offsets``.

    Positions ij dx (``lattice.lattice_sites``): the pair (a, b) is in the tree's list iff
    |ij_a - ij_b| dx < radius up to the rounding of the float coordinates, so every lattice
    offset inside the (shrunk) radius is a neighbour offset, decided in integers; an offset
    within rounding of the radius (the tree's decision would be the rounding's) or a period
    that is not a whole number of cells declines (the tree decides)."""
    from .lattice import lattice_pattern, lattice_sites

    sites = lattice_sites(x)
    if sites is None:
        return None
    ij, dx = sites
    reach = radius / dx
    m = int(np.floor(reach)) + 1
    di, dj = np.meshgrid(np.arange(-m, m + 1), np.arange(-m, m + 1), indexing="xy")
    dist = np.hypot(di, dj).ravel()
    eps = np.finfo(float).eps
    if np.any(np.abs(dist - reach) <= _ROUNDING * eps * (np.abs(ij).max() + reach + 1.0)):
        return None
    inside = dist < reach
    offsets = np.column_stack([di.ravel()[inside], dj.ravel()[inside]])
    cells = [0, 0]
    for c in (0, 1):
        length = 0.0 if period is None else float(period[c])
        if length:
            k = round(length / dx)
            if k < 1 or abs(k * dx - length) > _ROUNDING * eps * length:
                return None
            cells[c] = k
    found = lattice_pattern(ij, offsets, tuple(cells), with_offsets=True)
    return None if found is None else (*found, offsets, dx)


def _boxsize(period):
    return [float(p) for p in period]


def minimum_image(d: np.ndarray, length: float) -> np.ndarray:
    """Pair-vector component d wrapped to the nearest periodic image (``length`` 0: as is).

    Rounding is odd, round(-t) = -round(t), so mirrored pairs stay exactly antisymmetric."""
    if not length:
        return d
    return d - length * np.round(d / length)


def summation_density(nl: NeighbourList, mass: np.ndarray) -> np.ndarray:
    """Equation [13]: rho_a = sum_b m_b W(|r_a - r_b|, h), the self term included."""
    mw = mass[nl.indices]
    mw *= nl.W
    return nl.row_sum(mw)


def _symmetric_gradient_data(nl, mass, rho, row_scale=None):
    """Data of sum_b m_b (A_a / rho_a^2 + A_b / rho_b^2) grad_a W_ab, one array per component
    and row_scale_a per pair (None without ``row_scale``), the divergence's factor.

    The factors common to both components (m_b F_ab, rho_b^2) are formed once; each
    component's products are the same, in the same order, as written in [14]."""
    mF = mass[nl.indices]
    mF *= nl.F
    rb2 = rho[nl.indices]
    rb2 **= 2
    rho2 = rho**2
    out = []
    for comp in (nl.rx, nl.ry):
        g = mF * comp  # m_b grad_a W_ab (component); 0 on the diagonal slot
        diag = nl.row_sum(g) / rho2
        np.divide(g, rb2, out=g)
        g[nl.diag] = diag
        out.append(g)
    del mF, rb2
    return out, None if row_scale is None else nl.row_values(row_scale)


def _symmetric_gradient(nl, mass, rho, row_scale=None):
    """Matrices of sum_b m_b (A_a / rho_a^2 + A_b / rho_b^2) grad_a W_ab (``row_scale``:
    times row_scale_a), one per component."""
    data, scale = _symmetric_gradient_data(nl, mass, rho, row_scale)
    if scale is not None:
        for d in data:
            d *= scale
    return tuple(nl.matrix(d) for d in data)


def pressure_gradient(nl: NeighbourList, mass: np.ndarray, rho: np.ndarray):
    """Equation [14] as matrices (Gx, Gy) with (grad P / rho)_a = (Gx P, Gy P)_a:

        (grad P / rho)_a = sum_b m_b (P_a / rho_a^2 + P_b / rho_b^2) grad_a W_ab.

    The pairwise forces m_a m_b (P_a/rho_a^2 + P_b/rho_b^2) grad_a W_ab are antisymmetric, so
    sum_a m_a (G P)_a = 0 exactly over the full set (momentum conservation).
    """
    return _symmetric_gradient(nl, mass, rho)


def velocity_divergence(nl: NeighbourList, mass: np.ndarray, rho: np.ndarray):
    """Equation [15] as matrices (Dx, Dy) with (div u)_a = Dx u + Dy v:

        (div u)_a = rho_a sum_b m_b (u_a / rho_a^2 + u_b / rho_b^2) . grad_a W_ab,

    i.e. D = diag(rho) G component-wise (the same symmetric form as [14]).
    """
    return _symmetric_gradient(nl, mass, rho, row_scale=rho)


def gradient_and_divergence(nl: NeighbourList, mass: np.ndarray, rho: np.ndarray):
    """``pressure_gradient`` and ``velocity_divergence`` at once, ``(Gx, Gy, Dx, Dy)``: the
    divergence's data are the gradient's times rho_a, so the sums are formed once (the same
    bits as the two calls)."""
    G, scale = _symmetric_gradient_data(nl, mass, rho, row_scale=rho)
    return tuple(nl.matrix(d) for d in G + [g * scale for g in G])


def _pair_laplacian(nl: NeighbourList, coef: np.ndarray) -> sp.csr_matrix:
    """sum_b coef_ab (A_a - A_b) as a matrix: off-diagonal -coef, diagonal the row sum.

    ``coef`` must be 0 on the diagonal slots; it is overwritten (it becomes the data)."""
    diag = nl.row_sum(coef)
    data = np.negative(coef, out=coef)
    data[nl.diag] = diag
    return nl.matrix(data)


class _PairFactors:
    """The pair factors that [16] and [17] share, each formed once: (rho_a + rho_b)^2 and
    r^2 / (r^2 + eta^2) (0 on the self pairs, where F = 0 anyway)."""

    def __init__(self, nl: NeighbourList, rho: np.ndarray, eta: float):
        self.density = nl.row_values(rho)
        self.density += rho[nl.indices]
        self.density **= 2
        if nl.offset is not None:  # a lattice: per offset, gathered (the same bits)
            self.ratio = np.take(self._ratio(nl.offset_r, eta), nl.offset.astype(np.intp))
            return
        self.ratio = self._ratio(nl.r, eta)

    @staticmethod
    def _ratio(r, eta):
        r2 = np.square(r)
        pos = r2 > 0.0
        if eta == 0.0:
            np.copyto(r2, pos)  # np.where(pos, 1.0, 0.0)
        else:
            # r2 > 0 guard: for eta**2 below the smallest float (eta < 1e-154) the self pairs
            # would be 0/0 = NaN, and NaN * F(=0) poisons the diagonal through the row sum
            den = r2 + eta**2
            np.divide(r2, den, out=r2, where=pos)
            np.copyto(r2, 0.0, where=~pos)
        return r2


def _ppe_coef(nl, mass, f: _PairFactors):
    coef = mass[nl.indices]  # the products of [16] in the order written, in place
    coef *= 8.0
    coef /= f.density
    coef *= nl.F
    coef *= f.ratio
    return coef


def _viscous_coef(nl, mass, rho, nu, f: _PairFactors):
    nu = np.broadcast_to(np.asarray(nu, dtype=float), rho.shape)
    mu = rho * nu
    coef = mass[nl.indices]  # the products of [17] in the order written, in place
    coef *= 4.0
    mu_sum = nl.row_values(mu)
    mu_sum += mu[nl.indices]
    coef *= mu_sum
    del mu_sum
    coef /= f.density
    coef *= nl.F
    coef *= f.ratio
    return coef


def ppe_laplacian(
    nl: NeighbourList, mass: np.ndarray, rho: np.ndarray, eta: float = 0.0
) -> sp.csr_matrix:
    """Equation [16], the PPE operator L with div(grad P / rho)_a = (L P)_a:

        sum_b m_b 8 / (rho_a + rho_b)^2 * P_ab (r_ab . grad_a W_ab) / (r_ab^2 + eta^2).

    Rows annihilate constants exactly; with equal masses and constant density L is symmetric
    negative semi-definite. ``eta`` is the regularisation length (Shao & Lo use 0.1 h).
    """
    return _pair_laplacian(nl, _ppe_coef(nl, mass, _PairFactors(nl, rho, eta)))


def viscous_laplacian(
    nl: NeighbourList, mass: np.ndarray, rho: np.ndarray, nu, eta: float = 0.0
) -> sp.csr_matrix:
    """Equation [17], the viscous operator V with (nu lap u)_a = (V u)_a per velocity component:

        sum_b m_b 4 (mu_a + mu_b) / (rho_a + rho_b)^2
              * (r_ab . grad_a W_ab) / (r_ab^2 + eta^2) u_ab,

    with mu = rho nu. For constant density V = nu rho L, so [16] and [17] share one Taylor factor.
    """
    return _pair_laplacian(nl, _viscous_coef(nl, mass, rho, nu, _PairFactors(nl, rho, eta)))


def ppe_and_viscous(nl: NeighbourList, mass: np.ndarray, rho: np.ndarray, nu, eta: float = 0.0):
    """``ppe_laplacian`` and ``viscous_laplacian`` at once, ``(L, V)``, with their common pair
    factors formed once (the same bits as the two calls)."""
    f = _PairFactors(nl, rho, eta)
    L = _pair_laplacian(nl, _ppe_coef(nl, mass, f))
    return L, _pair_laplacian(nl, _viscous_coef(nl, mass, rho, nu, f))


def shepard_interpolation(
    x_eval: np.ndarray,
    x: np.ndarray,
    mass: np.ndarray,
    rho: np.ndarray,
    kernel: Kernel,
    h: float,
    normalise: bool = True,
    period=None,
) -> sp.csr_matrix:
    """Matrix S with (S A)_k = sum_b (m_b / rho_b) A_b W(x_k - x_b) [/ sum_b (m_b/rho_b) W].

    The SPH interpolant at arbitrary points (used by wall-pressure Method 2); with
    ``normalise`` it is Shepard-corrected so constants are reproduced exactly. ``period``
    as in ``neighbour_list`` (evaluation points are wrapped into the box).
    """
    from scipy.spatial import cKDTree

    xe = np.atleast_2d(np.asarray(x_eval, dtype=float))
    if period is None:
        tree, etree = cKDTree(x), cKDTree(xe)
    else:
        box = _boxsize(period)
        xe = xe.copy()
        for c, length in enumerate(box):
            if length:
                xe[:, c] = np.mod(xe[:, c], length)
        tree, etree = cKDTree(x, boxsize=box), cKDTree(xe, boxsize=box)
    pairs = etree.sparse_distance_matrix(
        tree, kernel.radius(h) * (1.0 - 1e-9), output_type="ndarray"
    )
    k, b = pairs["i"].astype(np.int64), pairs["j"].astype(np.int64)
    # Exact coincidences (x_eval on a particle): whether sparse_distance_matrix reports the zero
    # distances depends on the SciPy version (1.17 keeps them; a dok/coo result may drop them).
    # Add them from a nearest-neighbour query and keep each (k, b) pair once; adding them
    # unconditionally counted the coincident particle twice.
    d0, j0 = tree.query(xe, k=1)
    hit = np.flatnonzero(d0 == 0.0)
    k = np.concatenate([k, hit])
    b = np.concatenate([b, np.asarray(j0, dtype=np.int64)[hit]])
    _, first = np.unique(k * len(x) + b, return_index=True)
    k, b = k[first], b[first]
    ddx, ddy = xe[k, 0] - x[b, 0], xe[k, 1] - x[b, 1]
    if period is not None:
        ddx, ddy = minimum_image(ddx, period[0]), minimum_image(ddy, period[1])
    r = np.hypot(ddx, ddy)
    w = mass[b] / rho[b] * kernel.w(r / h) / h**2
    S = sp.csr_matrix((w, (k, b)), shape=(len(xe), len(x)))
    if normalise:  # a point with no particle in its support keeps an empty row
        tot = np.asarray(S.sum(axis=1)).ravel()
        S = sp.diags(np.divide(1.0, tot, out=np.zeros_like(tot), where=tot > 0.0)) @ S
    return S.tocsr()
