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


def _build_one(sid: str, results) -> tuple:
    """Section ``sid`` and the checks it made; ``(None, [])`` when it is optional and not
    wanted (``wanted(results)``: e.g. the external files' section)."""
    m = section_module(sid)
    if hasattr(m, "wanted") and not m.wanted(results):
        return None, []
    checks: list = []
    return _section(m.build, results, checks), checks


def build_sections(chosen, results, workers: int = 1) -> tuple[list, list]:
    """The sections ``chosen`` (ids, in order) and their checks, in that order.

    With ``workers`` > 1 they are built in that many fresh processes (spawn, as the study
    engine's workers): a section reads only the result files and makes its own figures, so
    they are independent, and drawing the figures is the report's serial tail after a
    parallel study (about 25 s of the full profile). The sections and checks are the same
    either way (tested)."""
    if workers < 2 or len(chosen) < 2:
        parts = [_build_one(sid, results) for sid in chosen]
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(min(workers, len(chosen)), mp_context=ctx) as pool:
            futures = [pool.submit(_build_one, sid, results) for sid in chosen]
            parts = [f.result() for f in futures]
    body = [sec for sec, _ in parts if sec is not None]
    return body, [c for _, cs in parts for c in cs]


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
    chosen = list(SECTIONS) if sections is None else check_sections(sections)
    if external and "external" not in chosen:
        chosen.append("external")
    workers = jobs or dask_local or 1  # (a remote cluster's size is not ours to use here)
    body, checks = build_sections(chosen, results, workers)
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
