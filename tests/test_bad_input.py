"""The bad-input catalogue (issue 11, classes 3-6): every row is a hostile input to one
command, and every row must end with exit status 2, exactly one stderr line naming the
parameter, no traceback, and no file written or changed in the working directory.

Rows that "start work" patch the expensive entry point with a sentinel: a refusal must come
before it. A Hypothesis part generates scene files and flag values (valid, boundary,
invalid) and checks the same properties (exit 0 or 2; on 2, one line, nothing written).
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from isph_verify import resources
from isph_verify.cli import main

ROOT = Path(__file__).resolve().parents[1]
BIG = "9" * 400
LONG = "x" * 500


class WorkStarted(Exception):
    """Raised by a patched entry point: the command began its work before refusing."""


def _sentinel(*args, **kwargs):
    raise WorkStarted("work started before the input was validated")


def _snapshot(folder: Path) -> dict:
    out = {}
    for p in sorted(folder.rglob("*")):
        rel = str(p.relative_to(folder))
        out[rel] = "dir" if p.is_dir() else hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def _files(tmp: Path) -> None:
    """Input files some rows read (written before the snapshot)."""
    (tmp / "big.toml").write_text(f"n = {BIG}\n")
    (tmp / "deep.toml").write_text("n = " + "[" * 5000 + "]" * 5000 + "\n")
    (tmp / "wm_true.toml").write_text("n = 5\nwall_method = true\n")
    (tmp / "n_true.toml").write_text("n = true\n")
    (tmp / "long_key.toml").write_text(f"{'k' * 300} = 1\n")
    (tmp / "bad.toml").write_text("n = = 3\n")
    (tmp / "nan.toml").write_text("n = 5\ncourant = nan\n")
    (tmp / "bin.toml").write_bytes(b"\xff\xfe\x00n = 3")
    (tmp / "afolder").mkdir()
    (tmp / "old.json").write_text('{"old": 1}\n')  # must survive every row untouched
    (tmp / "old.npz").write_bytes(b"old npz")
    (tmp / "nan.csv").write_text(
        "x,y,u,v\n0.25,0.25,nan,0\n0.75,0.25,0,0\n0.25,0.75,0,0\n0.75,0.75,0,0\n"
    )
    (tmp / "nocols.csv").write_text("a,b\n1,2\n3,4\n")


def _patch(monkeypatch, what: str | None) -> None:
    if what == "memory":  # a process that may allocate 1 MB: every real plan must be refused
        monkeypatch.setattr(resources, "memory_limits", lambda: {"cgroup": 10**6})
        monkeypatch.setattr(resources, "available_memory_gb", lambda: 1e-3)
    elif what == "solve":
        from isph_verify.isph import solve

        monkeypatch.setattr(solve, "solve", _sentinel)
    elif what == "report":
        from isph_verify.report import build

        monkeypatch.setattr(build, "run_jobs", _sentinel)
    elif what == "bench":
        from isph_verify import bench

        monkeypatch.setattr(bench, "run_beside_rate", _sentinel)  # the cases' runner
    elif what == "fem":
        from isph_verify.fem import stokes

        monkeypatch.setattr(stokes, "solve", _sentinel, raising=False)


# (id, argv, parameter named in the message, patch) [, marks]
ROWS = [
    # --- taylor -----------------------------------------------------------------------------
    ("taylor-h-plusminus", ["taylor", "--h-over-dx", "+-10"], "--h-over-dx", None),
    ("taylor-h-superscript", ["taylor", "--h-over-dx", "1²"], "--h-over-dx", None),
    ("taylor-h-nan", ["taylor", "--h-over-dx", "nan"], "--h-over-dx", None),
    ("taylor-h-400-digits", ["taylor", "--h-over-dx", BIG], "--h-over-dx", None),
    ("taylor-h-long-text", ["taylor", "--h-over-dx", LONG], "--h-over-dx", None),
    ("taylor-eta-inf", ["taylor", "--eta-over-h", "inf"], "--eta-over-h", None),
    ("taylor-kernel", ["taylor", "--kernel", LONG], "kernel", None),
    ("taylor-out-proc", ["taylor", "--out", "/proc/x.json"], "--out", None),
    ("taylor-out-folder", ["taylor", "--out", "afolder"], "--out", None),
    ("taylor-out-missing-folder", ["taylor", "--out", "nope/t.json"], "--out", None),
    pytest.param(
        "taylor-out-txt",
        ["taylor", "--out", "t.txt"],
        "--out",
        None,
    ),
    # --- run --------------------------------------------------------------------------------
    ("run-n-plusminus", ["run", "--n", "+-10"], "n:", None),
    ("run-n-superscript", ["run", "--n", "1²"], "n:", None),
    ("run-n-inf", ["run", "--n", "inf"], "n:", None),
    ("run-n-float", ["run", "--n", "10.5"], "n:", None),
    ("run-n-400-digits", ["run", "--n", BIG], "n:", None),
    ("run-n-too-small", ["run", "--n", "2"], "n:", None),
    ("run-h-nan", ["run", "--h-over-dx", "nan"], "h_over_dx", None),
    ("run-h-out-of-range", ["run", "--h-over-dx", "0.79"], "h_over_dx", None),
    ("run-courant-neg-inf", ["run", "--courant", "-inf"], "courant", None),
    ("run-reynolds-subnormal", ["run", "--n", "4", "--reynolds", "5e-324"], "reynolds", None),
    ("run-reynolds-zero", ["run", "--reynolds", "0"], "reynolds", None),
    ("run-shepard", ["run", "--shepard", "maybe"], "shepard", None),
    ("run-jitter-too-big", ["run", "--arrangement", "jittered", "--jitter", "0.6"], "jitter", None),
    ("run-jitter-on-lattice", ["run", "--jitter", "0.2"], "jitter", None),
    ("run-arrangement", ["run", "--arrangement", "random"], "arrangement", None),
    (
        "run-seed-negative",
        ["run", "--arrangement", "jittered", "--jitter", "0.1", "--seed", "-1"],
        "seed",
        None,
    ),
    ("run-kernel-long", ["run", "--kernel", LONG], "kernel", None),
    ("run-snapshots-nan", ["run", "--mode", "march", "--snapshots", "nan"], "snapshots", None),
    ("run-toml-400-digits", ["run", "big.toml"], "n:", None),
    ("run-toml-wall-method-true", ["run", "wm_true.toml"], "wall_method", None),
    ("run-toml-n-true", ["run", "n_true.toml"], "n:", None),
    pytest.param(
        "run-toml-long-key",
        ["run", "long_key.toml"],
        "scene",
        None,
    ),
    ("run-toml-invalid", ["run", "bad.toml"], "scene file", None),
    ("run-toml-nan", ["run", "nan.toml"], "courant", None),
    ("run-toml-binary", ["run", "bin.toml"], "scene file", None),
    ("run-toml-missing", ["run", "nope.toml"], "scene file", None),
    ("run-out-txt", ["run", "--n", "4", "--out", "t.txt"], "--out", None),
    ("run-out-proc", ["run", "--n", "4", "--out", "/proc/x.json"], "--out", None),
    ("run-out-missing-folder", ["run", "--n", "4", "--out", "nope/r.json"], "--out", None),
    pytest.param(
        "run-toml-deep",
        ["run", "deep.toml"],
        "scene file",
        None,
    ),
    pytest.param(
        "run-wall-method-inf",
        ["run", "--wall-method", "inf"],
        "wall_method",
        None,
    ),
    pytest.param(
        "run-out-empty",
        ["run", "--n", "4", "--out", ""],
        "--out",
        None,
    ),
    pytest.param(
        "run-out-proc-before-work",
        ["run", "--n", "4", "--out", "/proc/x.json"],
        "--out",
        "solve",
    ),
    pytest.param(
        "run-out-npz-folder",
        ["run", "--n", "4", "--out", "afolder.json"],
        "--out",
        "solve",
    ),
    pytest.param(
        "run-march-zero-steps",
        ["run", "--n", "4", "--mode", "march", "--t-end", "1e-6", "--out", "m.json"],
        "t_end",
        None,
    ),
    pytest.param(
        "run-memory",
        ["run", "--n", "120"],
        "memory",
        "memory",
    ),
    ("run-scene-unknown", ["run", "--scene", "pipe"], "scene", None),
    ("run-tg-steady", ["run", "--scene", "taylor-green", "--n", "8"], "mode", None),
    (
        "run-body-force-text",
        ["run", "--scene", "channel", "--body-force", "1,x"],
        "body_force",
        None,
    ),
    ("run-body-force-one", ["run", "--scene", "channel", "--body-force", "1"], "body_force", None),
    ("run-jitter-on-lattice", ["run", "--jitter", "0.2"], "jitter", None),
    ("run-wall-velocity", ["run", "--wall-velocity", "slip"], "wall_velocity", None),
    # --- converge ---------------------------------------------------------------------------
    ("converge-sizes-plusminus", ["converge", "--sizes", "+-10", "20"], "--sizes", None),
    ("converge-sizes-superscript", ["converge", "--sizes", "1²", "20"], "--sizes", None),
    ("converge-ref-400-digits", ["converge", "--reference-n", BIG], "--reference-n", None),
    ("converge-out-txt", ["converge", "--sizes", "4", "5", "6", "--out", "c.txt"], "--out", None),
    pytest.param(
        "converge-one-size",
        ["converge", "--sizes", "10"],
        "--sizes",
        None,
    ),
    pytest.param(
        "converge-two-sizes",
        ["converge", "--sizes", "10", "17"],
        "--sizes",
        None,
    ),
    pytest.param(
        "converge-duplicates",
        ["converge", "--sizes", "5", "5", "6", "7"],
        "--sizes",
        None,
    ),
    pytest.param(
        "converge-ref-below-sizes",
        ["converge", "--sizes", "5", "6", "7", "--reference-n", "4"],
        "--reference-n",
        None,
    ),
    pytest.param(
        "converge-out-proc-before-work",
        ["converge", "--sizes", "4", "5", "6", "--out", "/proc/x.json"],
        "--out",
        "solve",
    ),
    pytest.param(
        "converge-memory",
        ["converge", "--sizes", "10", "20", "120"],
        "memory",
        "memory",
    ),
    # --- plan -------------------------------------------------------------------------------
    ("plan-n-superscript", ["plan", "--n", "1²"], "n:", None),
    ("plan-courant-nan", ["plan", "--courant", "nan"], "courant", None),
    ("plan-toml-400-digits", ["plan", "big.toml"], "n:", None),
    pytest.param(
        "plan-march-courant-5",
        ["plan", "--mode", "march", "--courant", "5"],
        "courant",
        None,
    ),
    # --- reference --------------------------------------------------------------------------
    ("reference-n-plusminus", ["reference", "--n", "+-10"], "--n", None),
    ("reference-n-400-digits", ["reference", "--n", BIG], "--n", None),
    ("reference-tol-nan", ["reference", "--tol", "nan"], "--tol", None),
    ("reference-grid-superscript", ["reference", "--grid", "1²"], "--grid", None),
    ("reference-out-proc", ["reference", "--n", "4", "--out", "/proc/x.json"], "--out", None),
    pytest.param(
        "reference-out-npz",
        ["reference", "--n", "4", "--out", "ref.npz"],
        "--out",
        None,
    ),
    pytest.param(
        "reference-memory",
        ["reference", "--n", "64"],
        "memory",
        "memory",
    ),
    # --- report -----------------------------------------------------------------------------
    pytest.param(
        "report-profile",
        ["report", "--profile", LONG],
        "--profile",
        None,
    ),
    pytest.param(
        "report-out-proc-before-work",
        ["report", "--profile", "test", "--out", "/proc/x.html", "--results", "res"],
        "--out",
        "report",
    ),
    pytest.param(
        "report-out-txt",
        ["report", "--profile", "test", "--out", "r.txt"],
        "--out",
        "report",
    ),
    ("report-jobs-zero", ["report", "--profile", "test", "--jobs", "0"], "--jobs", "report"),
    ("report-jobs-text", ["report", "--profile", "test", "--jobs", LONG], "--jobs", "report"),
    (
        "report-dask-local-zero",
        ["report", "--profile", "test", "--dask-local", "0"],
        "--dask-local",
        "report",
    ),
    (
        "report-scheduler-blank",
        ["report", "--profile", "test", "--scheduler", " "],
        "--scheduler",
        "report",
    ),
    (
        "report-jobs-and-dask",
        ["report", "--jobs", "2", "--dask-local", "2"],
        "--dask-local",
        "report",
    ),
    (
        "report-external-missing",
        ["report", "--profile", "test", "--external", "nope.csv"],
        "--external",
        "report",
    ),
    (
        "report-external-long-name",
        ["report", "--profile", "test", "--external", LONG],
        "--external",
        "report",
    ),
    (
        "report-external-nan",
        ["report", "--profile", "test", "--external", "nan.csv"],
        "--external",
        "report",
    ),
    (
        "report-external-no-columns",
        ["report", "--profile", "test", "--external", "nocols.csv"],
        "--external",
        "report",
    ),
    (
        "report-external-format",
        ["report", "--profile", "test", "--external", "old.json"],
        "--external",
        "report",
    ),
    (
        "converge-jobs-zero",
        ["converge", "--sizes", "4", "5", "6", "--jobs", "0"],
        "--jobs",
        "solve",
    ),
    (
        "converge-dask-local-text",
        ["converge", "--sizes", "4", "5", "6", "--dask-local", "1²"],
        "--dask-local",
        "solve",
    ),
    (
        "converge-scheduler-blank",
        ["converge", "--sizes", "4", "5", "6", "--scheduler", ""],
        "--scheduler",
        "solve",
    ),
    # --- bench ------------------------------------------------------------------------------
    ("bench-unknown-case", ["bench", "nope"], "cases", None),
    pytest.param(
        "bench-out-proc-before-work",
        ["bench", "steady_n10", "--out", "/proc/x.json"],
        "--out",
        "bench",
    ),
    pytest.param(
        "bench-out-txt",
        ["bench", "steady_n10", "--out", "b.txt"],
        "--out",
        "bench",
    ),
    (
        "bench-compare-not-a-revision",
        ["bench", "steady_n10", "--compare", "no-such-rev-xyz"],
        "--compare",
        "bench",
    ),
    (
        "bench-repeat-zero",
        ["bench", "steady_n10", "--compare", "HEAD", "--repeat", "0"],
        "--repeat",
        "bench",
    ),
    # --- compare ----------------------------------------------------------------------------
    ("compare-missing-file", ["compare", "nope.csv"], "nope.csv", None),
    ("compare-format", ["compare", "big.toml", "--format", "xlsx"], "--format", None),
    ("compare-mask-nan", ["compare", "big.toml", "--mask", "nan"], "--mask", None),
    ("compare-out-txt", ["compare", "big.toml", "--out", "c.txt"], "--out", None),
    # --- sweep ------------------------------------------------------------------------------
    ("sweep-missing-file", ["sweep", "nope.toml"], "nope.toml", None),
    ("sweep-jobs-superscript", ["sweep", "big.toml", "--jobs", "1²"], "--jobs", None),
    ("sweep-bad-study", ["sweep", "big.toml"], "n", None),
    # --- trade / advise ---------------------------------------------------------------------
    ("trade-profile", ["trade", "--profile", LONG], "--profile", None),
    ("trade-jobs-superscript", ["trade", "--jobs", "1²"], "--jobs", None),
    ("trade-out-txt", ["trade", "--out", "t.txt"], "--out", "solve"),
    ("trade-out-missing-folder", ["trade", "--out", "nope/t.json"], "--out", "solve"),
    ("trade-cases-file", ["trade", "--out", "t.json", "--cases", "old.json"], "--cases", "solve"),
    ("advise-target-nan", ["advise", "--target-error", "nan"], "--target-error", None),
    ("advise-target-negative", ["advise", "--target-error", "-1e-3"], "--target-error", None),
    ("advise-target-long", ["advise", "--target-error", BIG], "--target-error", None),
    ("advise-mask", ["advise", "--target-error", "1e-3", "--mask", "0.7"], "--mask", None),
    (
        "advise-budget-zero",
        ["advise", "--target-error", "1e-3", "--budget-s", "0"],
        "--budget-s",
        None,
    ),
    (
        "advise-memory-inf",
        ["advise", "--target-error", "1e-3", "--max-memory-gb", "inf"],
        "--max-memory-gb",
        None,
    ),
    ("advise-metric", ["advise", "--target-error", "1e-3", "--metric", LONG], "metric", None),
    (
        "advise-trade-missing",
        ["advise", "--target-error", "1e-3", "--trade", "nope.json"],
        "--trade",
        None,
    ),
    (
        "advise-trade-not-a-record",
        ["advise", "--target-error", "1e-3", "--trade", "old.json"],
        "--trade",
        None,
    ),
    (
        "advise-scene-out-txt",
        ["advise", "--target-error", "1e-3", "--scene-out", "a.txt"],
        "--scene-out",
        None,
    ),
    # --- atlas ------------------------------------------------------------------------------
    ("atlas-profile", ["atlas", "--profile", LONG], "--profile", None),
    ("atlas-jobs-superscript", ["atlas", "--jobs", "1²"], "--jobs", None),
    ("atlas-dask-zero", ["atlas", "--dask-local", "0"], "--dask-local", None),
    ("atlas-out-txt", ["atlas", "--out", "a.txt"], "--out", None),
    ("atlas-out-proc", ["atlas", "--out", "/proc/x.json"], "--out", None),
]


def _overquoted(line: str) -> bool:
    """True if the line quotes more than ~80 characters of one of the long values."""
    return any(c * 81 in line for c in "x9k")


def _call(argv, capsys):
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse
        code = exc.code
    cap = capsys.readouterr()
    return code, cap.err


@pytest.mark.parametrize(
    "row, argv, param, patch",
    ROWS,
    ids=lambda x: x if isinstance(x, str) and not x.startswith(("x" * 10, "9" * 10)) else None,
)
def test_bad_input(row, argv, param, patch, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    _files(tmp_path)
    if row == "run-out-npz-folder":
        (tmp_path / "afolder.npz").mkdir()
    _patch(monkeypatch, patch)
    before = _snapshot(tmp_path)
    code, err = _call(argv, capsys)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert "Traceback" not in err
    assert code == 2, f"exit {code}: {err[:300]}"
    assert len(lines) == 1, err[:500]
    assert param in lines[0], lines[0]
    assert not _overquoted(lines[0])
    assert _snapshot(tmp_path) == before


def test_every_command_is_in_the_catalogue():
    from isph_verify.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    argvs = [r.values[1] if hasattr(r, "values") else r[1] for r in ROWS]
    assert set(sub.choices) == {a[0] for a in argvs}


# --- through a real process: the exit status and stderr the shell sees -------------------

SUBPROCESS_ROWS = [
    (["run", "--n", "1²"], "n:"),
    (["taylor", "--out", "/proc/x.json"], "--out"),
    (["run", "big.toml"], "n:"),
    (["converge", "--sizes", "+-10", "20"], "--sizes"),
]


@pytest.mark.parametrize("argv, param", SUBPROCESS_ROWS)
def test_bad_input_in_a_process(argv, param, tmp_path):
    _files(tmp_path)
    before = _snapshot(tmp_path)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.run(
        [sys.executable, "-m", "isph_verify.cli", *argv],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
        check=False,
    )
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert len(lines) == 1 and param in lines[0]
    assert _snapshot(tmp_path) == before


# --- generated scenes and flags ------------------------------------------------------------
# The generators leave out what rows above test one by one (wall_method "inf", march t_end
# below one step, courant near the limit, memory), so that every generated example is cheap.

_INVALID_NUMBER_TEXT = st.sampled_from(
    [
        "+-10",
        "1²",
        "nan",
        "inf",
        "-inf",
        "",
        "1_0",
        "abc",
        BIG,
        "1e400",
        "5e-324",
        "٣",
        "0x10",
        "1,5",
        LONG,
    ]
)
_INT_KEYS = {"n": (3, 12)}
_FLOAT_KEYS = {
    "h_over_dx": (0.8, 2.5),
    "eta_over_h": (0.0, 1.0),
    "fictitious_distance": (0.05, 10.0),
    "reynolds": (1e-6, 1.0),
    "lid_speed": (1e-3, 10.0),
}
_CHOICES = {
    "kernel": ["cubic", "quintic", "wendland2"],
    "wall_method": [1, 2, 3],
    "corner": ["static", "lid"],
    "pressure_gauge": ["mean", "pin"],
    "solver": ["auto", "direct"],
}


@st.composite
def scene_values(draw):
    """(key -> value) for a steady scene: valid, at the boundary, or invalid."""
    vals = {"n": draw(st.integers(3, 12))}
    for key in draw(
        st.lists(st.sampled_from(sorted({**_FLOAT_KEYS, **_CHOICES})), max_size=3, unique=True)
    ):
        kind = draw(st.sampled_from(["valid", "boundary", "invalid"]))
        if key in _FLOAT_KEYS:
            lo, hi = _FLOAT_KEYS[key]
            if kind == "valid":
                v = draw(st.floats(lo, hi, allow_nan=False))
            elif kind == "boundary":
                v = draw(st.sampled_from([lo, hi]))
            else:
                v = draw(
                    st.one_of(
                        st.floats(hi * 1.01 + 1e-3, 1e300),
                        st.floats(-1e300, -1e-3),
                        _INVALID_NUMBER_TEXT,
                        st.booleans(),
                    )
                )
        else:
            v = draw(
                st.sampled_from(_CHOICES[key])
                if kind != "invalid"
                else st.one_of(st.text(max_size=20), st.integers(-5, 0), st.booleans(), st.just(4))
            )
        vals[key] = v
    if draw(st.integers(0, 4)) == 0:  # sometimes a bad n
        vals["n"] = draw(
            st.one_of(
                st.integers(-3, 2),
                st.integers(4001, 10**30),
                _INVALID_NUMBER_TEXT,
                st.booleans(),
                st.floats(3.5, 9.5),
            )
        )
    return vals


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    return '"' + str(v).replace("\\", "\\\\").replace('"', '\\"') + '"'


def _check_outcome(code, err, before, after):
    assert "Traceback" not in err
    assert code in (0, 2), f"exit {code}: {err[:300]}"
    if code == 2:
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert len(lines) == 1 and not _overquoted(lines[0]), err[:500]
        assert after == before


@settings(
    max_examples=25,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(scene_values(), st.sampled_from(["toml", "flags"]))
def test_generated_scenes(tmp_path_factory, values, how):
    tmp = tmp_path_factory.mktemp("gen")
    out = tmp / "r.json"
    if how == "toml":
        scene = tmp / "s.toml"
        scene.write_text("".join(f"{k} = {_toml_value(v)}\n" for k, v in values.items()))
        argv = ["run", str(scene), "--out", str(out)]
    else:
        argv = ["run", "--out", str(out)]
        for k, v in values.items():
            argv += [f"--{k.replace('_', '-')}", str(v).lower() if isinstance(v, bool) else str(v)]
    before = _snapshot(tmp)
    buf = io.StringIO()
    with contextlib.redirect_stderr(buf), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code
    _check_outcome(code, buf.getvalue(), before, _snapshot(tmp))
    if code == 0:
        assert out.exists() and out.with_suffix(".npz").exists()
