"""Convergence under disorder on the scenes with exact solutions (issue 14, items 6-7): the
periodic Taylor-Green vortex (exact field and decay rate) and the channel (exact physical
Poiseuille profile), both operator sets, fixed and growing h/dx (Quinlan, Basa & Lastiwka
2006); the periodic particle-shifting relaxation and the periodic PPE of the corrected
operators off the lattice that they need.

Every band is the measured seed-mean order (N = 10, 14, 20, 28, seeds 0, 1, 2; quoted with
the per-seed range) widened by a margin that covers the per-seed spread; where the claim is
"does not converge" the band says so.
"""

import numpy as np
import pytest

from isph_verify import disorder
from isph_verify.isph.discretisation import build
from isph_verify.isph.solve import discretise, solve
from isph_verify.kernels import get_kernel
from isph_verify.lattice import FLUID, periodic_lattice
from isph_verify.scene import make_scene
from isph_verify.studies import disorder as study

pytestmark = pytest.mark.verification

TG = {"scene": "taylor-green", "mode": "march", "t_end": 0.01, "h_over_dx": 1.2}
CH = {"scene": "channel", "h_over_dx": 1.2}
SIZES = (10, 14, 20, 28)
SEEDS = (0, 1, 2)


# -- periodic relaxation ------------------------------------------------------------------------


def test_periodic_lattice_is_a_fixed_point_of_the_periodic_shifting():
    """With minimum-image pairs every particle of the periodic lattice has a complete,
    symmetric stencil: grad C = 0 (measured max shift 7.8e-17 dx in 50 passes)."""
    ps = periodic_lattice(16)
    x = disorder.relax(
        ps.x, ps.kind == FLUID, get_kernel("cubic"), 1.2 * ps.dx, ps.dx, bounds=None,
        period=ps.period,
    )  # fmt: skip
    assert np.abs(x - ps.x).max() < 1e-12 * ps.dx


def test_relaxed_sets_on_the_periodic_scenes():
    """N = 16, h = 1.2 dx, jitter 0.3: kernel-sum RMS measured 0.100 -> 0.0063 (Taylor-Green)
    and 0.094 -> 0.0064 (channel), the level relax() settles at on the cavity (0.006-0.009 at
    1.2 dx, its docstring); periodic coordinates stay in [0, 1), the channel's fluid more than
    0.5 dx from its walls (relax's margin), walls and dummies on the lattice."""
    for keys in (TG, CH):
        j = build(make_scene(n=16, arrangement="jittered", jitter=0.3, **keys))
        r = build(make_scene(n=16, arrangement="relaxed", jitter=0.3, **keys))
        assert r.disorder["kernel_sum_rms"] < 0.01
        assert r.disorder["kernel_sum_rms"] < 0.1 * j.disorder["kernel_sum_rms"]
        xf = r.ps.x[: r.nF]
        assert xf[:, 0].min() >= 0.0 and xf[:, 0].max() < 1.0
        assert np.array_equal(r.ps.x[r.nF :], j.ps.x[j.nF :])
        if keys is TG:
            assert xf[:, 1].min() >= 0.0 and xf[:, 1].max() < 1.0
        else:
            dx = r.ps.dx
            assert xf[:, 1].min() >= 0.5 * dx - 1e-15 and xf[:, 1].max() <= 1 - 0.5 * dx + 1e-15


def test_relaxed_with_jitter_zero_is_the_periodic_lattice_bit_for_bit():
    lat = solve(make_scene(n=12, **TG))
    zero = solve(make_scene(n=12, arrangement="relaxed", jitter=0.0, seed=5, **TG))
    assert np.array_equal(zero.u, lat.u) and np.array_equal(zero.d.ps.x, lat.d.ps.x)


def test_same_seed_same_bits_on_a_relaxed_periodic_set():
    a = solve(make_scene(n=12, arrangement="relaxed", jitter=0.25, seed=3, **TG))
    b = solve(make_scene(n=12, arrangement="relaxed", jitter=0.25, seed=3, **TG))
    assert np.array_equal(a.d.ps.x, b.d.ps.x) and np.array_equal(a.u, b.u)


# -- the periodic PPE of the corrected operators off the lattice ------------------------------


