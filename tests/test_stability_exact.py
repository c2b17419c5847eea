"""Exact linear stability of the frozen step (issue 15 part 1, issue 11 class 2).

The failures of issue 11 are reproduced first (they exited 0 with blown-up fields) and must
now be refused (exit 2) before any work; a march at the predicted limit survives; above it a
march that is not refused stops with a NumericalError; predicted and observed (bisected march)
limits agree; on the periodic lattice the whole step spectrum equals the von Neumann symbol.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from isph_verify.cli import main
from isph_verify.errors import InputError, NumericalError
from isph_verify.isph import stability as st
from isph_verify.isph.discretisation import build
from isph_verify.isph.march import march
from isph_verify.isph.solve import discretise, solve
from isph_verify.isph.walls import system_for
from isph_verify.scene import make_scene
from isph_verify.verify import vonneumann as vn

pytestmark = pytest.mark.verification

# issue 11: the report's own march bisection (relative tolerance 0.005) measured 0.50873 at
# N = 10, h = 1.2 dx; the exact limit must lie in its bracket [0.50873 (1 - 0.005), 0.50873].
ISSUE11_OBSERVED = 0.50873
# predicted vs bisected-march limits: a march of 2 x 500 steps detects growth when the
# per-step growth rate |rho - 1| ~ 2 |dC| / C exceeds ~ 1 / 500, i.e. |dC| / C >~ 1e-3
OBSERVED_RTOL = 1e-3


def _run(argv, tmp_path, capsys):
    rc = main(argv + ["--out", str(tmp_path / "r.json")])
    err = capsys.readouterr().err.strip().splitlines()
    return rc, err, sorted(p.name for p in tmp_path.iterdir())


def _limit_in(message: str) -> float:
    return float(re.search(r"C <= ([0-9.eE+-]+)", message).group(1))


def test_issue11_n10_h12_march_refused(tmp_path, capsys):
    """Was: exit 0 with max|v| = 358 (lid speed 1)."""
    rc, err, files = _run(
        [
            "run",
            "--n",
            "10",
            "--h-over-dx",
            "1.2",
            "--mode",
            "march",
            "--courant",
            "0.514",
            "--t-end",
            "3.5",
        ],
        tmp_path,
        capsys,
    )
    assert rc == 2 and len(err) == 1 and files == []
    assert "courant" in err[0] and "0.514" in err[0]
    lim = _limit_in(err[0])
    assert lim < 0.514  # never tells the user to go below a value they are already below
    assert ISSUE11_OBSERVED * (1 - 0.005) <= lim <= ISSUE11_OBSERVED


def _old_prediction(d) -> float:
    """The pre-issue-15 prediction: eigsh on the viscous block from v0 = ones."""
    import scipy.sparse.linalg as spla

    V = d.V[:, : d.nF]
    lam = spla.eigsh(
        V,
        k=1,
        which="LM",
        tol=1e-8,
        return_eigenvectors=False,
        v0=np.ones(V.shape[0]),
        maxiter=20 * V.shape[0],
    )
    return 2.0 / (abs(lam[0]) * d.ps.dx**2)


def test_issue11_n20_old_limit_refused(tmp_path, capsys):
    """Was: at 0.999 of the old prediction a march wrote max|v| = 184, exit 0. The old value
    was wrong mainly because v0 = ones has no component on the antisymmetric eigenvectors:
    eigsh found the largest symmetric eigenvalue (0.3749), not the largest (the viscous block
    alone gives 0.3716 with a generic start vector)."""
    d = build(make_scene(n=20, mode="march"))
    c = 0.999 * _old_prediction(d)
    assert c > 1.005 * st.viscous_courant(d)
    rc, err, files = _run(
        ["run", "--n", "20", "--mode", "march", "--courant", f"{c:.6f}"], tmp_path, capsys
    )
    assert rc == 2 and len(err) == 1 and files == []
    assert _limit_in(err[0]) < c


def test_plan_refuses_and_reports_the_limit(capsys):
    assert (
        main(["plan", "--n", "10", "--h-over-dx", "1.2", "--mode", "march", "--courant", "0.5"])
        == 0
    )
    out = capsys.readouterr().out
    lim = float(re.search(r"largest stable C = ([0-9.]+)", out).group(1))
    assert ISSUE11_OBSERVED * (1 - 0.005) <= lim <= ISSUE11_OBSERVED
    assert (
        main(["plan", "--n", "10", "--h-over-dx", "1.2", "--mode", "march", "--courant", "0.514"])
        == 2
    )


def test_march_at_the_limit_survives():
    """At the reported limit rho = 1 - O(1e-13): the lid-driven march survives 4000 steps
    (the flip mode its first step excites neither grows nor decays, so it never becomes
    steady); at 0.98 of it the march reaches the steady solution of the same dt (the README:
    march and steady agree to 1e-8 at steady_tol 1e-7)."""
    d, system, _ = discretise(make_scene(n=20, mode="march"))
    c = st.max_stable_courant(st.StepOperator(d, system))["max_courant"]
    m = solve(make_scene(n=20, mode="march", courant=c, t_end=4000 * c / 21**2))
    assert m.steps == 4000 and np.isfinite(m.u).all() and np.abs(m.u).max() < 1.0
    assert m.info["stability"]["spectral_radius"] <= 1 + st.RHO_TOL
    c = 0.98 * c
    m = solve(make_scene(n=20, mode="march", courant=c, steady_tol=1e-7))
    assert m.info["converged"]
    s = solve(make_scene(n=20, mode="steady", courant=c))
    assert np.abs(m.u - s.u).max() < 1e-6


def test_march_above_the_limit_stops_with_a_numerical_error():
    """Bypassing the refusal: the growing march stops (NumericalError naming the step and the
    limit) instead of returning a blown-up field."""
    scene = make_scene(n=10, h_over_dx=1.2, mode="march", courant=0.514)
    d, system, _ = discretise(scene)
    with pytest.raises(NumericalError, match=r"diverged at step \d+.*C <= 0\.5085"):
        march(
            d,
            system,
            t_end=50.0,
            steady_tol=0.0,
            stable_courant=lambda: st.predicted_max_courant(d, system),
        )


def test_unconverged_eigensolve_is_not_a_pass(monkeypatch):
    monkeypatch.setattr(st, "ARPACK_MAXITER", 1)
    monkeypatch.setattr(st, "ARPACK_NCV", 4)
    monkeypatch.setattr(st, "POWER_STEPS", 5)
    monkeypatch.setattr(st, "DENSE_MAX", 0)  # the ARPACK path, and no dense fallback
    monkeypatch.setattr(st, "DENSE_FALLBACK_MAX", 0)
    d = build(make_scene(n=10, mode="march", courant=0.2))
    with pytest.raises(NumericalError, match="did not converge"):
        st.check_time_step(d, 0.2)


@pytest.mark.parametrize("h,method", [(1.2, 1), (1.0, 2), (2.5, 3)])
def test_dense_spectrum_equals_arpack(monkeypatch, h, method):
    """The dense path (LAPACK geev on the formed step) and ARPACK (implicitly restarted
    Arnoldi) are independent: their spectral radii at the same C agree to ARPACK_TOL with a
    margin (1e-7); the ARPACK run must have converged for the comparison to mean anything."""
    d, system, _ = discretise(make_scene(n=10, h_over_dx=h, wall_method=method, mode="march"))
    op = st.StepOperator(d, system)
    c = 0.8 * st.viscous_courant(d)
    dense = st.spectral_radius(op, c)
    assert dense["method"] == "dense" and op.size <= st.DENSE_MAX
    monkeypatch.setattr(st, "DENSE_MAX", 0)
    monkeypatch.setattr(st, "DENSE_FALLBACK_MAX", 0)
    arpack = st.spectral_radius(op, c)
    assert arpack["method"] == "arpack" and arpack["converged"]
    assert abs(dense["rho"] - arpack["rho"]) <= 1e-7 * arpack["rho"]
    assert abs(dense["rho_left"] - arpack["rho_left"]) <= 1e-7 * arpack["rho_left"]


@pytest.mark.parametrize("n,h,method", [(10, 1.2, 1), (20, 1.0, 1), (10, 1.0, 2), (10, 1.0, 3)])
def test_predicted_limit_equals_the_observed_one(n, h, method):
    keys = {"n": n, "h_over_dx": h, "wall_method": method, "mode": "march"}
    d, system, _ = discretise(make_scene(**keys))
    c_pred = st.max_stable_courant(st.StepOperator(d, system))["max_courant"]

    def make(c):
        d = build(make_scene(**keys, courant=c))
        return d, system_for(d)

    c_obs = st.observed_max_courant(make, 0.98 * c_pred, 1.02 * c_pred, steps=1000, rtol=2.5e-4)
    assert abs(c_obs / c_pred - 1) <= OBSERVED_RTOL


def test_above_the_limit_refused_below_accepted():
    d, system, _ = discretise(make_scene(n=12, wall_method=2, mode="march"))
    c = st.predicted_max_courant(d, system)
    assert st.check_time_step(d, 0.999 * c, system)["spectral_radius"] <= 1 + st.RHO_TOL
    with pytest.raises(InputError, match="courant") as exc:
        st.check_time_step(d, 1.001 * c, system)
    assert _limit_in(str(exc.value)) < 1.001 * c


@pytest.mark.parametrize("h,eta", [(1.0, 0.1), (1.3, 0.0)])
def test_periodic_step_spectrum_is_the_von_neumann_symbol(h, eta):
    """Taylor-Green (doubly periodic, no walls): every eigenvalue of the dense step matrix
    equals an amplification factor of the symbol (rounding: 1e-12); the ARPACK limit equals
    2 / max |V(k)| (regula falsi bracket 1e-4, but on the periodic set the crossing is the
    transverse branch, exact to rounding)."""
    n, c = 8, 0.3
    keys = {
        "scene": "taylor-green",
        "n": n,
        "h_over_dx": h,
        "eta_over_h": eta,
        "mode": "march",
        "t_end": 0.01,
    }
    d, system, _ = discretise(make_scene(**keys))
    op = st.StepOperator(d, system)
    A = op.linear_operator(c)
    M = np.column_stack([A.matvec(e) for e in np.eye(op.size)])
    ev = np.linalg.eigvals(M)
    assert np.abs(ev.imag).max() < 1e-12
    assert np.abs(np.sort(ev.real) - vn.symbol_spectrum(c, n, "cubic", h, eta)).max() < 1e-12
    keys["n"] = 16
    d, system, _ = discretise(make_scene(**keys))
    c_arpack = st.max_stable_courant(st.StepOperator(d, system))["max_courant"]
    c_symbol = vn.symbol_limit("cubic", h, eta, n=16)["max_courant"]
    assert abs(c_arpack / c_symbol - 1) < 1e-4
    # ARPACK's left-end radius at one C against the symbol's most negative factor
    r = st.spectral_radius(st.StepOperator(d, system), 0.9 * c_symbol)
    kx, ky = vn.periodic_wavenumbers(16)
    a = vn.amplification(0.9 * c_symbol, kx, ky, "cubic", h, eta)
    assert abs(r["rho_left"] - abs(a["transverse"].min())) < 1e-8
    assert abs(r["rho"] - 1.0) < 1e-8  # the uniform velocity: neutral on a periodic set


def test_projection_never_amplifies_at_the_default_regularisation():
    """0 <= rho |g|^2 / |L| <= 2 (|longitudinal| <= |transverse|) for every kernel and h/dx at
    eta <= 0.1 h, so the periodic limit is 2 / max |V|; at eta = h and h = 2 dx (wendland2)
    it exceeds 2 and no C is stable (verify/vonneumann.py)."""
    k = np.linspace(0.0, np.pi, 65)
    kx, ky = np.meshgrid(k, k, indexing="ij")
    for kernel in ("cubic", "quintic", "wendland2"):
        for h in (0.8, 1.0, 1.5, 2.5):
            for eta in (0.0, 0.1):
                pf = vn.symbols(kx, ky, kernel, h, eta)["projection_factor"]
                assert pf.min() >= -1e-14 and pf.max() <= 2.0
                lim = vn.symbol_limit(kernel, h, eta, grid=65)
                assert lim["max_courant"] == lim["viscous_courant"]
    assert vn.symbol_limit("wendland2", 2.0, 1.0, grid=65)["max_courant"] == 0.0


def _grows(keys: dict, courant: float, steps: int = 600) -> bool:
    """The homogeneous march (lid at rest) from a seeded random field grows over its second
    half: an observation independent of the eigen-solvers."""
    d, system, _ = discretise(make_scene(**keys, mode="march", courant=courant))
    d.u_b[:] = 0.0
    u0 = np.random.default_rng(3).standard_normal((d.nF, 2))
    half = march(d, system, t_end=(steps // 2) * d.dt, steady_tol=0.0, u0=u0)
    full = march(d, system, t_end=(steps // 2) * d.dt, steady_tol=0.0, u0=half.u, p0=half.p)
    return bool(np.linalg.norm(full.u) > np.linalg.norm(half.u))


@pytest.mark.verification
def test_jittered_paper_operators_amplify_as_the_step_vanishes():
    """The paper's operators on a jittered set (N = 20, jitter 0.2, h = 1.2 dx): the step
    amplifies as C -> 0 (rho = 1.008 at C = 1e-3 x the viscous limit, measured), so the stable
    set is a window [min_courant, max_courant], not [0, max_courant]. Checked by marching: a
    C well below the window's lower end grows, one inside the window decays."""
    keys = {"n": 20, "arrangement": "jittered", "jitter": 0.2, "h_over_dx": 1.2, "seed": 0}
    d, system, _ = discretise(make_scene(**keys, mode="march"))
    lim = st.max_stable_courant(st.StepOperator(d, system))
    assert not lim["stable_to_zero"] and lim["rho_small_courant"] > 1.0 + 1e-3
    assert 0.0 < lim["min_courant"] < 0.5 * lim["max_courant"]
    assert _grows(keys, lim["min_courant"] / 4)
    assert not _grows(keys, 0.5 * lim["max_courant"])


def test_lattice_limits_are_stable_to_zero():
    """On the lattice the stable set reaches C -> 0 (rho <= 1 at 1e-3 x the viscous limit)."""
    d, system, _ = discretise(make_scene(n=10, h_over_dx=1.2, mode="march"))
    lim = st.max_stable_courant(st.StepOperator(d, system))
    assert lim["stable_to_zero"] and lim["min_courant"] == 0.0
    assert lim["rho_small_courant"] <= 1.0 + st.RHO_TOL
