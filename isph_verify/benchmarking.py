"""Benchmark cases and their fresh-process runner (the library behind `isph-verify bench`).

Performance targets are checked here, never by timing assertions in the test suite. Each case
runs in a fresh Python process so its peak resident memory (``ru_maxrss``) is its own; the
case reports its problem size and per-phase wall times, the runner adds the peak memory, the
target, and whether it was met.

Cases register themselves with ``@case(name, target_s=..., target_gb=...)``; modules that own a
hot path (operators, the I-SPH solver, the FEM reference) define their cases in
a module listed in ``CASE_MODULES`` so that this runner stays small.
"""

from __future__ import annotations

import json
import os
import signal
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from .errors import InputError
from .provenance import provenance


@dataclass(frozen=True)
class Case:
    name: str
    run: Callable[[], dict] | None
    target_s: float | None
    target_gb: float | None
    about: str
    # whole-process cases: the command line (after ``python -m isph_verify.cli``), run in an
    # empty directory exactly as a user runs it; ``limit`` estimates the floor from the
    # command's output record and the machine's rates (see ``machine_rates``)
    argv: tuple = ()
    limit: Callable[[dict, dict], dict] | None = field(default=None, compare=False)
    target_rel: tuple | None = None  # (other case, factor): wall <= factor x the other's wall
    timeout_s: float | None = None  # the case's own time limit (default: the caller's)


CASES: dict[str, Case] = {}


def case(name: str, target_s=None, target_gb=None, about: str = "", timeout_s=None):
    def deco(fn):
        CASES[name] = Case(
            name, fn, target_s, target_gb, about or (fn.__doc__ or "").strip(), timeout_s=timeout_s
        )
        return fn

    return deco


def cli_case(
    name: str, argv, about: str, target_s=None, target_gb=None, limit=None, target_rel=None
) -> None:
    """Register a whole-process case: ``python -m isph_verify.cli *argv`` in a fresh empty
    directory (an ``{out}`` in argv becomes the output path there)."""
    CASES[name] = Case(name, None, target_s, target_gb, about, tuple(argv), limit, target_rel)


# modules whose import registers benchmark cases
CASE_MODULES = (
    "isph_verify.benchcases",
    "isph_verify.fem.benchcases",
    "isph_verify.studies.benchcases",
)


def _load_cases():
    import importlib

    for module in CASE_MODULES:
        importlib.import_module(module)


def _child(name: str) -> None:
    """Run one case in this process and print its JSON record."""
    _load_cases()
    t0 = time.perf_counter()
    rec = CASES[name].run()
    rec.setdefault("wall_s", time.perf_counter() - t0)
    rec["peak_rss_gb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2
    print(json.dumps(rec))


PACKAGE_ROOT = Path(__file__).resolve().parents[1]  # the checkout this package runs from


def _run_measured(cmd, root: Path, cwd, timeout: float):
    """Run ``cmd`` in ``cwd`` with ``root`` first on PYTHONPATH; returns (exit code, stdout,
    stderr, wall s, the child's own peak resident memory in GB from os.wait4)."""
    env = dict(os.environ, PYTHONPATH=str(root))
    with tempfile.TemporaryFile("w+") as fo, tempfile.TemporaryFile("w+") as fe:
        t0 = time.perf_counter()
        # its own session: a timeout kills the whole group (a report's worker processes too)
        proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=fo, stderr=fe, start_new_session=True)
        deadline = t0 + timeout
        while True:
            pid, status, ru = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            now = time.perf_counter()
            if now > deadline:
                os.killpg(proc.pid, signal.SIGKILL)
                os.wait4(proc.pid, 0)
                return -1, "", "timeout", timeout, float("nan")
            # 2 ms resolution for short cases, at most 1 % of the elapsed time for long ones
            time.sleep(min(0.05, max(0.002, 0.01 * (now - t0))))
        wall = time.perf_counter() - t0
        proc.returncode = os.waitstatus_to_exitcode(status)
        fo.seek(0)
        fe.seek(0)
        return proc.returncode, fo.read(), fe.read(), wall, ru.ru_maxrss / 1024**2


def _verdict(c: Case, rec: dict) -> dict:
    rec["case"] = c.name
    rec["target_s"], rec["target_gb"] = c.target_s, c.target_gb
    ok_t = c.target_s is None or rec["wall_s"] <= c.target_s
    ok_m = c.target_gb is None or rec["peak_rss_gb"] <= c.target_gb
    rec["meets_target"] = bool(ok_t and ok_m)
    return rec


