"""Disordered particles and corrected operators (issue 14): convergence under disorder two
ways (Quinlan, Basa & Lastiwka, Int. J. Numer. Meth. Engng 66, 2006), the off-lattice Taylor
statistics against jitter, and what the corrected operators cost. Reads only result files of
the study-engine producers in ``isph_verify.studies.disorder``."""

from __future__ import annotations

import numpy as np

from .. import blocks as b
from .. import figures
from ..blocks import Section
from ..jobs import Job
from .common import missing_text, waiting_check

# the report's profile jobs (by producer) this section reads besides its own ``jobs``:
# ``report --sections`` runs only the jobs of the sections it renders
READS = ()

ARRANGEMENTS = ("lattice", "jittered:0.1", "jittered:0.2", "jittered:0.3", "relaxed:0.3")
OPERATORS = ("sph", "corrected")
SCENES = ("cavity", "taylor-green", "channel")
ALPHA = 0.5
H_OVER_DX = 1.2
TG_T_END = 0.01
_PROFILES: dict[str, dict] = {
    # cavity: sizes, seeds, arrangements of the growing-h curves (and their sizes: h/dx must
    # stay <= 2.5, so the full profile's growing curves stop at N = 40, h/dx = 2.32); Taylor
    # patch and sizes, cost N; the exact scenes (Taylor-Green, channel): their sizes and
    # arrangements for each h mode
    "test": {
        "sizes": [8, 11],
        "seeds": [0],
        "growing": ("lattice", "jittered:0.2"),
        "n_side": 12,
        "taylor_sizes": [16, 24],
        "cost_n": 10,
        "exact_sizes": [10, 14],
        "exact_fixed": ("lattice", "jittered:0.2"),
        "exact_growing": ("jittered:0.2",),
    },
    "quick": {
        "sizes": [10, 14, 20],
        "seeds": [0],
        "growing": ("lattice", "jittered:0.2"),
        "n_side": 16,
        "taylor_sizes": [25, 50],
        "cost_n": 20,
        "exact_sizes": [10, 14, 20],
        "exact_fixed": ARRANGEMENTS,
        "exact_growing": ("lattice", "jittered:0.2"),
    },
    "full": {
        "sizes": [10, 14, 20, 28, 40, 56],
        "growing_sizes": [10, 14, 20, 28, 40],
        "seeds": [0, 1, 2],
        "growing": ARRANGEMENTS,
        "n_side": 32,
        "taylor_sizes": [25, 50, 100, 200],
        "cost_n": 100,
        "exact_sizes": [10, 14, 20, 28, 40, 56],
        "exact_growing_sizes": [10, 14, 20, 28, 40],
        "exact_fixed": ARRANGEMENTS,
        "exact_growing": ARRANGEMENTS,
    },
}
# The claim a user needs: jitter costs accuracy, but the solution still converges. Smallest
# fitted u order measured: 0.38 (quick sizes 10-20), 0.33 (N = 10-40, growing h/dx, corrected,
# jitter 0.3, where h/dx reaches 2.3 and the smoothing error O(h^2) = O(dx) dominates);
# fixed h/dx: 0.69-0.89. Floor 0.25: clearly converging, below every measured curve.
ORDER_FLOOR = 0.25
# What each scene's curves plot and tabulate (metric, label)
_METRICS = {
    "cavity": (("field_u", "RMS(u - u_FEM)"), ("field_v", "RMS(v - v_FEM)")),
    "taylor-green": (
        ("field_u", "RMS(u - u_exact)"),
        ("decay_rate", "|rate / 8 pi^2 - 1|"),
    ),
    "channel": (("field_u", "RMS(u - 6 y (1 - y))"), ("field_v", "RMS(v)")),
}
_TITLES = {
    "cavity": "Steady cavity against the 256 x 256 FEM",
    "taylor-green": "Taylor-Green vortex against the exact decay",
    "channel": "Channel (Poiseuille) against the exact physical profile",
}


