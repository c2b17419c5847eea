"""The report on the study engine (issue 12): every job a content-hashed, atomic, resumable
case; reused on the second run; resumed after SIGKILL without --fresh; the same bits from
two worker processes as from the serial executor; `report --external`; converge's
uncertainty keys on the engine."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from isph_verify.cli import main
from isph_verify.report import profiles
from isph_verify.report.pipeline import numbers, plan_cases, run_jobs
from isph_verify.studies import store
from isph_verify.studies.executors import THREAD_VARS, Processes

ROOT = Path(__file__).resolve().parents[1]


def committed(folder: Path) -> list[Path]:
    """Result files renamed into place (not failure records, not temp files)."""
    return sorted(p for p in folder.glob("*.json") if not p.name.endswith(".failed.json"))


PIPELINE = (
    "import sys; from isph_verify.report import profiles; "
    "from isph_verify.report.pipeline import run_jobs; "
    "r = run_jobs(profiles.profile_jobs('test'), sys.argv[1], quiet=True); "
    "print(r.study.line)"
)


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    """The test profile's jobs run once, cold, by the serial executor, in a fresh process
    with one BLAS thread (as the command line sets it); the HTML is test_report.py's."""
    folder = tmp_path_factory.mktemp("engine")
    proc = subprocess.run(
        [sys.executable, "-c", PIPELINE, str(folder / "results")],
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT), **dict.fromkeys(THREAD_VARS, "1")},
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    n = len({c.key for _, c, _ in plan_cases(profiles.profile_jobs("test"))})
    assert f"{n} cases: {n} computed, 0 reused, 0 failed" in proc.stdout
    return folder, {"results": str(folder / "results"), "computed": n, "failed": 0}


def test_every_job_is_an_engine_case_and_reused(serial):
    """All result files carry the engine's stamp with the full key; running the report's
    jobs again computes nothing (the canary recomputes one case and finds it equal)."""
    folder, res = serial
    jobs = profiles.profile_jobs("test")
    assert res["computed"] == len(committed(folder / "results"))
    for p in committed(folder / "results"):
        st = json.loads(p.read_text())["engine"]
        assert st["name"] == store.ENGINE and p.name == f"{st['producer']}-{st['key'][:16]}.json"
    again = run_jobs(jobs, folder / "results", quiet=True)
    assert again.study.count("computed") == 0 and again.study.count("reused") == res["computed"]
    assert all(e.status == "cached" for e in again.entries) and len(again.entries) == len(jobs)
    assert again.study.canary["status"] == "match"


def test_jobs2_bit_identical_to_serial(serial, tmp_path):
    """Every number of every result file (timings and provenance aside) is the same double
    from two worker processes as from the serial executor. The disorder cost
    rows are measured costs: excluded (volatile)."""
    folder, _ = serial
    ex = Processes(2)
    try:
        par = run_jobs(profiles.profile_jobs("test"), tmp_path / "r2", quiet=True, executor=ex)
    finally:
        ex.close()
    assert all(e.status == "computed" for e in par.entries)
    ser = {p.name: json.loads(p.read_text()) for p in committed(folder / "results")}
    from isph_verify.studies.cases import get_producer

    volatile = {e.job.producer for e in par.entries if get_producer(e.job.producer).volatile}
    assert volatile == {"disorder_cost"}  # the only measured-cost producer the test profile runs
    compared = 0
    for e in par.entries:
        if e.job.producer in volatile:  # measured costs (bench timings, trade's cost rows)
            continue
        a, b = numbers(ser[e.path.name]), numbers(e.record)
        assert a.shape == b.shape and a.size > 0, e.path.name
        assert np.array_equal(a, b), e.path.name  # bit for bit, not a tolerance
        za = store.load_arrays(folder / "results", ser[e.path.name])
        zb = store.load_arrays(e.path.parent, e.record)
        assert za.keys() == zb.keys() and all(np.array_equal(za[k], zb[k]) for k in za)
        compared += 1
    assert compared == len({e.path.name for e in par.entries if e.job.producer not in volatile})


# the kill test runs the report's pipeline on its cheaper jobs (the mechanism is the same for
# every producer; the expensive ones would only make the test slower)
CHEAP = ("run", "taylor", "converge", "stability", "edges", "shipped", "reference")
KILL_PIPELINE = PIPELINE.replace(
    "profiles.profile_jobs('test')",
    f"[j for j in profiles.profile_jobs('test') if j.producer in {CHEAP!r}]",
)


