"""The steady channel (periodic x) by GMRES with the Fourier-x / banded-y inverse of V_FF
(``isph.periodic_inverse``) against the sparse LU solve."""

from __future__ import annotations

import numpy as np
import pytest

from isph_verify.isph import periodic_inverse as pi
from isph_verify.isph.solve import discretise
from isph_verify.isph.steady import solve_steady, viscous_inverse
from isph_verify.scene import Scene, with_overrides

JITTER = {"arrangement": "jittered", "jitter": 0.2, "seed": 1}


def _channel(**keys):
    return discretise(with_overrides(Scene(), scene="channel", **keys))


def _inverse_residual(d, apply) -> float:
    b = np.random.default_rng(7).standard_normal(d.nF)
    return float(np.linalg.norm(d.fluid_product("V", apply(b)) - b) / np.linalg.norm(b))


@pytest.mark.verification
@pytest.mark.parametrize("h", [1.0, 1.2, 1.5])
@pytest.mark.parametrize("closure", ["copy", "mirror"])
@pytest.mark.parametrize("n", [24, 41])
def test_channel_inverse_is_exact_on_the_lattice(h, closure, n):
    # the Fourier modes along x and banded LU along y invert V_FF for any reach and either
    # closure; rounding of an O(1 / dx^2) operator: 1e-12 leaves 100x margin over the 1e-14
    # measured
    d, _, _ = _channel(n=n, h_over_dx=h, wall_velocity=closure)
    apply, exact = viscous_inverse(d)
    assert exact
    assert _inverse_residual(d, apply) < 1e-12
    # the stacked (u then v) form is the same inverse per component
    b = np.random.default_rng(3).standard_normal((2, d.nF))
    both = apply.stacked(b.ravel()).reshape(2, -1)
    assert np.max(np.abs(both[1] - apply(b[1]))) <= 1e-12 * np.max(np.abs(both[1]))
    cols = apply(b.T)
    assert np.max(np.abs(cols[:, 0] - both[0])) <= 1e-12 * np.max(np.abs(both[0]))


def test_channel_inverse_off_the_lattice_is_a_preconditioner():
    d, _, _ = _channel(n=30, **JITTER)
    apply, exact = viscous_inverse(d)
    assert not exact
    # a preconditioner, not an inverse: the residual is O(1) (measured 1.4 at N = 100), but
    # finite and below the identity's (|V b - b| / |b| ~ 1 / dx^2 ~ 1e3)
    r = _inverse_residual(d, apply)
    assert 1e-6 < r < 10.0


def test_supports_only_the_channel():
    d, _, _ = discretise(with_overrides(Scene(), n=12))
    assert not pi.supports(d)
    # the doubly periodic box (a march-only scene) has no walls along y
    d, _, _ = discretise(with_overrides(Scene(), scene="taylor-green", n=12, mode="march"))
    assert not pi.supports(d)
    with pytest.raises(ValueError, match="channel only"):
        viscous_inverse(d)
    d, _, _ = _channel(n=12)
    assert pi.supports(d)


def test_routing():
    from isph_verify.isph.auto_solver import LU_MAX_SIDE

    d, system, _ = _channel(n=LU_MAX_SIDE)
    assert solve_steady(d, system, "auto").solver == "direct"  # small N: LU
    d, system, _ = _channel(n=LU_MAX_SIDE + 1)
    assert solve_steady(d, system, "auto").solver == "krylov-coupled"
    d, system, _ = _channel(n=42)
    assert solve_steady(d, system, "auto").solver == "krylov-coupled"
    assert solve_steady(d, system, "direct").solver == "direct"


def _compare(n, keys, max_iterations):
    d, system, _ = _channel(n=n, **keys)
    ref = solve_steady(d, system, "direct")
    k = solve_steady(d, system, "krylov")
    assert k.solver == "krylov-coupled"
    assert 0 < k.iterations <= max_iterations
    # regression rule: 10x the Krylov tolerance (1e-10)
    du = np.linalg.norm(k.u - ref.u) / np.linalg.norm(ref.u)
    assert du < 1e-9
    # on the lattice the exact pressure is uniform (0 in the gauge) and the LU solve's is its
    # rounding (1e-7 in norm at N = 100): the pressure scale is the drop that would balance
    # the body force over the length, |g| L = 12, per particle
    scale = max(np.linalg.norm(ref.p), 12.0 * np.sqrt(len(ref.p)))
    assert np.linalg.norm(k.p - ref.p) < 1e-9 * scale
    # off the lattice Method 1's pin gauge is bordered by the PPE's null vector, in both paths
    bordered = not d.on_lattice and keys.get("wall_method", 1) == 1
    assert (k.ppe_incompatibility is not None) == (ref.ppe_incompatibility is not None) == bordered


CASES = [
    {},
    {"h_over_dx": 1.2},
    {"wall_method": 2},
    {"h_over_dx": 1.2, "wall_method": 2},
    {"wall_velocity": "mirror"},
    {"h_over_dx": 1.2, "wall_velocity": "mirror", "wall_method": 2},
]


@pytest.mark.verification
@pytest.mark.parametrize("keys", CASES)
def test_channel_krylov_matches_direct_on_the_lattice(keys):
    # the exact inverse: the preconditioned system is solved in one iteration (measured 1)
    _compare(50, keys, 2)


@pytest.mark.verification
@pytest.mark.parametrize("keys", [JITTER, {**JITTER, "wall_method": 2}])
def test_channel_krylov_matches_direct_jittered(keys):
    # measured 92 (Method 1) and 121 (Method 2) iterations at N = 50, GMRES(50)
    _compare(50, keys, 200)


@pytest.mark.slow
@pytest.mark.verification
@pytest.mark.parametrize(
    "keys", [{}, {"h_over_dx": 1.2}, {"wall_method": 2, "wall_velocity": "mirror"}, JITTER]
)
def test_channel_krylov_matches_direct_n100(keys):
    # measured 1 iteration on the lattice, 111 jittered (h = dx) at N = 100
    _compare(100, keys, 2 if "arrangement" not in keys else 200)
