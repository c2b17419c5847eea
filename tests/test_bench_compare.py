"""`isph-verify bench` machinery: relative targets, limit estimates, and --compare against a
git revision (never a timing assertion: only structure, verdict logic and arithmetic)."""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from isph_verify import benchmarking
from isph_verify.benchcases import TABLE, _dst_flops, _march_limit, _steady_limit

ROOT = Path(__file__).resolve().parents[1]
RATES = {
    "bandwidth_gb_s": 10.0,
    "dst_gflops": 2.0,
    "import_solver_stack_s": 0.5,
    "import_numpy_scipy_s": 0.2,
}


def test_every_table_row_is_a_whole_process_case_with_its_target():
    benchmarking._load_cases()
    want = {
        "run_100": None,
        "run_400": 1.5,
        "run_400_h1.2": 3.0,
        "run_400_h1.5": 3.0,
        "run_1000": 8.0,
        "run_100_march": 3.0,
        "reference_256": 5.0,
        "reference_512": 30.0,
        "report_quick": 15.0,
    }
    for name, target in want.items():
        c = benchmarking.CASES[name]
        assert name in TABLE and c.argv and c.target_s == target
    assert benchmarking.CASES["run_1000"].target_gb == 1.5
    assert benchmarking.CASES["run_400"].target_rel == ("run_399", 1.3)


def test_relative_targets_judge_against_the_same_run():
    benchmarking._load_cases()
    recs = [
        {"case": "run_399", "wall_s": 1.0, "meets_target": True},
        {"case": "run_400", "wall_s": 1.4, "meets_target": True},
        {"case": "run_100", "wall_s": 0.79, "meets_target": True},
    ]
    benchmarking.relative_targets(recs, RATES)
    assert recs[1]["meets_target"] is False  # 1.4 > 1.3 x 1.0
    assert recs[1]["target_rel"]["ratio"] == pytest.approx(1.4)
    assert recs[2]["meets_target"] is True  # 0.79 <= 1.6 x 0.5


def test_an_import_measured_beside_the_case_is_its_base():
    """The run's own import rate (0.5 s here) is replaced by the one measured beside the case:
    0.79 s is within 1.6 x 0.5 s but not within 1.6 x 0.45 s."""
    benchmarking._load_cases()
    rec = {"case": "run_100", "wall_s": 0.79, "meets_target": True}
    rec["rate_beside"] = {"import_solver_stack_s": 0.45, "samples_s": [0.45]}
    benchmarking.relative_targets([rec], RATES)
    assert rec["target_rel"]["base_s"] == 0.45 and rec["meets_target"] is False


def test_run_beside_rate_measures_the_import_before_each_run():
    benchmarking._load_cases()
    rec = benchmarking.run_beside_rate("run_100", {**RATES}, repeat=2)
    assert "error" not in rec and len(rec["runs_s"]) == 2
    assert rec["wall_s"] == min(rec["runs_s"])
    samples = rec["rate_beside"]["samples_s"]
    assert len(samples) == 2 and all(math.isfinite(t) and t > 0 for t in samples)
    assert rec["rate_beside"]["import_solver_stack_s"] == min(samples)
    # a case without an import-relative target runs without imports beside it
    other = benchmarking.run_beside_rate("steady_n10", {**RATES})
    assert "rate_beside" not in other and len(other["runs_s"]) == 1


def test_limit_counts_transforms_and_traffic():
    # 2-D DST-I of 511 x 511: 1022 real FFTs of length 1024, 2.5 L log2 L = 25600 flops each
    assert _dst_flops(511) == pytest.approx(1022 * 25600)
    out = {
        "info": {"pairs": 10**6, "fluid": 10**4, "iterations": 10, "linear_solver": "krylov-schur"}
    }
    lim = _steady_limit(out, RATES)
    traffic = 2e6 * 96 + 10 * 5 * 1e6 * 12 + 16 * 1e4 * 50
    assert lim["bytes"] == pytest.approx(traffic)
    assert lim["limit_s"] == pytest.approx(0.5 + traffic / 1e10 + 10 * 4 * _dst_flops(100) / 2e9)