def run_case(
    name: str, timeout: float = 1800.0, root: Path | None = None, rates: dict | None = None
) -> dict:
    """Run a case in a fresh interpreter (the package at ``root``, default this checkout);
    returns its record with target verdicts and, for whole-process cases, the limit."""
    c = CASES[name]
    root = Path(root or PACKAGE_ROOT)
    timeout = max(timeout, c.timeout_s or 0.0)
    if c.argv:
        return _run_cli_case(c, root, timeout, rates)
    code, out, err, _, _ = _run_measured(
        [sys.executable, "-m", "isph_verify.benchmarking", "--child", name], root, None, timeout
    )
    if code != 0:
        return {"case": name, "error": err.strip().splitlines()[-1:] or ["failed"]}
    rec = json.loads(out.strip().splitlines()[-1])
    return _verdict(c, rec)


def _run_cli_case(c: Case, root: Path, timeout: float, rates: dict | None) -> dict:
    with tempfile.TemporaryDirectory(prefix="isph-bench-") as tmp:
        out_path = str(Path(tmp) / "out.json")
        argv = [a.replace("{out}", out_path) for a in c.argv]
        cmd = [sys.executable] + (
            argv[1:] if argv[0] == "python" else ["-m", "isph_verify.cli"] + argv
        )
        code, _, err, wall, peak = _run_measured(cmd, root, tmp, timeout)
        if code != 0:
            return {"case": c.name, "error": err.strip().splitlines()[-1:] or ["failed"]}
        output = json.loads(Path(out_path).read_text()) if Path(out_path).exists() else {}
    rec = {"command": " ".join(c.argv), "wall_s": wall, "peak_rss_gb": peak}
    if rates is not None and "first_touch_us_per_page" in rates:
        rec["first_touch_s"] = peak * 2**30 / 4096 * rates["first_touch_us_per_page"] * 1e-6
    if c.limit is not None and rates is not None:
        rec["limit"] = c.limit(output, rates)
        rec["wall_over_limit"] = wall / rec["limit"]["limit_s"]
    for key in ("info", "dofs", "iterations", "steps"):
        if key in output:
            rec[key] = output[key]
    return _verdict(c, rec)


def relative_targets(records: list, rates: dict | None) -> list:
    """Apply the relative targets (``target_rel = (key, factor)``: wall <= factor x a machine
    rate measured in the same run, or x another case's wall in the same run) to records."""
    walls = {r["case"]: r["wall_s"] for r in records if "error" not in r}
    for r in records:
        c = CASES.get(r["case"])
        if c is None or c.target_rel is None or "error" in r:
            continue
        key, factor = c.target_rel
        # a rate measured beside the case (``run_beside_rate``) before the one of the run
        base = r.get("rate_beside", {}).get(key, (rates or {}).get(key, walls.get(key)))
        if base is None:
            continue
        r["target_rel"] = {"of": key, "factor": factor, "base_s": base, "ratio": r["wall_s"] / base}
        r["meets_target"] = bool(r["meets_target"] and r["wall_s"] <= factor * base)
    return records


# the import rates: what a fresh interpreter imports for each
IMPORTS = {
    "import_solver_stack_s": "import numpy, scipy.sparse.linalg, scipy.fft, scipy.spatial",
    "import_numpy_scipy_s": "import numpy, scipy",
}


