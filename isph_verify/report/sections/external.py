"""Particle output of another SPH code (`isph-verify report --external FILE...`): the tables
of `isph-verify compare` (errors per file and metric; with several resolutions the observed
orders with their 95 % bands, the asymptotic-range verdict and the least-squares uncertainty
of Eca & Hoekstra, J. Comput. Phys. 2014) and the errors against the spacing.

Shown only when the report was given external files (``wanted``)."""

from __future__ import annotations

from pathlib import Path

from .. import blocks as b
from .. import figures
from ..blocks import Section
from .common import missing_text


# the report's profile jobs (by producer) this section reads besides its own ``jobs``:
# ``report --sections`` runs only the jobs of the sections it renders
READS = ()


def wanted(results) -> bool:
    return results.entry("external") is not None


def build(results, checks) -> Section:
    sec = Section("external", 0, "External particle files")
    rec = results.get("external")
    if rec is None:
        sec.wait("External files: " + missing_text(results, "external"))
        return sec
    names = [n for n in rec["metrics"] if ":" not in n]  # per-region fields are in the JSON
    t = rec["taylor"]
    sec.add(
        b.text(
            f"{len(rec['files'])} file(s) read as `isph-verify compare` reads them "
            f"(columns by name, fluid particles only, unit cavity) and judged against "
            f"the `{rec['reference']['name']}` reference; Taylor factors for the "
            f"{t['kernel']} kernel at h = {t['h_over_dx']:g} dx, eta = "
            f"{t['eta_over_h']:g} h (pressure factor {b.num(t['pressure_factor'], 6)}); "
            f"corner mask r = {rec['mask']:g}."
        )
    )
    # the names given to this report (a reused result may have been read under another name:
    # it is keyed by the files' contents)
    given = results.entry("external").job.params.get("files", [])
    shown = given if len(given) == len(rec["files"]) else [f["path"] for f in rec["files"]]
    rows = [
        [Path(name).name, f["particles"], b.num(f["spacing"], 4)]
        + [b.num(f["errors"].get(n)) for n in names]
        for name, f in zip(shown, rec["files"])
    ]
    sec.add(
        b.table(
            "Errors per file (as `isph-verify compare`)",
            ["file", "particles", "spacing"] + names,
            rows,
        )
    )
    orders = rec.get("orders") or {}
    if orders:
        rows = []
        for n in names:
            o = orders.get(n)
            if o is None:
                continue
            band = o.get("band") or [None, None]
            g = o.get("lsq_gci") or {}
            rows.append(
                [
                    n,
                    b.num(o.get("order")),
                    f"[{b.num(band[0])}, {b.num(band[1])}]",
                    b.cell(
                        "yes" if o.get("asymptotic") else "no",
                        "pass" if o.get("asymptotic") else "hl",
                    ),
                    o.get("reason") or "",
                    b.num(g.get("u_fine")),
                    g.get("estimator", ""),
                ]
            )
        sec.add(
            b.table(
                "Observed orders over the files (95 % band; least-squares uncertainty "
                "of the finest error, Eca & Hoekstra 2014, with 4 or more files)",
                ["metric", "order", "band", "asymptotic", "why not", "U (finest)", "estimator"],
                rows,
            )
        )
        sp = [f["spacing"] for f in rec["files"]]
        lines = [
            {"x": sp, "y": [f["errors"].get(n) for f in rec["files"]], "marker": "o", "label": n}
            for n in names
            if all(
                isinstance(f["errors"].get(n), (int, float)) and f["errors"][n] > 0
                for f in rec["files"]
            )
        ]
        if lines:
            sec.add(
                b.figure(
                    "fig-external",
                    figures.line_panels(
                        [
                            {
                                "title": "external files against the reference",
                                "xlabel": "spacing / L",
                                "ylabel": "error",
                                "logx": True,
                                "logy": True,
                                "lines": lines,
                            }
                        ],
                        ncols=1,
                    ),
                    "Errors of the external files against their spacing (log-log).",
                )
            )
    else:
        sec.add(b.text("One file: no observed order (give files at several resolutions)."))
    return sec
