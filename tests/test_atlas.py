"""The stability atlas (issue 15 part 2): classification, the claims it makes, its CLI."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from isph_verify.cli import main
from isph_verify.isph.solve import solve
from isph_verify.scene import make_scene
from isph_verify.studies import atlas

pytestmark = pytest.mark.verification

_BASE = {}


def _base_u():
    if "u" not in _BASE:
        _BASE["u"] = solve(make_scene(n=6, mode="steady")).u
    return _BASE["u"]


@settings(max_examples=12, deadline=None)
@given(log_u=st.floats(-6.0, 6.0), log_re=st.floats(-9.0, 0.0))
def test_scale_invariance(log_u, log_re):
    """Zero-Reynolds frozen scheme: u / U does not depend on U or Re. The steady system is
    linear in the lid velocity, so the only difference is rounding of a direct solve
    (condition ~1e4 at N = 6: 1e-10 leaves a margin of 1e2 over 1e-12)."""
    U, Re = 10.0**log_u, 10.0**log_re
    sol = solve(make_scene(n=6, mode="steady", lid_speed=U, reynolds=Re))
    assert np.abs(sol.u / U - _base_u()).max() <= 1e-10


def test_tolerance_feeds_the_velocity_error():
    """GMRES tolerance -> velocity error: the true residual is below the solver's
    (preconditioned) stopping test, and the velocity error falls with tol and stays below
    it (measured: error / tol between 1e-3 and 0.15 at N = 20)."""
    rec = atlas.atlas_point({"group": "health", "n": 20, "wall_method": 1}).record
    assert rec["outcome"] == "works" and rec["gauge"] == "pin"
    assert rec["source_compatibility"] < 1e-12  # compatible: sums to rounding
    assert rec["direct_true_residual"] < 1e-12
    scan = rec["tolerance_scan"]
    errs = [r["velocity_error"] for r in scan]
    assert all(r["velocity_error"] <= r["tol"] for r in scan)
    assert all(b < a for a, b in itertools.pairwise(errs))
    assert all(r["true_residual"] <= r["tol"] for r in scan)


def test_march_above_the_limit_is_classified_refused():
    rec = atlas.atlas_point({"group": "courant", "n": 20, "courant": 0.5, "mode": "march"}).record
    assert rec["outcome"] == "refused" and "stable limit" in rec["message"]


def test_jitter_points_follow_the_solver():
    """The solver supports disordered sets, so a jitter point is classified like any other
    (no special case in the atlas), with a finite error that grows with the jitter at fixed
    N for the paper's operators (measured at N = 10: the centreline error rises with jitter)."""
    a = atlas.atlas_point({"group": "jitter", "n": 10, "jitter": 0.1}).record
    b = atlas.atlas_point({"group": "jitter", "n": 10, "jitter": 0.3}).record
    for rec in (a, b):
        assert rec["outcome"] in ("works", "degrades") and np.isfinite(rec["error"])
    assert b["error"] > a["error"]


def test_non_finite_never_silent(monkeypatch):
    monkeypatch.setattr(atlas, "_point", lambda params: {"error": float("nan")})
    rec = atlas.atlas_point({"group": "n", "n": 5}).record
    assert rec["outcome"] == "fails" and "non-finite" in rec["message"]
    json.dumps(rec, allow_nan=False)  # writable by the strict writers


def test_small_c_moves_the_steady_state():
    """Issue 15: the velocity next to the lid corners changes by about 0.18 between C = 0.25
    and 0.1 (the steady state depends on dt through the PPE stabilisation dt (L - D G))."""
    a = atlas.atlas_point({"group": "courant", "n": 20, "courant": 0.25}).record
    b = atlas.atlas_point({"group": "courant", "n": 20, "courant": 0.1}).record
    assert abs(b["corner_velocity"] - a["corner_velocity"] - 0.18) < 0.02


def test_atlas_cli_test_profile(tmp_path, capsys):
    out = tmp_path / "a.json"
    assert main(["atlas", "--profile", "test", "--out", str(out), "--quiet"]) == 0
    rec = json.loads(out.read_text())
    assert sum(rec["counts"].values()) == len(rec["points"]) == 4
    assert all(p["outcome"] in ("works", "degrades", "refused", "fails") for p in rec["points"])
    assert (tmp_path / "a_results").is_dir()


def test_ppe_condition_is_exact_when_small_and_reproducible_when_estimated():
    from isph_verify.isph.walls import system_for

    sol = solve(make_scene(n=8))
    system = system_for(sol.d)
    A = system.A.toarray()
    A[system.gauge] = 0.0
    A[system.gauge, system.gauge] = 1.0  # the pinned row P_g = 0
    assert atlas._condition(sol) == pytest.approx(np.linalg.cond(A, 1), rel=1e-10)
    big = solve(make_scene(n=48))
    assert system_for(big.d).A.shape[0] > atlas.CONDITION_EXACT_MAX
    np.random.seed(1)
    expected_next = np.random.random()
    np.random.seed(1)
    first = atlas._condition(big)
    # the estimate draws from numpy's global generator: seeded for the call, then restored
    assert np.random.random() == expected_next
    np.random.seed(2)
    assert atlas._condition(big) == first
    assert np.isfinite(first) and first > 1.0
