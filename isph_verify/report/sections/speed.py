"""Section 5, Speed against accuracy, on the trade study (``studies.trade``, issue 13): Pareto
fronts of error against time and against peak memory per metric (with and without corner
masks, by region), the fitted laws per family, the advisor's answers, what the corner mask
and the regularised lid change, and the paper's self-convergence metric only as a labelled
contrast."""

from __future__ import annotations

import math

import numpy as np

from .. import blocks as b
from .. import figures
from ..blocks import Section
from ..jobs import Job
from .common import missing_text

# the report's profile jobs (by producer) this section reads besides its own ``jobs``:
# ``report --sections`` runs only the jobs of the sections it renders
READS = ("converge",)

PROFILE_OF = {"test": "test", "quick": "quick", "full": "full"}
FRONT_METRICS = (
    "centreline_u",
    "centreline_u@0.1",
    "field_u",
    "field_u@0.1",
    "field_u@0.2",
    "field_u:interior",
    "field_u:wall",
    "field_u:corner",
    "field_v@0.1",
    "field_p@0.1",
)
LAW_METRICS = (
    "centreline_u",
    "field_u",
    "field_u@0.1",
    "field_u:interior",
    "field_u:wall",
    "field_u:corner",
    "field_p@0.1",
)
TARGETS = (1e-2, 3e-3, 1e-3, 3e-4, 1e-4)


def jobs(profile: str) -> list[Job]:
    """Every case of the trade study of the matching profile, one job each (so the study
    engine spreads them over its workers, largest first, and reuses each on rerun; the cases
    are the ones ``isph-verify trade`` runs, with the same cache keys)."""
    from ...studies.trade import plan_study

    out = []
    for p in plan_study(PROFILE_OF.get(profile, "quick")):
        case = p["case"]
        n = case.params["scene_keys"]["n"]
        out.append(Job(case.producer, case.params, f"trade: {p['family']} N={n}"))
    return out


class _Finished:
    """What ``studies.trade.assemble`` reads of a case: its record, or why it has none."""

    def __init__(self, entry):
        self.record = entry.record if entry is not None and entry.ok else None
        self.message = "no result" if entry is None else (entry.message or entry.status)


def trade_record(results) -> dict | None:
    """The trade record (``studies.trade.assemble``) from the report's finished trade cases,
    or None when none finished."""
    from ...studies.trade import assemble, nan_to_null, plan_study

    profile = PROFILE_OF.get(getattr(results, "profile", "quick"), "quick")
    plan = plan_study(profile)
    by_key = {
        p["case"].key: _Finished(results.entry(p["case"].producer, **p["case"].params))
        for p in plan
    }
    if not any(f.record is not None for f in by_key.values()):
        return None
    return nan_to_null(assemble(plan, by_key, profile))


def pareto_front(xs, ys) -> list[int]:
    """Indices of the points no other point beats in both cost and error, by cost."""
    from ...studies.trade import pareto_front as front

    return front(xs, ys)


def _n(x):
    return float("nan") if x is None else float(x)


def _label(row) -> str:
    scan = row.get("scan")
    extra = "" if not scan else " (" + ", ".join(f"{k} = {v}" for k, v in scan.items()) + ")"
    return row["family"] + extra


def build(results, checks) -> Section:
    sec = Section("speed", 5, "Speed against accuracy")
    rec = trade_record(results)
    if rec is None:
        sec.wait("The trade study: " + missing_text(results, "trade_case"))
        return sec
    rows = rec["rows"]
    sec.add(
        b.text(
            f"Trade study (`isph-verify trade --profile {rec['profile']}`): {len(rows)} steady "
            f"solves over {len(rec['families'])} families (kernel x h/dx x wall method x dummy "
            "velocity) and one-factor scans. Every error is against an independent reference: "
            f"uniform lid {rec['references']['uniform']}; regularised lid "
            f"{rec['references']['regularised']}. Time is the solve's wall time (build + solve), "
            "memory the case's own peak resident set (reset before the case; it includes the "
            "interpreter, about 0.1-0.2 GB). Laws: e = C dx^p on N >= 50, t = t0 + a N^b, "
            "m = m0 + c N^b."
        )
    )
    _fronts(sec, rec, checks)
    _laws(sec, rec, checks)
    _lids(sec, rec)
    _scenes(sec, rec, checks)
    _advice(sec, rec, checks)
    _march(sec, rec)
    _scans(sec, rec)
    _paper_contrast(sec, results)
    return sec


