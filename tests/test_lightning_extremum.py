"""The lightning solution's stationary points (``references.lightning._extremum``): the
analytic velocity gradient, and Newton's method on grad psi = (-v, u) = 0 against the
Nelder-Mead search on psi it replaced (kept as the fallback).

What is asserted and why: ``velocity_gradient`` equals central differences of ``evaluate``
(so the Jacobian Newton uses is the approximant's own); at the Moffatt eddies Newton's point
has a velocity at the rounding floor, its psi agrees with the Nelder-Mead value to the
rounding noise of psi there, and the left and right eddies are mirror images far more
closely than the Nelder-Mead search placed them.
"""

from __future__ import annotations

import numpy as np
import pytest

from isph_verify.references import lightning as ln


@pytest.fixture(scope="module")
def uniform():
    return ln.solve_lightning("uniform")


@pytest.mark.verification
def test_velocity_gradient_matches_finite_differences(uniform):
    """Central differences of u, v (step 1e-6: truncation ~1e-12, rounding ~1e-16 / 1e-6)
    at interior and corner points: measured <= 3.5e-11 against gradients of 6e-3 - 0.8;
    asserted 1e-9. A sign error in either term of W_x or W_y is O(0.1) there."""
    pts = np.array([[0.3, 0.6], [0.04, 0.04], [0.8, 0.2], [0.5, 0.9]])
    u, v, ux, uy, vx, vy = uniform.velocity_gradient(pts)
    u0, v0, _ = uniform.evaluate(pts)
    assert np.array_equal(u, u0) and np.array_equal(v, v0)
    h = 1e-6
    for k, (du, dv) in enumerate(((ux, vx), (uy, vy))):
        step = np.zeros(2)
        step[k] = h
        up, vp, _ = uniform.evaluate(pts + step)
        um, vm, _ = uniform.evaluate(pts - step)
        assert np.abs((up - um) / (2 * h) - du).max() < 1e-9
        assert np.abs((vp - vm) / (2 * h) - dv).max() < 1e-9


@pytest.mark.verification
def test_newton_eddies_agree_with_nelder_mead(uniform):
    """The first and second Moffatt eddies of both bottom corners (uniform lid, default
    poles). Measured: velocity at Newton's centre <= 1.5e-16 (Nelder-Mead's 3e-11 - 4e-10);
    |psi_Newton - psi_NM| <= 5.6e-17 against a rounding spread of psi of std 3.4e-17 within
    1e-10 of the centre; centres within 1.0e-6 of Nelder-Mead's, which stops where psi's
    rounding noise exceeds its variation (1/2 |H| dx^2 ~ 5e-18 at dx = 1e-6); left/right
    centres mirror images within 1.4e-10 (Nelder-Mead's 1.0e-6). Asserted: velocity 1e-14,
    psi 5e-16, centres 2e-6, mirror 1e-8 (which the Nelder-Mead centres fail)."""
    centres = {}
    for name, starts in ln.eddy_starts(uniform).items():
        for key, (pt, psi, size) in starts.items():
            newton = ln._newton_extremum(uniform, pt, psi, size)
            assert newton is not None
            nm = ln._nelder_mead_extremum(uniform, pt, psi, size)
            u, v, *_ = uniform.velocity_gradient(newton[1][None, :])
            assert np.hypot(u[0], v[0]) < 1e-14
            assert abs(newton[0] - nm[0]) < 5e-16
            assert np.abs(newton[1] - nm[1]).max() < 2e-6
            centres[name, key] = newton[1]
    for key in ("first", "second"):
        left, right = centres["left", key], centres["right", key]
        assert abs(left[0] - (1.0 - right[0])) < 1e-8 and abs(left[1] - right[1]) < 1e-8
