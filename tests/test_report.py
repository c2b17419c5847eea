"""`isph-verify report`: built from the tiny hidden ``test`` profile (a few seconds), every
section present, self-contained, rendered from the result files, and bad input refused
with one line and exit status 2, leaving an earlier report untouched."""

import importlib.util
import io
import json
import shutil
from html.parser import HTMLParser
from importlib import resources

import pytest

from isph_verify.cli import main
from isph_verify.report import build_report
from isph_verify.report import producers
from isph_verify.studies import cases
from isph_verify.report.profiles import profile_jobs
from isph_verify.progress import Progress
from isph_verify.report.sections.speed import pareto_front

# the MMS producer needs sympy (verify/mms.py), which is not a declared dependency
NO_SYMPY = [] if importlib.util.find_spec("sympy") else ["mms"]

SECTIONS = [
    "Summary",
    "Operators",
    "The paper reproduced",
    "SPH against the grid reference",
    "Speed against accuracy",
    "Stability at the extremes",
    "Scenes",
    "Disordered particles and corrected operators",
    "Provenance",
]


class _Tags(HTMLParser):
    """Every (tag, attrs) of a document and the h2 titles."""

    def __init__(self):
        super().__init__()
        self.tags, self.titles = [], []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self.tags.append((tag, attrs))
        if tag == "h2" and "data-title" in attrs:
            self.titles.append(attrs["data-title"])


def parse(html):
    p = _Tags()
    p.feed(html)
    return p


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    folder = tmp_path_factory.mktemp("report")
    res = build_report("test", folder / "index.html", quiet=True)
    return folder, res, (folder / "index.html").read_text()


def test_every_section_heading_in_order(built):
    _, res, html = built
    assert parse(html).titles == SECTIONS  # the seven sections of issue 6, in this order
    assert res["sections"] == SECTIONS


def test_self_contained_no_network(built):
    """No http(s) or protocol-relative URL in any src/href, no external scripts or styles:
    the file works offline from file://. Every figure is an embedded PNG."""
    _, _, html = built
    tags = parse(html).tags
    urls = [a[k] for _, a in tags for k in ("src", "href") if a.get(k)]
    assert not [u for u in urls if u.startswith(("http:", "https:", "//"))]
    assert not [t for t, a in tags if t == "link" or (t == "script" and "src" in a)]
    imgs = [a["src"] for t, a in tags if t == "img"]
    assert len(imgs) >= 10  # Figures 3-8, Taylor curves, error maps, Pareto, stability, MMS
    assert all(src.startswith("data:image/png;base64,") for src in imgs)


def test_summary_states_every_check_with_number_and_tolerance(built):
    """The test profile computes everything except the paper's 100 x 100 Table 1 reference,
    so the two Taylor factors pass and the Table 1 ratio checks say WAITING (no number)."""
    _, res, html = built
    assert res["counts"]["pass"] >= 10
    assert "1.0122270835" in html and "0.9910335785" in html  # measured factors, 10 decimals
    assert "to 9 significant digits" in html
    assert html.count("no paper ratios") == 2  # methods 1 and 2 of the test profile
    assert res["missing"] == NO_SYMPY  # every producer exists in this checkout


def test_second_build_reuses_every_result_file(built, tmp_path):
    folder, res, _ = built
    again = build_report("test", tmp_path / "again.html", results_dir=res["results"], quiet=True)
    # every file reused, the shipped ones too (keyed by their content: a file git changes
    # gets a new key and is re-read)
    assert again["computed"] == 0 and again["cached"] == len(profile_jobs("test"))
    assert again["cached"] == len(
        [p for p in (folder / "results").glob("*.json") if not p.name.endswith(".failed.json")]
    )


def test_renders_from_the_result_files_not_recomputing(built, tmp_path):
    """Change a number inside a cached result file: the report shows the changed number (and
    fails the check), so it reads the file instead of recomputing the physics."""
    folder, res, _ = built
    shutil.copytree(res["results"], tmp_path / "results")
    [path] = [
        p
        for p in (tmp_path / "results").glob("taylor-*.json")
        if json.loads(p.read_text())["h_over_dx"] == 1.0
    ]
    rec = json.loads(path.read_text())
    rec["laplacian_factor"] = 1.0123456789
    path.write_text(json.dumps(rec))
    out = build_report(
        "test", tmp_path / "index.html", results_dir=tmp_path / "results", quiet=True
    )
    html = (tmp_path / "index.html").read_text()
    assert out["computed"] == 0
    row = (
        '<td class="fail">FAIL</td><td>Taylor factor, cubic kernel, h = 1 dx</td>'
        "<td>1.0123456789</td>"
    )
    assert row in html  # the summary shows the file's (tampered) number, and fails it
    assert out["counts"]["fail"] >= 1