def _fronts(sec, rec, checks):
    rows = rec["rows"]
    table = []
    for m in FRONT_METRICS:
        fr = rec["pareto"].get(m)
        if not fr:
            continue
        for kind in ("time", "memory"):
            for i in fr[kind]:
                r = rows[i]
                table.append(
                    [
                        m,
                        kind,
                        _label(r),
                        r["config"]["n"],
                        b.num(r["cost"]["time_s"], 3),
                        b.num(r["cost"]["peak_rss_gb"], 3),
                        b.num(_n(r["errors"][m])),
                    ]
                )
    sec.add(
        b.table(
            "Pareto-optimal configurations per metric (uniform lid; error against the "
            "cached FEM), for error against time and against peak memory",
            ["metric", "cost", "configuration", "N", "time (s)", "peak RSS (GB)", "error"],
            table,
        )
    )
    uni = [
        i
        for i, r in enumerate(rows)
        if r["config"].get("scene", "cavity") == "cavity"
        and r["config"].get("lid_profile") == "uniform"
        and r["config"].get("corner") == "static"
    ]
    for m, fid in (("centreline_u", "fig-trade-cu"), ("field_u@0.1", "fig-trade-fu")):
        for kind, key, xl in (
            ("time", "time_s", "wall time of the solve (s)"),
            ("memory", "peak_rss_gb", "peak RSS of the case (GB)"),
        ):
            pts = [
                (
                    rows[i]["cost"][key],
                    _n(rows[i]["errors"][m]),
                    rows[i]["family"],
                    _colour(rows[i]["family"], rec["families"]),
                )
                for i in uni
            ]
            ok = [k for k, p in enumerate(pts) if math.isfinite(p[1])]
            front = [uni.index(i) for i in rec["pareto"][m][kind] if i in uni]
            sec.add(
                b.figure(
                    f"{fid}-{kind}",
                    figures.pareto_scatter(
                        pts,
                        front,
                        xl,
                        f"{m} (RMS against the FEM) / U",
                        f"{m} against {kind}, every configuration",
                    ),
                    f"{m} against {kind}; black: the Pareto front ({len(ok)} configurations).",
                )
            )
    errs = [_n(rows[i]["errors"]["centreline_u"]) for i in uni]
    cost = [rows[i]["cost"]["time_s"] for i in uni] + [rows[i]["cost"]["peak_rss_gb"] for i in uni]
    checks.append(
        b.check(
            "every trade configuration has a finite error and cost",
            "speed",
            f"{len(errs)} configurations",
            "finite",
            True,
            values=errs + cost,
            records=[rec],
        )
    )


def _colour(family, families):
    import matplotlib

    cmap = matplotlib.colormaps["tab20"]
    base = family.split(" /")[0]
    names = sorted({f.split(" /")[0] for f in families})
    return cmap(names.index(base) % 20) if base in names else "#777777"


def _law(rec, fam, metric):
    return next((la for la in rec["laws"] if la["family"] == fam and la["metric"] == metric), None)


def _scene_of(rec, fam) -> str:
    la = next((la for la in rec["laws"] if la["family"] == fam), None)
    return la["keys"].get("scene", "cavity") if la else "cavity"


