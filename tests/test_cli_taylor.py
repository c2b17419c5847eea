"""`isph-verify taylor` (issue 2): JSON output, the paper's values, input errors, --out."""

from __future__ import annotations

import json
import math

import pytest

from isph_verify import cli

KEYS = {"kernel", "h_over_dx", "eta_over_h", "laplacian_factor", "gradient_factor"}


def run(argv):
    """main() returns the status for handled errors; argparse errors raise SystemExit(2)."""
    try:
        return cli.main(argv)
    except SystemExit as exc:
        return exc.code


def test_json_output(capsys):
    """One JSON object on stdout with the required keys; the values are the paper's factor at
    h = dx (|rel| < 5e-10, see test_taylor.test_paper_factors) and, for the gradient, the same
    closed form 3/4 (2 + 2 sqrt2 t^2)/(2 + t^3), t = 2 - sqrt 2 (rtol 1e-14)."""
    rc = cli.main(["taylor", "--kernel", "cubic", "--h-over-dx", "1.0", "--json"])
    out, err = capsys.readouterr()
    assert rc == 0 and err == ""
    lines = out.splitlines()
    assert len(lines) == 1 and out.endswith("\n")
    res = json.loads(lines[0])
    assert KEYS <= set(res)
    assert (res["kernel"], res["h_over_dx"], res["eta_over_h"]) == ("cubic", 1.0, 0.0)
    assert abs(res["laplacian_factor"] / 1.012227083 - 1) < 5e-10
    t = 2 - math.sqrt(2)
    assert res["gradient_factor"] == pytest.approx(
        0.75 * (2 + 2 * math.sqrt(2) * t**2) / (2 + t**3), rel=1e-14
    )
    assert res["paper_laplacian_factor"] == 1.012227083


@pytest.mark.parametrize("kernel", ["quintic", "wendland2"])
def test_json_other_kernels_and_eta(capsys, kernel):
    """Other kernels and eta: no paper value is attached (it is only for cubic, eta = 0);
    the factors are finite and within 10% of 1 at h = 1.3 dx (measured 0.96-1.01)."""
    assert (
        cli.main(
            ["taylor", "--kernel", kernel, "--h-over-dx", "1.3", "--eta-over-h", "0.1", "--json"]
        )
        == 0
    )
    res = json.loads(capsys.readouterr().out)
    assert res["kernel"] == kernel and res["eta_over_h"] == 0.1
    assert "paper_laplacian_factor" not in res
    assert abs(res["laplacian_factor"] - 1) < 0.1 and abs(res["gradient_factor"] - 1) < 0.1


def test_text_output(capsys):
    """Human-readable output names the paper value for h = 1.2 dx."""
    assert cli.main(["taylor", "--h-over-dx", "1.2"]) == 0
    out = capsys.readouterr().out
    assert "0.9910335785" in out and "paper: 0.9910335789" in out


@pytest.mark.parametrize(
    "argv, name",
    [
        (["--kernel", "gauss"], "--kernel"),
        (["--kernel", ""], "--kernel"),
        (["--h-over-dx", "0"], "--h-over-dx"),
        (["--h-over-dx", "-1.5"], "--h-over-dx"),
        (["--h-over-dx", "nan"], "--h-over-dx"),
        (["--h-over-dx", "inf"], "--h-over-dx"),
        (["--h-over-dx", "abc"], "--h-over-dx"),
        (["--h-over-dx", "0.3"], "--h-over-dx"),  # no neighbours for the cubic (need > 0.5)
        (["--h-over-dx", "21"], "--h-over-dx"),
        (["--h-over-dx"], "--h-over-dx"),  # argparse: missing value
        (["--eta-over-h", "-0.1"], "--eta-over-h"),
        (["--eta-over-h", "NaN"], "--eta-over-h"),
        (["--density", "exact"], "--density"),  # argparse: invalid choice
    ],
)
def test_bad_input(capsys, argv, name):
    """Status 2, nothing on stdout, exactly one line on stderr that names the parameter, no
    traceback (both the InputError path and the argparse SystemExit path)."""
    rc = run(["taylor", *argv, "--json"])
    out, err = capsys.readouterr()
    assert rc == 2
    assert out == ""
    lines = err.strip("\n").split("\n")
    assert len(lines) == 1, err
    assert name in lines[0]
    assert "Traceback" not in err


def test_out_writes_file(tmp_path, capsys):
    """--out writes the same numbers plus provenance."""
    path = tmp_path / "taylor.json"
    assert cli.main(["taylor", "--h-over-dx", "1.2", "--json", "--out", str(path)]) == 0
    printed = json.loads(capsys.readouterr().out)
    saved = json.loads(path.read_text())
    assert saved["laplacian_factor"] == printed["laplacian_factor"]
    assert abs(saved["laplacian_factor"] / 0.9910335789 - 1) < 5e-10
    assert "versions" in saved and "git_revision" in saved


