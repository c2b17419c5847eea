"""Section 4, SPH against the grid reference (Taylor-Hood FEM, `isph-verify reference`) and
the independent lightning reference (`reference --method lightning`): the SPH orders against
both side by side, and each reference's own convergence."""

from __future__ import annotations

import numpy as np

from .. import blocks as b
from .. import figures
from ..blocks import Section
from ..figures import COLOURS
from .common import PSI_MIN_STOKES, PSI_MIN_TOL, missing_text, references, waiting_check


# the report's profile jobs (by producer) this section reads besides its own ``jobs``:
# ``report --sections`` runs only the jobs of the sections it renders
READS = ("reference", "run", "norms", "lightning", "fem_convergence", "shipped")


def centreline_differences(run: dict, ref: dict) -> dict:
    """Max and RMS of SPH - FEM on the two centrelines (both sampled at the same points)."""
    out = {}
    for line, xkey, q in (("x05", "y", "u"), ("y05", "x", "v")):
        a, r = run["centreline"][line], ref["centreline"][line]
        xs, xr = np.asarray(a[xkey]), np.asarray(r[xkey])
        fr = np.asarray(r[q]) if np.allclose(xs, xr) else np.interp(xs, xr, r[q])
        d = np.asarray(a[q]) - fr
        out[f"{q}_{line}"] = {"max": float(np.abs(d).max()), "rms": float(np.sqrt(np.mean(d**2)))}
    return out


