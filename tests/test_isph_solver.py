"""The frozen-particle I-SPH solver: march against steady, fast solvers against LU, gauge,
stability, dt dependence, and the paper's Table 1a/1b."""

import numpy as np
import pytest

from isph_verify.isph.discretisation import build as build_scene
from isph_verify.isph.lattice_solvers import gauged_solver
from isph_verify.isph.march import march
from isph_verify.isph.stability import observed_max_courant, predicted_max_courant
from isph_verify.isph.steady import solve_steady
from isph_verify.isph.walls import system_for as pressure_system
from isph_verify.scene import make_scene
from isph_verify.isph.solve import solve


def build(n, h_over_dx=1.0, **keys):
    """The discretisation of the cavity scene with these keys."""
    return build_scene(make_scene(n=n, h_over_dx=h_over_dx, **keys))


@pytest.mark.verification
@pytest.mark.parametrize("h_over_dx", [1.0, 1.2])
@pytest.mark.parametrize("method", [1, 2, 3])
def test_march_reaches_the_steady_solution(method, h_over_dx):
    """The issue's contract: march and steady agree to 1e-6 (max norm) for every method.
    The march stops at max|du|/dt < 1e-7; the slowest Stokes mode decays like exp(-52 t), so
    the remaining distance to the fixed point is ~1e-7/52 ~ 2e-9, far inside 1e-6."""
    d = build(16, h_over_dx)
    system = pressure_system(d, method)
    m = march(d, system, steady_tol=1e-7)
    s = solve_steady(d, system, "direct")
    assert m.converged
    assert np.abs(m.u - s.u).max() < 1e-6
    # pressures (same gauge particle) on fluid and wall particles
    assert np.abs(m.p - s.p)[: d.nE].max() < 1e-6 * max(1.0, np.abs(s.p).max())


@pytest.mark.parametrize("h_over_dx", [1.0, 1.2])
@pytest.mark.parametrize("method", [1, 2, 3])
def test_krylov_steady_matches_direct(method, h_over_dx):
    """The GMRES path (the Schur complement: the sine-transform inverse of V_FF is exact on the
    lattice at h = dx and, by the capacitance embedding, at 1.2 dx) against sparse LU: both
    solve the same linear system to relative residual 1e-10, so velocities (O(1)) agree to
    ~1e-8. The coupled path (off the lattice) is tested in test_disorder_solver.py."""
    d = build(45, h_over_dx)
    system = pressure_system(d, method)
    a = solve_steady(d, system, "direct")
    b = solve_steady(d, system, "krylov")
    assert b.solver == "krylov-schur"
    assert b.residual < 1e-10
    assert np.abs(a.u - b.u).max() < 1e-8
    # GMRES iteration counts are flat in N (measured 27-31 from N = 45 to 1000)
    assert b.iterations <= 45


@pytest.mark.parametrize("method", [1, 2, 3])
def test_transform_solvers_are_exact_at_h_equal_dx(method):
    """The DCT/DST PPE solvers of the march solve the same (gauged, for Methods 1 and 3)
    matrix as LU, to rounding."""
    d = build(13, 1.0)
    system = pressure_system(d, method)
    fast, name = system.solver(d)
    assert name.endswith("transform")
    lu, lu_name = gauged_solver(system.A, None if method == 2 else system.gauge, None, None)
    assert lu_name == "sparse-lu"
    b = np.random.default_rng(3).standard_normal(system.n_eq)
    b[system.gauge] = 0.0
    x1, x2 = fast(b), lu(b)
    assert np.abs(x1 - x2).max() < 1e-9 * np.abs(x2).max()


def test_transform_solver_declines_wider_stencils():
    """At h = 1.2 dx the stencil reaches the second dummy layer: not diagonal, so LU."""
    d = build(13, 1.2)
    assert pressure_system(d, 1).solver(d)[1] == "sparse-lu"


def test_methods_1_and_3_share_one_steady_state():
    """Method 3 is the explicit version of Method 1 (the paper: 'the same results')."""
    d = build(20, 1.0)
    a = solve_steady(d, pressure_system(d, 1), "direct")
    b = solve_steady(d, pressure_system(d, 3), "direct")
    assert np.abs(a.u - b.u).max() < 1e-10


