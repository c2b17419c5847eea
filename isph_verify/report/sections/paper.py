"""Section 3, The paper reproduced: Table 1a/1b beside the published numbers, Figures 3-8."""

from __future__ import annotations

import numpy as np

from ...verify.convergence import fit_order
from ...reference_data import paper_table1
from .. import blocks as b
from .. import figures
from ..blocks import Check, Section
from ..figures import COLOURS
from .common import best_reference, missing_text

# the report's profile jobs (by producer) this section reads besides its own ``jobs``:
# ``report --sections`` runs only the jobs of the sections it renders
READS = ("converge", "run", "shipped", "reference")

RATIO_TOL = 0.30
RATIO_MIN_N = 25  # the coarse levels lie outside the asymptotic range (as the tests assert)
ORDER_TOL = 0.15
MARCH_TOL = 1e-6


def build(results, checks) -> Section:
    sec = Section("paper", 3, "The paper reproduced")
    s = results.settings
    _table1(sec, results, checks, s)
    _figure8(sec, results, s)
    _figure8_fem(sec, results)
    _profiles(sec, results, s)
    _flow(sec, results, s)
    _march(sec, results, checks, s)
    return sec


def _table1(sec, results, checks, s):
    sec.add(
        b.text(
            "Table 1: RMS of u and v on y = 0.5 against the same method's h = dx "
            f"solution at N = {s['table_ref']} (`isph-verify converge`), beside the "
            "paper's numbers and our/paper ratio. Ratios outside 1 +- 30% are marked."
        )
    )
    for h, name in ((1.0, "Table 1a (h = dx)"), (1.2, "Table 1b (h = 1.2 dx)")):
        if h not in s["h_values"]:
            continue
        for m in s["methods"]:
            rec = results.get(
                "converge",
                h_over_dx=h,
                wall_method=m,
                reference_n=s["table_ref"],
                sizes=s["table_sizes"],
            )
            if rec is None:
                sec.wait(
                    f"{name}, method {m}: "
                    + missing_text(results, "converge", h_over_dx=h, wall_method=m)
                )
                continue
            rows, judged = [], []  # judged: (ratio, n, component) entering the check
            for r in rec["rows"]:
                cells = [r["n"], b.num(r["dx"], 4)]
                for c in ("u", "v"):
                    ratio = r.get(f"ratio_{c}")  # present only where the paper has a number
                    bad = ratio is not None and not abs(ratio - 1) <= RATIO_TOL  # NaN: bad
                    cells += [
                        b.num(r[f"rms_{c}"]),
                        b.num(r.get(f"paper_rms_{c}")),
                        b.cell(b.num(ratio), "fail" if bad else ""),
                    ]
                    if ratio is not None and r["n"] >= RATIO_MIN_N:
                        judged.append((ratio, r["n"], c))
                cells.append(b.num(r["seconds"], 2))
                rows.append(cells)
            worst = None
            if judged:  # argmax of |ratio - 1| returns a NaN's index first: it is reported
                dev = np.abs(np.array([j[0] for j in judged], dtype=float) - 1)
                worst = judged[int(np.argmax(dev))]
            rates, paper = rec["rates"], rec.get("paper", {})
            fitted = paper.get("rates_fitted_to_paper_table", {})
            note = (
                f"Fitted order (all levels but the reference): u {b.num(rates['u']['order'])}, "
                f"v {b.num(rates['v']['order'])}; fitted to the paper's table: "
                f"u {b.num(fitted.get('u'))}, v {b.num(fitted.get('v'))}."
            )
            sec.add(
                b.table(
                    f"{name}, method {m}",
                    ["N", "dx", "RMS u", "paper", "ratio", "RMS v", "paper", "ratio", "time (s)"],
                    rows,
                    note,
                )
            )
            if paper_table1(m, h) is None:  # not one of the paper's methods (Method 4):
                continue  # its column is shown beside the paper's, with nothing to compare
            label = f"{name}, method {m}: ratios to the paper, N >= {RATIO_MIN_N}"
            if worst is None:
                checks.append(
                    Check(
                        label,
                        "paper",
                        "n/a",
                        f"within 1 +- {RATIO_TOL:.0%}",
                        "waiting",
                        "no paper ratios: the reference is not the "
                        "paper's 100 x 100 solution in this profile",
                    )
                )
            else:
                checks.append(
                    b.check(
                        label,
                        "paper",
                        f"worst {b.num(worst[0])} ({worst[2]}, N = {worst[1]})",
                        f"within 1 +- {RATIO_TOL:.0%}",
                        abs(worst[0] - 1) <= RATIO_TOL,
                        [j[0] for j in judged],
                        [rec],
                    )
                )
            if fitted.get("u") is not None and worst is not None:  # same 100 x 100 reference
                orders = [rates[c]["order"] for c in ("u", "v")] + [fitted[c] for c in ("u", "v")]
                du = (
                    float(np.max(np.abs(np.subtract(orders[:2], orders[2:]))))
                    if b.finite(orders)
                    else float("nan")
                )  # np.max keeps a NaN
                checks.append(
                    b.check(
                        f"{name}, method {m}: fitted order vs the paper's table",
                        "paper",
                        f"u {b.num(orders[0])} / {b.num(orders[2])}, "
                        f"v {b.num(orders[1])} / {b.num(orders[3])}",
                        f"within +- {ORDER_TOL}",
                        du <= ORDER_TOL,
                        [du, orders],
                        [rec],
                    )
                )


