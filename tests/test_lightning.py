"""The lightning Stokes solver (isph_verify.references.lightning): a second, independent
reference for the Stokes cavity (Brubeck & Trefethen, SIAM J. Sci. Comput. 2022).

What is asserted and why: the Goursat formulas give an exact Stokes flow (finite differences
of the returned u, v, p satisfy lap u = grad p and div u = 0), the boundary conditions hold
between the sample points, the mirror symmetry and the zero-mean pressure gauge hold, the
solver converges root-exponentially in the number of poles (Gopal & Trefethen 2019), and
it agrees with the FEM within the contract (psi_min 1e-6, vortex centre 1e-5) for both
lids. The Moffatt eddies are checked against Moffatt's (1964) corner eigenvalue, computed
here independently.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from isph_verify.cli import main
from isph_verify.errors import InputError, NumericalError
from isph_verify.fem import post
from isph_verify.fem.reference import load_reference
from isph_verify.fem.stokes import solve_stokes
from isph_verify.references import lightning as ln

ROOT = Path(__file__).resolve().parents[1]
LIT = json.loads((ROOT / "reference" / "literature_stokes_cavity.json").read_text())


@pytest.fixture(scope="module")
def uniform():
    return ln.solve_lightning("uniform")


@pytest.fixture(scope="module")
def regularised():
    return ln.solve_lightning("regularised")


def _interior(count=9, top=0.9):
    g = np.linspace(0.1, 0.9, count)
    X, Y = np.meshgrid(g, np.linspace(0.1, top, count))
    return np.column_stack((X.ravel(), Y.ravel()))


# ------------------------------------------------------------------------- the formulas


@pytest.mark.verification
@pytest.mark.parametrize("lid", ["uniform", "regularised"])
def test_fields_satisfy_stokes_by_finite_differences(lid, uniform, regularised):
    """lap u - grad p and div u by Richardson-extrapolated central differences (O(h^4),
    h = 2e-3) on [0.1, 0.9]^2: measured <= 4e-9 (momentum) and 7e-8 (divergence) against
    pressure gradients of ~100 and ~25; asserted 1e-7 and 1e-6. With the sign of p flipped
    the momentum residual is 2 |grad p| ~ 50-200: the check can fail."""
    sol = uniform if lid == "uniform" else regularised
    r = ln.check_stokes(sol, _interior())
    assert r["momentum_x"] < 1e-7 and r["momentum_y"] < 1e-7 and r["divergence"] < 1e-6
    assert r["pressure_gradient_scale"] > 10.0

    class Flipped:
        @staticmethod
        def evaluate(pts):
            u, v, p = sol.evaluate(pts)
            return u, v, -p

    assert ln.check_stokes(Flipped, _interior())["momentum_x"] > 1.0


@pytest.mark.verification
def test_vorticity_and_stream_function_consistent(uniform):
    """omega = -4 Im f' equals v_x - u_y, and u = psi_y, v = -psi_x (central differences,
    h = 1e-4: truncation ~1e-8 |u'''|, rounding ~1e-12; asserted 1e-6)."""
    pts, h = _interior(5), 1e-4
    ex, ey = np.array([h, 0.0]), np.array([0.0, h])
    u, v, _ = uniform.evaluate(pts)
    psi_y = (uniform.psi(pts + ey) - uniform.psi(pts - ey)) / (2 * h)
    psi_x = (uniform.psi(pts + ex) - uniform.psi(pts - ex)) / (2 * h)
    assert np.abs(psi_y - u).max() < 1e-6 and np.abs(psi_x + v).max() < 1e-6
    vx = (uniform.evaluate(pts + ex)[1] - uniform.evaluate(pts - ex)[1]) / (2 * h)
    uy = (uniform.evaluate(pts + ey)[0] - uniform.evaluate(pts - ey)[0]) / (2 * h)
    assert np.abs(uniform.vorticity(pts) - (vx - uy)).max() < 1e-5


@pytest.mark.verification
@pytest.mark.parametrize("lid", ["uniform", "regularised"])
def test_boundary_conditions_between_samples(lid, uniform, regularised):
    """psi = 0 and (u, v) = (U(x), 0) on the lid, 0 elsewhere, at 4 x 997 points that are
    not samples, more than 0.01 from the lid corners: the weighted error 4e-11 divided by
    the distance 0.01 bounds the uniform lid's error by ~4e-9; asserted 1e-8 (measured
    ~2e-10 uniform, ~1e-11 regularised)."""
    sol = uniform if lid == "uniform" else regularised
    s = np.linspace(0.0015, 0.9985, 997)
    walls = {
        "bottom": np.column_stack((s, 0 * s)),
        "right": np.column_stack((1 + 0 * s, s)),
        "lid": np.column_stack((s, 1 + 0 * s)),
        "left": np.column_stack((0 * s, s)),
    }
    for name, pts in walls.items():
        keep = np.min(np.hypot(pts[:, :1] - [0.0, 1.0], pts[:, 1:] - 1.0), axis=1) > 0.01
        pts = pts[keep]
        u, v, _ = sol.evaluate(pts)
        target = ln.lid_profile(pts[:, 0], lid) if name == "lid" else 0.0
        assert np.abs(u - target).max() < 1e-8, name
        assert np.abs(v).max() < 1e-8 and np.abs(sol.psi(pts)).max() < 1e-8, name


@pytest.mark.verification
def test_mirror_symmetry_and_pressure_gauge(uniform, regularised):
    """u even, v and p odd about x = 1/2 (measured 1e-11, p 1e-10 relative; asserted 1e-9);
    zero-mean pressure: a 200 x 200 Gauss-Legendre mean of p (regularised lid, p smooth)
    and p(1/2, y) (zero by the symmetry) both below 1e-8 (measured 1e-15 and 3e-10)."""
    for sol in (uniform, regularised):
        sym = ln.symmetry_error(sol)
        assert sym["u"] < 1e-9 and sym["v"] < 1e-9 and sym["p_relative"] < 1e-9
        y = np.linspace(0.0, 0.95, 20)
        assert np.abs(sol.evaluate(np.column_stack((0.5 + 0 * y, y)))[2]).max() < 1e-8
    x, w = np.polynomial.legendre.leggauss(200)
    x, w = 0.5 * (x + 1), 0.5 * w
    X, Y = np.meshgrid(x, x)
    p = regularised.evaluate(np.column_stack((X.ravel(), Y.ravel())))[2]
    assert abs(np.sum(np.outer(w, w).ravel() * p)) < 1e-8


def test_bad_input_raises():
    for kw, name in (
        ({"lid": "parabolic"}, "--lid"),
        ({"n_poles": -1}, "--n-poles"),
        ({"degree": 2}, "--degree"),
        ({"tol": float("nan")}, "--tol"),
    ):
        with pytest.raises(InputError, match=name):
            ln.solve_lightning(**kw)
    # a tolerance the approximation cannot reach is a numerical failure, not bad input
    with pytest.raises(NumericalError, match="--tol"):
        ln.solve_lightning(n_poles=2, tol=1e-12)
    with pytest.raises(InputError, match="points"):
        ln.solve_lightning("regularised", n_poles=4, tol=0.1).evaluate(np.array([[0.5, 1.5]]))


# ------------------------------------------------------------------- own convergence


@pytest.mark.verification
def test_root_exponential_convergence():
    """Weighted boundary error against poles per corner n (uniform lid, degree 40): Gopal &
    Trefethen's exp(-C sqrt(n)). Measured 5.5e-4, 3.9e-7, 5.2e-10 at n = 4, 16, 32: a
    straight line in sqrt(n), slope -1.7 decades per unit of sqrt(n) (residual < 0.3
    decades); asserted slope < -1.2 and psi_min settled to 1e-9 by n = 32."""
    tab = ln.convergence_table("uniform", n_poles=(4, 16, 32))
    errs = [r["max_weighted_error"] for r in tab["rows"]]
    assert errs[0] > errs[1] > errs[2]
    assert tab["decades_per_sqrt_pole"] < -1.2
    sq = np.sqrt([4.0, 16.0, 32.0])
    resid = np.log10(errs) - np.polyval(np.polyfit(sq, np.log10(errs), 1), sq)
    assert np.abs(resid).max() < 0.3
    assert tab["rows"][1]["psi_min_change"] > 1e-9  # n = 16 is not yet converged ...
    ref = ln.primary_vortex(ln.solve_lightning("uniform", n_poles=40))[0]
    assert abs(tab["rows"][2]["psi_min"] - ref) < 1e-9  # ... n = 32 is


# ------------------------------------------------------------------ against the FEM


@pytest.mark.verification
def test_agrees_with_fem_uniform_lid(uniform):
    """Contract: psi_min within 1e-6 and vortex centre within 1e-5 of the cached FEM
    (n = 256). Measured 3.8e-9 and 3.3e-8 (the FEM's own GCI is 2e-8 absolute). The 101-point
    centreline velocities agree within 1e-6 (measured 1.1e-7, next to the lid)."""
    rec = load_reference().record
    psi_min, centre = ln.primary_vortex(uniform)
    assert abs(psi_min - rec["psi_min"]) < 1e-6
    assert np.abs(centre - np.array(rec["vortex_centre"])).max() < 1e-5
    line = post.centreline_record(uniform.evaluate)
    for key in ("x05", "y05"):
        for c in ("u", "v"):
            diff = np.array(line[key][c]) - np.array(rec["centreline"][key][c])
            assert np.abs(diff).max() < 1e-6, (key, c)
    # and the literature record's 7-digit values are the references' (rounded)
    assert abs(psi_min - LIT["primary_vortex"]["psi_min"]) < 1e-7
    assert abs(centre[1] - LIT["primary_vortex"]["centre"][1]) < 1e-7


@pytest.mark.verification
def test_agrees_with_fem_regularised_lid(regularised):
    """Contract on the regularised lid against the FEM at n = 64 (0.6 s): psi_min measured
    3.8e-7 apart and the centre 1.7e-6 (n = 128: 3.6e-8 and 2.4e-7, an order ~3.3 FEM
    convergence towards the lightning value); asserted 1e-6 and 1e-5."""
    fem = solve_stokes(64, lid="regularised")
    f_psi, f_centre = post.primary_vortex(fem)
    psi_min, centre = ln.primary_vortex(regularised)
    assert abs(psi_min - f_psi) < 1e-6
    assert np.abs(centre - f_centre).max() < 1e-5


@pytest.mark.verification
def test_bottom_wall_pressure_gradient_matches_fem(uniform):
    """dp/dy on y = 0: peak 2.524 at x = 0.25 (the FEM n = 256 recovered gradient, first
    order and ~1 % of the peak accurate on [0.1, 0.9], gives 2.502); asserted within 2 % of
    the peak (0.05) on x in [0.1, 0.9] (measured <= 0.029; the FEM's recovery degrades
    nearer the corners, where the lightning value agrees with a one-sided difference of its
    own p to 1e-8), and the peak location."""
    rec = load_reference().record
    bw = ln.bottom_wall(uniform)
    g, gf = np.array(bw["dpdy"]), np.array(rec["bottom_wall"]["dpdy"])
    x = np.array(bw["x"])
    mid = (x >= 0.1 - 1e-12) & (x <= 0.9 + 1e-12)
    assert np.abs(g[mid] - gf[mid]).max() < 0.02 * 2.5
    assert x[np.argmax(g)] == pytest.approx(0.25) and 2.4 < g.max() < 2.6


# -------------------------------------------------------------------- Moffatt eddies


def _moffatt_eigenvalue() -> complex:
    """First complex root lambda of sin(2 (lambda - 1) alpha) + (lambda - 1) sin(2 alpha) = 0,
    2 alpha = pi / 2 (Moffatt 1964, antisymmetric corner modes psi ~ r^lambda)."""
    from scipy.optimize import fsolve

    def eq(q):
        x = complex(q[0], q[1])
        r = np.sin(x * np.pi / 2) + x
        return [r.real, r.imag]

    x = fsolve(eq, [2.7, 1.1], xtol=1e-14)
    return 1.0 + complex(x[0], x[1])


@pytest.mark.verification
def test_moffatt_eddies_match_theory_and_published():
    """With 60 poles per corner (2 s): first eddy psi_max 2.2275716e-6, second -6.1419e-11
    (Goodwin's Cats2D page: 2.227e-6, -6.14e-11), intensity ratio 3.6268e4 and centre distance
    ratio 16.57 against Moffatt's exp(pi Re/Im lambda) = 3.6268e4 and exp(pi / Im lambda)
    = 16.567 (lambda = 3.7396 + 1.1190 i). Asserted: the published values to one unit of
    their last printed digit (Goodwin's 2.227e-6 is truncated: ours is 2.22757e-6), both
    ratios within 1 % of the asymptotic theory; the FEM n = 256 first
    eddy within 1e-3 relative (measured 3.5e-4)."""
    sol = ln.solve_lightning("uniform", n_poles=60)
    mo = ln.moffatt_eddies(sol)
    lam = _moffatt_eigenvalue()
    assert abs(lam - (3.7396 + 1.1190j)) < 1e-4
    for side in ("left", "right"):
        m = mo[side]
        assert m["resolved"]
        assert abs(m["psi_max"] - 2.227e-6) < 0.001e-6
        assert abs(m["second_eddy"]["psi"] - (-6.14e-11)) < 0.01e-11
        assert abs(m["intensity_ratio"] / np.exp(np.pi * lam.real / lam.imag) - 1) < 0.01
    c1, c2 = np.array(mo["left"]["centre"]), np.array(mo["left"]["second_eddy"]["centre"])
    assert abs(np.hypot(*c1) / np.hypot(*c2) / np.exp(np.pi / lam.imag) - 1) < 0.01
    fem = load_reference().record["moffatt"]["left"]["psi_max"]
    assert abs(mo["left"]["psi_max"] / fem - 1) < 1e-3
    assert abs(mo["left"]["psi_max"] - LIT["moffatt_eddies"]["first_psi_max"]) < 1e-12


# ------------------------------------------------------------------------------- CLI


def test_cli_lightning_writes_the_fem_keys(tmp_path, capsys):
    """--method lightning writes the FEM record's keys (regularised lid: 1 s)."""
    fem_keys = {
        "scene",
        "psi_min",
        "vortex_centre",
        "psi_argmin",
        "centreline",
        "centreline_extrema",
        "bottom_wall",
        "moffatt",
        "dofs",
        "iterations",
        "residual",
        "timings",
        "versions",
        "git_revision",
        "machine",
        "command",
        "fields",
    }
    out = tmp_path / "ln.json"
    assert (
        main(
            [
                "reference",
                "--method",
                "lightning",
                "--lid",
                "regularised",
                "--grid",
                "11",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    rec = json.loads(out.read_text())
    assert fem_keys <= set(rec) and rec["scene"]["method"] == "lightning"
    assert len(rec["centreline"]["x05"]["u"]) == 101 and len(rec["centreline"]["y05"]["p"]) == 101
    assert set(rec["centreline"]["y05"]) >= {"x", "u", "v", "p"}
    assert len(rec["bottom_wall"]["dpdy"]) == 101 and rec["timings"]["total_s"] > 0
    assert rec["lightning"]["boundary_points"] > 0 and rec["residual"] < 1e-8
    assert abs(rec["psi_min"] - LIT["regularised_lid"]["psi_min"]) < 1e-10
    with np.load(out.with_suffix(".npz")) as z:
        assert z["grid_u"].shape == (11, 11) and np.isfinite(z["grid_p"]).all()
    assert not out.with_suffix(".vtu").exists()
    assert "psi_min = -0.0836659820" in capsys.readouterr().out


@pytest.mark.parametrize(
    "args, name",
    [
        (["--method", "spectral"], "--method"),
        (["--method", "lightning", "--n", "32"], "--n"),
        (["--method", "lightning", "--solver", "direct"], "--solver"),
        (["--method", "lightning", "--corner", "lid"], "--corner"),
        (["--method", "lightning", "--n-poles", "x"], "--n-poles"),
        (["--n-poles", "10"], "--n-poles"),
        (["--method", "lightning", "--grid-only"], "--grid-only"),
    ],
)
def test_cli_bad_input_exit_2_nothing_written(tmp_path, capsys, args, name):
    out = tmp_path / "bad.json"
    assert main(["reference", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and name in err[0] and "Traceback" not in err[0]
    assert list(tmp_path.iterdir()) == []


def test_cli_unreachable_tolerance_exit_3_nothing_written(tmp_path, capsys):
    """2 poles cannot reach a 1e-14 boundary error: a numerical failure (exit 3), one line
    naming --tol, nothing written."""
    out = tmp_path / "miss.json"
    argv = ["reference", "--method", "lightning", "--tol", "1e-14", "--n-poles", "2"]
    assert main([*argv, "--out", str(out)]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--tol" in err[0] and "Traceback" not in err[0]
    assert list(tmp_path.iterdir()) == []


def test_report_jobs_share_one_solution_per_lid(uniform, regularised):
    """The report's lightning and norms jobs read ``_lightning_solution`` (one solve per lid
    per process): the same coefficients, bit for bit, as a solve of its own."""
    from isph_verify.studies import report_producers as rp

    rp._lightning_solution.cache_clear()
    for lid, fresh in (("uniform", uniform), ("regularised", regularised)):
        sol = rp._lightning_solution(lid)
        assert rp._lightning_solution(lid) is sol
        assert (sol.lid, sol.n_poles, sol.degree) == (fresh.lid, fresh.n_poles, fresh.degree)
        assert np.array_equal(sol.coef_f, fresh.coef_f)
        assert np.array_equal(sol.coef_g, fresh.coef_g)
        assert sol.p_mean == fresh.p_mean
    assert rp._lightning_solution.cache_info().misses == 2
    rp._lightning_solution.cache_clear()
