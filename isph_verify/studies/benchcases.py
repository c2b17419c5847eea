"""Benchmarks of the study engine's speed-up (``isph-verify bench report_full_jobs2_vs_serial``,
``trade_full_jobs2_vs_serial``, ``atlas_full_jobs2_vs_serial``).

Runs a study (``report``, ``trade`` or ``atlas``) twice from cold, serial and with
``--jobs 2``, each in a fresh process with its own fresh results folder, side by side in one
benchmark run, and records both wall times and their ratio (target >= 1.6 on the 2-core
machine). The machine may be shared and noisy: the record is what was measured, never
asserted by a test.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ..benchmarking import case

TARGET_RATIO = 1.6


def _outputs(command: str, folder: Path) -> list[str]:
    """The output options of ``command`` that put everything it writes under ``folder``."""
    if command == "report":
        return ["--out", str(folder / "index.html"), "--results", str(folder / "results")]
    if command == "trade":
        return ["--out", str(folder / "trade.json"), "--cases", str(folder / "cases")]
    return ["--out", str(folder / f"{command}.json")]  # atlas: its results go beside it


def _study(command: str, folder: Path, profile: str, extra: list[str]) -> float:
    """Wall time of ``isph-verify COMMAND --profile PROFILE`` in a fresh process, cold."""
    folder.mkdir(parents=True)  # the studies write into an existing folder only
    t0 = time.perf_counter()
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "isph_verify.cli",
            command,
            "--profile",
            profile,
            *_outputs(command, folder),
            "--quiet",
            *extra,
        ],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )
    wall = time.perf_counter() - t0
    if done.returncode != 0:  # the study's own one-line reason, not only its exit status
        last = (done.stderr.strip().splitlines() or ["(no message)"])[-1]
        raise RuntimeError(f"{command} --profile {profile} exited {done.returncode}: {last}")
    return wall


def jobs_vs_serial(profile: str, command: str = "report") -> dict:
    """Serial and ``--jobs 2`` wall times of a cold ``command`` (report, trade or atlas) of
    ``profile`` and their ratio."""
    with tempfile.TemporaryDirectory() as tmp:
        serial = _study(command, Path(tmp) / "serial", profile, [])
        jobs2 = _study(command, Path(tmp) / "jobs2", profile, ["--jobs", "2"])
    ratio = serial / jobs2
    return {
        "command": command,
        "profile": profile,
        "serial_s": serial,
        "jobs2_s": jobs2,
        "speedup": ratio,
        "target_speedup": TARGET_RATIO,
        "speedup_met": bool(ratio >= TARGET_RATIO),
        "cpus": os.cpu_count(),
        "load_average": list(os.getloadavg()),
        "wall_s": serial + jobs2,
    }


@case(
    "report_full_jobs2_vs_serial",
    about="report --profile full cold: serial against "
    "--jobs 2 (fresh processes and results folders), ratio >= 1.6 on 2 cores",
    timeout_s=4 * 3600.0,  # two full reports: about 36 min on a quiet 2-core machine
)
def report_full_jobs2_vs_serial():
    return jobs_vs_serial("full")


@case(
    "report_quick_jobs2_vs_serial",
    about="report --profile quick cold: serial against "
    "--jobs 2 (fresh processes and results folders)",
)
def report_quick_jobs2_vs_serial():
    return jobs_vs_serial("quick")


@case(
    "trade_full_jobs2_vs_serial",
    about="trade --profile full cold: serial against --jobs 2 (fresh processes and case "
    "folders); issue 18: <= 30 min serially, ratio >= 1.6 on 2 cores",
    timeout_s=2 * 3600.0,  # about 8 + 4.5 min on a quiet 2-core machine
)
def trade_full_jobs2_vs_serial():
    return jobs_vs_serial("full", "trade")


@case(
    "atlas_full_jobs2_vs_serial",
    about="atlas --profile full cold: serial against --jobs 2 (fresh processes and result "
    "folders); issue 18: <= 30 min serially, ratio >= 1.6 on 2 cores",
    timeout_s=3600.0,  # about 2.7 + 1.5 min on a quiet 2-core machine
)
def atlas_full_jobs2_vs_serial():
    return jobs_vs_serial("full", "atlas")


ADVICE_TARGETS = (1e-2, 3e-3)


@case(
    "advice_quick",
    about="the advisor's expected solve time and error against the achieved ones: the quick "
    "trade study (cold, in a temporary folder), then each advised configuration run",
)
def advice_quick():
    """For each target of ``ADVICE_TARGETS``: the advice from a cold quick trade study, then
    that configuration solved here, its wall time (build + solve, the trade rows' ``time_s``)
    and its centreline u error against the shipped FEM. Reported, never asserted: the time
    law is fitted on a shared machine."""
    from ..fields import centreline_record
    from ..isph.solve import solve
    from ..references import solve_reference
    from ..scene import make_scene
    from ..verify.metrics import evaluate_metrics
    from .advise import advise
    from .trade import null_to_nan, run_trade

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        rec, _ = run_trade("quick", Path(tmp) / "cases", quiet=True)
        study_s = time.perf_counter() - t0
    rec["laws"] = null_to_nan(rec["laws"])
    ref = solve_reference("fem-cached")
    rows = []
    for target in ADVICE_TARGETS:
        a = advise(rec, target, "centreline_u")
        sol = solve(make_scene(**a["config"]))
        d = sol.d
        parts = {"x": d.ps.x[: d.nF], "u": sol.u[:, 0], "v": sol.u[:, 1], "h": 0.0}
        err = evaluate_metrics(["centreline_u"], parts, centreline_record(sol.evaluate), ref)[
            "centreline_u"
        ]
        achieved = float(sol.timings["total_s"])
        rows.append(
            {
                "target": target,
                "family": a["family"],
                "n": a["config"]["n"],
                "basis": a["basis"],
                "expected_time_s": a["expected"]["time_s"],
                "achieved_time_s": achieved,
                "time_ratio": achieved / a["expected"]["time_s"],
                "expected_error": a["expected"]["error"],
                "achieved_error": float(err),
                "meets_target": bool(err <= target),
            }
        )
    return {"study_s": study_s, "advice": rows, "load_average": list(os.getloadavg())}


SCALING_SIZES = (50, 200, 600)  # cache-resident, about the L3 cache, far beyond it


def _timed_solves(n: int, repeat: int) -> list:
    """A fresh interpreter that solves the n x n steady cavity once (warm-up) and then
    ``repeat`` times, printing the seconds of the repeats (imports and the warm-up excluded)."""
    code = (
        "import time\n"
        "from isph_verify.scene import make_scene\n"
        "from isph_verify.isph.solve import solve\n"
        f"s = make_scene(n={n})\n"
        "solve(s)\n"
        "t = time.perf_counter()\n"
        f"for _ in range({repeat}):\n"
        "    solve(s)\n"
        "print(time.perf_counter() - t)\n"
    )
    return [sys.executable, "-c", code]


@case(
    "parallel_scaling",
    about="this machine's ceiling for two cases at once: the steady solve at N = 50, 200, "
    "600 alone and two copies together (fresh processes, one BLAS thread each); the slowdown "
    "of each copy and the speed-up ceiling 2 / slowdown that --jobs 2 can reach on such work",
)
def parallel_scaling():
    """Shared caches and memory bandwidth slow two concurrent cases down even on two idle
    cores; this measures by how much for the project's own work, so that a study's --jobs 2
    speed-up can be judged against what the machine allows. Reported, never asserted."""
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(sys.path),
        "OPENBLAS_NUM_THREADS": "1",
        "OMP_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
        "ISPH_VERIFY_THREADS": "1",  # each copy one solver thread, as a --jobs 2 worker
    }
    rows = []
    for n in SCALING_SIZES:
        repeat = max(2, int(round(2.5e5 / n**2)))  # a few seconds per run at every size
        cmd = _timed_solves(n, repeat)

        def run_together(k):
            procs = [
                subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, env=env) for _ in range(k)
            ]
            return [float(p.communicate()[0].strip().splitlines()[-1]) for p in procs]

        alone = min(run_together(1)[0] for _ in range(2))
        pair = run_together(2)
        slowdown = sum(pair) / len(pair) / alone
        rows.append(
            {
                "n": n,
                "repeat": repeat,
                "alone_s": alone,
                "together_s": pair,
                "slowdown": slowdown,
                "speedup_ceiling": 2.0 / slowdown,
            }
        )
    return {"rows": rows, "cpus": os.cpu_count(), "load_average": list(os.getloadavg())}
