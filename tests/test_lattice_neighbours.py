"""The neighbour list of an exact lattice by index arithmetic (issue 18).

``operators.neighbour_list`` takes the sparsity pattern of a set that is exactly a lattice from
``lattice.lattice_pattern`` and of every other set from the tree. The pattern must be the
tree's, pair for pair (sorted columns, self pairs, pairs at exactly the support radius left
out), bit for bit; the pair geometry and kernel values of the lattice path are computed once
per lattice offset, so they are the tree path's to the rounding of the coordinates (not the
same bits): checked on the scenes' sets (cavity, periodic box, channel; every kernel; h = 1,
1.2, 1.5 dx) and on random subsets of random lattices. The other build shortcuts are
checked against what they replace: the column split and row blocks against scipy's slices,
the branch-wise cubic kernel against its ``np.where`` form, the gradient-and-divergence pair
against the two builders, the lattice nearest-neighbour distances against the tree's.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from isph_verify import disorder
from isph_verify import operators as op
from isph_verify.isph.discretisation import row_block, split_columns
from isph_verify.kernels import KERNELS, get_kernel
from isph_verify.lattice import (
    FLUID,
    cavity_lattice,
    channel_lattice,
    dummy_layers,
    lattice_pattern,
    lattice_sites,
    periodic_lattice,
)

PATTERN = ("indptr", "indices", "rows", "diag")
GEOMETRY = ("rx", "ry", "r", "W", "F")
EPS = np.finfo(float).eps


def _tree_list(x, k, h, period=None):
    """The list with the tree's pattern (the index path switched off)."""
    with pytest.MonkeyPatch.context() as m:
        m.setattr(op, "_lattice_pattern", lambda *a: None)
        return op.neighbour_list(x, k, h, period)


def _same_bits(a, b):
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def _slopes(kernel):
    """max |dw/dq| and max |d^2w/dq^2| over the support (a fine grid; the second by
    differences of dw, which bound it from the kernels' piecewise polynomials)."""
    q = np.linspace(0.0, kernel.support, 200001)
    dw = kernel.dw(q)
    return np.abs(dw).max(), np.abs(np.diff(dw) / np.diff(q)).max()


def _close_geometry(fast, tree, x, dx, kernel, h, fields=GEOMETRY):
    """The per-offset values against the coordinates' differences, pair by pair.

    A coordinate i dx is rounded by eps / 2 |x| and the difference once more, so
    |dr| <= err_r = 2 eps (max|x| + dx) for rx, ry and r. W moves by at most
    max|dW/dr| err_r (plus its own rounding, a few eps |W|); F = W'(r) / r by
    |dF/dr| err_r with dF/dr = (W'' - F) / r (plus a few eps |F|). Asserted with a factor 4
    to spare (measured: at most 1.1 of these bounds over 2,500 random lattices)."""
    err_r = 2.0 * EPS * (np.abs(x).max() + dx)
    c1, c2 = _slopes(kernel)
    r = tree.r
    pos = r > 0.0
    for f in fields:
        a, b = getattr(fast, f), getattr(tree, f)
        assert a.dtype == b.dtype and a.shape == b.shape, f
        if f in ("rx", "ry", "r"):
            bound = np.full(len(b), err_r)
        elif f == "W":
            bound = err_r * c1 / h**3 + 4.0 * EPS * np.abs(b)
        else:
            bound = np.zeros(len(b))  # self pairs: F = 0 exactly on both paths
            bound[pos] = err_r * (c2 / h**4 + np.abs(b[pos])) / r[pos] + 8.0 * EPS * np.abs(b[pos])
        assert np.all(np.abs(a - b) <= 4.0 * bound), f


def _sets(kernel, hr):
    layers = dummy_layers(kernel.support * hr)
    return {
        "cavity": cavity_lattice(17, layers),
        "periodic": periodic_lattice(13),
        "channel": channel_lattice(11, layers),
    }