def test_corrected_periodic_ppe_off_the_lattice_is_projected_along_its_left_null_vector():
    """Off the lattice the corrected PPE matrix is not symmetric (measured |A - A^T| = 0.075
    |A|, N = 16, jitter 0.2) but still annihilates the constants (3e-16): the source is
    projected along the computed left null vector and the zero-mean solution satisfies the
    projected system; [16]'s matrix stays symmetric and keeps the mean-removal path."""
    from isph_verify.isph.incompatibility import left_null_vector

    d, s, _ = discretise(make_scene(n=16, arrangement="jittered", jitter=0.2, **TG))
    assert abs(s.A - s.A.T).max() == 0.0 and s.solver(d)[1] == "sparse-lu (zero mean)"
    d, s, _ = discretise(
        make_scene(n=16, arrangement="jittered", jitter=0.2, operators="corrected", **TG)
    )
    A = s.A
    assert abs(A - A.T).max() > 1e-3 * abs(A).max()
    solve_ppe, name = s.solver(d)
    assert name == "sparse-lu (zero mean, projected)"
    y = left_null_vector(A, s.gauge)
    assert np.abs(A.T @ y).max() < 1e-10 * abs(A).max() * np.abs(y).max()
    b = np.random.default_rng(1).standard_normal(A.shape[0])
    x = solve_ppe(b)
    bp = b - y * (y @ b) / (y @ y)
    assert abs(x.mean()) < 1e-12 * np.abs(x).max()
    assert np.linalg.norm(A @ x - bp) < 1e-10 * np.linalg.norm(bp)


# -- the producer -------------------------------------------------------------------------------


def test_cavity_record_has_no_scene_key_and_exact_scenes_say_what_they_compare_with():
    cav = study.convergence({"arrangement": "lattice", "sizes": [8]})
    assert "scene" not in cav and cav["reference"] == "fem-cached"
    tg = study.convergence({"scene": "taylor-green", "arrangement": "lattice", "sizes": [8]})
    assert tg["scene"] == "taylor-green" and tg["reference"] == "exact"
    assert set(tg["orders"]) == {"field_u", "field_v", "decay_rate"}
    row = tg["rows"][0]
    assert row["dx"] == 1 / 8 and row["decay_rate"] == abs(row["decay_rate_signed"])
    # the physical profile, not the lambda_V-scaled one (kept alongside): at h = dx the lattice
    # reproduces the scaled profile to rounding (test_scenes), and misses the physical one
    ch = study.convergence(
        {"scene": "channel", "arrangement": "lattice", "sizes": [8], "h_over_dx": 1.0}
    )
    row = ch["rows"][0]
    assert row["field_u_scaled"] < 1e-12 and row["field_u"] > 1e-3
    assert row["laplacian_factor"] == pytest.approx(1.0038341244036912, rel=1e-12)


def test_growing_schedule_uses_the_periodic_spacing():
    hs = study.h_over_dx_schedule([10, 20, 40], 1.2, "growing", 0.5, "taylor-green")
    dx = np.array([1 / 10, 1 / 20, 1 / 40])
    h = np.array(hs) * dx
    assert np.allclose(np.diff(np.log(h)) / np.diff(np.log(dx)), 0.5, rtol=1e-12)


# -- measured orders ----------------------------------------------------------------------------


def _curve(scene, arrangement, operators, h_mode="fixed", sizes=SIZES, seeds=SEEDS):
    keys = {"t_end": 0.01} if scene == "taylor-green" else {"wall_method": 1}
    return study.convergence(
        {
            "scene": scene,
            "arrangement": arrangement,
            "operators": operators,
            "sizes": list(sizes),
            "h_mode": h_mode,
            "h_over_dx": 1.2,
            "alpha": 0.5,
            "seeds": list(seeds),
            **keys,
        }
    )["orders"]


@pytest.mark.slow
def test_taylor_green_corrected_operators_keep_second_order_off_the_lattice():
    """Fixed h/dx: u field order measured 2.02 (lattice), 1.82 (jitter 0.2, per seed
    1.69-1.99), 2.07 (relaxed, 2.05-2.10); decay rate 2.02, 1.44 (1.31-1.57), 2.02. Bands:
    field [1.5, 2.25] off the lattice (the per-seed spread +- 0.2); the relaxed decay rate
    [1.85, 2.2]; the jittered decay rate above 1.1 (its per-seed spread is wider: the signed
    error is a sum of the smoothing and explicit-Euler terms)."""
    jit = _curve("taylor-green", "jittered:0.2", "corrected")
    assert 1.5 <= jit["field_u"] <= 2.25 and 1.5 <= jit["field_v"] <= 2.25, jit
    assert jit["decay_rate"] > 1.1, jit
    rel = _curve("taylor-green", "relaxed:0.3", "corrected")
    assert 1.85 <= rel["field_u"] <= 2.25 and 1.85 <= rel["decay_rate"] <= 2.2, rel