def test_sigkill_mid_report_resumes_without_fresh(tmp_path):
    """SIGKILL once 3 results are committed: the rerun (no --fresh) reuses every committed
    file, computes only the rest, and nothing is corrupt or left half written."""
    res = tmp_path / "results"
    jobs = [j for j in profiles.profile_jobs("test") if j.producer in CHEAP]
    total = len({c.key for _, c, _ in plan_cases(jobs)})
    proc = subprocess.Popen(
        [sys.executable, "-c", KILL_PIPELINE, str(res)],
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if res.is_dir() and len(committed(res)) >= 3:
            break
        time.sleep(0.01)
    assert proc.poll() is None, "the pipeline finished before the kill"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    before = {p.name: p.stat().st_mtime_ns for p in committed(res)}
    assert 3 <= len(before) < total  # killed mid-report
    again = run_jobs(jobs, res, quiet=True, canary=False)
    st = again.study
    assert st.failed == 0 and st.count("reused") == len(before)
    assert st.count("computed") == total - len(before)
    for name, mtime in before.items():  # reused, not rewritten
        assert (res / name).stat().st_mtime_ns == mtime
    assert not list(res.glob(".*.tmp"))


def _csv(path: Path, n: int) -> None:
    from isph_verify.isph.solve import solve
    from isph_verify.scene import make_scene

    sol = solve(make_scene(n=n))
    d = sol.d
    x = d.ps.x[: d.nF]
    np.savetxt(
        path,
        np.column_stack([x[:, 0], x[:, 1], sol.u[:, 0], sol.u[:, 1], sol.p[: d.nF]]),
        delimiter=",",
        header="x,y,u,v,p",
        comments="",
    )


def test_report_external_section_matches_compare(tmp_path, capsys):
    """`report --external` with two small CSVs: the section's job holds the numbers
    `isph-verify compare` writes for the same files (same code path), and the section shows
    them; the record is keyed by the files' contents."""
    from isph_verify.report.build import external_job
    from isph_verify.report.sections import external

    a, b, c = tmp_path / "a16.csv", tmp_path / "b20.csv", tmp_path / "c24.csv"
    for path, n in ((a, 16), (b, 20), (c, 24)):
        _csv(path, n)
    assert main(["compare", str(a), str(b), str(c), "--out", str(tmp_path / "c.json")]) == 0
    capsys.readouterr()
    ref = json.loads((tmp_path / "c.json").read_text())
    results = run_jobs([external_job([a, b, c])], tmp_path / "res", quiet=True)
    [e] = results.entries
    assert e.status == "computed"
    for mine, theirs in zip(e.record["files"], ref["files"]):
        assert mine["spacing"] == theirs["spacing"] and mine["errors"] == theirs["errors"]
    assert e.record["orders"]["field_u"]["order"] == ref["orders"]["field_u"]["order"]
    checks = []
    sec = external.build(results, checks)
    tables = [blk for blk in sec.blocks if blk["kind"] == "table"]
    assert tables[0]["rows"][0][0] == "a16.csv" and len(tables[0]["rows"]) == 3
    assert any(blk["kind"] == "figure" for blk in sec.blocks)
    # moving the file does not change its key (content-addressed)
    moved = tmp_path / "moved.csv"
    moved.write_bytes(a.read_bytes())
    again = run_jobs([external_job([moved, b, c])], tmp_path / "res", quiet=True)
    assert again.entries[0].status == "cached"


def test_converge_on_the_engine_new_keys(tmp_path, capsys):
    """`converge --jobs 2`: the levels are engine cases; the record keeps rows and rates and
    adds the orders with 95 % bands and the Eca & Hoekstra uncertainty (5 levels) and the
    Celik GCI. The band's order is the same least-squares slope as rates' (two
    implementations: numpy.polyfit and the regression of uncertainty.order_band)."""
    out = tmp_path / "c.json"
    args = [
        "converge",
        "--sizes",
        "6",
        "8",
        "10",
        "12",
        "14",
        "--reference-n",
        "16",
        "--out",
        str(out),
        "--quiet",
    ]
    assert main(args + ["--jobs", "2"]) == 0
    rec = json.loads(out.read_text())
    assert {"rows", "rates", "reference", "metric", "uncertainty", "celik_gci"} <= set(rec)
    for c in ("u", "v"):
        u = rec["uncertainty"][c]
        assert u["order"] == pytest.approx(rec["rates"][c]["order"], rel=1e-10)
        assert u["band"][0] < u["order"] < u["band"][1] and u["lsq_gci"] is not None
        g = rec["celik_gci"][c]
        assert g["phi"] == [r[f"rms_{c}"] for r in rec["rows"][-3:]][::-1]
    # serial, reusing the cases: the same rows bit for bit, nothing recomputed
    out2 = tmp_path / "c2.json"
    assert (
        main(args[:-3] + ["--out", str(out2), "--results", str(tmp_path / "c_results"), "--quiet"])
        == 0
    )
    rec2 = json.loads(out2.read_text())
    assert rec2["study"]["line"] == "6 cases: 0 computed, 6 reused, 0 failed"
    assert [r["rms_u"] for r in rec2["rows"]] == [r["rms_u"] for r in rec["rows"]]
    # the library path (every level in this process) gives the same numbers
    from isph_verify.scene import make_scene
    from isph_verify.verify.table1 import convergence_study

    lib = convergence_study(make_scene(), [6, 8, 10, 12, 14], 16)
    # (this process's BLAS may use other threads than the workers: last bits only)
    assert [r["rms_v"] for r in lib["rows"]] == pytest.approx(
        [r["rms_v"] for r in rec["rows"]], rel=1e-12
    )
