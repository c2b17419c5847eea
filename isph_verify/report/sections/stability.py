"""Section 6, Stability at the extremes: the exact time-step limits (spectral radius of the
whole frozen step), the atlas of every parameter (``studies.atlas``), predicted against
observed limits, and the edges of the supported parameter range."""

from __future__ import annotations

import numpy as np

from .. import blocks as b
from .. import figures
from ..blocks import Section
from .common import missing_text, waiting_check

# the report's profile jobs (by producer) this section reads besides its own ``jobs``:
# ``report --sections`` runs only the jobs of the sections it renders
READS = ("stability", "edges")

# the prediction is exact (ARPACK on the whole step); the observed limit is a bisection with
# relative tolerance rtol = 0.005 (profiles.py), so the two agree within that tolerance
LIMIT_TOL = 0.005
ATLAS_OBSERVED_TOL = 1e-3  # tests/test_stability_exact.py: 2 x 500-step marches
SCALE_TOL = 1e-10
PROFILE = {"test": "test", "quick": "quick", "full": "full"}


def jobs(profile: str) -> list:
    """Every point of the atlas of the profile, one job each (``studies.atlas.atlas_point``,
    the cases ``isph-verify atlas`` runs), so the engine spreads them over its workers."""
    from ...studies.atlas import points
    from ..jobs import Job

    name = PROFILE.get(profile, "quick")
    return [Job("atlas_point", p, f"atlas ({name}): {p.get('group')}") for p in points(name)]


def atlas_record(results) -> dict | None:
    """The atlas record (``studies.atlas.assemble``) from the report's finished points, or
    None when a point has no result (the section waits rather than judging part of it)."""
    from ...studies.atlas import assemble, points

    name = PROFILE.get(getattr(results, "profile", "quick"), "quick")
    recs = []
    for p in points(name):
        e = results.entry("atlas_point", **p)
        if e is None or not e.ok:
            return None
        recs.append({k: v for k, v in e.record.items() if k != "report_job"})
    return assemble(recs, name)


def build(results, checks) -> Section:
    sec = Section("stability", 6, "Stability at the extremes")
    rec = results.get("stability")
    if rec is None:
        sec.wait("Time-step limits: " + missing_text(results, "stability"))
        waiting_check(checks, "predicted time-step limit", "stability", "", results, "stability")
    else:
        sec.add(
            b.text(
                "Predicted limit: the largest C with spectral radius <= 1 of the "
                "whole frozen step (predictor, PPE with the lagged wall pressures, "
                "correction; ARPACK on a LinearOperator, stability.max_stable_courant). "
                "Observed: bisection on C of a "
                f"{rec['steps']}-step march from a random field with the lid at rest "
                f"(relative tolerance {rec['rtol']:g}; stability.observed_max_courant)."
            )
        )
        rows = []
        rels = np.array(
            [r["observed_max_courant"] / r["predicted_max_courant"] - 1 for r in rec["rows"]],
            dtype=float,
        )
        for r, rel in zip(rec["rows"], rels):
            good = b.verdict(abs(rel) <= LIMIT_TOL, rel)[0]
            rows.append(
                [
                    r["n"],
                    f"{r['h_over_dx']:g}",
                    f"{r['predicted_max_courant']:.5f}",
                    f"{r['observed_max_courant']:.5f}",
                    b.cell(f"{rel:+.2%}", good),
                    b.num(r["seconds"], 2),
                ]
            )
        sec.add(
            b.table(
                "Time-step limits, C = dt nu / dx^2 (method 1)",
                [
                    "N",
                    "h/dx",
                    "predicted C_max",
                    "observed C_max",
                    "observed / predicted - 1",
                    "time (s)",
                ],
                rows,
            )
        )
        # np.max propagates NaN (Python's max(worst, nan) would keep worst); no rows: nothing
        # was measured, which is not a pass
        worst = float(np.max(np.abs(rels))) if rels.size else float("nan")
        checks.append(
            b.check(
                "predicted time-step limit matches the observed one",
                "stability",
                f"worst {worst:.2%} over {len(rows)} cases",
                f"within {LIMIT_TOL:.1%}",
                worst <= LIMIT_TOL,
                [worst, rels],
                [rec],
            )
        )
        by_h = {}
        for r in rec["rows"]:
            by_h.setdefault(r["h_over_dx"], []).append(r)
        lines = []
        for h, rs in by_h.items():
            lines += [
                {
                    "x": [r["n"] for r in rs],
                    "y": [r["predicted_max_courant"] for r in rs],
                    "marker": "o",
                    "label": f"predicted, h = {h:g} dx",
                },
                {
                    "x": [r["n"] for r in rs],
                    "y": [r["observed_max_courant"] for r in rs],
                    "marker": "x",
                    "ls": "--",
                    "label": f"observed, h = {h:g} dx",
                },
            ]
        sec.add(
            b.figure(
                "fig-stability",
                figures.line_panels(
                    [
                        {
                            "title": "largest stable C against N",
                            "xlabel": "N",
                            "ylabel": "C_max",
                            "lines": lines,
                        }
                    ],
                    ncols=1,
                    width=7,
                    height=4,
                ),
                "Predicted and observed largest stable Courant number.",
            )
        )
    _atlas(sec, results, checks)
    _edges(sec, results, checks)
    return sec


