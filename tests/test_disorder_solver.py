"""The solver on disordered particle sets (issue 14): jitter 0 is the lattice bit for bit, the
same seed gives the same bits, the PPE's incompatibility is projected out (never a pinned
row), the error grows with jitter for the paper's operators and not for the corrected ones,
and the measured orders with their bands. Reference: the shipped 256 x 256 FEM."""

import itertools
import json
from pathlib import Path

import numpy as np
import pytest

from isph_verify.isph import incompatibility as inc
from isph_verify.isph import sampling
from isph_verify.isph.discretisation import build
from isph_verify.isph.solve import discretise, solve
from isph_verify.isph.steady import bordering, steady_system
from isph_verify.scene import make_scene, with_overrides
from isph_verify.studies import disorder as study

DATA = Path(__file__).parent / "data"
pytestmark = pytest.mark.verification


def _jit(j, **kw):
    return make_scene(arrangement="jittered", jitter=j, **kw)


# -- jitter 0 and seeds -----------------------------------------------------------------------


@pytest.mark.parametrize("arrangement", ["jittered", "relaxed"])
@pytest.mark.parametrize("case", ["m1_h1_direct", "m2_h12_direct", "m1_march"])
def test_jitter_zero_is_the_lattice_bit_for_bit(arrangement, case):
    params = json.loads((DATA / "regression_v1.json").read_text())["cases"][case]
    lat = solve(make_scene(**params))
    zero = solve(make_scene(arrangement=arrangement, jitter=0.0, seed=7, **params))
    assert zero.d.on_lattice and np.array_equal(zero.d.ps.x, lat.d.ps.x)
    assert np.array_equal(zero.u, lat.u) and np.array_equal(zero.p, lat.p)
    assert zero.steps == lat.steps
    with np.load(DATA / "regression_v1.npz") as z:  # and the record made before the refactor
        ref = z[f"{case}/u"]
    assert np.abs(zero.u - ref).max() <= 1e-13 * np.abs(ref).max()


@pytest.mark.parametrize("arrangement", ["jittered", "relaxed"])
def test_same_seed_same_bits_other_seed_other_set(arrangement):
    kw = {"n": 12, "arrangement": arrangement, "jitter": 0.25, "h_over_dx": 1.2}
    a, b = solve(make_scene(seed=3, **kw)), solve(make_scene(seed=3, **kw))
    c = solve(make_scene(seed=4, **kw))
    assert np.array_equal(a.d.ps.x, b.d.ps.x) and np.array_equal(a.u, b.u)
    assert np.array_equal(a.p, b.p)
    assert a.record()["info"]["disorder"] == b.record()["info"]["disorder"]
    assert not np.array_equal(a.d.ps.x, c.d.ps.x)


def test_walls_and_dummies_stay_on_the_lattice_and_the_measure_is_reported():
    lat, jit = build(make_scene(n=16)), build(_jit(0.3, n=16))
    relaxed = build(make_scene(n=16, arrangement="relaxed", jitter=0.3))
    nF = lat.nF
    assert np.array_equal(jit.ps.x[nF:], lat.ps.x[nF:])
    shift = np.abs(jit.ps.x[:nF] - lat.ps.x[:nF]).max() / lat.ps.dx
    assert 0.25 < shift <= 0.3  # uniform in +-0.3 dx: 512 draws reach past 0.25 dx
    assert lat.disorder["kernel_sum_rms"] < 1e-13
    # measured (h = dx) 0.136 jittered, 0.0153 relaxed; disorder.relax settles at about 0.015
    # at h = dx from any jitter (its docstring): bound 0.02, and < 0.15 of the jittered set
    assert relaxed.disorder["kernel_sum_rms"] < 0.02
    assert relaxed.disorder["kernel_sum_rms"] < 0.15 * jit.disorder["kernel_sum_rms"]
    assert jit.disorder["arrangement"] == "jittered" and jit.disorder["seed"] == 0


def test_transform_solvers_decline_off_the_lattice():
    """h = dx: on the lattice the march uses the DCT and the steady solve the Schur path with
    the exact sine-transform inverse; off it both must decline (their self-check, and the
    viscous inverse is no longer exact)."""
    from isph_verify.isph.steady import viscous_inverse

    d_l, s_l, _ = discretise(make_scene(n=45))
    d_j, s_j, _ = discretise(_jit(0.2, n=45))
    assert s_l.solver(d_l)[1] == "dct-embedded" and viscous_inverse(d_l)[1]  # 47: embedded
    assert s_j.solver(d_j)[1] == "sparse-lu" and not viscous_inverse(d_j)[1]


# -- the PPE off the lattice ------------------------------------------------------------------


