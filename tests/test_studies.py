"""The study engine: keys, atomic result pairs, reuse, canary, failures, executors, faults.

Bit-identity across executors is asserted exactly (``==`` on the JSON numbers, ``array_equal``
on the NPZ arrays): the cases are deterministic and run with one BLAS thread everywhere, so any
difference at all is a bug. Fault tests kill the sweep with SIGKILL and check that the rerun
recomputes only what had not finished.
"""

import hashlib
import io
import json
import os
import random
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import _study_producers as tp
import numpy as np
import pytest

from isph_verify.cli import main
from isph_verify.errors import InputError
from isph_verify.studies import store
from isph_verify.studies.cases import NUMERICS_VERSION, PRODUCERS, make_case
from isph_verify.studies.engine import (
    compare_records,
    run_study,
    strip_volatile,
    write_summary,
)
from isph_verify.studies.executors import Dask, Processes, Serial, make_executor
from isph_verify.studies.studyfile import study_cases

ROOT = Path(__file__).resolve().parents[1]
TESTS = Path(__file__).resolve().parent

try:
    import distributed  # noqa: F401

    HAVE_DASK = True
except ImportError:
    HAVE_DASK = False
needs_dask = pytest.mark.skipif(not HAVE_DASK, reason="dask.distributed is not installed")


def squares(*xs, **extra):
    return [make_case("t_square", {"x": x, **extra}) for x in xs]


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), str(TESTS)])
    return env


def _sweep(*args, **kw):
    return subprocess.run(
        [sys.executable, "-m", "isph_verify.cli", "sweep", *map(str, args)],
        env=_env(),
        capture_output=True,
        text=True,
        check=False,
        **kw,
    )


# -- keys ------------------------------------------------------------------------------------


def test_key_hashes_defaults_filled_scene_never_paths():
    a = make_case("run", {"n": 10})
    b = make_case("run", {"n": 10, "h_over_dx": 1, "wall_method": 1.0})  # same scene
    assert a.key == b.key and len(a.key) == 64
    assert make_case("run", {"n": 11}).key != a.key
    # the documented recipe, recomputed here from the scene's own as_dict()
    from isph_verify.scene import make_scene

    canon = make_scene(n=10).as_dict()
    canon.pop("out")
    text = json.dumps(
        {
            "producer": "run",
            "producer_version": PRODUCERS["run"].version,
            "params": canon,
            "numerics_version": NUMERICS_VERSION,
        },
        sort_keys=True,
        separators=(",", ":"),
    )
    assert a.key == hashlib.sha256(text.encode()).hexdigest()
    with pytest.raises(InputError, match="^out: not a study parameter"):
        make_case("run", {"n": 10, "out": "x.json"})


# -- store -----------------------------------------------------------------------------------


@pytest.mark.parametrize("token", ["NaN", "Infinity", "-Infinity"])
def test_strict_reader_rejects_nonfinite_tokens(token):
    with pytest.raises(ValueError, match="non-finite"):
        store.strict_loads('{"a": [1.0, ' + token + "]}")