def _heatmap(st: dict) -> str:
    import matplotlib.pyplot as plt

    from ..figures import to_data_uri

    fig, ax = plt.subplots(figsize=(6.5, 3.4))
    grid = np.asarray(st["stable"], dtype=float)
    ax.imshow(grid, cmap="RdYlGn", vmin=0, vmax=1, aspect="auto", origin="lower")
    ax.set_xticks(range(len(st["courant"])), [f"{c:g}" for c in st["courant"]])
    ax.set_yticks(range(len(st["h_over_dx"])), [f"{h:g}" for h in st["h_over_dx"]])
    ax.set_xlabel("C = dt nu / dx^2")
    ax.set_ylabel("h / dx")
    ax.set_title(
        "stable (green) / growing (red): exact spectral radius, method 1, cubic", fontsize=9
    )
    fig.tight_layout()
    return to_data_uri(fig)


def _case_key(params: dict) -> str:
    """The case of an atlas point without its group, Courant number and mode, defaults
    filled (a ``courant`` march point and the ``limit`` point of the same case share it)."""
    import json

    from ...studies.atlas import scene_of

    keys = {k: v for k, v in params.items() if k not in ("group", "courant", "mode")}
    scene = scene_of(keys).as_dict()
    for k in ("courant", "mode", "dt", "dt_physical", "steady_tol", "snapshots"):
        scene.pop(k, None)  # the march's own settings, not the case
    return json.dumps(scene, sort_keys=True, default=str)


def _variant(params: dict) -> str:
    """The wall-velocity closure, operator set and arrangement of an atlas point."""
    arr = (
        f"{params.get('arrangement', 'jittered')} {params['jitter']:g}"
        if params.get("jitter")
        else "lattice"
    )
    return f"{params.get('wall_velocity', 'copy')}, {params.get('operators', 'sph')}, {arr}"


def _jitter_map(pts: list) -> dict | None:
    """The atlas's disordered points as a grid: log10 of the centreline error over
    (jitter, N), NaN where a point did not work (refused, failed, or not run)."""
    jit = [
        p
        for p in pts
        if p["params"].get("group") == "jitter"
        and p["params"].get("arrangement", "jittered") == "jittered"
    ]
    ns = sorted({p["params"]["n"] for p in jit})
    js = sorted({p["params"]["jitter"] for p in jit})
    if len(ns) < 2 or len(js) < 2:
        return None
    grid = np.full((len(js), len(ns)), np.nan)
    for p in jit:
        e = p.get("error")
        if p.get("outcome") in ("works", "degrades") and e is not None and e > 0:
            grid[js.index(p["params"]["jitter"]), ns.index(p["params"]["n"])] = np.log10(e)
    return {"n": ns, "jitter": js, "log_error": grid}


def _jitter_heatmap(m: dict) -> str:
    import matplotlib.pyplot as plt

    from ..figures import to_data_uri

    fig, ax = plt.subplots(figsize=(6.5, 3.4))
    im = ax.imshow(m["log_error"], cmap="viridis", aspect="auto", origin="lower")
    ax.set_xticks(range(len(m["n"])), [str(n) for n in m["n"]])
    ax.set_yticks(range(len(m["jitter"])), [f"{j:g}" for j in m["jitter"]])
    ax.set_xlabel("N")
    ax.set_ylabel("jitter / dx")
    ax.set_title("log10 centreline error against the FEM (blank: did not work)", fontsize=9)
    fig.colorbar(im, ax=ax)
    fig.tight_layout()
    return to_data_uri(fig)