def test_out_missing_folder(tmp_path, capsys):
    """--out into a folder that does not exist: status 2, one line naming --out, and nothing
    written (neither the file nor the folder nor a temporary file)."""
    target = tmp_path / "missing" / "taylor.json"
    rc = run(["taylor", "--json", "--out", str(target)])
    out, err = capsys.readouterr()
    assert rc == 2 and out == ""
    assert len(err.strip("\n").split("\n")) == 1 and "--out" in err
    assert not target.parent.exists()
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("kind", ["folder", "empty"])
def test_out_is_a_folder(tmp_path, capsys, kind):
    """--out naming an existing folder (or the empty name): status 2 and one line naming --out
    instead of an IsADirectoryError traceback; the folder is left as it was."""
    target = str(tmp_path) if kind == "folder" else ""
    rc = run(["taylor", "--json", "--out", target])
    out, err = capsys.readouterr()
    assert rc == 2 and out == ""
    assert len(err.strip("\n").split("\n")) == 1 and "--out" in err
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------------------------------
# issue 14: --jitter / --seed / --arrangement (per-particle statistics off the lattice)
# ---------------------------------------------------------------------------------------------


def _json(argv, capsys):
    assert cli.main(["taylor", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_lattice_arrangement_unchanged(capsys):
    """--arrangement lattice --jitter 0 prints exactly today's object (no new keys)."""
    base = _json(["--h-over-dx", "1.2"], capsys)
    same = _json(
        ["--h-over-dx", "1.2", "--arrangement", "lattice", "--jitter", "0", "--seed", "5"], capsys
    )
    assert same == base and "off_lattice" not in base


@pytest.mark.verification
def test_jittered_zero_reproduces_lattice_factors(capsys):
    """--arrangement jittered --jitter 0: every interior particle has the lattice factors
    (mean within 1e-13 of the lattice value, std < 1e-13), consistency errors < 1e-13."""
    res = _json(
        ["--h-over-dx", "1.2", "--arrangement", "jittered", "--jitter", "0", "--n-side", "16"],
        capsys,
    )
    st = res["off_lattice"]["statistics"]
    for key in ("laplacian_factor", "gradient_factor"):
        assert abs(st[key]["mean"] - res[key]) < 1e-13 and st[key]["std"] < 1e-13
    for key in (
        "zeroth_order",
        "first_order_position",
        "first_order_gradient",
        "laplacian_linear_error",
        "laplacian_factor_xy",
    ):
        assert max(abs(st[key]["min"]), abs(st[key]["max"])) < 1e-13


@pytest.mark.verification
def test_jittered_statistics_and_seed(capsys):
    """Jitter 0.1, h = 1.2 dx, N = 32: the Laplacian factor spreads (measured std 0.015 with
    seed 3: asserted in [0.005, 0.05]); the linear-field response of [16], O(jitter), is
    measured 0.091 mean (asserted in [0.03, 0.3]); the same seed gives identical JSON, another
    seed different numbers; the corrected set has factor 1 at every particle (1e-12)."""
    argv = ["--h-over-dx", "1.2", "--jitter", "0.1", "--seed", "3"]
    a, b = _json(argv, capsys), _json(argv, capsys)
    assert a == b
    st = a["off_lattice"]["statistics"]
    assert a["off_lattice"]["arrangement"] == "jittered"
    assert set(st["laplacian_factor"]) == {"mean", "std", "min", "max"}
    assert 0.005 <= st["laplacian_factor"]["std"] <= 0.05
    assert 0.03 <= st["laplacian_linear_error"]["mean"] <= 0.3
    c = _json([*argv[:-1], "4"], capsys)
    assert c["off_lattice"]["statistics"] != st
    corr = _json([*argv, "--operators", "corrected"], capsys)["off_lattice"]["statistics"]
    for key in ("laplacian_factor", "gradient_factor"):
        assert abs(corr[key]["min"] - 1) < 1e-12 and abs(corr[key]["max"] - 1) < 1e-12


@pytest.mark.parametrize(
    "argv, name",
    [
        (["--jitter", "0.6"], "--jitter"),
        (["--jitter", "nan"], "--jitter"),
        (["--jitter", "0.1", "--arrangement", "lattice"], "--jitter"),
        (["--arrangement", "random"], "--arrangement"),
        (["--seed", "-1"], "--seed"),
        (["--seed", "1.5"], "--seed"),
        (["--n-side", "3", "--jitter", "0.1"], "--n-side"),
    ],
)
def test_bad_disorder_input(capsys, argv, name):
    """Status 2, one line naming the option, nothing on stdout."""
    rc = run(["taylor", *argv, "--json"])
    out, err = capsys.readouterr()
    assert rc == 2 and out == ""
    assert len(err.strip("\n").split("\n")) == 1 and name in err


@pytest.mark.parametrize("argv", [["taylor"], ["taylor", "--json"]])
def test_a_closed_stdout_is_not_a_crash(argv):
    """`isph-verify taylor | head -1`: the reader goes away; exit 0, no traceback (never 1).

    The pipe's read end is closed before the command starts, so its first write fails with
    EPIPE deterministically (Python ignores SIGPIPE, so it is a BrokenPipeError)."""
    import os
    import subprocess
    import sys

    r, w = os.pipe()
    os.close(r)
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "isph_verify", *argv], stdout=w, stderr=subprocess.PIPE
        )
    finally:
        os.close(w)
    assert proc.returncode == 0, proc.stderr.decode()[-400:]
    assert b"Traceback" not in proc.stderr