def _figure8(sec, results, s):
    panels = []
    for h in s["h_values"]:
        for c in ("u", "v"):
            lines = []
            for m in s["methods"]:
                rec = results.get(
                    "converge",
                    h_over_dx=h,
                    wall_method=m,
                    reference_n=s["table_ref"],
                    sizes=s["table_sizes"],
                )
                if rec is None:
                    continue
                rows = [r for r in rec["rows"] if r[f"rms_{c}"] > 0]
                dx = np.array([r["dx"] for r in rows])
                fit = rec["rates"][c]
                lines.append(
                    {
                        "x": dx,
                        "y": [r[f"rms_{c}"] for r in rows],
                        "marker": "o",
                        "ls": "none",
                        "color": COLOURS[m],
                        "label": f"method {m} (order {b.num(fit['order'])})",
                    }
                )
                if fit["order"] is not None:
                    lines.append(
                        {
                            "x": dx,
                            "y": fit["constant"] * dx ** fit["order"],
                            "color": COLOURS[m],
                            "lw": 0.9,
                        }
                    )
                pt = rec.get("paper", {}).get("table")
                if pt:
                    pairs = [(1 / (n + 1), e) for n, e in zip(pt["sizes"], pt[c]) if e > 0]
                    lines.append(
                        {
                            "x": [p[0] for p in pairs],
                            "y": [p[1] for p in pairs],
                            "marker": "x",
                            "ls": "none",
                            "color": COLOURS[m],
                            "label": f"paper, method {m}",
                        }
                    )
            if lines:
                panels.append(
                    {
                        "title": f"RMS {c} on y = 0.5, h = {h:g} dx",
                        "xlabel": "dx / L",
                        "ylabel": f"RMS {c} / U",
                        "lines": lines,
                        "logx": True,
                        "logy": True,
                        "legend": "lower right",
                    }
                )
    if panels:
        sec.add(
            b.figure(
                "fig-8",
                figures.line_panels(panels),
                "Figure 8 redrawn: error against dx, with least-squares fitted orders "
                "(lines); crosses: the paper's Table 1.",
            )
        )
    else:
        sec.wait("Figure 8: no convergence results.")


