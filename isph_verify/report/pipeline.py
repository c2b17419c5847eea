"""Run or reuse the jobs of a profile through the study engine; load their results for the
sections.

Every job is a study case (``studies.cases.make_case(job.producer, job.params)``): its result
files are ``<results>/<producer>-<key16>.json`` (+ ``.npz``), content-hashed by the producer,
its version, its defaults-filled params and the numerics version, written atomically as each
case finishes (``studies.store``), so an interrupted report resumes where it stopped and a
second report with the same profile recomputes nothing. The engine's canary recomputes one
reused case and compares it; a result file that is damaged on disk (not strict JSON, NaN, a
wrong stamp, an NPZ whose hash does not match) is never trusted: it is recomputed with a
warning. Failed jobs are recorded (``<stem>.failed.json``) and shown by their sections; the
report still renders.

The report layer only reads results: the producers live in ``studies.report_producers``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from .jobs import Job


@dataclass
class Entry:
    job: Job
    # "computed", "cached" (reused), "missing" (producer or input not in the checkout),
    # "failed"
    status: str
    path: Path | None = None
    record: dict | None = None
    message: str = ""
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return self.record is not None


@dataclass
class Results:
    folder: Path
    entries: list[Entry] = field(default_factory=list)
    study: object = None  # the engine's StudyResult (counts, canary, executor)
    profile: str = "quick"  # the report profile (sections that assemble a study read it)

    def entry(self, producer: str, **params) -> Entry | None:
        for e in self.entries:
            if e.job.matches(producer, **params):
                return e
        return None

    def get(self, producer: str, **params) -> dict | None:
        e = self.entry(producer, **params)
        return e.record if e is not None else None

    def all(self, producer: str, **params) -> list[Entry]:
        return [e for e in self.entries if e.job.matches(producer, **params) and e.ok]

    def fields(self, entry: Entry | None) -> dict | None:
        """The arrays of the NPZ stored with a result (hash-checked, no pickle), or None."""
        if entry is None or not entry.ok:
            return None
        from ..studies import store

        if not (entry.record.get("engine") or {}).get("npz"):
            return None
        try:
            return store.load_arrays(entry.path.parent, entry.record)
        except FileNotFoundError:
            return None
        except (OSError, ValueError) as exc:  # zip/value errors, hash mismatch: damaged
            raise InputError(
                f"result file: the NPZ of {entry.path.name!r} is damaged "
                f"({str(exc)[:80]}); delete it or use --fresh"
            ) from None

    def fields_at(self, entry: Entry | None, name: str | None = None) -> dict | None:
        """The NPZ beside a result file (kept for older callers: ``name`` is ignored, the
        engine's stamp names the file)."""
        return self.fields(entry)


def prepare_folder(folder: Path, what: str) -> Path:
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(
            f"{what}: cannot create folder {str(folder)[:80]!r} "
            f"({exc.strerror or exc.__class__.__name__})"
        ) from None
    if not folder.is_dir() or not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(f"{what}: folder {str(folder)[:80]!r} is not writable")
    return folder


UNAVAILABLE = "Unavailable: "


def plan_cases(jobs: list[Job]):
    """Each job's case (or, for a producer not in this checkout, the reason), validated
    before any work: a bad parameter is an InputError (one line)."""
    from ..studies.cases import make_case

    out = []
    for job in jobs:
        try:
            out.append((job, make_case(job.producer, job.params), ""))
        except InputError as exc:
            if str(exc).startswith("producer: unknown"):
                out.append((job, None, f"no producer {job.producer!r} in this checkout"))
            else:
                raise
    return out


def run_jobs(
    jobs: list[Job],
    folder: Path,
    fresh: bool = False,
    quiet: bool = False,
    executor=None,
    canary: bool = True,
) -> Results:
    """Run (or reuse) every job in ``folder`` with the study engine.

    Parameters
    ----------
    jobs : list of Job
        The profile's jobs; equal cases run once.
    folder : path
        The results folder (created).
    fresh : bool
        Recompute every case.
    quiet : bool
        No progress bar, no warnings.
    executor : studies executor, optional
        Default ``Serial()``; not closed here.
    canary : bool
        Recompute one reused case and compare it (``studies.engine``).

    Returns
    -------
    Results
        One Entry per job, in the jobs' order.
    """
    from ..studies.engine import run_study

    folder = prepare_folder(folder, "--results")
    planned = plan_cases(jobs)
    cases = [c for _, c, _ in planned if c is not None]
    study = run_study(cases, folder, executor, quiet=quiet, canary=canary, fresh=fresh)
    by_key = {r.case.key: r for r in study.results}
    results = Results(folder, study=study)
    workers = getattr(executor, "workers", 1) if executor is not None else 1
    for job, case, why in planned:
        if case is None:
            results.entries.append(Entry(job, "missing", message=why))
            continue
        r = by_key[case.key]
        path = folder / f"{case.stem}.json"
        if r.status == "failed":
            msg = r.message
            status = "missing" if msg.startswith(UNAVAILABLE) else "failed"
            results.entries.append(
                Entry(job, status, message=msg.removeprefix(UNAVAILABLE), seconds=r.seconds)
            )
            continue
        rec = dict(r.record)
        st = rec.get("engine", {})
        # what older readers (blocks.source) look for: never written to disk
        rec["report_job"] = {
            "producer": job.producer,
            "params": job.params,
            "key": case.key,
            "seconds": st.get("seconds", r.seconds),
            "created": st.get("created"),
        }
        status = "computed" if r.status == "computed" else "cached"
        msg = ""
        if get_volatile(job.producer):
            msg = (
                f"timings measured {st.get('created', '?')} on {st.get('host') or '?'}"
                + (
                    f" beside {workers - 1} other worker(s)"
                    if status == "computed" and workers > 1
                    else ""
                )
                + ("" if status == "computed" else ", reused (--fresh re-measures)")
            )
        results.entries.append(
            Entry(job, status, path, rec, msg, seconds=float(st.get("seconds", r.seconds)))
        )
    return results


def get_volatile(producer: str) -> bool:
    from ..studies.cases import get_producer

    return get_producer(producer).volatile


def numbers(record) -> np.ndarray:
    """Every number of a record (volatile keys and the stamp left out), in a fixed order: what
    two executors must agree on bit for bit."""
    from ..studies.engine import strip_volatile

    out: list[float] = []

    def walk(x):
        if isinstance(x, dict):
            for k in sorted(x):
                if k != "report_job":
                    walk(x[k])
        elif isinstance(x, list):
            for v in x:
                walk(v)
        elif isinstance(x, (int, float)) and not isinstance(x, bool):
            out.append(float(x))

    walk(strip_volatile(record))
    return np.asarray(out, dtype=np.float64)