@pytest.mark.slow
def test_taylor_green_papers_operators_stall_at_fixed_h_and_recover_with_growing_h():
    """Quinlan et al.'s split: at fixed h/dx the discretisation error O((dx/h)^k) of a
    jittered set does not shrink, so [16]'s u error stalls: order measured 0.30 (jitter 0.2,
    per seed 0.22-0.34) and 0.25 (jitter 0.3, 0.11-0.35). With h/dx growing like dx^(-1/2)
    it shrinks: 1.01 at jitter 0.3 (0.84-1.09). Bands: stall [-0.1, 0.6] (the seeds' spread
    plus 0.25); growing [0.7, 1.3] and at least 0.4 above the fixed-h order (measured 0.76)."""
    fixed2 = _curve("taylor-green", "jittered:0.2", "sph")
    fixed3 = _curve("taylor-green", "jittered:0.3", "sph")
    grow3 = _curve("taylor-green", "jittered:0.3", "sph", "growing")
    for o in (fixed2, fixed3):
        assert -0.1 <= o["field_u"] <= 0.6, o
    assert 0.7 <= grow3["field_u"] <= 1.3, grow3
    assert grow3["field_u"] > fixed3["field_u"] + 0.4


def test_taylor_green_papers_operators_on_the_lattice_stop_at_the_lambda_v_bias():
    """On the lattice [16] converges to the rate 8 pi^2 lambda_V, not 8 pi^2 (lambda_V =
    0.9809 at h = 1.2 dx, eta = 0.1 h): the decay-rate error against the exact rate grows
    towards 1 - lambda_V = 0.0191 (measured 0.0167, 0.0179, 0.0185 at N = 20, 28, 40),
    so its fitted order is negative (-0.35 over N = 10-56)."""
    r = study.convergence(
        {"scene": "taylor-green", "arrangement": "lattice", "sizes": [20, 28, 40]}
    )
    errs = [q["decay_rate_signed"] for q in r["rows"]]
    assert all(-0.0191 < e < -0.016 for e in errs) and errs[0] > errs[1] > errs[2]
    assert r["orders"]["decay_rate"] < 0


@pytest.mark.slow
def test_channel_corrected_operators_converge_first_order_off_the_lattice():
    """Fixed h/dx, u against 6 y (1 - y): measured 1.02 (jitter 0.2, per seed 1.005-1.03),
    1.04 (relaxed, 1.03-1.05), the lattice 1.06 (the copy wall closure is first order).
    Band [0.85, 1.2]: the spread is small; 0.15 on either side."""
    for arr in ("jittered:0.2", "relaxed:0.3"):
        o = _curve("channel", arr, "corrected")
        assert 0.85 <= o["field_u"] <= 1.2, (arr, o)


@pytest.mark.slow
def test_channel_papers_operators_stall_on_jittered_sets_and_not_on_relaxed_ones():
    """Fixed h/dx, u against the physical profile: [16] on jitter 0.2 measured 0.03 (per seed
    -0.26 to 0.27): no convergence; on the relaxed set 1.01 (0.92-1.11): the shifting removes
    most of the discretisation error. Bands [-0.45, 0.45] and [0.75, 1.25] (the seeds' spread
    with 0.15-0.2 to spare)."""
    jit = _curve("channel", "jittered:0.2", "sph")
    rel = _curve("channel", "relaxed:0.3", "sph")
    assert -0.45 <= jit["field_u"] <= 0.45, jit
    assert 0.75 <= rel["field_u"] <= 1.25, rel


def test_channel_error_grows_along_the_growing_h_path():
    """h/dx = 1.2, 1.40, 1.66 at N = 10, 14, 20 (2.32 at N = 40): on the lattice, corrected
    operators, the u error measured 0.0178, 0.0356, 0.0440 (order -1.39; -1.04 over N =
    10-28): at fixed h/dx the error is C(h/dx) dx (first order: the copy wall closure) with C
    growing like (h/dx)^3.8 (measured 0.0045 and 0.0529 at N = 40, h/dx = 1.2 and 2.32),
    faster than the shrinking dx can compensate along this path. Band [-1.6, -1.2] around
    -1.39 (one deterministic curve: the margin is for rounding-free changes of the solver
    path, not seeds)."""
    o = _curve("channel", "lattice", "corrected", "growing", sizes=(10, 14, 20), seeds=(0,))
    assert -1.6 <= o["field_u"] <= -1.2, o


def test_exactly_zero_error_has_no_order_and_is_recorded():
    """The channel's v on the lattice is exactly 0 on the Krylov path (N > 40): its order is
    None (no order to fit), the record is storable, and u still has a finite order."""
    from isph_verify.studies.disorder import convergence
    from isph_verify.studies.store import to_jsonable

    rec = convergence(
        {
            "scene": "channel",
            "arrangement": "lattice",
            "operators": "sph",
            "sizes": [41, 46],
            "h_mode": "fixed",
            "h_over_dx": 1.2,
            "seeds": [0],
            "wall_method": 1,
        }
    )
    assert [r["field_v"] for r in rec["rows"]] == [0.0, 0.0]
    assert rec["orders"]["field_v"] is None
    # u's error is positive at both sizes, so it has an order (on the lattice it levels off at
    # the lambda_V bias of the physical profile: README, "Disordered particles")
    assert rec["orders"]["field_u"] is not None and np.isfinite(rec["orders"]["field_u"])
    to_jsonable(rec)  # raises on NaN
