"""The report end to end: validate the outputs, run or reuse the jobs, build the sections,
render, write atomically (an earlier report survives every failure)."""

from __future__ import annotations

import datetime as _dt
import time
from pathlib import Path

from ..errors import InputError
from ..provenance import provenance, validate_output, write_text
from . import profiles
from .jobs import Job
from .pipeline import prepare_folder, run_jobs
from .render import render
from .sections import SECTIONS, check_sections, section_module, summary
from .sections import provenance as provenance_section


def _section(build, results, checks):
    """A section from the result files; a file that parses but lacks what its producer
    writes (edited, or from an incompatible version) is an input error, not a traceback."""
    try:
        return build(results, checks)
    except (KeyError, IndexError, TypeError, ValueError, AttributeError) as exc:
        where = build.__module__.rsplit(".", 1)[-1]
        raise InputError(
            f"result files: unexpected content for the {where} section "
            f"({exc.__class__.__name__}: {exc}); rebuild them with --fresh"
        ) from None


def external_job(files) -> Job:
    """The job of ``--external FILE...``, every file validated first (InputError, one line):
    it exists, its format is known, its particles read (columns, finite values, inside the
    domain, no duplicates) and the spacings are distinct."""
    from ..external import readers
    from ..studies.report_producers import external_config
    from ..verify import compare

    paths = []
    for f in files:
        p = Path(f)
        try:
            is_file = p.is_file()
        except OSError as exc:  # e.g. a name too long for the file system
            raise InputError(
                f"--external: cannot read {str(f)[:80]!r} "
                f"({exc.strerror or exc.__class__.__name__})"
            ) from None
        if not is_file:
            raise InputError(f"--external: {str(f)[:80]!r} does not exist")
        paths.append(str(p.resolve()))
    try:
        cfg = external_config({"files": paths})
        data = [
            readers.read_particles(f, fmt, None, None, 1.0, 1.0, (0.0, 0.0), 1.0)
            for f, fmt in zip(paths, cfg["formats"])
        ]
        compare.check_spacings([d["spacing"] for d in data])
    except InputError as exc:
        text = str(exc)
        raise InputError(text if text.startswith("--external") else f"--external: {text}") from None
    return Job("external", {"files": paths}, f"external files ({len(paths)})")


def build_report(
    profile: str = "quick",
    out="reports/index.html",
    results_dir=None,
    fresh: bool = False,
    quiet: bool = False,
    check: bool = False,
    jobs: int | None = None,
    dask_local: int | None = None,
    scheduler: str | None = None,
    external=None,
    canary: bool = True,
    sections=None,
) -> dict:
    """Build the report; returns {"out", "counts", "seconds", ...}. InputError on bad input.

    ``jobs`` (local processes), ``dask_local`` (a Dask LocalCluster of that many workers)
    or ``scheduler`` (an existing Dask scheduler) choose the study engine's executor (default:
    this process). ``external``: particle files of another code (``isph-verify compare``),
    shown in their own section. ``sections``: registered section ids to render (default
    all); only the jobs they read run. Failed jobs do not fail the build: their sections show
    the failure and the summary counts it (the CLI still exits 0, see ``report.cli``).
    """
    from ..studies.executors import make_executor

    # an unknown profile or section fails before any work
    job_list = profiles.profile_jobs(profile, sections)
    if external:
        job_list.append(external_job(external))
    out = Path(out)
    prepare_folder(out.parent if str(out.parent) else Path("."), "--out")
    validate_output(out, ".html")
    results_dir = Path(results_dir) if results_dir else out.parent / "results"
    t0 = time.perf_counter()
    executor = make_executor(jobs, dask_local, scheduler)
    try:
        results = run_jobs(
            job_list, results_dir, fresh=fresh, quiet=quiet, executor=executor, canary=canary
        )
    finally:
        executor.close()
    results.settings = profiles.settings(profile)
    results.profile = profile
    pipeline_s = time.perf_counter() - t0
    checks = []
    chosen = list(SECTIONS) if sections is None else check_sections(sections)
    if external and "external" not in chosen:
        chosen.append("external")
    mods = [section_module(sid) for sid in chosen]
    # a section may be optional (``wanted(results)``: e.g. the external files' section)
    body = [
        _section(m.build, results, checks)
        for m in mods
        if not hasattr(m, "wanted") or m.wanted(results)
    ]
    meta = {
        "profile": profile,
        "provenance": provenance(),
        "pipeline_s": pipeline_s,
        "created": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M:%S"),
        "files": sum(e.ok for e in results.entries),
        "computed": sum(e.status == "computed" for e in results.entries),
        "cached": sum(e.status == "cached" for e in results.entries),
        "failed": sum(e.status == "failed" for e in results.entries),
        "executor": results.study.executor if results.study is not None else "serial",
        "canary": results.study.canary if results.study is not None else None,
    }
    body.append(provenance_section.build(results, checks, meta))
    for number, sec in enumerate(body, start=2):  # numbered by the registry's order
        sec.number = number
    head = summary.build(checks, body)
    meta["counts"] = head.counts
    html = render([head, *body], meta, check=check)
    write_text(out, html)
    return {
        "out": str(out),
        "counts": head.counts,
        "seconds": time.perf_counter() - t0,
        "pipeline_s": pipeline_s,
        "results": str(results_dir),
        "computed": meta["computed"],
        "cached": meta["cached"],
        "failed": meta["failed"],
        "canary": meta["canary"],
        "executor": meta["executor"],
        "line": results.study.line if results.study is not None else "",
        "missing": [e.job.producer for e in results.entries if not e.ok],
        "sections": [s.title for s in (head, *body)],
    }
