"""Section 2, Operators: lattice Taylor factors per kernel and h/dx, MMS operator orders."""

from __future__ import annotations

import numpy as np

from .. import blocks as b
from .. import figures
from ...reference_data import paper as paper_data
from ..blocks import Section
from .common import missing_text, sig_digits_agree, waiting_check

# the report's profile jobs (by producer) this section reads besides its own ``jobs``:
# ``report --sections`` runs only the jobs of the sections it renders
READS = ("taylor", "mms")

# the paper's factors, read from reference/paper.json (the one place they are transcribed)
PAPER = {
    float(k.rsplit("_", 1)[1]): v
    for k, v in paper_data()["laplacian_factor"].items()
    if k.startswith("h_over_dx_")
}
TABLE_H = (0.8, 1.0, 1.2, 1.5, 2.0, 2.5)


def build(results, checks) -> Section:
    sec = Section("operators", 2, "Operators")
    sec.add(
        b.text(
            "Factor by which the lattice SPH Laplacian [16]/[17] and gradient [14] "
            "multiply the exact operators (summation density [13], eta = 0, the paper's "
            "Taylor analysis, section 2.3.4). Source: `isph-verify taylor`."
        )
    )
    direct = {h: results.get("taylor", kernel="cubic", h_over_dx=h) for h in PAPER}
    rows = []
    for h, paper in PAPER.items():
        rec = direct[h]
        if rec is None:
            sec.wait(missing_text(results, "taylor", kernel="cubic", h_over_dx=h))
            continue
        ok, tol = sig_digits_agree(rec["laplacian_factor"], paper, 9)
        checks.append(
            b.check(
                f"Taylor factor, cubic kernel, h = {h:g} dx",
                "operators",
                f"{rec['laplacian_factor']:.10f}",
                f"paper {paper} to 9 significant digits (|diff| <= {tol:.0e})",
                ok,
                [rec["laplacian_factor"]],
                [rec],
                f"difference {rec['laplacian_factor'] - paper:+.2e}",
            )
        )
        rows.append(
            [
                b.cell(f"{h:g}", "hl"),
                b.cell(f"{rec['laplacian_factor']:.10f}", "hl"),
                f"{paper}",
                b.cell("agrees" if ok is True else "differs", "pass" if ok is True else "fail"),
                f"{rec['gradient_factor']:.10f}",
                rec["n_neighbours"],
                f"{rec['density_ratio']:.8f}",
            ]
        )
    if rows:
        sec.add(
            b.table(
                "The paper's two factors (cubic spline kernel)",
                [
                    "h/dx",
                    "Laplacian factor",
                    "paper",
                    "9 digits",
                    "gradient factor",
                    "neighbours",
                    "rho / rho_nominal",
                ],
                rows,
            )
        )
    tab = (direct[1.0] or {}).get("table")
    if not tab:
        sec.wait("The factor table over h/dx (`isph-verify taylor --table`) is not available.")
    else:
        rows = []
        for kernel, t in tab.items():
            hs = np.asarray(t["h_over_dx"])
            for h in TABLE_H:
                k = np.flatnonzero(np.isclose(hs, h))
                if k.size:
                    hl = "hl" if kernel == "cubic" and h in PAPER else ""
                    rows.append(
                        [
                            b.cell(kernel, hl),
                            b.cell(f"{h:g}", hl),
                            b.cell(f"{t['laplacian_factor'][k[0]]:.10f}", hl),
                            f"{t['gradient_factor'][k[0]]:.10f}",
                        ]
                    )
        sec.add(
            b.table(
                "Factors per kernel and h/dx (highlighted: the paper's values)",
                ["kernel", "h/dx", "Laplacian factor", "gradient factor"],
                rows,
            )
        )
        cross = [
            [
                k,
                ", ".join(f"{c:.4f}" for c in t["crosses_one_at"]) or "none",
                f"{t['worst']['laplacian_factor']:.5f} at h/dx = {t['worst']['h_over_dx']:g}",
            ]
            for k, t in tab.items()
        ]
        sec.add(
            b.table(
                "Where the Laplacian factor equals 1, and its largest deviation",
                ["kernel", "factor = 1 at h/dx", "furthest from 1"],
                cross,
            )
        )
        panels = []
        for key, name in (
            ("laplacian_factor", "Laplacian [16]/[17]"),
            ("gradient_factor", "gradient [14]"),
        ):
            lines = [
                {"x": t["h_over_dx"], "y": t[key], "label": k, "lw": 1.4} for k, t in tab.items()
            ]
            if key == "laplacian_factor":
                lines.append(
                    {
                        "x": list(PAPER),
                        "y": list(PAPER.values()),
                        "ls": "none",
                        "marker": "o",
                        "color": "k",
                        "label": "paper (cubic)",
                    }
                )
            panels.append(
                {
                    "title": f"{name} factor against h/dx",
                    "xlabel": "h / dx",
                    "ylabel": "factor",
                    "lines": lines,
                    "hline": 1.0,
                }
            )
        sec.add(
            b.figure(
                "fig-taylor",
                figures.line_panels(panels),
                "Taylor factors against h/dx for every kernel; dotted: exact (1). "
                "The kinks are where new lattice neighbours enter the support.",
            )
        )
    mms = results.get("mms")
    if mms is None:
        sec.wait("MMS orders: " + missing_text(results, "mms"))
        waiting_check(
            checks,
            "MMS orders within their bands",
            "operators",
            "order within the band of each operator",
            results,
            "mms",
        )
    else:
        from .mms import add_mms

        add_mms(sec, mms, checks)
    return sec