def build(results, checks) -> Section:
    sec = Section("grid", 4, "SPH against the grid reference")
    s = results.settings
    refs = references(results)
    if not refs:
        sec.wait("FEM reference: " + missing_text(results, "reference"))
        waiting_check(
            checks,
            "FEM psi_min against the Stokes value",
            "grid",
            f"{PSI_MIN_STOKES} +- {PSI_MIN_TOL:.0e}",
            results,
            "reference",
        )
        return sec
    rows = []
    for label, ref in refs:
        # -0.10007 is quoted to 5 digits; the converged value (-0.100076) truncates to it,
        # so the criterion is one unit of the last quoted digit
        ok = abs(ref["psi_min"] - PSI_MIN_STOKES) <= PSI_MIN_TOL
        checks.append(
            b.check(
                f"psi_min, {label}",
                "grid",
                f"{ref['psi_min']:.8f}",
                f"{PSI_MIN_STOKES} +- {PSI_MIN_TOL:.0e} (one unit of the last quoted digit)",
                ok,
                [ref["psi_min"]],
                [ref],
                f"vortex centre ({ref['vortex_centre'][0]:.4f}, {ref['vortex_centre'][1]:.4f})",
            )
        )
        ext = ref.get("centreline_extrema", {})
        rows.append(
            [
                label,
                f"{ref['psi_min']:.8f}",
                ", ".join(f"{c:.5f}" for c in ref["vortex_centre"]),
                _extremum(ext.get("u_min_x05")),
                _extremum(ext.get("v_max_y05")) + " / " + _extremum(ext.get("v_min_y05")),
                ref.get("dofs"),
                b.num(ref.get("timings", {}).get("total_s"), 3),
            ]
        )
    if results.get("reference") is None:
        sec.wait("This run's FEM reference: " + missing_text(results, "reference"))
    sec.add(
        b.table(
            "FEM references (Taylor-Hood P2/P1, `isph-verify reference`)",
            [
                "reference",
                "psi_min",
                "vortex centre",
                "u_min on x = 0.5",
                "v max / min on y = 0.5",
                "dofs",
                "time (s)",
            ],
            rows,
        )
    )
    label, ref = refs[0]
    runs = {
        (h, m): results.get("run", n=s["run_n"], h_over_dx=h, wall_method=m, mode="steady")
        for h in s["h_values"]
        for m in s["methods"]
    }
    rows = []
    for (h, m), run in runs.items():
        if run is None:
            continue
        d = centreline_differences(run, ref)
        rows.append(
            [
                m,
                f"{h:g}",
                s["run_n"],
                b.num(d["u_x05"]["max"]),
                b.num(d["u_x05"]["rms"]),
                b.num(d["v_y05"]["max"]),
                b.num(d["v_y05"]["rms"]),
                b.num(min(run["centreline"]["x05"]["u"]), 4),
            ]
        )
    if rows:
        sec.add(
            b.table(
                f"SPH - {label} on the centrelines (101 points each)",
                [
                    "method",
                    "h/dx",
                    "N",
                    "max |du| x = 0.5",
                    "RMS du",
                    "max |dv| y = 0.5",
                    "RMS dv",
                    "SPH u_min x = 0.5",
                ],
                rows,
                "Centreline differences are read from the two result files' profiles.",
            )
        )
    panels = []
    for line, xkey, q, where in (("x05", "y", "u", "x = 0.5"), ("y05", "x", "v", "y = 0.5")):
        for h in s["h_values"]:
            lines = [
                {
                    "x": run["centreline"][line][xkey],
                    "y": run["centreline"][line][q],
                    "color": COLOURS[m],
                    "label": f"SPH method {m}",
                    "lw": 1.2,
                }
                for (hh, m), run in runs.items()
                if hh == h and run is not None
            ]
            lines.append(
                {
                    "x": ref["centreline"][line][xkey],
                    "y": ref["centreline"][line][q],
                    "color": "k",
                    "ls": "--",
                    "label": label,
                }
            )
            panels.append(
                {
                    "title": f"{q} on {where}, h = {h:g} dx, N = {s['run_n']}",
                    "xlabel": f"{xkey} / L",
                    "ylabel": f"{q} / U",
                    "lines": lines,
                }
            )
    sec.add(
        b.figure(
            "fig-overlay",
            figures.line_panels(panels),
            f"Centreline profiles: SPH (every method) overlaid on the {label}.",
        )
    )
    if results.get("reference") is not None:
        _error_maps(sec, results, s)
    _two_references(sec, results, checks, refs)
    nrec = results.get("norms")
    if nrec is None:
        sec.wait(
            "Norms with and without corner masks, their orders, self- against "
            "FEM-convergence: " + missing_text(results, "norms")
        )
        waiting_check(checks, "SPH against FEM orders", "grid", "", results, "norms")
    else:
        from .norms import add_norms

        add_norms(sec, nrec, checks)
    return sec


def _extremum(e) -> str:
    if not e:
        return "n/a"
    if isinstance(e, dict):
        val = e.get("value", e.get("u", e.get("v")))
        return b.num(val, 5) if isinstance(val, (int, float)) else str(e)
    return b.num(e, 5) if isinstance(e, (int, float)) else str(e)


def _error_maps(sec, results, s):
    fem = results.fields(results.entry("reference"))
    if fem is None or "grid_u" not in fem:
        sec.wait("Error maps: the reference NPZ has no grid samples (`--grid`).")
        return
    maps = []
    for h in s["h_values"]:
        for m in s["methods"]:
            e = results.entry("run", n=s["run_n"], h_over_dx=h, wall_method=m, mode="steady")
            f = results.fields(e) if e is not None and e.ok else None
            if f is None:
                continue
            u, v = figures.lattice_grid(f, "u"), figures.lattice_grid(f, "v")
            if u.shape != fem["grid_u"].shape:
                sec.wait(
                    f"Error map, method {m}, h = {h:g}: grids differ "
                    f"({u.shape} vs {fem['grid_u'].shape})."
                )
                continue
            err = np.hypot(u - fem["grid_u"], v - fem["grid_v"])  # both indexed [y, x]
            maps.append((f"method {m}, h = {h:g} dx", fem["grid_x"], err))
    if maps:
        sec.add(
            b.figure(
                "fig-errmap",
                figures.error_maps(maps),
                f"|u_SPH - u_FEM| on the SPH lattice (N = {s['run_n']}), log scale: "
                "the error concentrates at the two lid corners, where the pressure is "
                "singular.",
            )
        )