def _conv_params(p, arrangement, ops, h_mode, scene="cavity"):
    if scene == "cavity":  # unchanged keys: the cavity's cached results stay valid
        sizes = p["sizes"] if h_mode == "fixed" else p.get("growing_sizes", p["sizes"])
        return {
            "arrangement": arrangement,
            "operators": ops,
            "sizes": sizes,
            "h_mode": h_mode,
            "h_over_dx": H_OVER_DX,
            "alpha": ALPHA,
            "seeds": p["seeds"],
            "wall_method": 1,
            "radius": 0.1,
        }
    sizes = (
        p["exact_sizes"] if h_mode == "fixed" else p.get("exact_growing_sizes", p["exact_sizes"])
    )
    out = {
        "scene": scene,
        "arrangement": arrangement,
        "operators": ops,
        "sizes": sizes,
        "h_mode": h_mode,
        "h_over_dx": H_OVER_DX,
        "alpha": ALPHA,
        "seeds": p["seeds"],
    }
    if scene == "taylor-green":
        out["t_end"] = TG_T_END
    else:
        out["wall_method"] = 1
    return out


def jobs(profile: str) -> list:
    p = _PROFILES.get(profile, _PROFILES["quick"])
    out = []
    for ops in OPERATORS:
        for arr in ARRANGEMENTS:
            out.append(
                Job(
                    "disorder_convergence",
                    _conv_params(p, arr, ops, "fixed"),
                    f"disorder: {ops} {arr} fixed h/dx",
                )
            )
        for arr in p["growing"]:
            out.append(
                Job(
                    "disorder_convergence",
                    _conv_params(p, arr, ops, "growing"),
                    f"disorder: {ops} {arr} growing h/dx",
                )
            )
    for scene in SCENES[1:]:
        for ops in OPERATORS:
            for h_mode in ("fixed", "growing"):
                for arr in p["exact_" + h_mode]:
                    out.append(
                        Job(
                            "disorder_convergence",
                            _conv_params(p, arr, ops, h_mode, scene),
                            f"disorder: {scene} {ops} {arr} {h_mode} h/dx",
                        )
                    )
    out.append(
        Job(
            "disorder_taylor",
            {
                "jitters": [0.0, 0.1, 0.2, 0.3],
                "n_side": p["n_side"],
                "h_over_dx": H_OVER_DX,
                "seed": 0,
                "sizes": p["taylor_sizes"],
            },
            "disorder: Taylor",
        )
    )
    out.append(
        Job(
            "disorder_cost",
            {"n": p["cost_n"], "jitter": 0.2, "h_over_dx": H_OVER_DX, "seed": 0},
            "disorder: cost",
        )
    )
    return out


def build(results, checks) -> Section:
    sec = Section("disorder", 7, "Disordered particles and corrected operators")
    sec.add(
        b.text(
            "Fluid particles jittered uniformly within +-J dx per coordinate (walls and dummies on "
            "the lattice), or jittered and relaxed by the particle shifting of Lind et al. (J. "
            "Comput. Phys. 2012; on the periodic scenes with minimum-image pairs, the periodic "
            "coordinates wrapped). Three scenes: the steady cavity (Method 1, velocity RMS over "
            "the fluid particles against the 256 x 256 FEM with discs of radius 0.1 about the "
            "lid corners removed); the periodic Taylor-Green vortex marched to t = "
            f"{TG_T_END:g} (field RMS against the exact vortex at the time reached, and the "
            "decay rate against the exact 8 pi^2); the channel (steady Poiseuille, Method 1, "
            "copy wall closure) against the exact *physical* profile 6 y (1 - y): not the "
            "lambda_V-scaled profile the lattice tests compare with, so the paper's operators "
            "carry their lattice bias 1 - 1/lambda_V (about 2 % at h = 1.2 dx, from the eta "
            "regularisation of [16]) into these curves, and so does the Taylor-Green decay rate "
            "(8 pi^2 lambda_V). "
            f"Refinement at fixed h/dx = {H_OVER_DX:g}, and with h proportional to "
            f"dx^(1 - alpha), alpha = {ALPHA:g} (h/dx = {H_OVER_DX:g} at the coarsest N), the two "
            "ways of Quinlan, Basa & Lastiwka (2006). Orders: least-squares slopes of log error "
            "against log dx (dx = 1/(N + 1) with walls, 1/N on the periodic box). The PPE "
            "source off the lattice is made compatible by projecting along the computed left "
            "null vector (its relative size in the tables); no PPE row is given up."
        )
    )
    _convergence(sec, results, checks)
    _taylor(sec, results, checks)
    _cost(sec, results, checks)
    return sec


