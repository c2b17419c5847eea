"""Scenes: the exact cases that separate what the cavity mixes together.

Channel (the velocity wall closure), hydrostatic tank (the pressure wall closure, the four
wall methods), Taylor-Green (the interior operator and the explicit step) and the
regularised-lid cavity (the scheme's own order without corner singularities). Reads only the
``scene_errors`` and ``regularised_lid`` result files (``studies/scenes.py``).
"""

from __future__ import annotations

import numpy as np

from .. import blocks as b
from ..blocks import Section
from ..jobs import Job
from .common import missing_text

# the report's profile jobs (by producer) this section reads besides its own ``jobs``:
# ``report --sections`` runs only the jobs of the sections it renders
READS = ()

SIZES = {"test": [6, 12], "quick": [8, 16, 32], "full": [10, 20, 40, 80]}
TG_SIZES = {"test": [8, 16], "quick": [16, 32, 64], "full": [16, 32, 64, 128]}
REF = {"test": ("fem", 12), "quick": ("fem", 24), "full": ("lightning", None)}

ISOLATES = {
    "channel": "Plane Poiseuille flow, periodic in x: P stays uniform, so the channel isolates "
    "the velocity wall closure (every pressure method gives the same velocity).",
    "hydrostatic": "The closed box at rest under g = (0, -1): dP/dn = rho g . n on the walls, "
    "so the tank isolates the pressure wall closure.",
    "taylor-green": "The doubly periodic decaying vortex: no walls, so it isolates the interior "
    "viscous operator and the explicit step (decay rate of one mode).",
}


def _params(profile: str) -> dict:
    s = SIZES[profile]
    return {
        "channel": {
            "scene": "channel",
            "sizes": s,
            "keys": {},
            "variants": [
                {"h_over_dx": 1.0, "wall_velocity": "copy"},
                {"h_over_dx": 1.2, "wall_velocity": "copy"},
                {"h_over_dx": 1.2, "wall_velocity": "mirror"},
            ],
        },
        "hydrostatic": {
            "scene": "hydrostatic",
            "sizes": s,
            "keys": {},
            "variants": [
                {"wall_method": m, "wall_velocity": "mirror" if m == 4 else "copy"}
                for m in (1, 2, 3, 4)
            ],
        },
        "taylor-green": {
            "scene": "taylor-green",
            "sizes": TG_SIZES[profile],
            "keys": {"mode": "march", "t_end": 0.01},
            "variants": [{}],
        },
    }


def _reg_params(profile: str) -> dict:
    name, n = REF[profile]
    return {
        "sizes": SIZES[profile],
        "wall_methods": [1, 2, 3, 4],
        "closures": ["copy", "mirror"],
        "reference": name,
        "reference_n": n,
    }


def jobs(profile: str) -> list:
    out = [Job("scene_errors", p, label=f"scene {k}") for k, p in _params(profile).items()]
    out.append(Job("regularised_lid", _reg_params(profile), label="regularised lid"))
    return out


def _orders(ns, es, dx):
    h = np.array([dx(n) for n in ns])
    e = np.asarray(es, dtype=float)
    return np.log(e[:-1] / e[1:]) / np.log(h[:-1] / h[1:])


def _variant(r):
    return ", ".join(f"{k} {r[k]}" for k in ("wall_method", "wall_velocity", "h_over_dx") if k in r)


def _groups(rows):
    out = {}
    for r in rows:
        out.setdefault(_variant(r), []).append(r)
    return out


def build(results, checks) -> Section:
    sec = Section("scenes", 0, "Scenes")
    sec.add(
        b.text(
            "Each scene models only what it needs (`isph-verify plan --scene NAME`); "
            "errors are at the fluid particles against the exact solution, pressure "
            "zero-mean on the fluid; orders between successive sizes."
        )
    )
    found = {e.job.params.get("scene"): e for e in results.all("scene_errors")}
    for name in ("channel", "hydrostatic", "taylor-green"):
        e = found.get(name)
        if e is None:
            sec.wait(f"{name}: " + missing_text(results, "scene_errors", scene=name))
            continue
        sec.add(b.text(f"**{name}**. {ISOLATES[name]}"))
        _TABLES[name](sec, e.record, checks)
    _regularised(sec, results, checks)
    return sec


def _channel(sec, rec, checks):
    dx = lambda n: 1.0 / (n + 1)
    rows, worst_h1 = [], np.nan
    orders = {}
    for var, rs in _groups(rec["rows"]).items():
        es = [r["errors"]["u"]["max"] for r in rs]
        ss = [r["errors_scaled"]["u"]["max"] for r in rs]
        o = _orders([r["n"] for r in rs], ss, dx)
        orders[var] = o
        if rs[0]["h_over_dx"] == 1.0:
            worst_h1 = float(np.max(ss))
        for i, r in enumerate(rs):
            rows.append(
                [
                    var,
                    r["n"],
                    b.num(es[i]),
                    b.num(ss[i]),
                    "" if i == 0 or rs[0]["h_over_dx"] == 1.0 else f"{o[i - 1]:.2f}",
                    f"{r['laplacian_factor']:.6f}",
                ]
            )
    sec.add(
        b.table(
            "Channel: max |u - u_exact| and against the lambda_V-scaled profile "
            "6 y (1 - y) / lambda_V",
            ["variant", "N", "exact", "scaled", "order (scaled)", "lambda_V"],
            rows,
            note="At h = dx the scaled profile is reproduced to rounding; at "
            "h = 1.2 dx the dummies enter: copy order 1, mirror order 2.",
        )
    )
    checks.append(
        b.check(
            "channel at h = dx reproduces the scaled profile",
            "scenes",
            f"max {worst_h1:.1e}",
            "< 1e-12",
            worst_h1 < 1e-12,
            [worst_h1],
            [rec],
        )
    )
    for closure, (lo, hi) in (("copy", (0.9, 1.2)), ("mirror", (1.85, 2.15))):
        key = f"wall_velocity {closure}, h_over_dx 1.2"
        o = float(orders[key][-1]) if key in orders and len(orders[key]) else float("nan")
        checks.append(
            b.check(
                f"channel order with {closure} dummies (h = 1.2 dx)",
                "scenes",
                f"{o:.2f}",
                f"in [{lo}, {hi}]",
                lo < o < hi,
                [o],
                [rec],
            )
        )