def test_march_floor_is_the_imports_plus_the_measured_transforms_and_products_per_step():
    out = {"info": {"pairs": 10**5, "fluid": 10**4}, "steps": 12412}
    lim = _march_limit(out, {**RATES, "dct_pair_102_us": 200.0})
    assert lim["ppe_transforms_s"] == pytest.approx(12412 * 200e-6)
    assert lim["floor_s"] == pytest.approx(0.5 + 12412 * 200e-6)
    # with the products measured too, each step costs at least both
    both = _march_limit(out, {**RATES, "dct_pair_102_us": 200.0, "march_products_100_us": 90.0})
    assert both["products_s"] == pytest.approx(12412 * 90e-6)
    assert both["floor_s"] == pytest.approx(0.5 + 12412 * 290e-6)
    # another grid: the pair was measured at 102 x 102 only, so no floor is claimed
    other = _march_limit({"info": {"pairs": 10**5, "fluid": 40**2}, "steps": 10}, {**RATES})
    assert "floor_s" not in other and other["limit_s"] > 0.5


@pytest.mark.slow
def test_compare_runs_both_revisions_and_writes_the_ratio(tmp_path):
    out = tmp_path / "cmp.json"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "isph_verify.cli",
            "bench",
            "steady_n10",
            "--compare",
            "HEAD",
            "--out",
            str(out),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    rec = json.loads(out.read_text())
    (row,) = rec["cases"]
    assert row["case"] == "steady_n10" and "error" not in row["this"]
    assert "error" not in row["other"]
    assert row["ratio"] == pytest.approx(row["this"]["wall_s"] / row["other"]["wall_s"])
    assert len(rec["rev_sha"]) == 40
    assert rec["rates"]["bandwidth_gb_s"] > 0
    # touching fresh memory is a page fault per page, never free (0.3-9 us measured)
    touch = rec["rates"]["first_touch_us_per_page"], rec["rates"]["retouch_us_per_page"]
    assert all(math.isfinite(t) and t > 0 for t in touch)
    # a 2-D DCT-II pair of 102 x 102 (2 x 102 transforms of length 102 each way) takes time
    assert math.isfinite(rec["rates"]["dct_pair_102_us"]) and rec["rates"]["dct_pair_102_us"] > 1
    # four banded products of 10^4 rows with 9-18 diagonals take at least a microsecond
    products = rec["rates"]["march_products_100_us"]
    assert math.isfinite(products) and products > 1


def test_timeout_kills_the_whole_process_group(tmp_path):
    """A case over its time limit is killed with everything it started (a report's workers):
    the grandchild must not outlive the timeout (gone, or a zombie awaiting its reaper)."""
    import sys
    import time
    from pathlib import Path

    from isph_verify.benchmarking import _run_measured

    pid_file = tmp_path / "grandchild.pid"
    code = (
        "import subprocess, sys, time\n"
        "p = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'])\n"
        f"open({str(pid_file)!r}, 'w').write(str(p.pid))\n"
        "time.sleep(60)\n"
    )
    rc, _, err, _, _ = _run_measured([sys.executable, "-c", code], Path.cwd(), tmp_path, 3.0)
    assert rc == -1 and err == "timeout"
    pid = int(pid_file.read_text())
    time.sleep(0.5)
    status = Path(f"/proc/{pid}/status")
    alive = status.exists() and "\nState:\tZ" not in status.read_text()
    assert not alive


@pytest.mark.parametrize("command", ["report", "trade", "atlas"])
def test_study_speedup_cases_keep_every_output_in_their_own_folder(tmp_path, command):
    """The jobs-2-against-serial cases run each study cold into a fresh folder: every output
    option of the command must point inside it (a path outside would make the second run
    warm: the trade and the atlas reuse finished cases)."""
    from isph_verify.studies.benchcases import _outputs

    args = _outputs(command, tmp_path / "serial")
    paths = [Path(a) for a in args if not a.startswith("--")]
    assert len(paths) == len(args) // 2 >= 1
    assert all(p.parent == tmp_path / "serial" for p in paths)


def test_a_failed_study_run_reports_the_studys_own_message(tmp_path):
    """A study that exits 2 must fail the benchmark case with its one-line reason, never
    record a wall time (the bench would otherwise report the time of a refusal)."""
    from isph_verify.studies.benchcases import _study

    with pytest.raises(RuntimeError, match=r"exited 2: .*--profile: unknown 'nosuch'"):
        _study("atlas", tmp_path / "x", "nosuch", [])
    assert (tmp_path / "x").is_dir()  # the folder the study was given existed