def _iterations_figure(rows: list) -> str | None:
    """GMRES iterations and the PPE condition estimate against N (the atlas's N scan)."""
    pts = [(r[0], r[1], r[2]) for r in rows if r[1] is not None and r[2] is not None]
    if len(pts) < 2:
        return None
    from .. import figures

    return figures.line_panels(
        [
            {
                "title": "Krylov iterations against N",
                "xlabel": "N",
                "ylabel": "iterations",
                "logx": True,
                "lines": [{"x": [p[0] for p in pts], "y": [p[1] for p in pts], "marker": "o"}],
            },
            {
                "title": "PPE condition estimate against N",
                "xlabel": "N",
                "ylabel": "1-norm condition estimate",
                "logx": True,
                "logy": True,
                "lines": [{"x": [p[0] for p in pts], "y": [p[2] for p in pts], "marker": "s"}],
            },
        ]
    )


def _atlas(sec, results, checks):
    rec = atlas_record(results)
    if rec is None:
        sec.wait("Stability atlas: " + missing_text(results, "atlas_point"))
        waiting_check(
            checks, "atlas: every point classified", "stability", "", results, "atlas_point"
        )
        return
    pts = rec["points"]
    c = rec["counts"]
    sec.add(
        b.text(
            f"Atlas ({rec['profile']} profile, {len(pts)} points): {c['works']} work, "
            f"{c['degrades']} degrade (RMS centreline velocity error against the shipped FEM above "
            f"{rec['degrade_band']:g} lid speeds), {c['refused']} are refused before any work "
            f"(exit 2) and {c['fails']} fail (exit 3). A march is refused above the exact limit; "
            "disordered arrangements are refused until the solver supports them."
        )
    )
    classes = ("works", "degrades", "refused", "fails")
    unclassified = [p for p in pts if p.get("outcome") not in classes]
    checks.append(
        b.check(
            "atlas: every point classified, no silent NaN",
            "stability",
            f"{len(pts) - len(unclassified)} of {len(pts)}",
            "works | degrades | refused | fails",
            bool(pts) and not unclassified,
            [c[k] for k in classes],
            [rec],
        )
    )
    lim = [p for p in pts if p["params"]["group"] in ("limit", "observed") and "max_courant" in p]
    rows = [
        [
            p["params"].get("n"),
            p["params"].get("scene", "cavity"),
            p["params"].get("kernel", "cubic"),
            f"{p['params'].get('h_over_dx', 1.0):g}",
            p["params"].get("wall_method", 1),
            _variant(p["params"]),
            f"{p['max_courant']:.5f}",
            f"{p['min_courant']:.3g}" if p.get("min_courant") else "0",
            f"{p['viscous_courant']:.5f}",
            f"{p['symbol_courant']:.5f}",
            f"{p['observed_courant']:.5f}" if "observed_courant" in p else "",
        ]
        for p in lim
    ]
    sec.add(
        b.table(
            "Exact largest stable C (the whole step), the smallest where the step amplifies "
            "as C -> 0 (then only C in [C_min, C_max] is stable), the viscous block alone, "
            "the periodic von Neumann symbol and, where bisected, the observed march limit",
            [
                "N",
                "scene",
                "kernel",
                "h/dx",
                "method",
                "dummies, operators, arrangement",
                "exact C_max",
                "C_min (stable from)",
                "viscous block",
                "periodic symbol",
                "observed",
            ],
            rows,
        )
    )
    obs = np.array(
        [p["observed_over_predicted"] for p in pts if "observed_over_predicted" in p], dtype=float
    )
    worst = float(np.max(np.abs(obs))) if obs.size else float("nan")
    checks.append(
        b.check(
            "atlas: exact limit confirmed by the bisected march",
            "stability",
            f"worst {worst:.2e} over {obs.size} points",
            f"within {ATLAS_OBSERVED_TOL:g}",
            worst <= ATLAS_OBSERVED_TOL,
            [worst, obs],
            [rec],
        )
    )
    # each march at a given C against the exact limit of the same case (its ``limit`` point):
    # above it the guard must refuse, at or below it the march must run
    limits = {
        _case_key(p["params"]): p["max_courant"]
        for p in pts
        if p["params"]["group"] == "limit" and "max_courant" in p
    }
    marches = [
        (p, limits.get(_case_key(p["params"])))
        for p in pts
        if p["params"]["group"] == "courant" and p["params"].get("mode") == "march"
    ]
    above = [p for p, c in marches if c is not None and p["params"]["courant"] > c]
    below = [p for p, c in marches if c is not None and p["params"]["courant"] <= c]
    checks.append(
        b.check(
            "atlas: marches above the exact limit are refused",
            "stability",
            f"{sum(p['outcome'] == 'refused' for p in above)} of {len(above)}",
            "refused (exit 2)",
            bool(above) and all(p["outcome"] == "refused" for p in above),
            [],
            [rec],
        )
    )
    if below:
        checks.append(
            b.check(
                "atlas: marches at or below the exact limit run",
                "stability",
                f"{sum(p['outcome'] in ('works', 'degrades') for p in below)} of {len(below)}",
                "none refused or failed",
                all(p["outcome"] in ("works", "degrades") for p in below),
                [],
                [rec],
            )
        )
    st = rec["stability_map"]
    if st["h_over_dx"]:
        sec.add(
            b.figure(
                "fig-atlas-stability",
                _heatmap(st),
                "Stability map, C against h/dx (exact spectral radius at N = "
                f"{min(p['params']['n'] for p in lim)}).",
            )
        )
    jm = _jitter_map(pts)
    if jm is not None:
        sec.add(
            b.figure(
                "fig-atlas-jitter",
                _jitter_heatmap(jm),
                "Disordered particles: centreline error against jitter and N "
                "(jittered sets, the paper's operators, Method 1, h = dx).",
            )
        )
    cour = sorted(
        (p for p in pts if p["params"]["group"] == "courant" and "corner_velocity" in p),
        key=lambda p: p["params"]["courant"],
    )
    if cour:
        sec.add(
            b.table(
                "The steady state moves with C (steady mode: the same discrete "
                "scheme; |u| at the fluid particles next to the lid corners)",
                ["N", "C", "|u| next to the corners", "centreline error", "rho(C)", "outcome"],
                [
                    [
                        p["params"]["n"],
                        f"{p['params']['courant']:g}",
                        f"{p['corner_velocity']:.4f}",
                        f"{p['error']:.4f}",
                        f"{p.get('spectral_radius', float('nan')):.6f}",
                        p["outcome"],
                    ]
                    for p in cour
                ],
            )
        )
    nrows = list(rec["n_iterations"])
    if nrows:
        sec.add(
            b.table(
                "N from the smallest lattice to the largest that fits",
                [
                    "N",
                    "iterations",
                    "PPE condition (1-norm est.)",
                    "time (s)",
                    "memory estimate (GB)",
                    "outcome",
                ],
                [
                    [
                        r[0],
                        "" if r[1] is None else r[1],
                        "" if r[2] is None else f"{r[2]:.3g}",
                        "" if r[3] is None else f"{r[3]:.2f}",
                        "" if r[4] is None else f"{r[4]:.3g}",
                        r[5],
                    ]
                    for r in nrows
                ],
            )
        )
        fig = _iterations_figure(nrows)
        if fig is not None:
            sec.add(
                b.figure(
                    "fig-atlas-iterations",
                    fig,
                    "The pressure solver against N: GMRES iterations and the PPE "
                    "condition estimate (steady solves of the atlas's N scan).",
                )
            )
    health = [p for p in pts if p["params"]["group"] == "health" and "tolerance_scan" in p]
    for p in health:
        sc = p["tolerance_scan"]
        sec.add(
            b.table(
                f"Pressure solver health, N = {p['params']['n']}, method "
                f"{p['params'].get('wall_method', 1)}: gauge {p['gauge']}, PPE source "
                f"compatibility {p['source_compatibility']:.1e}, direct solve true "
                f"residual {p['direct_true_residual']:.1e}",
                [
                    "GMRES tol",
                    "iterations",
                    "solver residual",
                    "true residual",
                    "max velocity error",
                ],
                [
                    [
                        f"{r['tol']:g}",
                        r["iterations"],
                        f"{r['solver_residual']:.2e}",
                        f"{r['true_residual']:.2e}",
                        f"{r['velocity_error']:.2e}",
                    ]
                    for r in sc
                ],
            )
        )
        errs = np.array([r["velocity_error"] for r in sc], dtype=float)
        tols = np.array([r["tol"] for r in sc], dtype=float)
        ok = bool(np.all(errs <= tols)) and bool(np.all(np.diff(errs) < 0))
        checks.append(
            b.check(
                f"tolerance scan (method {p['params'].get('wall_method', 1)}): "
                "the velocity error falls with the solver tolerance and stays "
                "below it",
                "stability",
                f"{errs[-1]:.1e} at tol {tols[-1]:g}",
                "error <= tol, decreasing",
                ok,
                [errs],
                [rec],
            )
        )
    scale = [p for p in pts if "dimensionless_difference" in p]
    if scale:
        worst = float(np.max([p["dimensionless_difference"] for p in scale]))
        checks.append(
            b.check(
                "scale invariance: u / U independent of U and Re",
                "stability",
                f"{worst:.1e} over {len(scale)} points",
                f"<= {SCALE_TOL:g}",
                worst <= SCALE_TOL,
                [worst],
                [rec],
            )
        )
    sec.add(
        b.table(
            "Every extreme of the atlas with its outcome",
            ["group", "point", "outcome", "message"],
            [
                [
                    e["group"],
                    b.params_text(e["point"]),
                    b.cell(
                        e["outcome"],
                        {"works": "pass", "degrades": "hl", "refused": "hl", "fails": "fail"}[
                            e["outcome"]
                        ],
                    ),
                    e["message"][:110],
                ]
                for e in rec["extremes"]
                if e["outcome"] in ("works", "degrades", "refused", "fails")
            ],
        )
    )


