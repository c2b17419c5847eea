"""The building blocks a section is made of (rendered by templates/macros.html.j2), and the
verification checks collected for the summary."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from numbers import Real


def text(s: str) -> dict:
    return {"kind": "text", "text": s}


def missing(s: str) -> dict:
    """A plain notice that an input is not available: never a made-up number."""
    return {"kind": "missing", "text": s}


def figure(fig_id: str, src: str, caption: str) -> dict:
    return {"kind": "figure", "id": fig_id, "src": src, "caption": caption}


def table(caption: str, columns: list, rows: list, note: str = "") -> dict:
    """``rows``: lists of cells; a cell is a value or {"text": ..., "cls": "pass|fail|hl"}."""
    return {"kind": "table", "caption": caption, "columns": columns, "rows": rows, "note": note}


def cell(value, cls: str = "", href: str = "") -> dict:
    return {"text": value, "cls": cls, "href": href}


def num(x, digits: int = 3, fixed: bool = False) -> str:
    if x is None:
        return "n/a"
    if isinstance(x, bool):
        return str(x)
    if fixed:
        return f"{x:.{digits}f}"
    return f"{x:.{digits}g}" if abs(x) >= 1e-3 or x == 0 else f"{x:.{digits - 1}e}"


def params_text(params: dict) -> str:
    return json.dumps(params, sort_keys=True, separators=(", ", "="))[1:-1].replace('"', "")


@dataclass
class Check:
    name: str
    section: str  # id of the section holding the evidence
    value: str  # the measured number(s)
    tolerance: str  # the criterion
    status: str  # "pass", "fail", "waiting" (input missing), "error" (producer failed)
    detail: str = ""
    sources: tuple = ()  # job keys of the result files the check read (``source``)


@dataclass
class Section:
    id: str
    number: int
    title: str
    blocks: list = field(default_factory=list)
    status: str = "complete"  # "complete", "partial" (some inputs missing)

    def add(self, *blocks) -> None:
        self.blocks.extend(blocks)

    def wait(self, what: str) -> None:
        self.blocks.append(missing(what))
        self.status = "partial"


# ---------------------------------------------------------------------------------------------
# Evidence is never trusted blindly: a check passes only on finite numbers from records that
# hold nothing but finite numbers. Every reduction a check makes must propagate NaN (numpy's
# max/min/all, never Python's max(a, b), whose result depends on the order of a NaN).


def _numbers(value):
    """Every number in ``value`` (a number, None, or nested sequences / arrays)."""
    if getattr(value, "ndim", None) == 0 and hasattr(value, "item"):
        value = value.item()  # numpy scalars and 0-d arrays
    if value is None or isinstance(value, (str, bytes, bool)):
        yield value
    elif isinstance(value, Real):
        yield float(value)
    elif isinstance(value, dict):
        for v in value.values():
            yield from _numbers(v)
    else:
        try:
            items = list(value.ravel() if hasattr(value, "ravel") else value)
        except TypeError:
            yield value
            return
        if not items:
            yield None  # an empty list where numbers are expected: nothing to judge
        for v in items:
            yield from _numbers(v)


def finite(*values) -> bool:
    """True when every value (numbers, nested lists or arrays of them) is a finite real.

    None (a missing number), an empty sequence, a bool or a string is not: a check reading
    one has nothing to judge.

    Parameters
    ----------
    *values : number, sequence or array
        The numbers a check read.

    Returns
    -------
    bool
    """
    for v in values:
        for x in _numbers(v):
            if isinstance(x, bool) or not isinstance(x, float) or not math.isfinite(x):
                return False
    return True


def first_non_finite(obj, path: str = "") -> str | None:
    """Key path (``rows[2].rms_u``) of the first NaN or infinite number in a nested record,
    None if it holds none. None, strings and bools are not numbers and are skipped.

    The path is formed only for the bad value found (``_first_bad`` returns its keys): every
    check scans its records, and forming a path string per number was 0.26 s of the quick
    report under the profiler (122,000 calls)."""
    bad = _first_bad(obj)
    if bad is None:
        return None
    steps, leaf = bad
    for kind, key in reversed(steps):
        if kind == "key":
            path = f"{path}.{key}" if path else str(key)
        elif kind == "index":
            path = f"{path}[{key}]"
        else:  # an array's element
            path += "".join(f"[{int(i)}]" for i in key)
    return (path or "(value)") if leaf == "number" else path


def _first_bad(obj):
    """``(steps, leaf)`` of the first non-finite number in ``obj`` (steps leaf first:
    ("key", k), ("index", i), ("element", index tuple); leaf "number" or "array"), or None."""
    if isinstance(obj, dict):
        kind, items = "key", obj.items()
    elif isinstance(obj, (list, tuple)):
        kind, items = "index", enumerate(obj)
    elif isinstance(obj, float):
        return None if math.isfinite(obj) else ([], "number")
    elif hasattr(obj, "dtype") and getattr(obj.dtype, "kind", "") in "fc":
        import numpy as np

        arr = np.asarray(obj)
        if np.isfinite(arr).all():
            return None
        return [("element", tuple(np.argwhere(~np.isfinite(arr))[0]))], "array"
    else:
        return None
    for key, v in items:
        if type(v) is float:  # the common leaf, checked without a call
            if not math.isfinite(v):
                return [(kind, key)], "number"
            continue
        if v is None or type(v) in (str, int, bool):
            continue
        bad = _first_bad(v)
        if bad is not None:
            bad[0].append((kind, key))
            return bad
    return None


def source(record) -> str:
    """The job key naming a record's result file ("" for a record not from the pipeline)."""
    if not isinstance(record, dict):
        return ""
    job = record.get("report_job")
    return str(job.get("key", "")) if isinstance(job, dict) else ""


def _record_name(record) -> str:
    job = record.get("report_job") if isinstance(record, dict) else None
    if isinstance(job, dict):
        return f"{job.get('producer', 'result')} file {job.get('key', '')}".strip()
    return "result record"


def verdict(ok, *values, records=()) -> tuple[str, str]:
    """The status of a check and, when it fails on bad evidence, why.

    Parameters
    ----------
    ok : bool or numpy bool
        The criterion evaluated on the values (anything but True fails).
    *values : number, sequence or array
        Every number the criterion read: one that is not finite (or missing) fails the check.
    records : sequence of dict
        The result records the numbers came from: a record holding any non-finite number is
        damaged evidence (no writer of this package produces one), and fails every check
        reading it.

    Returns
    -------
    (str, str)
        ``("pass" | "fail", reason)``; the reason is "" unless bad evidence caused the fail.
    """
    for rec in records:
        bad = first_non_finite(rec)
        if bad is not None:
            return "fail", f"non-finite value at {bad} in the {_record_name(rec)}"
    if not finite(*values):
        return "fail", "a number the check reads is missing or not finite"
    np_true = getattr(ok, "dtype", None) is not None and ok.dtype.kind == "b" and ok.ndim == 0
    return ("pass" if ok is True or (np_true and bool(ok)) else "fail"), ""


def check(
    name: str, section: str, value: str, tolerance: str, ok, values=(), records=(), detail: str = ""
) -> Check:
    """A Check judged by ``verdict(ok, *values, records=records)``; its sources are the
    records' job keys. A failure on bad evidence is stated in the detail."""
    status, why = verdict(ok, *values, records=records)
    detail = "; ".join(t for t in (why, detail) if t)
    return Check(
        name, section, value, tolerance, status, detail, tuple(s for s in map(source, records) if s)
    )