@pytest.mark.parametrize("kernel", sorted(KERNELS))
@pytest.mark.parametrize("hr", [1.0, 1.2, 1.5])
@pytest.mark.parametrize("scene", ["cavity", "periodic", "channel"])
def test_lattice_list_is_the_tree_list(kernel, hr, scene):
    k = get_kernel(kernel)
    ps = _sets(k, hr)[scene]
    h = hr * ps.dx
    fast = op.neighbour_list(ps.x, k, h, ps.period)
    tree = _tree_list(ps.x, k, h, ps.period)
    assert fast.on_lattice and not tree.on_lattice
    for f in PATTERN:
        assert _same_bits(getattr(fast, f), getattr(tree, f)), f
    _close_geometry(fast, tree, ps.x, ps.dx, k, h)
    # the same offset, the same values: every axis neighbour at distance dx exactly
    axis = (fast.rx == 0.0) != (fast.ry == 0.0)
    assert np.unique(fast.r[axis & (fast.r < 1.5 * ps.dx)]).tolist() == [ps.dx]
    # sorted columns, one self pair per row, nothing at the support radius
    assert all(np.all(np.diff(fast.indices[a:b]) > 0) for a, b in zip(fast.indptr, fast.indptr[1:]))
    assert np.array_equal(fast.indices[fast.diag], np.arange(ps.n))
    assert fast.r.max() < k.radius(h)


def test_h_equal_dx_cubic_stencil_is_nine_points():
    k = get_kernel("cubic")
    ps = cavity_lattice(12, 1)
    nl = op.neighbour_list(ps.x, k, ps.dx)
    counts = np.diff(nl.indptr)[ps.kind == FLUID]
    assert nl.on_lattice and counts.max() == 9  # (+-2, 0) at exactly 2h is left out


lattices = st.tuples(
    st.integers(3, 14),  # sites per side
    st.integers(-5, 5),  # index of the first site (negative indices included)
    st.sampled_from([0.1, 1.0 / 7.0, 1.0 / 13.0, 0.037, 0.5]),  # spacing
    st.floats(0.4, 2.3),  # h / dx
    st.sampled_from(sorted(KERNELS)),
    st.integers(0, 2**32 - 1),
    st.floats(0.0, 0.6),  # fraction of sites left empty
)


@settings(max_examples=60, deadline=None)
@given(lattices)
def test_random_lattice_subsets_give_the_tree_pattern(case):
    side, first, dx, hr, kernel, seed, holes = case
    rng = np.random.default_rng(seed)
    idx = np.arange(first, first + side)
    I, J = np.meshgrid(idx, idx, indexing="xy")
    ij = np.column_stack([I.ravel(), J.ravel()])
    ij = ij[rng.random(len(ij)) >= holes]
    if len(ij) < 2:
        return
    ij = ij[rng.permutation(len(ij))]  # any particle order
    x = ij * dx
    k = get_kernel(kernel)
    fast = op.neighbour_list(x, k, hr * dx)
    tree = _tree_list(x, k, hr * dx)
    for f in ("indptr", "indices"):
        assert _same_bits(getattr(fast, f), getattr(tree, f)), f
    _close_geometry(fast, tree, x, dx, k, hr * dx, ("r", "W", "F"))


def test_sets_off_the_lattice_decline_the_index_path():
    ps = cavity_lattice(8, 1)
    assert lattice_sites(ps.x) is not None
    x = ps.x.copy()
    x[0, 0] += 1e-15  # one ulp-scale move
    assert lattice_sites(x) is None
    assert lattice_sites(ps.x + 0.25 * ps.dx) is None  # a shifted lattice: the tree decides
    nl = op.neighbour_list(x, get_kernel("cubic"), ps.dx)
    assert not nl.on_lattice


