"""Taylor-Hood P2/P1 grid reference of the Stokes cavity (isph_verify.fem).

Values (reference/literature_stokes_cavity.json): the only published psi_min found is -1.0007e-1
(Goodwin, Cats2D "Moffatt eddies" page, 300 x 300 FE; 5 digits). The 7-digit psi_min = -0.1000763
and the centre (0.5, 0.7650265) come from this project's independent lightning Stokes solver
(isph_verify/references/lightning.py), which agrees with the FEM n = 256 to 4e-9 and 3e-8.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from isph_verify.cli import main
from isph_verify.errors import InputError
from isph_verify.fem import post
from isph_verify.fem.mesh import cavity_mesh, graded_coordinates, locate
from isph_verify.fem.reference import load_reference
from isph_verify.fem.stokes import SolverError, boundary_velocity, solve_stokes
from isph_verify.verify.convergence import grid_convergence_index

ROOT = Path(__file__).resolve().parents[1]
LIT = json.loads((ROOT / "reference" / "literature_stokes_cavity.json").read_text())
PSI_LIT = LIT["primary_vortex"]["psi_min"]  # the references, 7 digits
PSI_PUBLISHED = LIT["primary_vortex"]["psi_min_published"]  # Goodwin (Cats2D), 5 digits
CENTRE_LIT = LIT["primary_vortex"]["centre"]


def _scalars(sol) -> dict:
    psi, c = post.primary_vortex(sol)
    ex = post.centreline_extrema(sol)
    return {
        "psi_min": psi,
        "xc": c[0],
        "yc": c[1],
        "u_min_x05": ex["u_min_x05"]["value"],
        "v_max_y05": ex["v_max_y05"]["value"],
        "v_min_y05": ex["v_min_y05"]["value"],
    }


@pytest.fixture(scope="module")
def static_series():
    """Default scene (uniform lid, static corners, MINRES) at n = 16, 32, 64."""
    return {n: solve_stokes(n) for n in (16, 32, 64)}


@pytest.fixture(scope="module")
def static_scalars(static_series):
    return {n: _scalars(s) for n, s in static_series.items()}


# ---------------------------------------------------------------------------------- mesh


def test_mesh_is_mirror_symmetric():
    """Reflecting x -> 1 - x maps the triangle set onto itself (even n), exactly."""
    m = cavity_mesh(6, 0.4)

    def tris(px):
        corners = np.round(np.stack((px[:, m.t[0]], px[:, m.t[1]], px[:, m.t[2]])), 13)
        return {tuple(sorted(map(tuple, corners[:, :, e]))) for e in range(m.t.shape[1])}

    mirrored = m.p.copy()
    mirrored[0] = 1.0 - mirrored[0]
    assert tris(m.p) == tris(mirrored)


def test_grading_clusters_at_lid_corners():
    g = 0.6
    x, y = graded_coordinates(40, g)
    assert np.all(np.diff(x) > 0) and np.all(np.diff(y) > 0)
    assert (x[0], x[20], x[-1], y[0], y[-1]) == (0.0, 0.5, 1.0, 0.0, 1.0)
    # first cells: size ratio to the uniform 1/40 is 1 - g to O(h^2) (the map's slope)
    assert abs(x[1] * 40 - (1 - g)) < 5e-3 and abs((1 - y[-2]) * 40 - (1 - g)) < 5e-3
    assert (1 - x[-2]) == pytest.approx(x[1], rel=1e-12)


def test_locate_finds_the_containing_triangle():
    n, g = 9, 0.5  # odd n and grading: the general case
    m = cavity_mesh(n, g)
    xs, ys = graded_coordinates(n, g)
    pts = np.random.default_rng(1).random((2, 2000))
    pts[:, :4] = [[0, 1, 0, 1], [0, 0, 1, 1]]  # the corners too
    tri = locate(xs, ys, pts)
    a, b, c = (m.p[:, m.t[k, tri]] for k in range(3))
    # barycentric coordinates all >= 0 (to rounding): the point is inside its triangle
    det = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])
    l1 = ((pts[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (pts[1] - a[1])) / det
    l2 = ((b[0] - a[0]) * (pts[1] - a[1]) - (pts[0] - a[0]) * (b[1] - a[1])) / det
    assert min(l1.min(), l2.min(), (1 - l1 - l2).min()) > -1e-12


def test_boundary_conventions():
    from skfem import Basis, ElementTriP2

    basis = Basis(cavity_mesh(4), ElementTriP2())
    for corner, at_corner in (("static", 0.0), ("lid", 1.0)):
        dofs, ub = boundary_velocity(basis, corner, "uniform")
        x, y = basis.doflocs[:, dofs]
        corner_mask = (y == 1.0) & ((x == 0.0) | (x == 1.0))
        assert corner_mask.sum() == 2 and np.all(ub[corner_mask] == at_corner)
        assert np.all(ub[(y == 1.0) & ~corner_mask] == 1.0) and np.all(ub[y < 1.0] == 0.0)
    dofs, ub = boundary_velocity(basis, "static", "regularised")
    x, y = basis.doflocs[:, dofs]
    np.testing.assert_allclose(
        ub, np.where(y == 1.0, 16 * x**2 * (1 - x) ** 2, 0.0), rtol=0, atol=1e-15
    )


# ------------------------------------------------------------------------------ accuracy


@pytest.mark.verification
def test_psi_min_matches_published_value(static_scalars):
    """psi_min at n = 64 within 1e-5 of the references' -0.1000763 and of the published
    -1.0007e-1 (one unit of its last printed digit) (static corners).

    Measured: -0.1000768 (5e-7 and 6.8e-6 away); the lid-corner convention is first order and
    is still 3.8e-4 off at n = 64 (see test_corner_conventions_share_the_limit)."""
    assert abs(static_scalars[64]["psi_min"] - PSI_LIT) < 1e-5
    assert abs(static_scalars[64]["psi_min"] - PSI_PUBLISHED) < 1e-5


@pytest.mark.verification
def test_vortex_centre_on_symmetry_axis(static_series, static_scalars):
    """The mirror-symmetric mesh makes v_h odd about x = 1/2 to solver precision, so the
    stagnation point is on the axis to ~1e-8 (asserted 1e-4, the issue's bound); the y
    coordinate at n = 64 is within 1e-5 (the references' accuracy) of the lightning solver's
    0.7650265 (measured 0.765025, 1.5e-6 away)."""
    for s in static_scalars.values():
        assert abs(s["xc"] - 0.5) < 1e-4
    assert abs(static_scalars[64]["yc"] - CENTRE_LIT[1]) < 1e-5
    # symmetry of the fields themselves: u even, v and p odd in x - 1/2 (MINRES tol 1e-8:
    # algebraic errors ~1e-8 in u, v and ~1e-5 in the 1/r-singular pressure near corners)
    sol = static_series[64]
    pts = np.random.default_rng(2).random((500, 2)) * [1.0, 0.9]
    u, v, p = sol.evaluate(pts)
    um, vm, pm = sol.evaluate(np.column_stack((1.0 - pts[:, 0], pts[:, 1])))
    assert np.abs(u - um).max() < 1e-7 and np.abs(v + vm).max() < 1e-7
    assert np.abs(p + pm).max() < 1e-5


@pytest.mark.verification
def test_mesh_convergence_table(static_scalars):
    """Three-grid study (Celik et al. 2008 GCI) of every scalar on n = 16, 32, 64.

    Measured apparent orders: u_min, v_max, v_min ~4.7-5 (superconvergent pre-asymptotic),
    vortex y 2.2, psi_min 0.65 (its differences are ~1e-6, the size of the corner pollution
    that dominates psi at these n); asserted: the GCI band of every scalar is below 5e-5
    relative, and the published psi_min lies inside the psi_min band."""
    table = {}
    for key in ("psi_min", "yc", "u_min_x05", "v_max_y05", "v_min_y05"):
        phi = [static_scalars[n][key] for n in (64, 32, 16)]
        g = grid_convergence_index(phi, 2.0, 2.0)
        table[key] = g
        assert g["p"] is not None and g["gci_fine21"] < 5e-5, (key, g)
    print("\nscalar      n=16          n=32          n=64          p      Richardson   GCI")
    for key, g in table.items():
        print(
            f"{key:10s} "
            + " ".join(f"{v:+.9f}" for v in g["phi"][::-1])
            + f"  {g['p']:5.2f}  {g['phi_ext21']:+.9f}  {g['gci_fine21']:.1e}"
        )
    g = table["psi_min"]
    assert abs(g["phi"][0] - PSI_LIT) <= g["gci_fine21"] * abs(g["phi"][0])
    # v_max = -v_min by symmetry, to the MINRES tolerance
    for s in static_scalars.values():
        assert abs(s["v_max_y05"] + s["v_min_y05"]) < 1e-7


@pytest.mark.verification
def test_graded_mesh_converges_to_the_same_value():
    """Corner grading g = 0.5 (cells halved at the lid corners) at n = 32: psi_min measured
    -0.1000748, 1.2e-6 from the published value; asserted 5e-6 (the uniform n = 32 error
    is 1.2e-6 too: grading mainly helps the corner-dominated pressure)."""
    s = _scalars(solve_stokes(32, grading=0.5))
    assert abs(s["psi_min"] - PSI_LIT) < 5e-6 and abs(s["xc"] - 0.5) < 1e-4


@pytest.mark.verification
def test_corner_conventions_share_the_limit(static_scalars):
    """corner='lid' converges at first order (measured p = 1.00 +- 0.01 on n = 16..128:
    the moving corner node adds an O(h) lid segment) to the same limit as 'static': its
    Richardson value from n = 16, 32, 64 matches static n = 64 within its own GCI (5e-3
    relative measured; asserted 1e-4 absolute on psi_min)."""
    phi = [_scalars(solve_stokes(n, corner="lid"))["psi_min"] for n in (64, 32, 16)]
    g = grid_convergence_index(phi, 2.0, 2.0)
    assert 0.8 < g["p"] < 1.2
    assert abs(g["phi_ext21"] - static_scalars[64]["psi_min"]) < 1e-4


def _grid_l2_orders(lid: str) -> list[float]:
    """Observed orders of the L2 (200 x 200 cell-centre samples) velocity differences."""
    s = (np.arange(200) + 0.5) / 200
    X, Y = np.meshgrid(s, s)
    pts = np.column_stack((X.ravel(), Y.ravel()))
    fields = {}
    for n in (8, 16, 32, 64):
        u, v, _ = solve_stokes(n, lid=lid).evaluate(pts)
        fields[n] = np.concatenate((u, v))
    e = [np.sqrt(np.mean((fields[n] - fields[2 * n]) ** 2)) for n in (8, 16, 32)]
    return [float(np.log2(e[i] / e[i + 1])) for i in range(2)]


@pytest.mark.verification
def test_regularised_lid_converges_faster():
    """Smooth lid 16 x^2 (1 - x)^2: the optimal P2 order 3 in L2 (measured 2.95, 2.97);
    uniform lid: the O(1) velocity jump at the corners caps it at 1 (measured 1.01, 0.97).
    Asserted with +-0.5 slack for the pre-asymptotic n = 8 level."""
    smooth, singular = _grid_l2_orders("regularised"), _grid_l2_orders("uniform")
    assert min(smooth) > 2.5 and max(singular) < 1.5


@pytest.mark.verification
def test_moffatt_eddies_resolved(static_series):
    """First Moffatt eddy in both bottom corners at n = 64: psi > 0 (counter-rotating),
    psi_max 2.28e-6 at n = 64 vs 2.224e-6 at n = 128 (measured) against the references'
    2.2275716e-6 (lightning; Goodwin's Cats2D page prints 2.227e-6): 2.4 % high at n = 64,
    asserted within 5 %; left and right mirror images."""
    mo = post.moffatt_eddies(static_series[64])
    left, right = mo["left"], mo["right"]
    assert left["resolved"] and right["resolved"]
    first = LIT["moffatt_eddies"]["first_psi_max"]
    assert abs(left["psi_max"] - first) < 0.05 * first
    assert abs(left["psi_max"] - right["psi_max"]) < 1e-3 * left["psi_max"]
    assert abs(left["centre"][0] - (1 - right["centre"][0])) < 1e-6
    assert 0.03 < left["centre"][0] < 0.045 and 0.03 < left["centre"][1] < 0.045


@pytest.mark.verification
def test_bottom_wall_pressure_gradient(static_series):
    """dp/dy on y = 0 is odd about x = 1/2 (p is odd) and converges: the recovered gradient
    is first order at the wall (measured p = 1.1 on x in [0.1, 0.9], n = 16/32/64)."""
    bw = {n: np.array(post.bottom_wall(s)["dpdy"]) for n, s in static_series.items()}
    x = np.array(post.bottom_wall(static_series[16])["x"])
    for g in bw.values():
        # antisymmetry to 1e-4: MINRES 1e-8 algebraic pressure error amplified by 1/h
        assert np.abs(g + g[::-1]).max() < 1e-4
    sel = (x >= 0.1) & (x <= 0.9)
    e1 = np.abs(bw[16] - bw[32])[sel].max()
    e2 = np.abs(bw[32] - bw[64])[sel].max()
    assert 0.8 < np.log2(e1 / e2) < 2.5


# ------------------------------------------------------------------------------ solvers


@pytest.mark.verification
def test_direct_and_minres_agree():
    """At MINRES tol 1e-10 the two paths agree to 7e-11 in u, v and 3e-11 relative in p
    (measured n = 16, 32); asserted 1e-9 / 1e-9 relative (100x the residual: the error is at
    most cond x residual and the block preconditioner keeps that condition O(10))."""
    for n in (16, 32):
        d = solve_stokes(n, solver="direct")
        m = solve_stokes(n, solver="minres", tol=1e-10)
        assert np.abs(d.u - m.u).max() < 1e-9 and np.abs(d.v - m.v).max() < 1e-9
        assert np.abs(d.p - m.p).max() < 1e-9 * np.abs(d.p).max()
        assert abs(d.p @ d.pressure_mass) < 1e-12 * np.abs(d.p).max()  # zero mean


@pytest.mark.verification
def test_minres_iterations_flat(static_series):
    """Block-diagonal refined-P1 / pressure-mass preconditioning is h-independent (the mass
    matrix is spectrally equivalent to the Schur complement for inf-sup stable Taylor-Hood,
    the refined P1 Laplacian to L), so the counts stay flat: measured 66, 68, 64 for
    n = 16, 32, 64 (and 60 at 128, 256). Asserted max/min < 1.5."""
    its = [static_series[n].iterations for n in (16, 32, 64)]
    print("\nMINRES iterations n = 16, 32, 64:", its)
    assert max(its) / min(its) < 1.5


def test_minres_failure_raises_with_residual():
    with pytest.raises(SolverError, match=r"in \d+ iterations.*residual"):
        solve_stokes(16, maxiter=3)


def test_bad_parameters_raise():
    for kw, name in (
        (dict(n=1), "--n"),
        (dict(n=8, corner="x"), "--corner"),
        (dict(n=8, solver="lu"), "--solver"),
        (dict(n=8, grading=1.0), "--grading"),
        (dict(n=8, lid="parabolic"), "--lid"),
        (dict(n=8, tol=0.0), "--tol"),
        (dict(n=256, solver="direct"), "--n"),
    ):
        with pytest.raises(InputError, match=name):
            solve_stokes(**kw)


def test_evaluate_rejects_points_outside(static_series):
    with pytest.raises(InputError, match="points"):
        static_series[16].evaluate(np.array([[0.5, 1.2]]))
    with pytest.raises(InputError, match="points"):
        static_series[16].evaluate(np.array([0.5, 0.5]))


def test_centreline_record_layout():
    """The shared layout from any callable: 101 points, coordinates and values aligned."""
    rec = post.centreline_record(lambda pts: (pts[:, 0], pts[:, 1], pts[:, 0] * pts[:, 1]))
    assert rec["x05"]["y"] == pytest.approx(np.linspace(0, 1, 101).tolist(), abs=1e-15)
    assert rec["x05"]["u"] == pytest.approx([0.5] * 101, abs=1e-15)
    assert np.array_equal(rec["y05"]["x"], rec["y05"]["u"])
    assert rec["y05"]["v"] == pytest.approx([0.5] * 101)
    assert rec["y05"]["p"] == pytest.approx((0.5 * np.linspace(0, 1, 101)).tolist(), abs=1e-15)


# ---------------------------------------------------------------------------------- CLI


def test_cli_reference_writes_contract(tmp_path, capsys):
    out = tmp_path / "ref.json"
    assert main(["reference", "--n", "8", "--out", str(out), "--grid", "11"]) == 0
    rec = json.loads(out.read_text())
    for key in (
        "scene",
        "psi_min",
        "vortex_centre",
        "centreline",
        "bottom_wall",
        "dofs",
        "iterations",
        "timings",
        "versions",
        "git_revision",
    ):
        assert key in rec
    assert rec["scene"]["n"] == 8 and rec["scene"]["corner"] == "static"
    assert len(rec["centreline"]["x05"]["y"]) == 101 and len(rec["centreline"]["y05"]["p"]) == 101
    assert set(rec["centreline"]["x05"]) >= {"y", "u", "v"}
    assert set(rec["centreline"]["y05"]) >= {"x", "u", "v", "p"}
    assert len(rec["bottom_wall"]["x"]) == len(rec["bottom_wall"]["dpdy"]) == 101
    assert rec["timings"]["total_s"] > 0 and rec["dofs"] == 2 * 17**2 + 9**2
    with np.load(out.with_suffix(".npz")) as z:
        assert z["grid_u"].shape == (11, 11) and z["u"].shape == (81,)
    # the VTU is written directly (no meshio needed); its content: tests/test_fem_fast.py
    assert (
        out.with_suffix(".vtu").is_file() and rec["fields"]["vtu"] == out.with_suffix(".vtu").name
    )


@pytest.mark.parametrize(
    "args, name",
    [
        (["--n", "1"], "--n"),
        (["--n", "abc"], "--n"),
        (["--corner", "wall"], "--corner"),
        (["--solver", "cg"], "--solver"),
        (["--grading", "0.99"], "--grading"),
        (["--tol", "0"], "--tol"),
        (["--lid", "smooth"], "--lid"),
    ],
)
def test_cli_bad_input_exit_2_no_file(tmp_path, capsys, args, name):
    out = tmp_path / "bad.json"
    assert main(["reference", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and name in err[0] and "Traceback" not in err[0]
    assert list(tmp_path.iterdir()) == []


def test_cli_solver_miss_is_a_numerical_failure_exit_3(tmp_path, capsys):
    """MINRES capped at 2 iterations misses its tolerance: not bad input but a numerical
    failure (exit status 3), one line with the residual, nothing written."""
    out = tmp_path / "miss.json"
    assert main(["reference", "--n", "16", "--maxiter", "2", "--out", str(out)]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "residual" in err[0] and "Traceback" not in err[0]
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------------ cached reference


@pytest.mark.verification
def test_cached_reference_consistent():
    """reference/fem (n = 256) against the lightning reference and the n = 64 solution:
    psi_min within 1e-6 of -0.1000763 (measured 3e-8 from the rounded value, 3.8e-9 from the
    lightning solver's -0.10007626642), the centre within 1e-5 of (0.5, 0.7650265)
    (measured 1e-8); the 201 x 201 grid reproduces the recorded
    centreline (the grid contains x = 0.5, y = 0.5 at every other 101-point sample)."""
    ref = load_reference()
    rec = ref.record
    assert abs(rec["psi_min"] - PSI_LIT) < 1e-6
    assert np.abs(np.array(rec["vortex_centre"]) - CENTRE_LIT).max() < 1e-5
    assert rec["scene"]["n"] == 256 and "command" in rec and rec["git_revision"]
    u_line = np.array(rec["centreline"]["x05"]["u"])
    grid_line = ref.grid["grid_u"][:, 100]  # x = 0.5 column, y = 0, 0.005, ...
    np.testing.assert_allclose(grid_line[::2], u_line, rtol=0, atol=1e-12)
    u, _, _ = ref.evaluate(np.array([[0.5, 0.25], [0.25, 0.5]]))
    fem, _, _ = solve_stokes(32).evaluate(np.array([[0.5, 0.25], [0.25, 0.5]]))
    assert np.abs(u - fem).max() < 1e-4  # n = 32 centreline error ~1e-5 (table above)


@pytest.mark.slow
@pytest.mark.verification
def test_fine_convergence_n64_128_256():
    """GCI on n = 64, 128, 256 (the cached reference's uncertainty): psi_min and vortex y."""
    rec = load_reference().record
    s = {n: _scalars(solve_stokes(n)) for n in (64, 128)}
    for key, ref_val in (("psi_min", rec["psi_min"]), ("yc", rec["vortex_centre"][1])):
        g = grid_convergence_index([ref_val, s[128][key], s[64][key]], 2.0, 2.0)
        print(key, g["p"], g["phi_ext21"], g["gci_fine21"])
        assert g["gci_fine21"] < 1e-6