EXACT_READING = (
    "Reading the exact scenes (numbers in the tables). At fixed h/dx the corrected operators "
    "converge on every set: Taylor-Green at second order, the channel at first (its copy wall "
    "closure is first order). The paper's operators stall on jittered sets: the "
    "discretisation error of Quinlan et al., O((dx/h)^k), does not shrink at fixed h/dx. On "
    "the lattice [16] converges to the lambda_V-scaled solution, so against the exact one its "
    "error levels off at the bias (the Taylor-Green decay-rate error approaches 1 - lambda_V "
    "from below: a negative order). A relaxed set behaves nearly like the lattice. Along the "
    "growing-h path [16]'s Taylor-Green field error on jittered sets converges again (the "
    "discretisation part shrinks with dx/h), but at these N the error at fixed N grows with "
    "h/dx faster than dx shrinks: on the lattice, and in the channel, whose wall-layer error "
    "at fixed N grows like (h/dx)^3.8 (measured, corrected operators, h/dx 1.2 -> 2.32), both "
    "operator sets' errors rise along this path (negative orders). The decay-rate error is "
    "the sum of a negative smoothing term and the positive explicit-Euler term (dt sigma / 2, "
    "dt = C dx^2), which cancel near the coarse end of the growing path: its orders there are "
    "not asymptotic, and on jittered sets with [16] they scatter between seeds by up to 1."
)


def _scene_of(rec) -> str:
    return rec.get("scene", "cavity")  # the cavity's records carry no scene key


def _convergence(sec, results, checks):
    entries = results.all("disorder_convergence")
    if not entries:
        sec.wait("Convergence under disorder: " + missing_text(results, "disorder_convergence"))
        waiting_check(
            checks,
            "solution converges on disordered sets",
            "disorder",
            "",
            results,
            "disorder_convergence",
        )
        return
    recs = [e.record for e in entries]
    for scene in SCENES:
        mine = [r for r in recs if _scene_of(r) == scene]
        if scene == "taylor-green" and any(_scene_of(r) != "cavity" for r in recs):
            sec.add(b.text(EXACT_READING))
        if mine:
            _scene_curves(sec, scene, mine)
    cavity = [r for r in recs if _scene_of(r) == "cavity"]
    if cavity:
        orders = np.array([r["orders"]["field_u"] for r in cavity], dtype=float)
        worst = float(np.min(orders))
        checks.append(
            b.check(
                "the velocity converges on every disordered set",
                "disorder",
                f"smallest fitted order {worst:.2f} over {len(cavity)} cavity curves",
                f"> {ORDER_FLOOR}",
                worst > ORDER_FLOOR,
                [orders],
                cavity,
            )
        )
    _exact_checks(recs, checks)


