"""The neighbour list of a jittered set by lattice offsets (issue 14).

``operators.neighbour_list`` takes the pattern of a set within ``dev`` spacings of a square
lattice (a jittered cavity: fluid within +-jitter dx, walls and dummies on their sites) from
the lattice offsets that can reach within the support and a distance filter with the tree's
own arithmetic. Everything it returns must be the tree path's, bit for bit: the same pairs in
the same order, the same pair vectors, distances and kernel values.
"""

from __future__ import annotations

import numpy as np
import pytest

from isph_verify import disorder
from isph_verify import operators as op
from isph_verify.kernels import get_kernel
from isph_verify.lattice import FLUID, cavity_lattice, dummy_layers

FIELDS = ("indptr", "indices", "rows", "diag", "rx", "ry", "r", "W", "F")


def _tree_list(x, k, h):
    """The list with the tree's pattern (the near-lattice path switched off)."""
    with pytest.MonkeyPatch.context() as m:
        m.setattr(op, "_near_lattice_pattern", lambda *a: None)
        return op.neighbour_list(x, k, h)


def _jittered(n, kernel, hr, jitter, seed):
    ps = cavity_lattice(n, dummy_layers(kernel.radius(hr)))
    return ps, disorder.jitter(ps.x, ps.kind == FLUID, ps.dx, jitter, seed)


@pytest.mark.parametrize("n", [37, 160])
@pytest.mark.parametrize("jitter", [0.1, 0.5])
@pytest.mark.parametrize("kernel,hr", [("cubic", 1.0), ("cubic", 1.2), ("quintic", 1.0)])
def test_jittered_cavity_gives_the_tree_list_bit_for_bit(n, jitter, kernel, hr):
    k = get_kernel(kernel)
    ps, x = _jittered(n, k, hr, jitter, seed=n)
    h = hr * ps.dx
    radius = k.radius(h) * (1.0 - 1e-9)
    assert op._near_lattice_pattern(x, radius) is not None  # the path under test is taken
    fast, tree = op.neighbour_list(x, k, h), _tree_list(x, k, h)
    for f in FIELDS:
        a, b = getattr(fast, f), getattr(tree, f)
        assert a.dtype == b.dtype and a.shape == b.shape, f
        assert a.tobytes() == b.tobytes(), f


def test_candidates_cover_the_pairs_of_the_largest_jitter():
    """At jitter 0.5 particles two sites apart come within the support (2 dx at h = dx): the
    list holds such pairs, beyond the lattice's 9-point stencil, as many as the tree's."""
    k = get_kernel("cubic")
    ps, x = _jittered(60, k, 1.0, 0.5, seed=7)
    nl = op.neighbour_list(x, k, ps.dx)
    far = np.maximum(np.abs(nl.rx), np.abs(nl.ry)) > 1.5 * ps.dx  # beyond the 9-point stencil
    assert np.count_nonzero(far) > 0
    assert nl.nnz == _tree_list(x, k, ps.dx).nnz


def test_sets_off_a_square_lattice_keep_the_tree():
    k = get_kernel("cubic")
    ps, x = _jittered(30, k, 1.0, 0.2, seed=1)
    radius = k.radius(ps.dx) * (1.0 - 1e-9)
    # not k^2 particles
    assert op._near_lattice_pattern(x[:-1], radius) is None
    # a deviation beyond half a spacing
    far = x.copy()
    far[0] += 0.6 * ps.dx
    assert op._near_lattice_pattern(far, radius) is None
    # two particles on one site
    twin = x.copy()
    fluid = np.flatnonzero(ps.kind == FLUID)
    twin[fluid[1]] = twin[fluid[0]]
    assert op._near_lattice_pattern(twin, radius) is None
    # random points in a square: no lattice within the bound
    rng = np.random.default_rng(0)
    assert op._near_lattice_pattern(rng.random((900, 2)), 0.05) is None