@pytest.mark.parametrize("operators", ["sph", "corrected"])
def test_left_null_vector_is_computed_not_assumed(operators):
    _d_l, s_l, _ = discretise(make_scene(n=20, operators=operators))
    y_l = inc.left_null_vector(s_l.A, s_l.gauge)
    rep_l = inc.null_vector_report(s_l.A, y_l)
    # lattice: uniform (the README's compatible source); 1e-9 is LU rounding on ~2e3 unknowns
    assert rep_l["residual"] < 1e-9 and rep_l["nonuniformity"] < 1e-9
    d, s, _ = discretise(_jit(0.2, n=20, operators=operators))
    y = inc.ppe_null_vector(d, s)
    rep = inc.null_vector_report(s.A, y, d.ps.mass[: s.n_eq])
    assert rep["residual"] < 1e-9  # A^T y = 0
    # not uniform (and the masses are uniform here): measured 9.8e-4 (sph), 6.2e-2 (corrected)
    assert rep["nonuniformity"] > 1e-4 and rep["distance_from_masses"] > 1e-3


@pytest.mark.parametrize("wall_method", [1, 2, 3])
def test_march_and_steady_agree_off_the_lattice(wall_method):
    """The march projects the incompatible part out each step; the steady solve is the
    bordered system of its fixed point. Measured |du| 2e-11, |dp| 5e-10 at steady_tol 1e-9."""
    kw = {"n": 12, "seed": 3, "wall_method": wall_method}
    s = solve(_jit(0.2, mode="steady", **kw))
    m = solve(_jit(0.2, mode="march", steady_tol=1e-9, **kw))
    assert np.abs(s.u - m.u).max() < 1e-9 and np.abs(s.p - m.p).max() < 1e-8
    if wall_method != 2:  # Method 2 gives up no row (shift gauge): nothing to project
        a, b = s.info["ppe_incompatibility"]["relative"], m.info["ppe_incompatibility"]
        assert abs(a - b["relative_final"]) < 1e-9
        assert 1e-4 < a < 1e-1  # measured 2.2e-3: incompatible, and small
    else:
        assert "ppe_incompatibility" not in s.info


def test_no_ppe_row_is_given_up():
    """Every PPE row of the bordered steady solution holds up to the projected part y sigma,
    the gauge row included (a pinned row would leave a residual there)."""
    d, s, _ = discretise(_jit(0.3, n=14))
    y = bordering(d, s)
    S = steady_system(d, s, y)
    import scipy.sparse.linalg as spla

    z = spla.spsolve(S.K.tocsc(), S.rhs)
    m = 2 * d.nF + s.n_eq
    r = (S.K[:m, :m] @ z[:m] - S.rhs[:m])[2 * d.nF :]  # PPE rows without the sigma column
    proj, size = inc.project(r, y)
    # measured 4e-11 of |r|: rounding of the LU solve (the full residual is 1e-15 of the
    # right-hand side; the PPE rows are differences of terms ~1e2 larger than r)
    assert np.abs(proj).max() < 1e-9 * np.abs(r).max()
    p = z[2 * d.nF : m]
    assert abs(p[s.gauge]) < 1e-12 * np.abs(p).max()  # the extra row P_g = 0 (rounding)
    assert size > 0.99  # what is left of the PPE rows is all along y


def test_lattice_records_report_no_projection():
    assert "ppe_incompatibility" not in solve(make_scene(n=12)).info


def test_krylov_coupled_path_off_the_lattice_matches_the_direct_solve():
    sc = _jit(0.2, n=42)  # > 40: auto takes GMRES (coupled, transforms as preconditioner)
    k = solve(sc)
    dsol = solve(with_overrides(sc, solver="direct"))
    assert k.info["linear_solver"] == "krylov-coupled" and k.info["residual"] < 1e-10
    assert np.abs(k.u - dsol.u).max() < 1e-8 and np.abs(k.p - dsol.p).max() < 1e-6


# -- sampling -----------------------------------------------------------------------------------


def test_scattered_sampling_converges_on_a_smooth_field():
    """Clough-Tocher on fluid + wall particles at jitter 0.3: max error measured 8.4e-3
    (N = 20), 1.8e-3 (N = 40), 6.0e-4 (N = 80): order 2.2 then 1.6; assert order > 1.5 over
    N = 20-40 (second order, less the noise of a max over random points) and the particle
    values reproduced exactly."""
    rng = np.random.default_rng(5)
    pts = rng.uniform(0, 1, (2000, 2))

    def f(x):
        return np.sin(np.pi * x[:, 0]) * np.cos(2 * np.pi * x[:, 1])

    errs = []
    for n in (20, 40):
        d = build(_jit(0.3, n=n))
        vals = f(d.ps.x[: d.nE])
        errs.append(np.abs(sampling.sample(d.ps, vals, pts, scattered=True) - f(pts)).max())
        back = sampling.sample(d.ps, vals, d.ps.x[: d.nF], scattered=True)
        assert np.abs(back - vals[: d.nF]).max() < 1e-12
    assert np.log(errs[0] / errs[1]) / np.log(41 / 21) > 1.5