def _hydrostatic(sec, rec, checks):
    dx = lambda n: 1.0 / (n + 1)
    rows, last = [], {}
    for var, rs in _groups(rec["rows"]).items():
        vs = [max(r["errors"]["u"]["max"], r["errors"]["v"]["max"]) for r in rs]
        ps = [r["errors"]["p"]["max"] for r in rs]
        ov, op = _orders([r["n"] for r in rs], vs, dx), _orders([r["n"] for r in rs], ps, dx)
        last[rs[0]["wall_method"]] = (vs[-1], ps[-1])
        for i, r in enumerate(rs):
            rows.append(
                [
                    var,
                    r["n"],
                    b.num(vs[i]),
                    "" if i == 0 else f"{ov[i - 1]:.2f}",
                    b.num(r["errors"]["p"]["rms"]),
                    b.num(ps[i]),
                    "" if i == 0 else f"{op[i - 1]:.2f}",
                ]
            )
    sec.add(
        b.table(
            "Hydrostatic tank, h = dx: spurious velocity and pressure error per wall "
            "method (Method 4 with mirrored dummies)",
            ["variant", "N", "max |u|", "order", "rms p err", "max p err", "order"],
            rows,
            note="Method 4 (Adami, Hu & Adams 2012) is exact for a hydrostatic "
            "pressure at the wall particles, yet not better here: in the "
            "projection the wall-layer divergence of u* (dt g in the fluid, 0 "
            "at the resting walls) is a source the closure does not cancel.",
        )
    )
    if 1 in last and 4 in last:
        ratio = last[4][0] / last[1][0]
        checks.append(
            b.check(
                "hydrostatic: Method 4 / Method 1 spurious velocity (finest N)",
                "scenes",
                f"{ratio:.2f}",
                "measured, not orders of magnitude (0.3 .. 5)",
                0.3 < ratio < 5.0,
                [ratio],
                [rec],
            )
        )


def _taylor_green(sec, rec, checks):
    rows, devs = [], []
    for r in rec["rows"]:
        dr = r["decay_rate"]
        dev = dr["measured"] / dr["predicted"] - 1.0
        devs.append(dev)
        rows.append(
            [
                r["n"],
                f"{dr['measured']:.6f}",
                f"{dr['exact']:.6f}",
                f"{dr['predicted']:.6f}",
                f"{dr['truncation_term']:+.3%}",
                f"{dr['euler_term']:+.3%}",
                f"{dev:.2e}",
                b.num(r["errors"]["p"]["max"]),
            ]
        )
    sec.add(
        b.table(
            "Taylor-Green decay rate (C = 0.25, t = 0.01): measured, exact 8 pi^2, "
            "predicted 8 pi^2 lambda_V (1 + truncation + forward Euler)",
            [
                "N",
                "measured",
                "exact",
                "predicted",
                "truncation",
                "forward Euler",
                "measured/predicted - 1",
                "max p err",
            ],
            rows,
        )
    )
    d = np.asarray(devs)
    ratio = float(np.min(d[:-1] / d[1:])) if len(d) > 1 else float("nan")
    checks.append(
        b.check(
            "Taylor-Green: measured/predicted - 1 falls like dx^4",
            "scenes",
            f"min ratio {ratio:.1f} per halving",
            "> 12 (16 for dx^4)",
            ratio > 12.0,
            [ratio, d],
            [rec],
        )
    )


_TABLES = {
    "channel": lambda *a: _channel(*a),
    "hydrostatic": lambda *a: _hydrostatic(*a),
    "taylor-green": lambda *a: _taylor_green(*a),
}


def _regularised(sec, results, checks):
    e = results.entry("regularised_lid")
    if e is None or not e.ok:
        sec.wait("Regularised lid: " + missing_text(results, "regularised_lid"))
        return
    rec = e.record
    dx = lambda n: 1.0 / (n + 1)
    rows, worst = [], []
    groups = {}
    for r in rec["rows"]:
        groups.setdefault((r["wall_method"], r["wall_velocity"]), []).append(r)
    for (m, closure), rs in sorted(groups.items()):
        o = _orders([r["n"] for r in rs], [r["rms"] for r in rs], dx)
        worst.append(o[-1])
        rows.append(
            [m, closure] + [b.num(r["rms"]) for r in rs] + [", ".join(f"{x:.2f}" for x in o)]
        )
    ns = [r["n"] for r in next(iter(groups.values()))]
    ref = rec["reference"] + (f" {rec['reference_n']}" if rec.get("reference_n") else "")
    sec.add(
        b.text(
            "**regularised-lid cavity**. The lid 16 x^2 (1 - x)^2 has no corner "
            "singularity, so the order is the scheme's own, apart from the corners."
        )
    )
    sec.add(
        b.table(
            f"Regularised lid: rms |u - u_ref| over the fluid (reference {ref})",
            ["method", "closure"] + [f"N = {n}" for n in ns] + ["orders"],
            rows,
        )
    )
    w = float(np.min(worst))
    checks.append(
        b.check(
            "regularised lid: every method converges",
            "scenes",
            f"lowest final order {w:.2f}",
            "> 0.8",
            w > 0.8,
            [w],
            [rec],
        )
    )