def machine_rates(root: Path | None = None) -> dict:
    """Rates of this machine for the limit estimates, measured in a fresh process: memory
    bandwidth (streaming c = a + b over 3 x 64 MB; over 3 x 1 MB, repeated, for working sets
    that stay in cache), the 2-D DST-I rate at a length that
    factors well (flops counted as 2.5 L log2 L per real FFT of length L = 2 (N + 1)), the
    median time of the march's PPE transform pair at n = 100 (a 2-D DCT-II and its inverse
    on the 102 x 102 grid of fluid and wall particles, called as the march calls them,
    ``dct_pair_102_us``) and of its sparse products there (V on u and v, D, the gradient:
    ``march_products_100_us``; the march's own operators), and
    the whole-process time of importing what the solver needs (numpy, scipy.sparse.linalg,
    scipy.fft, scipy.spatial) and of numpy + scipy alone, and the cost of a fresh process's
    first touch of memory per 4 KiB page (200 MB; ``retouch``: the same again after freeing
    it). On a virtual machine whose host takes freed memory back the first is measured at
    6-9 us against 0.3 us a page (and 0.3 us again when a process starts right after
    another one freed its memory): up to 2.2 s per GB of a process's peak. Each
    whole-process case records ``first_touch_s``, that cost for its whole peak, an upper
    bound: the kernel batches faults (populating 250 MB at once took 2 us a page), and
    prefaulting 250 MB on the second core during ``run``'s imports did not shorten
    ``run --n 400`` (four interleaved pairs), so it is not what the case waits for."""
    code = (
        "import time, json, numpy as np\n"
        "from scipy.fft import dctn, dstn, idctn\n"
        # first touch of 200 MB by a fresh process, then the same again after freeing it
        "t = time.perf_counter(); f = np.ones(25 * 10**6); cold = time.perf_counter() - t\n"
        "del f\n"
        "t = time.perf_counter(); f = np.ones(25 * 10**6); warm = time.perf_counter() - t\n"
        "del f\n"
        "a = np.random.rand(8 * 2**20); b = a.copy(); c = np.empty_like(a)\n"
        "ts = []\n"
        "for _ in range(5):\n"
        "    t = time.perf_counter(); np.add(a, b, out=c); ts.append(time.perf_counter() - t)\n"
        "bw = 3 * a.nbytes / min(ts)\n"
        "a = np.random.rand(2**17); b = a.copy(); c = np.empty_like(a); ts = []\n"
        "for _ in range(200):\n"
        "    t = time.perf_counter(); np.add(a, b, out=c); ts.append(time.perf_counter() - t)\n"
        "bwc = 3 * a.nbytes / min(ts)\n"
        "X = np.random.rand(511, 511, 2); ts = []\n"
        "for _ in range(5):\n"
        "    t = time.perf_counter(); dstn(X, type=1, axes=(0, 1))\n"
        "    ts.append(time.perf_counter() - t)\n"
        "L = 1024; fl = 2 * 2 * 511 * 2.5 * L * np.log2(L)\n"
        # the march at n = 100: its own PPE transform pair (a DCT-II and its inverse on the
        # 102 x 102 grid, 102 = 2 3 17, as the march calls them) and its sparse products (V
        # on u and v, D, the gradient of the implicit unknowns), with its own operators
        "from isph_verify.scene import make_scene\n"
        "from isph_verify.isph.solve import discretise\n"
        "from isph_verify.isph.march import MarchOperators, step_solver\n"
        "d, system, _ = discretise(make_scene(n=100, mode='march'))\n"
        "ppe = step_solver(d, system)[0]\n"
        "P = np.random.rand(102, 102); tp = []\n"
        # the public pair if the march does not keep its grid (a scipy whose kernel differs)
        "fwd = getattr(ppe, '_dct', lambda g, k: (dctn if k == 2 else idctn)(g, type=2,\n"
        "              norm='ortho', axes=(1, 0), overwrite_x=True))\n"
        "for _ in range(300):\n"
        "    t = time.perf_counter(); fwd(fwd(P, 2), 3)\n"
        "    tp.append(time.perf_counter() - t)\n"
        "pair = float(np.median(tp))\n"
        "ops = MarchOperators(d, system); u = np.random.rand(2 * d.nF); tq = []\n"
        "x = np.random.rand(system.n_eq)\n"
        "for _ in range(300):\n"
        "    t = time.perf_counter()\n"
        "    ops.V.matvec(u, out=ops._t); ops.D.matvec(u, out=ops._rhs)\n"
        "    ops.GT.matvec(x, out=ops._grad)\n"
        "    tq.append(time.perf_counter() - t)\n"
        "products = float(np.median(tq))\n"
        "pages = 2e8 / 4096\n"
        "print(json.dumps({'bandwidth_gb_s': bw / 1e9, 'cache_bandwidth_gb_s': bwc / 1e9,\n"
        "                  'dst_gflops': fl / min(ts) / 1e9,\n"
        "                  'first_touch_us_per_page': cold / pages * 1e6,\n"
        "                  'retouch_us_per_page': warm / pages * 1e6,\n"
        "                  'dct_pair_102_us': pair * 1e6,\n"
        "                  'march_products_100_us': products * 1e6}))\n"
    )
    root = Path(root or PACKAGE_ROOT)
    _, out, _, _, _ = _run_measured([sys.executable, "-c", code], root, None, 300)
    rates = json.loads(out.strip().splitlines()[-1])
    for key in IMPORTS:
        rates[key] = import_time(key, root)
    return rates


def import_time(key: str, root: Path | None = None, repeat: int = 3) -> float:
    """The fastest of ``repeat`` fresh interpreters importing ``IMPORTS[key]``."""
    root = Path(root or PACKAGE_ROOT)
    return min(
        _run_measured([sys.executable, "-c", IMPORTS[key]], root, None, 60)[3]
        for _ in range(repeat)
    )


