"""The trade study and the advisor (issue 13): law fits, Pareto fronts, the JSON layout, the
engine's reuse on rerun, and advice that meets its target when run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isph_verify.cli import main
from isph_verify.errors import InputError
from isph_verify.studies import advise as adv
from isph_verify.studies import trade


def test_offset_power_fit_recovers_known_exponent():
    # noise-free t = 0.05 + 2e-6 N^2.1: the least-squares fit must return it to rounding
    n = np.array([50, 70, 100, 140, 200, 400, 1000], float)
    f = trade.fit_offset_power(n, 0.05 + 2e-6 * n**2.1)
    assert f["exponent"] == pytest.approx(2.1, abs=1e-6)
    assert f["offset"] == pytest.approx(0.05, rel=1e-5)
    assert f["constant"] == pytest.approx(2e-6, rel=1e-4)
    assert f["residual"] < 1e-8


def test_offset_power_fit_ignores_small_n_and_reports_stderr():
    # N = 25 is below the fit range: a wild value there must not move the fit
    rng = np.random.default_rng(0)
    n = np.array([25, 50, 70, 100, 140, 200, 280, 400], float)
    t = 0.02 + 1e-5 * n**2.0
    t *= 1 + 0.02 * rng.standard_normal(len(n))  # 2 % timing noise
    t[0] = 100.0
    f = trade.fit_offset_power(n, t)
    assert f["n_range"] == [50.0, 400.0]
    # 2 % noise on 7 points: the exponent within a few standard errors of 2
    assert abs(f["exponent"] - 2.0) < 4 * f["exponent_stderr"] + 0.02
    assert 0 < f["exponent_stderr"] < 0.2


def test_error_law_known_order():
    n = np.array([25, 50, 100, 200, 400])
    dx = 1.0 / (n + 1.0)
    law = trade.fit_error_law(n, 0.3 * dx**1.5)
    assert law["error_order"] == pytest.approx(1.5, abs=1e-10)
    assert law["error_constant"] == pytest.approx(0.3, rel=1e-9)
    assert law["n_range"] == [50.0, 400.0]
    # the smallest N meeting a target inverts the law: e(N) = target
    nn = trade.n_for_error(law, 1e-4)
    assert 0.3 * (1 / (nn + 1)) ** 1.5 == pytest.approx(1e-4, rel=1e-9)


def test_pareto_front():
    assert trade.pareto_front([1, 2, 3, 4], [5, 3, 4, 1]) == [0, 1, 3]
    # a NaN error is never on the front, and an equal-cost worse point is dominated
    assert trade.pareto_front([1, 1, 2, 3], [2, 1, float("nan"), 0.5]) == [1, 3]


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    folder = tmp_path_factory.mktemp("trade")
    rec, res = trade.run_trade("test", folder / "cases")
    assert res.failed == 0 and res.count("computed") == len(res.results)
    again, res2 = trade.run_trade("test", folder / "cases")
    return folder, rec, res2, again


def test_rerun_reuses_every_case(study):
    _, rec, res2, again = study
    assert res2.count("reused") == len(res2.results) and res2.count("computed") == 0
    assert res2.canary is not None and res2.canary["status"] == "match"
    assert [r["errors"] for r in again["rows"]] == [r["errors"] for r in rec["rows"]]


def test_json_keys(study):
    from isph_verify.scene import make_scene

    _, rec, _, _ = study
    assert {"rows", "pareto", "laws"} <= set(rec)
    for r in rec["rows"]:
        assert set(r["cost"]) >= {
            "time_s",
            "process_s",
            "peak_rss_gb",
            "particles",
            "nnz",
            "iterations",
        }
        assert "field_u@0.1" in r["errors"] and "field_u@0.1:interior" in r["errors"]
        assert make_scene(**r["config"]).keys()["n"] == r["config"]["n"]  # run accepts it
        assert 0.01 < r["cost"]["peak_rss_gb"] < 10
    for fr in rec["pareto"].values():
        assert set(fr) == {"time", "memory"} and fr["time"]
    law = rec["laws"][0]
    assert set(law) >= {
        "family",
        "error_order",
        "error_order_stderr",
        "error_constant",
        "n_range",
        "time_exponent",
        "time_constant",
        "memory_exponent",
        "memory_constant",
        "fit_residual",
    }


@pytest.mark.verification
def test_centreline_order_first_with_copy_dummies(study):
    # the README's measurement: first order against the FEM for Method 1 with copied dummies
    _, rec, _, _ = study
    law = next(
        la
        for la in rec["laws"]
        if la["family"] == "cubic h=1dx M1 copy" and la["metric"] == "centreline_u"
    )
    assert 0.85 < law["error_order"] < 1.2


def _achieved(config: dict) -> float:
    from isph_verify.fields import centreline_record
    from isph_verify.isph.solve import solve
    from isph_verify.references import solve_reference
    from isph_verify.scene import make_scene
    from isph_verify.verify.metrics import evaluate_metrics

    sol = solve(make_scene(**config))
    d = sol.d
    parts = {"x": d.ps.x[: d.nF], "u": sol.u[:, 0], "v": sol.u[:, 1], "h": 0.0}
    return evaluate_metrics(
        ["centreline_u"], parts, centreline_record(sol.evaluate), solve_reference("fem-cached")
    )["centreline_u"]


@pytest.mark.verification
@pytest.mark.parametrize("target", [0.03, 0.02, 0.012])
def test_advice_meets_target(study, target):
    _, rec, _, _ = study
    a = adv.advise(rec, target, "centreline_u")
    assert a["reachable"] and a["basis"] in adv.BASIS
    achieved = _achieved(a["config"])
    if a["basis"] == "measured":
        assert achieved == pytest.approx(a["expected"]["error"], rel=1e-9)
        assert achieved <= target
    else:
        # extrapolated from N <= 28: the law's own misfit (max log residual) bounds the miss
        assert achieved <= target * math.exp(2 * a["law"]["fit_residual"]) * 1.02


def test_advice_config_runs_as_toml(study, tmp_path, monkeypatch):
    _, rec, _, _ = study
    a = adv.advise(rec, 0.03, "centreline_u")
    scene = tmp_path / "advice.toml"
    scene.write_text(adv.to_toml(a["config"]))
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(scene), "--out", str(tmp_path / "r.json")]) == 0
    assert (tmp_path / "r.json").is_file()


def test_advice_out_of_reach_and_budget(study):
    _, rec, _, _ = study
    a = adv.advise(rec, 1e-9, "centreline_u")
    assert not a["reachable"] and "out of reach" in a["statement"]
    assert a["config"]["n"] <= trade.N_MAX
    with pytest.raises(InputError, match="--budget-s"):  # no configuration runs in 1 us
        adv.advise(rec, 0.012, "centreline_u", budget_s=1e-6)
    alts = adv.advise(rec, 0.02, "centreline_u")["alternatives"]
    assert all(x["family"] != adv.advise(rec, 0.02)["family"] for x in alts)
    with pytest.raises(InputError, match="--metric"):
        adv.advise(rec, 0.02, "field_u@0.33")


def test_trade_and_advise_cli(study, tmp_path, monkeypatch, capsys):
    import json

    from isph_verify.provenance import write_json

    _, rec, _, _ = study
    write_json(tmp_path / "t.json", trade.nan_to_null(rec))
    monkeypatch.chdir(tmp_path)
    assert main(["advise", "--target-error", "0.02", "--trade", "t.json", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"target", "metric", "config", "expected", "basis", "reachable", "alternatives"} <= set(
        out
    )
    assert set(out["expected"]) == {"error", "time_s", "peak_rss_gb"}


def test_other_scenes_are_their_own_families(study):
    """The channel rows are judged against the exact Poiseuille profile, form their own
    family and front, and never answer a question about the cavity."""
    _, rec, _, _ = study
    chan = [r for r in rec["rows"] if r["config"]["scene"] == "channel"]
    assert [r["config"]["n"] for r in chan] == list(trade.PROFILES["test"]["scenes"]["channel"][1])
    assert all(r["reference"]["name"] == "exact" for r in chan)
    assert set(rec["pareto_scenes"]) == {"channel"}
    cavity_rows = set(rec["pareto"]["centreline_u"]["time"])
    assert not cavity_rows & {rec["rows"].index(r) for r in chan}
    a = adv.advise(rec, 0.03, "field_u", scene="channel")
    assert a["config"]["scene"] == "channel" and "channel" in a["family"]
    assert adv.advise(rec, 0.03, "field_u")["config"]["scene"] == "cavity"
    with pytest.raises(InputError, match="--scene"):
        adv.advise(rec, 0.03, "field_u", scene="hydrostatic")


@pytest.mark.verification
def test_channel_at_h_equal_dx_does_not_converge_to_the_exact_profile(study):
    """At h = dx the SPH channel is 1 / lambda_V times Poiseuille at every particle (README),
    so its error against the exact profile is the constant (1 - 1 / lambda_V) RMS(u_exact):
    no order. lambda_V at eta = 0.1 h is the lattice sum of ``isph-verify taylor`` (1.00383;
    the paper's 1.012227083 is its eta = 0 value), an independent computation."""
    from isph_verify.isph.discretisation import build
    from isph_verify.scene import make_scene
    from isph_verify.scenes import SCENES
    from isph_verify.verify.taylor import taylor_record

    _, rec, _, _ = study
    lam = taylor_record("cubic", 1.0, eta_over_h=0.1)["laplacian_factor"]
    rows = [r for r in rec["rows"] if r["config"]["scene"] == "channel"]
    assert rows
    for r in rows:
        scene = make_scene(**r["config"])
        d = build(scene)
        u = SCENES.get("channel").exact(scene).evaluate(d.ps.x[: d.nF])[0]
        rms = float(np.sqrt(np.mean(np.asarray(u) ** 2)))
        # 1e-6: the steady solve's Krylov tolerance, far below the 0.4 % being checked
        assert r["errors"]["field_u"] / rms == pytest.approx(1.0 - 1.0 / lam, rel=1e-6)


def test_a_case_after_a_larger_one_measures_its_own_memory():
    """In one process (the serial executor) a small case run after a large one must not read
    the large one's freed heap as its own peak. Measured (cavity, h = dx): N = 300 peaks at
    0.30 GB from a 0.09 GB baseline; the N = 10 case after it starts at 0.097 GB when the freed
    heap is returned first and at 0.229 GB when it is not (0.63 of the large case's growth)."""

    def cost(n):
        keys = {**trade.FAMILIES[0], **trade.VARIANTS["uniform"], "n": n, "mode": "steady"}
        return trade.trade_case({"scene_keys": keys, "reference": trade.reference_for(keys)})

    big = cost(300).record["timings"]
    small = cost(10).record["timings"]
    if (
        "clear_refs" not in small["peak_rss_method"]
        or "malloc_trim" not in small["peak_rss_method"]
    ):
        pytest.skip("no per-case peak reset or malloc_trim on this platform")
    grown = big["peak_rss_gb"] - big["rss_baseline_gb"]
    assert grown > 0.1  # the large case did allocate
    # back near the interpreter: within a quarter of the large case's growth (0.06 measured,
    # 0.63 without the release)
    assert small["rss_baseline_gb"] < big["rss_baseline_gb"] + 0.25 * grown
    assert small["peak_rss_gb"] < big["rss_baseline_gb"] + 0.25 * grown


def test_advice_never_offers_a_measured_miss():
    """A law fitted to a curve whose largest N lies above it (e.g. flattening) may predict a
    measured N meets the target when that run missed: the advice must move to a larger N
    (the law's order from the missed run), never return the miss as "measured" (seen on the
    full study: quintic h = 1.5 dx mirror, N = 70 advised for 1e-3 with its measured 1.12e-3)."""
    law = {
        "family": "cubic h=1dx M1 copy",
        "keys": {**trade.FAMILIES[0], **trade.VARIANTS["uniform"]},
        "error_order": 1.0,
        "error_order_stderr": 0.05,
        "error_constant": 0.1,
        "time_offset": 0.0,
        "time_constant": 1e-5,
        "time_exponent": 2.0,
        "memory_offset": 0.1,
        "memory_constant": 1e-8,
        "memory_exponent": 2.0,
        # the law says e(99) = 1e-3 exactly; the run at N = 99 measured 1.5e-3
        "measured": [
            {"n": 49, "error": 2e-3, "time_s": 0.03, "peak_rss_gb": 0.1},
            {"n": 99, "error": 1.5e-3, "time_s": 0.1, "peak_rss_gb": 0.1},
        ],
    }
    o = adv._option(law, 1.1e-3)
    assert o["basis"] == "predicted" and o["expected"]["error"] <= 1.1e-3
    # first order from (99, 1.5e-3): (100) (1.5 / 1.1) - 1 = 135.4 -> 136
    assert o["n"] == 136
    assert o["expected"]["error"] == pytest.approx(1.5e-3 * 100 / 137, rel=1e-12)