def _figure8_fem(sec, results):
    from ..profiles import FIGURES_5_8

    rec = results.get("shipped", path=FIGURES_5_8)
    if rec is None:
        sec.wait("Figure 8 against the FEM: " + missing_text(results, "shipped", path=FIGURES_5_8))
        return
    fem = (rec.get("reference") or {}).get("fem") or {}
    panels = []
    for h in rec["h_over_dx"]:
        for c in ("u", "v"):
            lines = []
            for m in rec["methods"]:
                e = rec["error_vs_dx"].get(f"method_{m}/h_over_dx_{h:g}")
                if not e or f"fem_rms_{c}" not in e:
                    continue
                fit = fit_order(e["dx"], e[f"fem_rms_{c}"])
                own = fit_order(e["dx"], e[f"rms_{c}"])
                # the reference level itself (error 0) has no place on a log axis
                kept = [(x, y) for x, y in zip(e["dx"], e[f"rms_{c}"]) if y > 0]
                lines += [
                    {
                        "x": e["dx"],
                        "y": e[f"fem_rms_{c}"],
                        "marker": "s",
                        "color": COLOURS[m],
                        "label": f"method {m} vs FEM (order {b.num(fit['order'])})",
                    },
                    {
                        "x": [k[0] for k in kept],
                        "y": [k[1] for k in kept],
                        "marker": "o",
                        "ls": "--",
                        "color": COLOURS[m],
                        "label": f"method {m}, paper metric (order {b.num(own['order'])})",
                    },
                ]
            if lines:
                panels.append(
                    {
                        "title": f"RMS {c} on y = 0.5, h = {h:g} dx",
                        "xlabel": "dx / L",
                        "ylabel": f"RMS {c} / U",
                        "logx": True,
                        "logy": True,
                        "lines": lines,
                        "legend": "lower right",
                    }
                )
    if panels:
        sec.add(
            b.figure(
                "fig-8-fem",
                figures.line_panels(panels),
                "Figure 8 against an independent reference (data: reference/"
                f"{FIGURES_5_8}, isph_verify.verify.paper): error against the FEM "
                f"({fem.get('n', '?')} x {fem.get('n', '?')}, grading "
                f"{fem.get('grading', '?')}; solid) beside the paper's metric against "
                "the finest SPH run (dashed). Orders: least-squares fits over the "
                "points shown.",
            )
        )


def _steady_runs(results, s):
    return {
        (h, m): results.get("run", n=s["run_n"], h_over_dx=h, wall_method=m, mode="steady")
        for h in s["h_values"]
        for m in s["methods"]
    }


def _profiles(sec, results, s):
    runs = _steady_runs(results, s)
    ref_label, ref = best_reference(results)
    specs = [
        ("fig-5", "Figure 5 redrawn: u and v on y = 0.5", [("y05", "x", "u"), ("y05", "x", "v")]),
        ("fig-6", "Figure 6 redrawn: pressure on y = 0.5", [("y05", "x", "p")]),
        (
            "fig-7",
            (
                "Figure 7 redrawn: dP/dy on the bottom wall. The physical wall-normal "
                "pressure gradient is not zero (reference, dashed: peak about 2.5 at x = 0.25); "
                "Methods 1 and 3 reach about 0.36 of it (N = 100) and Method 2 has the opposite "
                "sign, so Method 2's near-zero wall gradient concerns the auxiliary condition "
                "dP/dn = 0, not accuracy"
            ),
            [("bottom_wall", "x", "dpdy")],
        ),
    ]
    for fig_id, caption, quantities in specs:
        panels = []
        for line, xkey, q in quantities:
            for h in s["h_values"]:
                lines = []
                for m in s["methods"]:
                    rec = runs[(h, m)]
                    if rec is None:
                        continue
                    data = rec["centreline"][line] if line != "bottom_wall" else rec[line]
                    lines.append(
                        {
                            "x": data[xkey],
                            "y": data[q],
                            "color": COLOURS[m],
                            "label": f"SPH method {m}",
                            "lw": 1.3,
                        }
                    )
                if ref is not None:  # both pressures have zero mean (FEM: over the domain)
                    data = ref["centreline"][line] if line != "bottom_wall" else ref[line]
                    lines.append(
                        {
                            "x": data[xkey],
                            "y": data[q],
                            "color": "k",
                            "ls": "--",
                            "lw": 1.0,
                            "label": ref_label,
                        }
                    )
                if lines:
                    where = "y = 0.5" if line == "y05" else "y = 0 (bottom wall)"
                    panels.append(
                        {
                            "title": f"{q} on {where}, h = {h:g} dx, N = {s['run_n']}",
                            "xlabel": "x / L",
                            "ylabel": q,
                            "lines": lines,
                        }
                    )
        if panels:
            sec.add(b.figure(fig_id, figures.line_panels(panels), caption + "."))
        else:
            sec.wait(f"{caption}: no steady run results.")