def test_lattice_pattern_declines_what_it_cannot_match():
    ij = np.array([[0, 0], [1, 0], [1, 0]])  # two particles on one site
    offsets = np.array([[0, 0], [1, 0], [-1, 0]])
    assert lattice_pattern(ij, offsets) is None
    ps = periodic_lattice(4)
    wide = np.array([[d, 0] for d in range(-2, 3)])  # reach of half the period: images repeat
    assert lattice_pattern(ps.ij, wide, (4, 4)) is None
    sparse = np.array([[0, 0], [10**4, 0]])  # a bounding box far larger than the set
    assert lattice_pattern(sparse, offsets) is None


def test_an_offset_at_the_support_radius_within_rounding_leaves_it_to_the_tree():
    # radius * (1 - 1e-9) = 2 dx exactly: the tree's decision for (2, 0) is the rounding's
    k = get_kernel("cubic")
    ps = cavity_lattice(10, 2)
    h = ps.dx / (1.0 - 1e-9)
    assert op._lattice_pattern(ps.x, k.radius(h) * (1.0 - 1e-9), None) is None
    nl = op.neighbour_list(ps.x, k, h)
    tree = _tree_list(ps.x, k, h)
    assert not nl.on_lattice and _same_bits(nl.indices, tree.indices)


def _cubic_where(q, derivative=False):
    s = 10.0 / (7.0 * np.pi)
    if derivative:
        inner, outer = -3.0 * q + 2.25 * q**2, -0.75 * (2.0 - q) ** 2
    else:
        inner, outer = 1.0 - 1.5 * q**2 + 0.75 * q**3, 0.25 * (2.0 - q) ** 3
    return s * np.where(q < 1.0, inner, np.where(q < 2.0, outer, 0.0))


def test_branchwise_cubic_is_the_where_form_bit_for_bit():
    rng = np.random.default_rng(7)
    edges = [0.0, 1.0, 2.0, np.nextafter(1.0, 0.0), np.nextafter(2.0, 0.0), 2.5, np.sqrt(2.0)]
    q = np.concatenate([rng.uniform(0.0, 2.5, 20000), edges, 1.0 + rng.normal(0.0, 1e-15, 500)])
    k = get_kernel("cubic")
    with np.errstate(invalid="ignore"):
        for f, deriv in ((k.w, False), (k.dw, True)):
            assert _same_bits(f(q), _cubic_where(q, deriv))
            assert f(0.5) == _cubic_where(np.float64(0.5), deriv) and np.ndim(f(0.5)) == 0
            assert f(np.nan) == 0.0  # off the support, as np.where gave


def test_column_split_and_row_blocks_are_scipys_slices():
    rng = np.random.default_rng(3)
    M = sp.random(60, 80, density=0.2, random_state=rng, format="csr")
    for k in (0, 25, 80):
        F, B = split_columns(M, k)
        for mine, ref in ((F, M[:, :k]), (B, M[:, k:])):
            assert mine.shape == ref.shape
            for f in ("data", "indices", "indptr"):
                assert np.array_equal(getattr(mine, f), getattr(ref, f)), f
    # a second matrix on the same index arrays reuses the split and shares its index arrays
    M2 = sp.csr_matrix((rng.uniform(size=M.nnz), M.indices, M.indptr), shape=M.shape)
    plans: dict = {}
    (F1, _), (F2, B2) = split_columns(M, 25, plans), split_columns(M2, 25, plans)
    assert len(plans) == 1 and np.shares_memory(F1.indices, F2.indices)
    for mine, ref in ((F2, M2[:, :25]), (B2, M2[:, 25:])):
        for f in ("data", "indices", "indptr"):
            assert np.array_equal(getattr(mine, f), getattr(ref, f)), f
    for start, stop in ((0, 60), (0, 17), (0, 43), (17, 43), (43, 60)):
        R = row_block(M, start, stop)
        assert R.shape == (stop - start, 80)
        assert (R != M[start:stop]).nnz == 0
        # a view when it is most of the matrix (scipy copies a smaller one: ``prune``)
        if stop - start > 30:
            assert np.shares_memory(R.data, M.data)