def _scene_curves(sec, scene, recs):
    metrics = _METRICS[scene]
    rows: list = []
    panels: dict = {m: [] for m, _ in metrics}
    for h_mode in ("fixed", "growing"):
        for ops in OPERATORS:
            lines: dict = {m: [] for m, _ in metrics}
            for r in recs:
                if r["h_mode"] != h_mode or r["operators"] != ops:
                    continue
                rs = r["rows"]
                for m, _ in metrics:
                    lines[m].append(
                        {
                            "x": [q["n"] for q in rs],
                            "y": [q[m] for q in rs],
                            "marker": "o",
                            "label": r["arrangement"],
                        }
                    )
                fin = rs[-1]
                rows.append(
                    [
                        h_mode,
                        ops,
                        r["arrangement"],
                        fin["n"],
                        b.num(fin["h_over_dx"], 2),
                        *[b.num(fin[m], 3) for m, _ in metrics],
                        *[b.num(r["orders"][m], 2) for m, _ in metrics],
                        b.num(fin["disorder"], 3),
                        b.num(fin["ppe_incompatibility"], 2),
                    ]
                )
            for m, label in metrics:
                if lines[m]:
                    panels[m].append(
                        {
                            "title": f"{ops}, {h_mode} h/dx",
                            "xlabel": "N",
                            "ylabel": label,
                            "lines": lines[m],
                            "logx": True,
                            "logy": True,
                        }
                    )
    names = [label for _, label in metrics]
    sec.add(
        b.table(
            f"{_TITLES[scene]}: errors at the finest N, fitted orders",
            [
                "h/dx",
                "operators",
                "arrangement",
                "N",
                "h/dx at N",
                *names,
                *[f"order of {n}" for n in names],
                "kernel-sum RMS",
                "PPE incompatibility",
            ],
            rows,
        )
    )
    for i, (m, label) in enumerate(metrics):
        if scene != "cavity" and m == "field_v" or not panels[m]:
            continue  # the channel's v is 0 on the lattice (rounding): tabulated only
        if scene == "cavity" and m != "field_u":
            continue
        fig_id = "fig-disorder-convergence" + ("" if scene == "cavity" else f"-{scene}-{i}")
        sec.add(
            b.figure(
                fig_id,
                figures.line_panels(
                    panels[m], ncols=2, width=10, height=4 * ((len(panels[m]) + 1) // 2)
                ),
                f"{_TITLES[scene]}: {label} against N, each operator set, both refinement paths.",
            )
        )


# Scenes with an exact solution, fixed h/dx = 1.2, field_u orders measured (full sizes
# N = 10-56, seeds 0-2, per-seed range; quick: N = 10-20, seed 0):
# * the corrected operators on every set: Taylor-Green 1.50-2.05 (per seed >= 1.41; quick
#   1.89-2.04), channel 0.87-1.04 (>= 0.85; quick 0.89-1.07). Floors 1.2 and 0.7: below every
#   measured curve by more than the seeds' spread;
# * the paper's operators on jittered sets (Quinlan et al.'s discretisation error, which does
#   not shrink at fixed h/dx): Taylor-Green 0.17-0.20 (<= 0.24; quick 0.33-0.35), channel
#   0.03-0.18 (<= 0.21; quick <= 0.10). Ceiling 0.6: above every measured curve by 0.25, below
#   every corrected floor.
CORRECTED_FLOOR = {"taylor-green": 1.2, "channel": 0.7}
STALL_CEILING = 0.6


def _exact_checks(recs, checks):
    for scene in SCENES[1:]:
        fixed = [r for r in recs if _scene_of(r) == scene and r["h_mode"] == "fixed"]
        corr = [r for r in fixed if r["operators"] == "corrected"]
        if corr:
            o = np.array([r["orders"]["field_u"] for r in corr], dtype=float)
            worst = float(np.min(o))
            checks.append(
                b.check(
                    f"{scene}: the corrected operators converge to the exact solution at fixed "
                    "h/dx on every set",
                    "disorder",
                    f"smallest fitted u order {worst:.2f} over {len(corr)} curves",
                    f"> {CORRECTED_FLOOR[scene]}",
                    worst > CORRECTED_FLOOR[scene],
                    [o],
                    corr,
                )
            )
        jit = [
            r
            for r in fixed
            if r["operators"] == "sph" and str(r["arrangement"]).startswith("jittered")
        ]
        if jit:
            o = np.array([r["orders"]["field_u"] for r in jit], dtype=float)
            top = float(np.max(o))
            checks.append(
                b.check(
                    f"{scene}: the paper's operators stall on jittered sets at fixed h/dx "
                    "(Quinlan et al.'s discretisation error)",
                    "disorder",
                    f"largest fitted u order {top:.2f} over {len(jit)} curves",
                    f"< {STALL_CEILING}",
                    top < STALL_CEILING,
                    [o],
                    jit,
                )
            )


def _taylor(sec, results, checks):
    rec = results.get("disorder_taylor")
    if rec is None:
        sec.wait("Taylor statistics: " + missing_text(results, "disorder_taylor"))
        return
    rows = []
    for s in rec["statistics"]:
        st = s["statistics"]
        cells = [
            s["operators"],
            s["arrangement"],
            f"{s['jitter']:g}",
            b.num(s["disorder"]["kernel_sum_rms"], 3),
        ]
        for key in list(st)[:4]:
            cells.append(f"{st[key]['mean']:.4g} +- {st[key]['std']:.2g}")
        rows.append(cells)
    keys = list(rec["statistics"][0]["statistics"])[:4]
    sec.add(
        b.table(
            "Per-particle Taylor statistics over an interior patch (mean +- std)",
            ["operators", "arrangement", "jitter", "kernel-sum RMS", *keys],
            rows,
        )
    )
    lines = []
    for e in rec["operator_error"]:
        lines.append(
            {
                "x": [q["n"] for q in e["rows"]],
                "y": [q["rel_rms"] for q in e["rows"]],
                "marker": "o" if e["operators"] == "sph" else "x",
                "label": f"{e['operators']}, J = {e['jitter']:g}",
            }
        )
    sec.add(
        b.figure(
            "fig-disorder-operator",
            figures.line_panels(
                [
                    {
                        "title": "Laplacian of sin(2 pi x): relative RMS error",
                        "xlabel": "N",
                        "ylabel": "relative error",
                        "lines": lines,
                        "logx": True,
                        "logy": True,
                    }
                ],
                ncols=1,
                width=7,
                height=4,
            ),
            "Operator error against N at fixed h/dx: [16] grows like 1/dx off the lattice, the "
            "corrected Laplacian does not.",
        )
    )
    sph = [e for e in rec["operator_error"] if e["operators"] == "sph" and e["jitter"] > 0]
    growth = [e["rows"][-1]["rel_rms"] / e["rows"][0]["rel_rms"] for e in sph]
    ok = bool(growth) and all(g > 1.0 for g in growth)
    checks.append(
        b.check(
            "[16]'s pointwise error grows under refinement off the lattice",
            "disorder",
            ", ".join(f"{g:.2f}x" for g in growth),
            "> 1x (grows like 1/dx)",
            ok,
            [growth],
            [rec],
        )
    )


def _window(r: dict) -> str:
    """The stable C of a cost row: its limit, or the window [a, b] and rho as C -> 0."""
    if r.get("min_courant", 0.0) > 0.0:
        return (
            f"[{r['min_courant']:.3g}, {r['predicted_max_courant']:.4f}] "
            f"(rho {r['rho_small_courant']:.3g})"
        )
    return f"{r['predicted_max_courant']:.4f}"


def _cost(sec, results, checks):
    rec = results.get("disorder_cost")
    if rec is None:
        sec.wait("Cost: " + missing_text(results, "disorder_cost"))
        return
    rows = [
        [
            r["operators"],
            b.num(r["build_s"], 3),
            b.num(r["solve_s"], 3),
            r["nnz"],
            b.num(r["build_peak_mb"], 1),
            _window(r),
            r["iterations"],
            r["solver"],
        ]
        for r in rec["rows"]
    ]
    sec.add(
        b.table(
            f"What the correction costs (N = {rec['n']}, jitter {rec['jitter']:g}, steady solve)",
            [
                "operators",
                "build (s)",
                "solve (s)",
                "operator nnz",
                "build peak (MB)",
                "stable C (march)",
                "iterations",
                "solver",
            ],
            rows,
            "Stable C: the exact limit of the whole frozen step, C = dt nu / dx^2 "
            "(stability.max_stable_courant); an interval [a, b] where the step amplifies as "
            "C -> 0 (its spectral radius at C = 1e-3 x the viscous limit, in brackets, "
            "exceeds 1), so that only C in [a, b] is stable.",
        )
    )
    vals = [r["predicted_max_courant"] for r in rec["rows"]]
    checks.append(
        b.check(
            "the march's stable step is finite for both operator sets",
            "disorder",
            ", ".join(f"{v:.4f}" for v in vals),
            "> 0",
            all(v > 0 for v in vals),
            [vals],
            [rec],
        )
    )