# -- accuracy under disorder ------------------------------------------------------------------


def _curve(arrangement, operators, sizes, seeds=(0,)):
    return study.convergence(
        {
            "arrangement": arrangement,
            "operators": operators,
            "sizes": list(sizes),
            "seeds": list(seeds),
            "h_over_dx": 1.2,
        }
    )


def test_error_grows_with_jitter_for_the_papers_operators_not_for_the_corrected():
    """N = 20, h = 1.2 dx, u RMS against the FEM (corner discs 0.1 removed), seed 0. Measured
    (sph): 0.0345 (lattice), 0.0363, 0.0398, 0.0444 (J = 0.1, 0.2, 0.3): +5%, +15%, +29%;
    corrected: 0.0344, 0.0344, 0.0346, 0.0351 (within 2% of the lattice)."""
    e = {}
    for ops in ("sph", "corrected"):
        for a in ("lattice", "jittered:0.1", "jittered:0.2", "jittered:0.3"):
            e[ops, a] = _curve(a, ops, [20])["rows"][0]["field_u"]
    sph = [e["sph", a] for a in ("lattice", "jittered:0.1", "jittered:0.2", "jittered:0.3")]
    assert all(b > 1.02 * a for a, b in itertools.pairwise(sph))  # strictly growing, > 2% a step
    assert sph[-1] > 1.2 * sph[0]
    lat = e["corrected", "lattice"]
    for a in ("jittered:0.1", "jittered:0.2", "jittered:0.3"):
        assert abs(e["corrected", a] / lat - 1) < 0.05  # measured <= 2%
    assert abs(e["sph", "lattice"] / lat - 1) < 0.01  # on the lattice both sets agree


def test_measured_orders_under_disorder_with_their_bands():
    """Fixed h/dx = 1.2, N = 10, 14, 20, 28, jitter 0.2, seeds 0, 1, 2: the seed-mean fitted
    order of the u error measured 0.73 (sph) and 0.77 (corrected), per seed 0.68-0.78 and
    0.71-0.83; the lattice 0.83 for both. Band [0.6, 0.95]: the per-seed spread with 0.1 to
    spare; below it the velocity would have lost its first-order convergence (README: 0.85
    unmasked, 1.05 with discs 0.2, at larger N)."""
    for ops in ("sph", "corrected"):
        r = _curve("jittered:0.2", ops, [10, 14, 20, 28], seeds=(0, 1, 2))
        assert 0.6 <= r["orders"]["field_u"] <= 0.95, (ops, r["orders"])
        assert 0.6 <= r["orders"]["field_v"] <= 0.95, (ops, r["orders"])


def test_growing_h_schedule_follows_dx_to_the_one_minus_alpha():
    hs = study.h_over_dx_schedule([10, 21, 43], 1.0, "growing", 0.5)
    dx = np.array([1 / 11, 1 / 22, 1 / 44])
    h = np.array(hs) * dx
    assert np.allclose(np.diff(np.log(h)) / np.diff(np.log(dx)), 0.5, rtol=1e-12)
    assert hs[0] == 1.0


def test_amg_null_vector_is_the_same_bits_whatever_the_global_rng():
    """Above LU_MAX unknowns the PPE's left null vector comes from pyamg, whose set-up draws
    np.random.rand start vectors: seeded (resources.seeded_legacy_rng), two processes with
    different global RNG states get the same bits (unseeded they differed by 5e-9 - 3e-8),
    and the caller's own stream of the global RNG is left where it was. (``ppe_null_vector``
    of this set takes the cosine-transform preconditioner, which draws nothing: the multigrid,
    its fallback, is called directly.)"""
    d, system, _ = discretise(make_scene(n=205, arrangement="jittered", jitter=0.2, seed=1))
    assert system.n_eq > inc.LU_MAX
    np.random.seed(1)
    y1 = inc.left_null_vector(system.A, system.gauge)
    np.random.seed(2)
    expected_next = np.random.rand()
    np.random.seed(2)
    y2 = inc.left_null_vector(system.A, system.gauge)
    assert np.random.rand() == expected_next
    assert np.array_equal(y1, y2)