def test_method_2_gauge_leaves_no_point_source():
    """Method 2's PPE is not exactly compatible; its gauge keeps every PPE equation and lets
    the walls lag the interpolant by a uniform offset (walls.py), the natural fixed point of
    its march. With the Taylor-Green manufactured solution (nonzero wall velocities) a pinned
    row left a pressure spike of 0.64 at the gauge particle (N = 20) and a 5.4e-3 velocity
    error; now the pressure error there is the field's own (measured 6.6e-3 at N = 20, the
    same as Method 1's) and the velocity error 1.3e-3. Asserted: < 0.02 and < 2e-3; march
    and Krylov reach the same state."""
    from isph_verify.verify import mms

    a = mms.solver_mms("tg-cavity", 20, 2, solver="direct")
    b = mms.solver_mms("tg-cavity", 20, 2, solver="krylov")
    assert abs(a["p_at_gauge"]) < 0.02
    assert a["u"]["max"] < 2e-3
    assert abs(a["u"]["max"] - b["u"]["max"]) < 1e-9


def test_ppe_source_is_compatible_so_the_gauge_row_is_free():
    """The all-Neumann PPE of Method 1 is solvable only if its source sums to zero (its matrix
    is symmetric with the constant as null vector). Measured: the sum is 1e-15 of the source's
    size, so replacing a row by P_g = 0 changes nothing; moving g moves u by < 1e-10."""
    d = build(20, 1.0)
    s1 = pressure_system(d, 1)
    base = solve_steady(d, s1, "direct")
    us = d.predictor(base.u)
    b = d.divergence(us, d.nE) / d.dt
    assert abs(b.sum()) < 1e-12 * np.abs(b).sum()
    s1.gauge = 0  # a fluid particle in the bottom-left corner instead of the centre
    moved = solve_steady(d, s1, "direct")
    assert np.abs(moved.u - base.u).max() < 1e-10


@pytest.mark.verification
@pytest.mark.parametrize("h_over_dx", [1.0, 1.2])
def test_predicted_time_step_limit_matches_observed(h_over_dx):
    """Forward Euler on the viscous operator: C_max = 2/(dx^2 |lambda_max|) (eigsh). The
    bisected observed limit of the full scheme lies within 3% of it (measured: equal at h = dx,
    1.6% lower at h = 1.2 dx and N = 10, where the projection couples in)."""
    n = 10
    c_pred = predicted_max_courant(build(n, h_over_dx))

    def make(c):
        dd = build(n, h_over_dx, courant=c)
        return dd, pressure_system(dd, 1)

    c_obs = observed_max_courant(make, 0.5 * c_pred, 1.5 * c_pred, steps=300, rtol=0.005)
    assert abs(c_obs / c_pred - 1.0) < 0.03


def test_steady_state_dependence_on_dt():
    """The SPH projection is inexact: the steady system contains dt (L - D G), a Rhie-Chow-like
    stabilisation. Measured (C = 0.1 against 0.25): on the y = 0.5 centreline the change is
    7e-4 (N = 20) and 6e-5 (N = 50), shrinking faster than dx^2; at the particles next to the
    singular lid corners it is 0.18 at any N (and 0.73 at C = 0.01: small dt weakens the
    stabilisation where the pressure is singular). Asserted: centreline change < 2e-3 at
    N = 20, shrinking by more than (51/21)^2 = 5.9 to N = 50; corner change > 0.05."""
    from isph_verify.verify.table1 import table1_points

    pts = table1_points(100)
    change, corner = [], []
    for n in (20, 50):
        a = solve(make_scene(n=n, courant=0.25))
        b = solve(make_scene(n=n, courant=0.1))
        ua, _, _ = a.evaluate(pts)
        ub, _, _ = b.evaluate(pts)
        change.append(np.sqrt(np.mean((ua - ub) ** 2)))
        corner.append(np.abs(a.u - b.u).max())
    assert change[0] < 2e-3
    assert change[0] / change[1] > (51 / 21) ** 2
    assert min(corner) > 0.05