def _fastest(runs: list) -> dict:
    """The fastest record of ``runs`` that did not fail (the first, an error, if all did)."""
    return min((r for r in runs if "error" not in r), key=lambda r: r["wall_s"], default=runs[0])


def run_beside_rate(name: str, rates: dict, repeat: int = 1) -> dict:
    """``run_case`` ``repeat`` times, the fastest kept; for a case whose target is relative to
    an import rate (``run_100``), that import is measured before each run too, and the
    fastest of those is recorded as ``rate_beside``: the host's speed drifts within minutes
    here (the solver-stack import read 0.39-0.86 s in one session), so a rate measured at the
    start of a long bench does not describe the minute of a case at its end."""
    c = CASES[name]
    key = c.target_rel[0] if c.target_rel and c.target_rel[0] in IMPORTS else None
    runs, beside = [], []
    for _ in range(repeat):
        if key is not None:
            beside.append(import_time(key, repeat=1))
        runs.append(run_case(name, rates=rates))
    rec = _fastest(runs)
    rec["runs_s"] = [r["wall_s"] for r in runs if "error" not in r]
    if key is not None:
        rec["rate_beside"] = {key: min(beside), "samples_s": beside}
    return rec


def compare(rev: str, names, repeat: int = 1, timeout: float = 1800.0) -> dict:
    """Each case for this checkout (A) and git revision ``rev`` (B, checked out into a
    temporary worktree and run with its own code via PYTHONPATH), in fresh processes,
    interleaved (A B, then B A, ...), so both see the same machine load; the faster of
    ``repeat`` runs per side. Returns ``{"rev", "cases": [{"case", "this", "other",
    "ratio"}]}`` with ratio = this wall / other wall (below 1: this revision is faster)."""
    rev_id = subprocess.run(
        ["git", "rev-parse", "--verify", "--quiet", rev + "^{commit}"],
        cwd=PACKAGE_ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    if rev_id.returncode != 0:
        raise InputError(f"--compare: {rev[:80]!r} is not a git revision of {PACKAGE_ROOT}")
    sha = rev_id.stdout.strip()
    rows = []
    with tempfile.TemporaryDirectory(prefix="isph-compare-") as tmp:
        other = Path(tmp) / "tree"
        subprocess.run(
            ["git", "worktree", "add", "--detach", "--quiet", str(other), sha],
            cwd=PACKAGE_ROOT,
            check=True,
            capture_output=True,
        )
        try:
            rates = machine_rates()
            for name in names:
                this, that = [], []
                for k in range(repeat):
                    order = ((PACKAGE_ROOT, this), (other, that))
                    for root, sink in order if k % 2 == 0 else order[::-1]:
                        sink.append(run_case(name, timeout, root, rates))
                best_a, best_b = _fastest(this), _fastest(that)
                ratio = (
                    best_a["wall_s"] / best_b["wall_s"]
                    if "error" not in best_a and "error" not in best_b
                    else None
                )
                relative_targets([row["this"] for row in rows] + [best_a], rates)
                rows.append(
                    {
                        "case": name,
                        "this": best_a,
                        "other": best_b,
                        "ratio": ratio,
                        "repeat": repeat,
                    }
                )
                _print_compare(rows[-1])
        finally:
            subprocess.run(
                ["git", "worktree", "remove", "--force", str(other)],
                cwd=PACKAGE_ROOT,
                capture_output=True,
                check=False,
            )
    return {"rev": rev, "rev_sha": sha, "rates": rates, "cases": rows}


def _print_compare(row: dict) -> None:
    def wall(r):
        return f"{r['wall_s']:8.2f} s" if "error" not in r else "   error  "

    ratio = f"{row['ratio']:6.2f}" if row["ratio"] is not None else "   n/a"
    print(
        f"{row['case']:22s} this {wall(row['this'])}  other {wall(row['other'])}  ratio {ratio}",
        flush=True,
    )


def run_cases(names=None) -> dict:
    """Run benchmark cases (default: all but the parts of ``steady_scaling``) in fresh
    processes; returns ``{"cases": [records], **provenance}``."""
    _load_cases()
    names = list(names) if names else [n for n in CASES if not n.startswith("steady_n")]
    unknown = [n for n in names if n not in CASES]
    if unknown:
        raise InputError(f"cases: unknown case {unknown[0][:80]!r}; valid: {', '.join(CASES)}")
    return {"cases": [run_case(n) for n in names], **provenance()}


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--child":
        # run through the importable module so the cases register in its CASES, not __main__'s
        from isph_verify import benchmarking as _bench

        _bench._child(sys.argv[2])