def _corrupt(kind, folder, case, other):
    j, z = store.json_path(folder, case), store.npz_path(folder, case)
    if kind == "truncated":
        j.write_text(j.read_text()[: len(j.read_text()) // 2])
    elif kind == "nan":
        rec = json.loads(j.read_text())
        rec["y"] = float("nan")
        j.write_text(json.dumps(rec))  # allow_nan: writes the NaN token
    elif kind == "wrong_key":
        j.write_text(store.json_path(folder, other).read_text())
    elif kind == "npz_hash":
        b = bytearray(z.read_bytes())
        b[-30] ^= 0xFF
        z.write_bytes(bytes(b))
    elif kind == "npz_missing":
        z.unlink()
    elif kind == "no_stamp":
        rec = json.loads(j.read_text())
        del rec["engine"]
        j.write_text(json.dumps(rec))


@pytest.mark.parametrize(
    "kind", ["truncated", "nan", "wrong_key", "npz_hash", "npz_missing", "no_stamp"]
)
def test_corrupt_result_is_detected_and_recomputed(tmp_path, kind):
    cases = squares(1, 2, 3)
    assert run_study(cases, tmp_path, quiet=True).line == "3 cases: 3 computed, 0 reused, 0 failed"
    _corrupt(kind, tmp_path, cases[1], cases[2])
    assert store.check_case(tmp_path, cases[1]).status == "corrupt"
    err = io.StringIO()
    res = run_study(cases, tmp_path, stream=err, canary=False)
    assert res.line == "3 cases: 1 computed, 2 reused, 0 failed"
    assert f"{cases[1].stem}.json is corrupt" in err.getvalue()
    assert store.check_case(tmp_path, cases[1]).status == "done"
    rec = store.check_case(tmp_path, cases[1]).record
    assert rec["y"] == 4.0 and store.load_arrays(tmp_path, rec)["a"].tolist() == [0.0, 2.0, 4.0]


def test_write_order_npz_renamed_before_json(tmp_path, monkeypatch):
    """A kill between the two renames leaves an NPZ without its JSON: the case is missing."""
    case = squares(2)[0]
    real = os.replace
    calls = []

    def replace(src, dst):
        calls.append(Path(dst).suffix)
        if Path(dst).suffix == ".json":
            raise KeyboardInterrupt  # the kill, just before the commit
        real(src, dst)

    monkeypatch.setattr(store.os, "replace", replace)
    with pytest.raises(KeyboardInterrupt):
        run_study([case], tmp_path, quiet=True)
    assert calls == [".npz", ".json"]
    assert store.check_case(tmp_path, case).status == "missing"
    assert not list(tmp_path.glob(".*.tmp"))  # temp files cleaned up


# -- reuse, canary, failures -----------------------------------------------------------------


def test_rerun_reuses_and_recomputes_only_new_cases(tmp_path):
    cases = squares(1, 2, 3, 4)
    assert run_study(cases, tmp_path, quiet=True).count("computed") == 4
    mtimes = {c.key: store.json_path(tmp_path, c).stat().st_mtime_ns for c in cases}
    res = run_study(cases + squares(5), tmp_path, quiet=True)
    assert res.line == "5 cases: 1 computed, 4 reused, 0 failed"
    assert res.canary["status"] == "match" and res.canary["case"] == cases[0].stem  # cheapest
    assert {c.key: store.json_path(tmp_path, c).stat().st_mtime_ns for c in cases} == mtimes


def test_canary_catches_unversioned_code_change(tmp_path, monkeypatch):
    cases = squares(1, 2, 3)
    run_study(cases, tmp_path, quiet=True)
    monkeypatch.setattr(tp, "FACTOR", 1.0 + 1e-9)  # far below any plot, far above 1e-12
    err = io.StringIO()
    res = run_study(cases, tmp_path, stream=err)
    assert res.canary["status"] == "mismatch" and "record.y" in res.canary["difference"]
    assert res.line == "3 cases: 3 computed, 0 reused, 0 failed"  # every reused one redone
    assert "stored results are stale" in err.getvalue()
    assert store.check_case(tmp_path, cases[2]).record["y"] == 9.0 * (1.0 + 1e-9)
    assert run_study(cases, tmp_path, quiet=True).canary["status"] == "match"


def test_compare_records_tolerance_and_volatile_keys():
    a = {"u": [1.0, 2.0, 1e-30], "s": "x", "timings": {"t": 1.0}, "engine": {"key": "a"}}
    b = {
        "u": [1.0, 2.0 * (1 + 5e-13), 0.0],
        "s": "x",
        "timings": {"t": 9.0},
        "engine": {"key": "b"},
    }
    assert compare_records(a, b) is None  # 5e-13 relative and 1e-30 absolute of scale 2
    assert "record.u[1]" in compare_records(a, {**b, "u": [1.0, 2.0 * (1 + 1e-11), 0.0]})
    assert "record.s" in compare_records(a, {**b, "s": "y"})
    assert compare_records(a, {**b, "n": 1}).startswith("record: keys differ")


def test_failed_case_recorded_study_continues_exit_4(tmp_path, capsys):
    study = tmp_path / "s.toml"
    study.write_text('producer = "t_boom"\n[grid]\nx = [1, 2, 3]\n[[case]]\nx = 9\nfail = true\n')
    out = tmp_path / "out"
    assert main(["sweep", str(study), "--out", str(out), "--quiet"]) == 4
    assert capsys.readouterr().out.strip() == "4 cases: 3 computed, 0 reused, 1 failed"
    bad = make_case("t_boom", {"x": 9, "fail": True})
    fail = json.loads(store.failure_path(out, bad).read_text())
    assert fail["failure"]["error"] == "RuntimeError: boom at x=9"
    assert "Traceback" in fail["failure"]["detail"]
    assert store.check_case(out, bad).status == "missing"  # a failure is never a result
    summary = json.loads((out / "study.json").read_text())
    assert summary["counts"] == {"computed": 3, "reused": 0, "failed": 1}
    assert main(["sweep", str(study), "--out", str(out), "--quiet"]) == 4  # retried, reused 3
    assert capsys.readouterr().out.strip() == "4 cases: 0 computed, 3 reused, 1 failed"


def test_nonfinite_output_is_a_failed_case(tmp_path):
    res = run_study([make_case("t_nonfinite", {"x": 1})], tmp_path, quiet=True)
    assert res.failed == 1 and "non-finite value nan in record.x" in res.results[0].message


def test_memory_estimate_above_limit_is_refused_not_run(tmp_path):
    big = make_case("t_marker", {"marker": str(tmp_path / "big"), "mem": 3.0})
    small = make_case("t_marker", {"marker": str(tmp_path / "small"), "mem": 0.5})
    res = run_study([big, small], tmp_path / "r", quiet=True, memory_limit_gb=2.0)
    assert res.line == "2 cases: 1 computed, 0 reused, 1 failed"
    assert res.results[0].message == (
        "refused: memory estimate 3.00 GB exceeds the worker limit 2.00 GB"
    )
    assert not (tmp_path / "big").exists() and (tmp_path / "small").exists()


class _Recording(Serial):
    def __init__(self):
        super().__init__()
        self.order = []

    def map(self, tasks, on_start=None):
        self.order += [t[0] for t in tasks]
        return super().map(tasks, on_start)


def test_largest_estimated_cases_start_first(tmp_path):
    cases = squares(2, 5, 1, 4, 3)
    ex = _Recording()
    run_study(cases, tmp_path, ex, quiet=True)
    assert ex.order == [c.key for c in squares(5, 4, 3, 2, 1)]


# -- study file and CLI ----------------------------------------------------------------------


def test_study_grid_and_explicit_cases():
    header, cases = study_cases(
        {
            "scene": {"mode": "steady"},
            "grid": {"n": [10, 20], "wall_method": [1, 2]},
            "case": [{"n": 30}, {"n": 10}],
        }
    )
    assert header["producer"] == "run" and len(cases) == 6
    assert [c.params for c in cases[:2]] == [
        {"mode": "steady", "n": 10, "wall_method": 1},
        {"mode": "steady", "n": 10, "wall_method": 2},
    ]
    assert cases[5].key == cases[0].key  # n = 10 with the default wall method 1: one case


@pytest.mark.parametrize(
    "text, msg",
    [
        ("[grid]\nn = [10, 1]\n", "study case 2: n: 1 is out of range in [3, 4000]"),
        ("[grid]\nn = 10\n", "grid.n: expected a non-empty list"),
        ("colour = 1\n", "study file: unknown key 'colour'"),
        ('producer = "nope"\n', "study case 1: producer: unknown 'nope'"),
        ("[scene]\nn = nan\n", "study case 1: n: expected an integer"),
        ("[grid\n", "study file: not valid TOML"),
    ],
)
def test_bad_study_file_exit_2_one_line_nothing_written(tmp_path, capsys, text, msg):
    study = tmp_path / "bad.toml"
    study.write_text(text)
    assert main(["sweep", str(study), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and msg in err
    assert not (tmp_path / "out").exists() and not (tmp_path / "bad_results").exists()


def test_status_reports_without_running(tmp_path, capsys):
    study = tmp_path / "s.toml"
    study.write_text('producer = "t_square"\n[grid]\nx = [1, 2, 3]\n')
    out = tmp_path / "out"
    cases = squares(1, 2, 3)
    run_study(cases[:2], out, quiet=True)
    _corrupt("npz_hash", out, cases[1], None)
    before = sorted(p.name for p in out.iterdir())
    assert main(["sweep", str(study), "--out", str(out), "--status"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [ln.split()[0] for ln in lines[:3]] == ["done", "corrupt", "missing"]
    assert "NPZ hash mismatch" in lines[1]
    assert lines[-1] == "3 cases: 1 done, 1 missing, 1 corrupt, 0 failed"
    assert sorted(p.name for p in out.iterdir()) == before


def test_summary_csv_and_json(tmp_path):
    import csv

    res = run_study(squares(1, 2), tmp_path, quiet=True)
    write_summary(res, "s.toml")
    rows = list(csv.DictReader((tmp_path / "study.csv").open()))
    assert [r["param.x"] for r in rows] == ["1", "2"] and [r["y"] for r in rows] == ["1.0", "4.0"]
    assert rows[0]["status"] == "computed" and rows[0]["key"] == res.results[0].case.key
    assert json.loads((tmp_path / "study.json").read_text())["line"] == res.line


def test_dask_missing_is_one_line_input_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(InputError, match=r"^dask executor: dask is not installed; pip install"):
        make_executor(dask_local=2)


# -- executors -------------------------------------------------------------------------------

MINI = (
    '[scene]\nmode = "steady"\n[grid]\nn = [8, 13, 21]\nwall_method = [1, 2]\n'
    '[[case]]\nn = 8\nmode = "march"\n[[case]]\nn = 12\nh_over_dx = 1.2\n'
)


def _load_all(folder):
    out = {}
    for j in sorted(Path(folder).glob("run-*.json")):
        rec = store.strict_loads(j.read_text())
        out[j.name] = (strip_volatile(rec), store.load_arrays(folder, rec))
    return out


def _assert_identical(a, b):
    assert a.keys() == b.keys() and len(a) > 0
    for name in a:
        assert a[name][0] == b[name][0], name  # every JSON number exactly equal
        assert a[name][1].keys() == b[name][1].keys()
        for k in a[name][1]:
            x, y = a[name][1][k], b[name][1][k]
            assert x.dtype == y.dtype and np.array_equal(x, y), (name, k)


@needs_dask
def test_serial_processes_dask_bit_identical(tmp_path):
    study = tmp_path / "mini.toml"
    study.write_text(MINI)
    runs = {}
    for flag in ([], ["--jobs", "2"], ["--dask-local", "2"]):
        out = tmp_path / ("r" + "".join(flag))
        t0 = time.perf_counter()
        p = _sweep(study, "--out", out, "--quiet", *flag, timeout=120)
        assert p.returncode == 0, p.stderr
        assert p.stdout.strip() == "8 cases: 8 computed, 0 reused, 0 failed"
        runs[" ".join(flag) or "serial"] = (_load_all(out), time.perf_counter() - t0)
    for name in ("--jobs 2", "--dask-local 2"):
        _assert_identical(runs["serial"][0], runs[name][0])


@needs_dask
def test_dask_worker_killed_mid_case_is_rescheduled(tmp_path):
    """Also: ``--scheduler`` on an existing cluster, whose workers were started (on purpose)
    with OMP_NUM_THREADS=2, runs and warns about it."""
    import distributed

    cluster = distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        env={"OMP_NUM_THREADS": "2"},
    )
    try:
        client = distributed.Client(cluster)
        pidfile = tmp_path / "pid"
        cases = [
            make_case("t_slow", {"x": 4.0, "sleep": 2.0, "pidfile": str(pidfile)}),
            make_case("t_slow", {"x": 9.0, "sleep": 0.2, "pidfile": str(tmp_path / "q")}),
        ]
        box = {}
        th = threading.Thread(
            target=lambda: box.update(
                res=run_study(cases, tmp_path / "r", Dask(client=client), quiet=True)
            )
        )
        th.start()
        deadline = time.monotonic() + 60
        while not pidfile.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.3)
        pid = int(pidfile.read_text())
        assert pid in client.run(os.getpid).values()  # a worker of our cluster
        os.kill(pid, signal.SIGKILL)  # mid-case: the case sleeps 2 s
        th.join(120)
        res = box["res"]
        assert res.line == "2 cases: 2 computed, 0 reused, 0 failed"
        rec = store.check_case(tmp_path / "r", cases[0]).record
        assert rec["y"] == 2.0 and rec["engine"]["seconds"] >= 2.0
        study = tmp_path / "s.toml"
        study.write_text("[grid]\nn = [8, 9]\n")
        p = _sweep(study, "--scheduler", cluster.scheduler_address, timeout=120)
        assert p.returncode == 0 and p.stdout.strip() == "2 cases: 2 computed, 0 reused, 0 failed"
        assert "dask workers have OMP_NUM_THREADS=2" in p.stderr
        client.close()
    finally:
        cluster.close()


def test_processes_executor_survives_a_dead_worker(tmp_path):
    cases = [make_case("t_die_once", {"x": 1, "flag": str(tmp_path / "flag")})] + squares(2, 3)
    ex = Processes(2)
    try:
        res = run_study(cases, tmp_path / "r", ex, quiet=True)
    finally:
        ex.close()
    assert res.line == "3 cases: 3 computed, 0 reused, 0 failed"


# -- SIGKILL at several points ---------------------------------------------------------------

KILL = "[grid]\nn = [10, 20, 30, 40, 50, 60]\nwall_method = [1, 2]\n"


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sigkill_then_rerun_completes_and_recomputes_nothing_finished(tmp_path, seed):
    """Killed once k result files are committed (k from the seed; k = 0: during start-up),
    i.e. while the next case is computing or being written."""
    study = tmp_path / "k.toml"
    study.write_text(KILL)
    out = tmp_path / "out"
    k = [0, *random.Random(seed).sample(range(1, 11), 3)][seed]
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "isph_verify.cli",
            "sweep",
            str(study),
            "--out",
            str(out),
            "--quiet",
        ],
        env=_env(),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 60
    while len(list(out.glob("run-*.json"))) < k and time.monotonic() < deadline:
        time.sleep(0.002)
    if k == 0:
        time.sleep(0.3)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    _, cases = study_cases({"grid": {"n": [10, 20, 30, 40, 50, 60], "wall_method": [1, 2]}})
    done = {
        c.key: store.json_path(out, c).stat().st_mtime_ns
        for c in cases
        if store.check_case(out, c).status == "done"
    }
    p = _sweep(study, "--out", out, "--quiet", "--no-canary", timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == (
        f"12 cases: {12 - len(done)} computed, {len(done)} reused, 0 failed"
    )
    assert all(store.check_case(out, c).status == "done" for c in cases)
    assert {
        k: store.json_path(out, c).stat().st_mtime_ns for c in cases for k in [c.key] if k in done
    } == done
    assert not list(out.glob(".*.tmp"))
    assert k <= len(done) < 12  # the kill landed where intended: mid-study


# -- VTU -------------------------------------------------------------------------------------


def test_vtu_roundtrip_and_refusals(tmp_path):
    pytest.importorskip("meshio")
    from isph_verify.vtk import read_vtu, write_vtu

    rng = np.random.default_rng(1)
    pts = rng.random((50, 2))
    data = {
        "u": rng.standard_normal(50),
        "p": rng.standard_normal(50),
        "kind": rng.integers(0, 3, 50),
    }
    path = tmp_path / "f.vtu"
    write_vtu(path, pts, data)
    q, d = read_vtu(path)
    assert np.array_equal(q, pts) and all(np.array_equal(d[k], data[k]) for k in data)
    before = path.read_bytes()
    with pytest.raises(InputError, match="'u' contains non-finite"):
        write_vtu(path, pts, {**data, "u": np.where(np.arange(50) == 3, np.nan, 1.0)})
    with pytest.raises(InputError, match=r"'p' has shape \(49,\)"):
        write_vtu(path, pts, {**data, "p": np.ones(49)})
    assert path.read_bytes() == before and not list(tmp_path.glob(".*"))


def test_compare_arrays_numeric_tolerance_and_exact_others():
    from isph_verify.studies.engine import compare_arrays

    a = {"u": np.array([1.0, 2.0]), "k": np.array([True, False])}
    assert compare_arrays(a, {"u": np.array([1.0, 2.0 + 1e-13]), "k": a["k"].copy()}) is None
    assert compare_arrays(a, {"u": np.array([1.0, 2.0 + 1e-9]), "k": a["k"]}).startswith(
        "arrays.u[1]"
    )
    assert (
        compare_arrays(a, {"u": a["u"], "k": np.array([True, True])}) == "arrays.k: values differ"
    )


def test_fresh_recomputes_everything(tmp_path):
    cases = squares(1, 2)
    run_study(cases, tmp_path, quiet=True)
    assert (
        run_study(cases, tmp_path, quiet=True, fresh=True).line
        == "2 cases: 2 computed, 0 reused, 0 failed"
    )


def test_serial_executor_runs_each_case_with_one_blas_thread(tmp_path):
    """Issue 12: one BLAS thread per case in every executor, the serial one included, even
    when the calling process allows more (a Python caller that did not go through the CLI)."""
    from threadpoolctl import threadpool_info, threadpool_limits

    with threadpool_limits(limits=2, user_api="blas"):
        outer = [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]
        res = run_study([make_case("t_blas_threads", {"x": 1})], tmp_path, quiet=True)
    assert outer and max(outer) == 2  # the caller's setting, so the check below can fail
    assert res.results[0].record["blas_threads"] == [1] * len(outer)