def _edges(sec, results, checks):
    rec = results.get("edges")
    if rec is None:
        sec.wait("Edges of the parameter range: " + missing_text(results, "edges"))
        return
    rows = []
    for r in rec["rows"]:
        if r["ok"]:
            outcome = (
                f"ran: u_min on x = 0.5 = {r['u_min_x05']:.4f}"
                + (f", {r['steps']} steps" if r["steps"] else "")
                + ("" if r["finite"] else ", NON-FINITE values")
            )
            cls = "pass" if r["finite"] is True else "fail"
        else:
            outcome, cls = "error: " + r["error"], "hl"
        rows.append([r["case"], r["command"], b.cell(outcome, cls), b.num(r["seconds"], 2)])
    sec.add(
        b.table(
            f"At and beyond the edges (supported: N >= 3, 0.8 <= h/dx <= 2.5; predicted "
            f"C_max = {rec['predicted_max_courant']:.5f} at N = {rec['n']}, h = dx)",
            ["case", "command", "outcome", "time (s)"],
            rows,
            "Errors are the one-line messages `isph-verify run` prints (exit status 2).",
        )
    )
    by = {r["case"]: r for r in rec["rows"]}
    inside = [
        by[c]
        for c in (
            "h/dx at the lower edge",
            "h/dx at the upper edge",
            "smallest lattice",
            "march, C just below the limit",
        )
        if c in by
    ]
    bad = [r["case"] for r in inside if not (r["ok"] is True and r.get("finite") is True)]
    checks.append(
        b.check(
            "runs at the edges of the supported range finish with finite fields",
            "stability",
            f"{len(inside) - len(bad)} of {len(inside)}",
            "all finish, finite",
            bool(inside) and not bad,
            [r["u_min_x05"] for r in inside if r["ok"] is True],
            [rec],
            ", ".join(bad),
        )
    )
    above = by.get("march, C just above the limit")
    if above is not None:
        clear = above["ok"] is False and "stable limit" in str(above.get("error", ""))
        checks.append(
            b.check(
                "C just above the limit is refused with a clear error",
                "stability",
                str(above.get("error", "ran"))[:90],
                "InputError naming the limit",
                clear,
                [],
                [rec],
            )
        )
    outside = [by[c] for c in ("h/dx just below the range", "N below the range") if c in by]
    named = [
        r
        for r in outside
        if r["ok"] is False and ("h_over_dx" in str(r["error"]) or "n:" in str(r["error"]))
    ]
    checks.append(
        b.check(
            "inputs outside the range are refused, naming the parameter",
            "stability",
            f"{len(named)} of {len(outside)}",
            "one-line error naming it",
            bool(outside) and len(named) == len(outside),
            [],
            [rec],
        )
    )