@pytest.mark.verification
@pytest.mark.parametrize("h_over_dx", [1.0, 1.2])
def test_table_1_method_1_within_30_percent(h_over_dx):
    """The paper's Table 1a/1b, Method 1, N >= 25: each RMS within 30% of the published value
    (measured ratios 1.02-1.17), and the fitted order within 0.15 of the order fitted to the
    published table (1.62/1.57 for u, v at h = dx)."""
    from isph_verify.verify.table1 import convergence_study
    from isph_verify.reference_data import paper_table1
    from isph_verify.verify.convergence import fit_order

    scene = make_scene(wall_method=1, h_over_dx=h_over_dx)
    rec = convergence_study(scene, [25, 35, 50, 70, 100])
    paper = paper_table1(1, h_over_dx)
    for row in rec["rows"]:
        k = paper["sizes"].index(row["n"])
        for c in ("u", "v"):
            ref = paper[c][k]
            if ref > 0:
                assert abs(row[f"rms_{c}"] / ref - 1.0) < 0.30, (row["n"], c)
    for c in ("u", "v"):
        dx = [1 / (n + 1) for n in paper["sizes"][2:6]]
        p_paper = fit_order(dx, paper[c][2:6])["order"]
        assert abs(rec["rates"][c]["order"] - p_paper) < 0.15


def test_same_inputs_same_numbers():
    a = solve(make_scene(n=20, wall_method=2))
    b = solve(make_scene(n=20, wall_method=2))
    assert np.array_equal(a.u, b.u) and np.array_equal(a.p, b.p)


@pytest.mark.parametrize(
    "kernel, h_over_dx", [("cubic", 0.8), ("cubic", 2.5), ("quintic", 1.0), ("wendland2", 1.0)]
)
def test_extremes_of_the_supported_range(kernel, h_over_dx):
    """At the edges of the supported h/dx range and for the other kernels the march still
    reaches the steady solution (1e-6, as for the paper's settings) and the u minimum on
    x = 0.5 stays within 35% of the Stokes value -0.207 at N = 16 (measured: -0.24 for the
    paper's settings, -0.27 at h = 2.5 dx, whose support spans 5 of the 17 spacings)."""
    d = build(16, h_over_dx, kernel=kernel)
    system = pressure_system(d, 1)
    m = march(d, system, steady_tol=1e-7)
    s = solve_steady(d, system, "direct")
    assert np.abs(m.u - s.u).max() < 1e-6
    sol = solve(make_scene(n=16, h_over_dx=h_over_dx, kernel=kernel))
    px = np.column_stack([np.full(201, 0.5), np.linspace(0, 1, 201)])
    u, _, _ = sol.evaluate(px)
    assert abs(u.min() / -0.207 - 1.0) < 0.35


def test_smallest_lattice_runs():
    """N = 3 (the smallest accepted) gives a finite steady state with backflow below the lid."""
    sol = solve(make_scene(n=3))
    assert np.all(np.isfinite(sol.u)) and sol.u[:, 0].min() < 0


@pytest.mark.slow
@pytest.mark.verification
def test_method_2_distance_that_reproduces_the_paper():
    """Which fictitious distance d reproduces the paper's Method 2 numbers (Table 1a)?
    Measured RMS of log(ours/paper) over sizes 10-70: d = 0.5 dx 0.15, 0.75 dx 0.11,
    1 dx 0.105, 1.25 dx 0.18, 1.5 dx 0.29, 2 dx 0.51: d = dx fits best, every ratio within 17%.
    (At h = 1.2 dx no d fits better than 0.32: the paper's 100x100 Method 2 v entry, 5.3e-4,
    is three times ours.)"""
    from isph_verify.verify.table1 import convergence_study

    score = {}
    for dist in (0.5, 1.0, 1.5):
        rec = convergence_study(
            make_scene(wall_method=2, fictitious_distance=dist), [10, 17, 25, 35, 50, 70, 100]
        )
        logs = [np.log(r[f"ratio_{c}"]) for r in rec["rows"] if "ratio_u" in r for c in "uv"]
        score[dist] = float(np.sqrt(np.mean(np.square(logs))))
    assert min(score, key=score.get) == 1.0
    assert score[1.0] < 0.12


def test_total_time_counts_the_build_once():
    # a phase sum cannot exceed the elapsed time around the call (it did by build_s when
    # solve() built the discretisation itself: the trade study's cost axis was inflated)
    import time

    t0 = time.perf_counter()
    sol = solve(make_scene(n=60))
    wall = time.perf_counter() - t0
    tm = sol.timings
    assert tm["build_s"] + tm["pressure_system_s"] + tm["solve_s"] <= tm["total_s"] <= wall