def _flow(sec, results, s):
    e = results.entry("run", n=s["run_n"], h_over_dx=1.0, wall_method=1, mode="steady")
    fields = results.fields(e) if e is not None and e.ok else None
    if fields is None:
        sec.wait(
            "Figure 4 (velocity vectors and streamlines): the steady run's NPZ fields "
            "are not available."
        )
        return
    sec.add(
        b.figure(
            "fig-4",
            figures.flow_field(fields, f"N = {s['run_n']}, h = dx, method 1"),
            "Figure 4 redrawn: velocity vectors and streamlines of the steady state, "
            "from the particle fields (NPZ) of `isph-verify run`.",
        )
    )


def _march(sec, results, checks, s):
    n = s["march_n"]
    march = results.get("run", n=n, mode="march")
    steady = results.get("run", n=n, h_over_dx=1.0, wall_method=1, mode="steady")
    if march is None or not march.get("history"):
        sec.wait(
            "Figure 3: "
            + (missing_text(results, "run", n=n, mode="march") or "the march has no snapshots")
        )
        return
    lines = [
        {"x": snap["y"], "y": snap["u"], "lw": 1.2, "label": f"t = {snap['t']:.3g} L^2/nu"}
        for snap in march["history"]
    ]
    lines.append(
        {
            "x": march["centreline"]["x05"]["y"],
            "y": march["centreline"]["x05"]["u"],
            "color": "k",
            "lw": 1.6,
            "label": f"end of march, t = {march['t_end']:.3g}",
        }
    )
    if steady is not None:
        lines.append(
            {
                "x": steady["centreline"]["x05"]["y"],
                "y": steady["centreline"]["x05"]["u"],
                "color": "orange",
                "ls": "--",
                "lw": 1.2,
                "label": "steady solve",
            }
        )
    sec.add(
        b.figure(
            "fig-3",
            figures.line_panels(
                [
                    {
                        "title": f"u on x = 0.5 during the march, N = {n}, h = dx, method 1",
                        "xlabel": "y / L",
                        "ylabel": "u / U",
                        "lines": lines,
                    }
                ],
                ncols=1,
                width=7.5,
                height=4.5,
            ),
            "Figure 3 redrawn: development of the x = 0.5 profile in time "
            "(`isph-verify run --mode march --snapshots ...`).",
        )
    )
    if steady is None:
        return
    # one array, one np.max: a NaN anywhere on either centreline makes diff NaN (Python's
    # max over the four would keep or drop it depending on where it sits)
    parts = []
    for ln in ("x05", "y05"):
        for q in ("u", "v"):
            a = np.asarray(march["centreline"][ln][q], dtype=float)
            r = np.asarray(steady["centreline"][ln][q], dtype=float)
            if a.shape != r.shape or a.size == 0:
                raise ValueError(
                    f"centreline {ln}.{q}: march and steady profiles differ in "
                    f"length ({a.size} vs {r.size})"
                )
            parts.append(np.abs(a - r))
    diff = float(np.max(np.concatenate(parts)))
    checks.append(
        b.check(
            f"march reaches the steady solution (N = {n})",
            "paper",
            f"max |u_march - u_steady| = {diff:.2e} on the centrelines ({march['steps']} steps)",
            f"<= {MARCH_TOL:g}",
            diff <= MARCH_TOL,
            [diff],
            [march, steady],
            f"march steady_tol {march['scene']['steady_tol']:g}",
        )
    )