# Issue 17's acceptance of the second reference: psi_min within 1e-6 and the vortex centre
# within 1e-5 of the fine FEM (the FEM's own GCI at n = 256 is 2e-8 in psi_min, 8e-8 in y)
LIGHTNING_PSI_TOL = 1e-6
LIGHTNING_CENTRE_TOL = 1e-5
# orders of the same SPH runs against the two references: the references differ by ~1e-6,
# far below the SPH errors (>= 1e-4 at these sizes), so the orders may differ by at most
# ~2 * 1e-6 / 1e-4 / ln 2 ~ 0.03 once the FEM mesh resolves the flow to 1e-6 (n >= 64);
# 0.1 leaves room for the coarsest FEM of the quick profile near the corners
ORDER_AGREEMENT = 0.1
ORDER_AGREEMENT_MIN_FEM_N = 64


def _two_references(sec, results, checks, refs) -> None:
    """The lightning reference against the FEM, the SPH orders against both, and each
    reference's own convergence."""
    light = results.get("lightning", lid="uniform")
    if light is None:
        sec.wait("Lightning reference: " + missing_text(results, "lightning", lid="uniform"))
        waiting_check(
            checks,
            "lightning psi_min against the FEM",
            "grid",
            f"{LIGHTNING_PSI_TOL:.0e}",
            results,
            "lightning",
            lid="uniform",
        )
    else:
        label, fem = refs[0]
        dpsi = abs(light["psi_min"] - fem["psi_min"])
        dc = float(np.max(np.abs(np.subtract(light["vortex_centre"], fem["vortex_centre"]))))
        checks.append(
            b.check(
                f"lightning psi_min against the {label}",
                "grid",
                f"{light['psi_min']:.9f} (difference {dpsi:.1e})",
                f"<= {LIGHTNING_PSI_TOL:.0e}",
                dpsi <= LIGHTNING_PSI_TOL,
                [light["psi_min"], fem["psi_min"]],
                [light, fem],
            )
        )
        checks.append(
            b.check(
                f"lightning vortex centre against the {label}",
                "grid",
                ", ".join(f"{c:.7f}" for c in light["vortex_centre"]) + f" (difference {dc:.1e})",
                f"<= {LIGHTNING_CENTRE_TOL:.0e}",
                dc <= LIGHTNING_CENTRE_TOL,
                [*light["vortex_centre"], *fem["vortex_centre"]],
                [light, fem],
            )
        )
    nrec = results.get("norms")
    both = (nrec or {}).get("against_lightning")
    if both:
        rows = []
        for lid, by_m in both.items():
            for m, st in by_m.items():
                for c in ("u", "v", "p"):
                    of, ol = st["fem"]["orders"][c], st["lightning"]["orders"][c]
                    rows.append(
                        [
                            m,
                            lid,
                            c,
                            b.num(st["fem"]["rms"][c][-1]),
                            b.num(st["lightning"]["rms"][c][-1]),
                            b.num(of["order"]),
                            b.num(ol["order"]),
                            ", ".join(b.num(x) for x in of["pairwise"]),
                            ", ".join(b.num(x) for x in ol["pairwise"]),
                        ]
                    )
                if lid == "regularised" and nrec["fem_n"] >= ORDER_AGREEMENT_MIN_FEM_N:
                    d = [
                        abs(st["fem"]["orders"][c]["order"] - st["lightning"]["orders"][c]["order"])
                        for c in ("u", "v")
                    ]
                    checks.append(
                        b.check(
                            f"SPH u, v orders against FEM and lightning agree (method {m}, smooth "
                            "lid)",
                            "grid",
                            ", ".join(b.num(x) for x in d),
                            f"|difference| <= {ORDER_AGREEMENT}",
                            max(d) <= ORDER_AGREEMENT,
                            d,
                            [nrec],
                        )
                    )
        sizes = ", ".join(str(n) for n in next(iter(both["uniform"].values()))["sizes"])
        sec.add(
            b.table(
                f"SPH orders (RMS at the fluid particles, no mask, N = {sizes}) against the "
                f"FEM ({nrec['fem_n']} x {nrec['fem_n']}) and against the lightning reference, "
                "side by side",
                [
                    "method",
                    "lid",
                    "field",
                    "finest RMS vs FEM",
                    "finest RMS vs lightning",
                    "order vs FEM",
                    "order vs lightning",
                    "pairwise vs FEM",
                    "pairwise vs lightning",
                ],
                rows,
                "Pressure errors are against the exact pressure (not Taylor-corrected). With the "
                "uniform lid both references are singular at the lid corners, where the coarse "
                "FEM and the lightning solution differ most.",
            )
        )
    elif nrec is not None:
        sec.wait(
            "SPH orders against the lightning reference: the norms result has none "
            "(rebuild it with --fresh)."
        )
    _own_convergence(sec, results, checks)


