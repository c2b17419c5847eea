"""The tiled scattered sampling of disordered sets (isph/sampling.py, issue 14): a point's value
comes from its own tile alone, the tiles reproduce the global Clough-Tocher interpolant to the
level of its own iterative gradient estimate, and periodic sets are sampled by minimum images."""

import numpy as np
import pytest

from isph_verify.isph import sampling
from isph_verify.isph.discretisation import build
from isph_verify.scene import make_scene

pytestmark = pytest.mark.verification


def _smooth(x):
    return np.sin(np.pi * x[:, 0]) * np.cos(2 * np.pi * x[:, 1])


def test_a_points_value_does_not_depend_on_the_other_points_requested():
    """N = 100 (3 x 3 tiles of 48 spacings): the values of 100 points sampled alone, in a set of
    2000 and in reversed order are the same bits; the particles are reproduced to rounding."""
    d = build(make_scene(arrangement="jittered", jitter=0.3, n=100))
    pts = np.random.default_rng(2).uniform(0, 1, (2000, 2))
    vals = np.column_stack([_smooth(d.ps.x[: d.nE]), d.ps.x[: d.nE, 0]])
    f = sampling.scattered_interpolant(d.ps, vals)
    many = f(pts)
    assert len(np.unique(sampling._tiles(d.ps, d.nE).of(pts), axis=0)) == 9
    assert np.array_equal(sampling.scattered_interpolant(d.ps, vals)(pts[:100]), many[:100])
    assert np.array_equal(f(pts[::-1]), many[::-1])
    back = f(d.ps.x[: d.nE])
    assert np.abs(back - vals).max() < 1e-13  # measured 6.7e-16


def test_tiles_reproduce_the_global_interpolant():
    """Against scipy's global Clough-Tocher interpolant on all fluid + wall particles at
    jitter 0.3: max difference measured 2.8e-9 (N = 80) and 1.5e-9 (N = 160) on a field of size
    1, the level at which the global interpolant itself depends on the order of its vertices
    (5.8e-9 at N = 20, one tile: the same points in another order), against an interpolation
    error of 6.0e-4 and 1.3e-4. Asserted < 1e-7; the interpolation error unchanged to 1e-6."""
    from scipy.interpolate import CloughTocher2DInterpolator
    from scipy.spatial import Delaunay

    pts = np.random.default_rng(5).uniform(0, 1, (2000, 2))
    for n in (80, 160):
        d = build(make_scene(arrangement="jittered", jitter=0.3, n=n))
        x = d.ps.x[: d.nE]
        tiled = sampling.sample(d.ps, _smooth(x), pts, scattered=True)
        whole = CloughTocher2DInterpolator(Delaunay(x), _smooth(x))(pts)
        assert np.abs(tiled - whole).max() < 1e-7, n
        err_t, err_w = (np.abs(v - _smooth(pts)).max() for v in (tiled, whole))
        assert abs(err_t - err_w) < 1e-6 * err_w + 1e-7, (n, err_t, err_w)


def test_a_line_is_sampled_on_its_band():
    """Points on one axis-parallel line are evaluated on the band of particles within
    BAND_HALO spacings of it: the same bits for any subset of the line (two points or all),
    and the global Clough-Tocher interpolant reproduced as the tiles reproduce it (measured
    max difference on x = 0.5 and y = 0.37 at jitter 0.3: 2.4e-9 at N = 80, 9.2e-10 at N = 160,
    as the tiles' within 2e-15, on a field of size 1; asserted < 1e-7 as for the tiles)."""
    from scipy.interpolate import CloughTocher2DInterpolator
    from scipy.spatial import Delaunay

    s = np.linspace(0.0, 1.0, 101)
    lines = [np.column_stack([np.full(101, 0.5), s]), np.column_stack([s, np.full(101, 0.37)])]
    for n in (80, 160):
        d = build(make_scene(arrangement="jittered", jitter=0.3, n=n))
        x = d.ps.x[: d.nE]
        f = sampling.scattered_interpolant(d.ps, _smooth(x))
        whole = CloughTocher2DInterpolator(Delaunay(x), _smooth(x))
        for line in lines:
            got = f(line)
            assert sampling._line_axis(line) is not None
            assert np.array_equal(
                sampling.scattered_interpolant(d.ps, _smooth(x))(line[3:5]), got[3:5]
            )
            assert np.abs(got - whole(line)).max() < 1e-7, n


def test_periodic_set_is_sampled_by_minimum_images():
    """Channel (period 1 in x) at jitter 0.3, N = 100: points and their images one period away give
    the same values (to the rounding of the wrap, x + 1 - 1), points within a spacing of the
    periodic boundary are finite, and a smooth periodic field is interpolated to the accuracy of
    the cavity's (measured max error 1.2e-4 here, 6.3e-5 at the seam; asserted < 1e-3)."""
    d = build(make_scene(scene="channel", arrangement="jittered", jitter=0.3, n=100, h_over_dx=1.2))
    x = d.ps.x[: d.nE]

    def g(p):
        return np.sin(2 * np.pi * p[:, 0]) * np.cos(np.pi * p[:, 1])

    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(0, 1, 500), rng.uniform(0, 1, 500)])
    pts[:100, 0] = rng.uniform(-d.ps.dx, d.ps.dx, 100) % 1.0  # at the periodic seam
    f = sampling.scattered_interpolant(d.ps, g(x))
    here = f(pts)
    assert np.abs(f(pts + [1.0, 0.0]) - here).max() < 1e-13
    assert np.isfinite(here).all()
    assert np.abs(here - g(pts)).max() < 1e-3