def test_gradient_and_divergence_is_the_two_builders():
    ps = cavity_lattice(9, 2)
    k = get_kernel("quintic")
    nl = op.neighbour_list(ps.x, k, 1.2 * ps.dx)
    rho = op.summation_density(nl, ps.mass) * (1.0 + 0.01 * np.sin(np.arange(ps.n)))
    both = op.gradient_and_divergence(nl, ps.mass, rho)
    sep = op.pressure_gradient(nl, ps.mass, rho) + op.velocity_divergence(nl, ps.mass, rho)
    for a, b in zip(both, sep):
        assert _same_bits(a.data, b.data) and _same_bits(a.indices, b.indices)


@pytest.mark.parametrize("eta_over_h", [0.0, 0.1])
def test_ppe_and_viscous_is_the_two_builders(eta_over_h):
    ps = cavity_lattice(9, 2)
    k = get_kernel("cubic")
    h = 1.2 * ps.dx
    nl = op.neighbour_list(ps.x, k, h)
    rho = op.summation_density(nl, ps.mass) * (1.0 + 0.01 * np.cos(np.arange(ps.n)))
    nu = np.linspace(1.0, 2.0, ps.n)
    L, V = op.ppe_and_viscous(nl, ps.mass, rho, nu, eta_over_h * h)
    assert _same_bits(L.data, op.ppe_laplacian(nl, ps.mass, rho, eta_over_h * h).data)
    assert _same_bits(V.data, op.viscous_laplacian(nl, ps.mass, rho, nu, eta_over_h * h).data)


@pytest.mark.parametrize("hr", [1.0, 1.5])
def test_lattice_nearest_neighbours_are_the_trees(hr):
    k = get_kernel("cubic")
    ps = cavity_lattice(15, dummy_layers(k.support * hr))
    nl = op.neighbour_list(ps.x, k, hr * ps.dx)
    for sel in (np.flatnonzero(ps.kind == FLUID), np.arange(ps.n)):
        fast = disorder._list_nearest(nl, sel)
        tree = cKDTree(ps.x).query(ps.x[sel], k=2)[0][:, 1]
        # the offset's distance against the coordinates' (rounding: see _close_geometry)
        assert fast is not None and np.abs(fast - tree).max() <= 4.0 * EPS * np.abs(ps.x).max()
        assert np.all(fast == ps.dx)
    # periodic lists keep the tree
    pp = periodic_lattice(8)
    assert disorder._list_nearest(op.neighbour_list(pp.x, k, pp.dx, pp.period), [0]) is None


@pytest.mark.parametrize("jitter", [1e-3, 0.2, 0.5])
def test_nearest_neighbours_off_the_lattice_are_the_trees(jitter):
    """Off the lattice the nearest distance is the row's smallest pair distance r of the
    list: hypot(rx, ry) against the tree's root of summed squares, so equal to a few
    rounding units of the distance (both are correctly rounded to within 1 ulp of the exact
    distance of the same two coordinate differences)."""
    k = get_kernel("cubic")
    ps = cavity_lattice(15, dummy_layers(k.support))
    x = ps.x + jitter * ps.dx * np.random.default_rng(0).uniform(-1, 1, ps.x.shape)
    sel = np.arange(ps.n)
    fast = disorder._list_nearest(op.neighbour_list(x, k, ps.dx), sel)
    tree = cKDTree(x).query(x, k=2)[0][:, 1]
    assert fast is not None and np.abs(fast - tree).max() <= 4.0 * EPS * tree.max()
    # a particle without a neighbour in its support: the tree is needed
    far = np.vstack([x, [[10.0, 10.0]]])
    assert disorder._list_nearest(op.neighbour_list(far, k, ps.dx), [len(x)]) is None