def _own_convergence(sec, results, checks) -> None:
    conv = results.get("fem_convergence")
    if conv is None:
        sec.wait("FEM convergence: " + missing_text(results, "fem_convergence"))
    else:
        rows = [
            [r["n"], f"{r['psi_min']:.9f}", f"{r['vortex_y']:.7f}", b.num(r["seconds"], 2)]
            for r in conv["rows"]
        ]
        sec.add(
            b.table(
                "The FEM reference's own convergence (uniform lid, static corners)",
                ["cells per side", "psi_min", "vortex y", "time (s)"],
                rows,
            )
        )
        grows = []
        for k, g in conv["gci"].items():
            grows.append(
                [
                    k,
                    b.num(g.get("p")),
                    b.num(g.get("phi_ext21"), 9),
                    b.num(g.get("gci_fine21"), 2),
                    b.num(g.get("asymptotic_ratio")),
                ]
            )
        if grows:
            sec.add(
                b.table(
                    "Three-grid GCI of the FEM (Celik et al., J. Fluids Eng. 2008) on "
                    "the three finest meshes",
                    [
                        "quantity",
                        "apparent order",
                        "Richardson value",
                        "GCI (relative)",
                        "asymptotic ratio (~1)",
                    ],
                    grows,
                )
            )
    rows = []
    for lid in ("uniform", "regularised"):
        light = results.get("lightning", lid=lid)
        table = (light or {}).get("convergence")
        if not table:
            continue
        for r in table["rows"]:
            rows.append(
                [
                    lid,
                    r["n_poles"],
                    r["unknowns"],
                    b.num(r["max_weighted_error"], 2),
                    b.num(r["psi_min_change"], 2),
                    b.num(r["vortex_y_change"], 2),
                    b.num(r["seconds"], 2),
                ]
            )
        slope = table["decades_per_sqrt_pole"]
        checks.append(
            b.check(
                f"lightning boundary error decays root-exponentially ({lid} lid)",
                "grid",
                f"{b.num(slope)} decades per sqrt(pole)",
                "slope < 0",
                slope is not None and slope < 0,
                [slope],
                [light],
                "Gopal & Trefethen (2019): error ~ exp(-C sqrt(N))",
            )
        )
    if rows:
        sec.add(
            b.table(
                "The lightning reference's own convergence (poles per corner; changes "
                "against the last row)",
                [
                    "lid",
                    "poles per corner",
                    "unknowns",
                    "max weighted boundary error",
                    "psi_min change",
                    "vortex y change",
                    "time (s)",
                ],
                rows,
            )
        )
    else:
        sec.wait("Lightning convergence: " + missing_text(results, "lightning"))