def _laws(sec, rec, checks):
    table, orders = [], []
    for fam in rec["families"]:
        if " /" in fam or _scene_of(rec, fam) != "cavity":
            continue
        cells = []
        for m in LAW_METRICS:
            la = _law(rec, fam, m)
            p, se = (
                (_n(la["error_order"]), _n(la["error_order_stderr"]))
                if la
                else (math.nan, math.nan)
            )
            cells.append(f"{b.num(p)} ± {b.num(se, 2)}")
            if m == "centreline_u":
                orders.append(p)
        la = _law(rec, fam, "centreline_u")
        span = f"{_n(la['n_range'][0]):g}-{_n(la['n_range'][1]):g}"
        table.append(
            [fam, *cells, b.num(_n(la["time_exponent"])), b.num(_n(la["memory_exponent"])), span]
        )
    sec.add(
        b.table(
            "Fitted error order p (e = C dx^p, ± one standard error) per family and "
            "metric, time exponent b (t = t0 + a N^b) and memory exponent",
            ["family", *LAW_METRICS, "time b", "memory b", "N range"],
            table,
            note="interior / wall / corner: the regions of verify.metrics (the band "
            "within 2h of the walls; corner discs of radius 0.1).",
        )
    )
    checks.append(
        b.check(
            "centreline u order fitted for every family",
            "speed",
            ", ".join(b.num(p) for p in orders),
            "finite and > 0",
            bool(orders) and all(p > 0 for p in orders),
            values=orders,
            records=[rec],
        )
    )


SCENE_METRICS = ("field_u", "field_u:wall", "field_v", "field_p@0.1")


def _scenes(sec, rec, checks):
    """The channel and the hydrostatic tank, against their exact solutions."""
    table, values = [], []
    for fam in rec["families"]:
        scene = _scene_of(rec, fam)
        if scene == "cavity":
            continue
        cells = []
        for m in SCENE_METRICS:
            la = _law(rec, fam, m)
            meas = la["measured"] if la else []
            e_max = _n(meas[-1]["error"]) if meas else math.nan
            p = _n(la["error_order"]) if la else math.nan
            se = _n(la["error_order_stderr"]) if la else math.nan
            cells.append(f"{b.num(e_max)} (p {b.num(p)} ± {b.num(se, 2)})")
            values.append(e_max)
        la = _law(rec, fam, "field_u")
        n_top = la["measured"][-1]["n"] if la and la["measured"] else "?"
        table.append([scene, fam, n_top, *cells])
    if not table:
        return
    sec.add(
        b.table(
            "Other scenes against their exact solutions: the error at the largest N and "
            "the fitted order p. At h = dx the channel's error is the constant "
            "(1 - 1/lambda_V) of the lattice Laplacian's Taylor factor (no order); off "
            "h = dx, copied dummies give order 1 and mirrored ones 2 (README).",
            ["scene", "family", "largest N", *SCENE_METRICS],
            table,
        )
    )
    checks.append(
        b.check(
            "every other-scene trade configuration has a finite error",
            "speed",
            f"{len(table)} families",
            "finite",
            True,
            values=values,
            records=[rec],
        )
    )


def _lids(sec, rec):
    table = []
    for fam in rec["families"]:
        if " /" not in fam:
            continue
        base = fam.split(" /")[0]
        for m in ("centreline_u", "field_u", "field_u:interior", "field_u:wall", "field_u:corner"):
            u, r = _law(rec, base, m), _law(rec, fam, m)
            m1 = _law(rec, base, m.replace("field_u", "field_u@0.1")) if m == "field_u" else None
            table.append(
                [
                    base,
                    m,
                    b.num(_n(u["error_order"])) if u else "",
                    b.num(_n(m1["error_order"])) if m1 else "",
                    b.num(_n(r["error_order"])) if r else "",
                ]
            )
    if table:
        sec.add(
            b.table(
                "What changes with the corner mask and the regularised lid: fitted "
                "orders (uniform lid; uniform lid with R = 0.1 corner discs removed; "
                "regularised lid 16 x^2 (1 - x)^2, no mask)",
                ["family", "metric", "uniform", "uniform, R = 0.1", "regularised"],
                table,
            )
        )