def test_missing_producer_is_said_plainly(built, tmp_path, monkeypatch):
    """A producer whose code is absent: its section says "Not available" and why, the
    summary marks the check WAITING, and no FEM number appears."""
    folder, res, _ = built
    shutil.copytree(res["results"], tmp_path / "results")
    for p in [
        *(tmp_path / "results").glob("reference-*"),
        *(tmp_path / "results").glob("shipped-*"),
    ]:
        p.unlink()

    def absent(params):
        raise producers.Unavailable("the FEM reference is not in this checkout yet")

    from dataclasses import replace

    for name in ("reference", "shipped"):
        monkeypatch.setitem(cases.PRODUCERS, name, replace(cases.get_producer(name), fn=absent))
    out = build_report(
        "test", tmp_path / "index.html", results_dir=tmp_path / "results", quiet=True
    )
    html = (tmp_path / "index.html").read_text()
    grid = html[html.index('id="grid"') : html.index('id="speed"')]
    assert "Not available" in grid and "not in this checkout yet" in grid
    assert "<table" not in grid and "<img" not in grid  # no FEM number, no figure
    assert '<td class="waiting">WAITING</td><td>FEM psi_min against the Stokes value' in html
    assert out["missing"] == ["reference", "shipped", "shipped"] + NO_SYMPY
    assert out["counts"]["waiting"] >= 1


def test_pareto_front():
    """(time, error): (1, 5) and (2, 3) and (4, 1) are not beaten; (3, 4) is beaten by (2, 3)."""
    assert pareto_front([1, 2, 3, 4], [5, 3, 4, 1]) == [0, 1, 3]


def test_templates_are_package_data():
    """The templates load through the package (PackageLoader), so they ship in the wheel."""
    names = {p.name for p in (resources.files("isph_verify.report") / "templates").iterdir()}
    assert {"report.html.j2", "macros.html.j2", "style.css", "check.js"} <= names


# ---- bad input: one line, exit 2, an earlier report untouched --------------------------


def _earlier(folder):
    out = folder / "index.html"
    out.write_text("<html>earlier report</html>")
    return out