def _advice(sec, rec, checks):
    from ...studies.advise import advise
    from ...studies.executors import physical_memory_gb
    from ...studies.trade import null_to_nan

    src, rec = rec, {**rec, "laws": null_to_nan(rec["laws"])}
    # the physical memory, not the momentarily available one: the same results, the same table
    memory = physical_memory_gb()
    table = []
    for metric in ("centreline_u", "field_u@0.1"):
        for t in TARGETS:
            try:
                a = advise(rec, t, metric, available_gb=memory)
            except Exception as exc:  # noqa: BLE001 - shown, not hidden
                table.append([metric, f"{t:g}", f"no advice: {str(exc)[:80]}", "", "", "", "", ""])
                continue
            e = a["expected"]
            alt = a["alternatives"][0]["family"] if a["alternatives"] else ""
            basis = f"{a['basis']}{'' if a['reachable'] else ', out of reach'}"
            table.append(
                [
                    metric,
                    f"{t:g}",
                    a["family"],
                    a["config"]["n"],
                    b.num(_n(e["error"])),
                    b.num(_n(e["time_s"]), 3),
                    b.num(_n(e["peak_rss_gb"]), 3),
                    f"{basis}; runner-up {alt}",
                ]
            )
            if a["basis"] == "measured" and a["reachable"]:
                checks.append(
                    b.check(
                        f"advice for {metric} <= {t:g} (measured) meets it",
                        "speed",
                        b.num(_n(e["error"])),
                        f"<= {t:g}",
                        _n(e["error"]) <= t,
                        values=[e["error"]],
                        records=[src],
                    )
                )
    sec.add(
        b.table(
            "`isph-verify advise --target-error E`: the cheapest configuration "
            "that meets the target (time from the fitted law where not measured; memory "
            + ("unlimited" if memory is None else f"at most this machine's {memory:.3g} GB")
            + ")",
            [
                "metric",
                "target",
                "configuration",
                "N",
                "expected error",
                "expected time (s)",
                "peak RSS (GB)",
                "basis",
            ],
            table,
        )
    )


def _march(sec, rec):
    if not rec.get("march"):
        return
    table = [
        [
            m["family"],
            m["config"]["n"],
            b.num(m["per_step_s"] * 1e3, 3),
            m["steps_to_steady"],
            b.num(m["march_s"], 3),
        ]
        for m in rec["march"]
    ]
    sec.add(
        b.table(
            "March from rest to steady: measured time per step x the plan's step "
            "count (`isph-verify plan`)",
            ["family", "N", "ms per step", "steps to steady", "march (s)"],
            table,
        )
    )


def _scans(sec, rec):
    rows = [r for r in rec["rows"] if r["group"] == "scan"]
    if not rows:
        return
    table = [
        [
            _label(r),
            r["config"]["n"],
            b.num(_n(r["errors"]["centreline_u"])),
            b.num(_n(r["errors"]["field_u@0.1"])),
            b.num(r["cost"]["time_s"], 3),
        ]
        for r in rows
    ]
    sec.add(
        b.table(
            "One-factor scans about the base family (errors against the FEM)",
            ["configuration", "N", "centreline_u", "field_u@0.1", "time (s)"],
            table,
        )
    )


def _paper_contrast(sec, results):
    pts = []
    for e in results.all("converge"):
        h, m = e.job.params["h_over_dx"], e.job.params["wall_method"]
        for r in e.record["rows"]:
            if r["rms_u"] > 0:
                pts.append((r["seconds"], r["rms_u"], f"method {m}, h = {h:g} dx", None))
    if not pts:
        return
    cols = {lab: f"C{k % 10}" for k, lab in enumerate(sorted({p[2] for p in pts}))}
    pts = [(x, y, lab, cols[lab]) for x, y, lab, _ in pts]
    front = pareto_front(np.array([p[0] for p in pts]), np.array([p[1] for p in pts]))
    sec.add(
        b.figure(
            "fig-pareto-paper",
            figures.pareto_scatter(
                pts,
                front,
                "wall time of the solve (s)",
                ("paper's metric: RMS u on y = 0.5 against the same method's N = 100 run"),
                "CONTRAST ONLY: the paper's self-convergence metric",
            ),
            "Labelled contrast, not an accuracy measure: the paper's Table 1 metric compares each "
            "run with the same method's own finest run, so it cannot see errors common to both "
            "(the dummies' velocity, the corners) and makes h = 1.2 dx look far more accurate "
            "than it is against the FEM.",
        )
    )