def _one_line_error(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("isph-verify report: error:"), err
    return err[0]


def test_unknown_profile(tmp_path, capsys):
    out = _earlier(tmp_path)
    assert main(["report", "--profile", "huge", "--out", str(out), "--quiet"]) == 2
    line = _one_line_error(capsys)
    assert "--profile" in line and "quick" in line and "full" in line
    assert out.read_text() == "<html>earlier report</html>"
    assert not (tmp_path / "results").exists()  # refused before any work


def test_output_folder_not_a_folder(tmp_path, capsys):
    """The output 'folder' is a regular file: unwritable even for root."""
    (tmp_path / "plain").write_text("x")
    assert (
        main(
            [
                "report",
                "--profile",
                "test",
                "--out",
                str(tmp_path / "plain" / "index.html"),
                "--quiet",
            ]
        )
        == 2
    )
    assert "--out" in _one_line_error(capsys)


def test_output_folder_read_only(tmp_path, capsys):
    import os

    if os.geteuid() == 0:
        pytest.skip(
            "root writes into read-only folders; covered by test_output_folder_not_a_folder"
        )
    ro = tmp_path / "ro"
    ro.mkdir()
    out = _earlier(ro)
    ro.chmod(0o500)
    try:
        assert main(["report", "--profile", "test", "--out", str(out), "--quiet"]) == 2
        assert "not writable" in _one_line_error(capsys)
        assert out.read_text() == "<html>earlier report</html>"
    finally:
        ro.chmod(0o700)


def test_corrupt_result_file_is_recomputed(built, tmp_path, capsys):
    """A truncated result file (as by a crash mid-write elsewhere) is never trusted and never
    fatal: the study engine warns, recomputes it, and the report is written."""
    folder, res, _ = built
    shutil.copytree(res["results"], tmp_path / "results")
    victim = sorted((tmp_path / "results").glob("converge-*.json"))[0]
    good = json.loads(victim.read_text())
    victim.write_text('{"rows": [1, 2')
    out = _earlier(tmp_path)
    assert (
        main(
            [
                "report",
                "--profile",
                "test",
                "--out",
                str(out),
                "--results",
                str(tmp_path / "results"),
            ]
        )
        == 0
    )
    cap = capsys.readouterr()
    assert f"{victim.name} is corrupt" in cap.err and "recomputing" in cap.err
    assert "1 computed" in cap.out
    again = json.loads(victim.read_text())["rows"]
    assert [(r["rms_u"], r["rms_v"]) for r in again] == [
        (r["rms_u"], r["rms_v"]) for r in good["rows"]
    ]
    assert out.read_text() != "<html>earlier report</html>"


def test_result_file_with_unexpected_content(built, tmp_path, capsys):
    """Valid JSON without what its producer writes (e.g. edited by hand): still one line."""
    folder, res, _ = built
    shutil.copytree(res["results"], tmp_path / "results")
    victim = sorted((tmp_path / "results").glob("converge-*.json"))[0]
    rec = json.loads(victim.read_text())
    del rec["rows"]
    victim.write_text(json.dumps(rec))
    out = _earlier(tmp_path)
    assert (
        main(
            [
                "report",
                "--profile",
                "test",
                "--out",
                str(out),
                "--results",
                str(tmp_path / "results"),
                "--quiet",
            ]
        )
        == 2
    )
    line = _one_line_error(capsys)
    assert "unexpected content" in line and "'rows'" in line and "--fresh" in line
    assert out.read_text() == "<html>earlier report</html>"


def test_progress_bar_on_stderr(built, tmp_path, capsys):
    """Without --quiet the engine's bar goes to stderr (one line per finished case when not a
    terminal; a reused study runs only its canary), the result line to stdout with the
    engine's closing counts; --quiet (used by every other CLI test here) prints no bar."""
    _, res, _ = built
    args = [
        "report",
        "--profile",
        "test",
        "--out",
        str(tmp_path / "r.html"),
        "--results",
        res["results"],
    ]
    assert main(args) == 0
    cap = capsys.readouterr()
    bars = [ln for ln in cap.err.splitlines() if ln.startswith("[")]
    jobs = len(profile_jobs("test"))
    assert len(bars) == 2 and "canary" in bars[0] and f"{jobs} cases" in bars[-1]
    assert bars[-1].startswith("[" + "#" * 28 + "]")  # full bar at the end
    assert cap.out.startswith("report (test):")
    assert f"{jobs} cases: 0 computed, {jobs} reused, 0 failed" in cap.out


def test_quiet_progress_writes_nothing():
    stream = io.StringIO()
    bar = Progress(3, quiet=True, stream=stream)
    bar.step("a")
    bar.advance("a")
    bar.finish()
    assert stream.getvalue() == ""


@pytest.mark.slow
def test_quick_profile_cold(tmp_path):
    """The README's default, from a cold cache: every job computed, none waiting (its time is
    measured by `isph-verify bench report_quick`, not asserted here)."""
    res = build_report("quick", tmp_path / "index.html", quiet=True)
    assert res["computed"] > 0 and res["cached"] == 0
    assert res["missing"] == NO_SYMPY
    assert res["counts"]["waiting"] == 0  # the quick profile has the paper's reference


@pytest.mark.slow
def test_full_profile_cold(tmp_path):
    """The paper's resolutions and beyond, with the full trade study and atlas (its time is
    `isph-verify bench report_full_jobs2_vs_serial`)."""
    res = build_report("full", tmp_path / "index.html", quiet=True)
    assert res["missing"] == NO_SYMPY and res["counts"]["waiting"] == 0


SECTION_IDS = ["operators", "paper", "grid", "speed", "stability", "scenes", "disorder"]


@pytest.mark.parametrize("k", range(len(SECTION_IDS)))
def test_one_section_reads_only_its_jobs_and_waits_for_none(built, tmp_path, k):
    """`report --sections ID`: the jobs are those the section reads (its READS) and asks for,
    all of them already in the full build's cache (none computed), and the section has every
    result it needs: no check waits. Its heading sits between the summary and provenance."""
    _, res, _ = built
    sid = SECTION_IDS[k]
    one = build_report(
        "test", tmp_path / "one.html", results_dir=res["results"], quiet=True, sections=[sid]
    )
    assert one["computed"] == 0 and one["failed"] == 0
    assert one["sections"] == ["Summary", SECTIONS[k + 1], "Provenance"]
    assert 0 < one["cached"] < len(profile_jobs("test"))
    # every check of the section has the verdict it has in the whole report (a job the
    # section reads but --sections left out would turn its checks into WAITING)
    mine, whole = _verdicts((tmp_path / "one.html").read_text()), _verdicts(built[2])
    mine = {v for v in mine if not v[1].startswith("every result file")}  # provenance's count
    assert mine and mine <= whole


def _verdicts(html: str) -> set:
    """(verdict, check) pairs of a report's summary table."""
    import html as _html
    import re

    text = _html.unescape(" ".join(re.sub(r"<[^>]+>", " ", html).split()))
    return set(re.findall(r"\b(PASS|FAIL|WAITING|ERROR) (.+?) §\d", text))


def test_unknown_section_is_refused_before_any_work(tmp_path, capsys):
    out = tmp_path / "r" / "index.html"
    assert (
        main(["report", "--profile", "test", "--sections", "operators,nope", "--out", str(out)])
        == 2
    )
    err = capsys.readouterr().err
    assert "--sections: unknown section 'nope'" in err and "valid: operators" in err
    assert not (tmp_path / "r").exists()


def test_sections_built_in_worker_processes_are_the_same(built):
    """``build_sections`` with 2 worker processes gives the sections (figures included, bit
    for bit) and checks, in order, of the in-process build."""
    from isph_verify.report import profiles
    from isph_verify.report.build import build_sections
    from isph_verify.report.pipeline import run_jobs
    from isph_verify.report.sections import SECTIONS

    _, res, _ = built
    results = run_jobs(profile_jobs("test"), res["results"], quiet=True, canary=False)
    results.settings, results.profile = profiles.settings("test"), "test"
    serial = build_sections(list(SECTIONS), results, 1)
    parallel = build_sections(list(SECTIONS), results, 2)
    assert len(serial[0]) >= 5 and len(serial[1]) >= 10  # a real report, not an empty one
    assert [s.id for s in parallel[0]] == [s.id for s in serial[0]]
    assert parallel == serial
