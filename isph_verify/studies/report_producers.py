"""The report's producers as study-engine producers: ``fn(params) -> Output | dict``.

Each runs one job of a report profile through the library and returns its record (and arrays)
in the layout of the command a user would run (``isph-verify run``, ``converge``, ``taylor``,
``bench``, ``reference``, ``compare``), so the report reads exactly what a user gets; the
engine (``engine.run_study``) writes, caches, resumes and canary-checks them like any study.

A producer whose code is not in this checkout raises ``Unavailable``; the engine records the
case as failed and the report shows it as "not available".

Estimates (``time_s``) are rough fits to the wall times measured on the project's 2-core
machine (serial, one BLAS thread); they only order the cases (largest first) and drive the
progress bar's ETA, never a verdict.

``bench`` is registered ``volatile``: its record is a set of wall-clock timings that differ
from run to run, so the engine never uses it as the canary (a mismatch would be noise, not
stale code). It is cached like every other case (the report says when and where it was
measured); ``--fresh`` re-measures it.
"""

from __future__ import annotations

import functools
import hashlib
import time

import numpy as np

from ..errors import InputError, NumericalError
from .cases import Output, register_producer


class Unavailable(Exception):
    """The producer's code (or a shipped input file) is not part of this checkout."""


def _scene(params: dict):
    from ..scene import make_scene

    return make_scene(**params)


def _run_seconds(**keys) -> float:
    """The plan's time estimate of one scene (``isph.plan.estimate``)."""
    from ..isph.plan import estimate

    e = estimate(_scene(keys))
    return e["build_s"] + e["solve_s"]


# ---- taylor -------------------------------------------------------------------------------


def taylor(params: dict) -> dict:
    from ..verify.taylor import taylor_record

    return taylor_record(params["kernel"], params["h_over_dx"], table=bool(params.get("table")))


def _taylor_estimate(params: dict) -> dict:
    return {"time_s": 2.0 if params.get("table") else 0.05, "memory_gb": 0.05}


# ---- converge (the paper's Table 1 metric) ------------------------------------------------


def converge(params: dict) -> dict:
    from ..verify.table1 import convergence_study

    p = dict(params)
    sizes, n_ref = p.pop("sizes"), p.pop("reference_n")
    return convergence_study(_scene(p), [int(n) for n in sizes], int(n_ref))


def _converge_estimate(params: dict) -> dict:
    p = {k: v for k, v in params.items() if k not in ("sizes", "reference_n")}
    t = _run_seconds(**{**p, "n": int(params["reference_n"]), "h_over_dx": 1.0, "mode": "steady"})
    t += sum(_run_seconds(**{**p, "n": int(n), "mode": "steady"}) for n in params["sizes"])
    return {"time_s": 0.2 + t, "memory_gb": 0.1}


def table1_level(params: dict) -> Output:
    """One level of ``converge``: u, v of the scene sampled where the Table 1 metric reads them
    (y = 0.5 at the x positions of the ``sample_n`` lattice; ``table1.level_samples``)."""
    from ..verify.table1 import level_samples

    p = dict(params)
    n_ref = int(p.pop("sample_n"))
    return Output(*level_samples(_scene(p), n_ref))


def _table1_canonical(params: dict) -> dict:
    from ..errors import check_int
    from .producers import scene_params

    p = dict(params)
    if "sample_n" not in p:
        raise InputError("table1_level: sample_n missing (the reference lattice size)")
    return {
        **scene_params({k: v for k, v in p.items() if k != "sample_n"}),
        "sample_n": check_int("sample_n", p["sample_n"], 3, 4000),
    }


def _table1_estimate(params: dict) -> dict:
    from ..isph.plan import estimate

    e = estimate(_scene({k: v for k, v in params.items() if k != "sample_n"}))
    return {"time_s": e["build_s"] + e["solve_s"], "memory_gb": e["memory_gb"]}


# ---- bench (volatile timings) --------------------------------------------------------------


def bench(params: dict) -> dict:
    from ..benchmarking import run_cases

    return run_cases(params["cases"])


_BENCH_S = {
    "steady_n10": 1.2,
    "steady_n25": 1.3,
    "steady_n50": 1.5,
    "steady_n100": 2.0,
    "steady_n200": 4.0,
    "steady_n400": 12.0,
    "march_100": 6.0,
}


def _bench_estimate(params: dict) -> dict:
    return {"time_s": sum(_BENCH_S.get(c, 5.0) for c in params["cases"]), "memory_gb": 0.5}


# ---- reference (the FEM record with grid samples) -----------------------------------------


def reference(params: dict) -> Output:
    """The FEM reference record (``isph-verify reference``) with u, v, p, psi sampled on a grid
    that coincides with the SPH fluid + wall lattice of the runs (``grid`` = N + 2 points per
    side), for error maps."""
    try:
        from ..fem.record import reference_record
        from ..fem.stokes import solve_stokes
    except ImportError as exc:
        raise Unavailable(
            f"the FEM reference (isph_verify/fem) is not importable ({exc})"
        ) from None
    sol = solve_stokes(int(params["n"]))
    rec, arrays = reference_record(sol, grid=int(params.get("grid", 0)))
    return Output(rec, arrays)


def _reference_estimate(params: dict) -> dict:
    n = int(params["n"])
    return {"time_s": 0.5 + 2.5e-4 * n * n, "memory_gb": 0.25 + 0.61 * (n / 256.0) ** 2}


# ---- lightning (the second, independent reference) ----------------------------------------


@functools.lru_cache(maxsize=2)
def _lightning_solution(lid: str):
    """``solve_lightning(lid)`` at its defaults, once per process: the ``lightning`` job of a
    lid and the ``norms`` job (``lightning: true``) both read it, and a serial report ran it
    twice per lid (the same arithmetic, so the same bits; the solution's evaluation cache
    holds only values of its own fields)."""
    from ..references.lightning import solve_lightning

    return solve_lightning(lid)


def lightning(params: dict) -> dict:
    """The lightning Stokes reference (``references.lightning``) for a lid profile: its
    record (``summary``, the FEM record layout) and, with ``convergence``, the solver's own
    convergence against poles per corner (``convergence_table``)."""
    from ..references import lightning as lt

    lid = params.get("lid", "uniform")
    sol = _lightning_solution(lid)
    rec = {"lid": lid, "scene": lt.scene(sol), **lt.summary(sol)}
    if params.get("convergence"):
        rec["convergence"] = lt.convergence_table(lid, n_poles=tuple(params["convergence"]))
    return rec


def _lightning_estimate(params: dict) -> dict:
    conv = params.get("convergence") or []
    return {"time_s": 1.5 + 0.002 * sum(int(n) ** 2 for n in conv), "memory_gb": 0.3}


def fem_convergence(params: dict) -> dict:
    """The FEM reference's own convergence: psi_min and the vortex centre on n cells per side
    for each of ``sizes`` (uniform lid, static corners), and the three-grid GCI of Celik et
    al. (J. Fluids Eng. 130, 2008) of each on the three finest meshes."""
    from ..fem.post import primary_vortex
    from ..fem.stokes import solve_stokes
    from ..verify.convergence import grid_convergence_index

    sizes = sorted(int(n) for n in params["sizes"])
    rows = []
    for n in sizes:
        t0 = time.perf_counter()
        psi_min, centre = primary_vortex(solve_stokes(n))
        rows.append(
            {
                "n": n,
                "h": 1.0 / n,
                "psi_min": float(psi_min),
                "vortex_x": float(centre[0]),
                "vortex_y": float(centre[1]),
                "seconds": time.perf_counter() - t0,
            }
        )
    fine = rows[::-1][:3]
    gci = (
        {
            k: _finite_or_none(
                grid_convergence_index([r[k] for r in fine], h=[r["h"] for r in fine])
            )
            for k in ("psi_min", "vortex_y")
        }
        if len(fine) == 3
        else {}
    )
    return {"rows": rows, "gci": gci}


def _fem_convergence_estimate(params: dict) -> dict:
    return {
        "time_s": sum(0.3 + 2.5e-4 * int(n) ** 2 for n in params["sizes"]),
        "memory_gb": 0.25 + 0.61 * (max(params["sizes"]) / 256.0) ** 2,
    }


# ---- shipped files (content-addressed) ----------------------------------------------------


def _shipped_source(params: dict):
    from ..reference_data import reference_dir

    try:
        return reference_dir() / params["path"]
    except InputError as exc:
        raise Unavailable(str(exc)) from None


def _shipped_canonical(params: dict) -> dict:
    """The path and the file's sha256: a shipped file changed by git gets a new key (so it is
    re-read), an unchanged one is reused."""
    try:
        src = _shipped_source(params)
        digest = hashlib.sha256(src.read_bytes()).hexdigest() if src.is_file() else None
    except (Unavailable, OSError):
        digest = None
    return {"path": str(params["path"]), "sha256": digest}


def shipped(params: dict) -> dict:
    """A result file shipped in ``reference/`` (the cached fine FEM reference, the Figures 5-8
    data), copied into the results so that the report lists it with its own provenance."""
    from ..provenance import read_json

    src = _shipped_source(params)
    if not src.is_file():
        raise Unavailable(f"reference/{params['path']} is not in this checkout yet")
    return {**read_json(src, "shipped result file"), "source_file": str(src)}


# ---- stability, edges ---------------------------------------------------------------------


def stability(params: dict) -> dict:
    """Predicted (eigsh) and observed (bisected march) time-step limits."""
    from ..isph.discretisation import build
    from ..isph.stability import observed_max_courant, predicted_max_courant
    from ..isph.walls import system_for

    rows = []
    for n, h in params["cases"]:
        t0 = time.perf_counter()
        c_pred = predicted_max_courant(build(_scene({"n": n, "h_over_dx": h})))

        def make(c, n=n, h=h):
            d = build(_scene({"n": n, "h_over_dx": h, "courant": c}))
            return d, system_for(d)

        c_obs = observed_max_courant(
            make, 0.5 * c_pred, 1.5 * c_pred, steps=params["steps"], rtol=params["rtol"]
        )
        rows.append(
            {
                "n": n,
                "h_over_dx": h,
                "predicted_max_courant": c_pred,
                "observed_max_courant": c_obs,
                "seconds": time.perf_counter() - t0,
            }
        )
    return {"rows": rows, "steps": params["steps"], "rtol": params["rtol"], "wall_method": 1}


def _stability_estimate(params: dict) -> dict:
    return {
        "time_s": sum(0.05 * n * (2.0 if h > 1.0 else 1.0) for n, h in params["cases"]),
        "memory_gb": 0.1,
    }


EDGE_FLAGS = {"n": "--n", "h_over_dx": "--h-over-dx", "mode": "--mode", "courant": "--courant"}


def edges(params: dict) -> dict:
    """Runs at and beyond the edges of the supported range, through the library path that
    ``isph-verify run`` takes, recording either the outcome or the one-line error a user
    would see (the command line shown is the equivalent ``run``)."""
    from ..isph.discretisation import build
    from ..isph.solve import result_record, solve
    from ..isph.stability import predicted_max_courant

    n = params["n"]
    c_lim = predicted_max_courant(build(_scene({"n": n})))
    cases = [
        ("h/dx at the lower edge", {"n": n, "h_over_dx": 0.8}),
        ("h/dx at the upper edge", {"n": n, "h_over_dx": 2.5}),
        ("smallest lattice", {"n": 3}),
        ("h/dx just below the range", {"n": n, "h_over_dx": 0.79}),
        ("N below the range", {"n": 2}),
        ("march, C just below the limit", {"n": n, "mode": "march", "courant": 0.98 * c_lim}),
        ("march, C just above the limit", {"n": n, "mode": "march", "courant": 1.02 * c_lim}),
    ]
    rows = []
    for what, p in cases:
        row = {
            "case": what,
            "params": p,
            "command": "isph-verify run " + " ".join(f"{EDGE_FLAGS[k]} {v}" for k, v in p.items()),
        }
        t0 = time.perf_counter()
        try:
            rec = result_record(solve(_scene(p)))
        except (InputError, NumericalError) as exc:
            row.update(ok=False, error=str(exc))
        else:
            u = np.asarray(rec["centreline"]["x05"]["u"], float)
            row.update(
                ok=True,
                u_min_x05=float(u.min()),
                finite=bool(np.isfinite(u).all()),
                steps=rec["steps"],
                info={k: rec["info"].get(k) for k in ("converged", "iterations", "residual")},
            )
        row["seconds"] = time.perf_counter() - t0
        rows.append(row)
    return {"n": n, "predicted_max_courant": c_lim, "rows": rows}


def _edges_estimate(params: dict) -> dict:
    return {"time_s": 0.5 + 0.1 * params["n"], "memory_gb": 0.1}


# ---- mms, norms ---------------------------------------------------------------------------

# Order bands of the verification layer's claims (tests/test_verify_mms.py): last pairwise order
MMS_BANDS = {
    "operator": (1.8, 2.2),
    "solver_u": (1.85, 2.2),
    "solver_p": (1.6, 2.1),
    "fem_u_l2": (2.8, 3.2),
    "fem_p_l2": (1.8, 3.5),
}


def mms(params: dict) -> dict:
    """Observed orders against manufactured solutions (isph_verify.verify.mms): every SPH
    operator, the steady I-SPH solve per method, and the Taylor-Hood FEM."""
    try:
        from ..verify import mms as m
    except ImportError as exc:
        raise Unavailable(
            f"the MMS orders (isph_verify/verify/mms.py) are not importable ({exc})"
        ) from None
    sol = params["solution"]

    def pick(study, key=None):
        r = study["rates"] if key is None else study["rates"][key]
        return {
            "dx": r.get("dx"),
            "error": r.get("error"),
            "pairwise": r["pairwise"],
            "order": r["order"],
        }

    t0 = time.perf_counter()
    ops = []
    for o in m.OPERATORS:
        st = m.operator_study(sol, o, sizes=params["operator_sizes"])
        ops.append({"operator": o, **pick(st), "rel_max": [r["rel_max"] for r in st["rows"]]})
    solver = []
    for method in params["methods"]:
        st = m.solver_study(sol, sizes=params["solver_sizes"], method=method)
        solver.append(
            {
                "method": method,
                "dx": [r["dx"] for r in st["rows"]],
                "u": pick(st, "u"),
                "p": pick(st, "p"),
            }
        )
    fe = m.fem_study(sol, sizes=params["fem_sizes"])
    fem = {
        "h": [r["h"] for r in fe["rows"]],
        **{
            k: {
                "error": [r[k] for r in fe["rows"]],
                "pairwise": fe["rates"][k]["pairwise"],
                "order": fe["rates"][k]["order"],
            }
            for k in ("u_l2", "p_l2")
        },
    }
    return {
        "solution": sol,
        "operators": ops,
        "solver": solver,
        "fem": fem,
        "bands": MMS_BANDS,
        "band_of": "the last pairwise order",
        "seconds": time.perf_counter() - t0,
    }


def _mms_estimate(params: dict) -> dict:
    n_op = max(params["operator_sizes"])
    n_s = max(params["solver_sizes"])
    n_f = max(params["fem_sizes"])
    # recalibrated on the full profile (measured 5.9 s, the old coefficients gave 40 s)
    t = 3e-5 * n_op**2 + len(params["methods"]) * 2.2e-4 * n_s**2 + 4.5e-4 * n_f**2
    return {"time_s": 1.0 + t, "memory_gb": 0.3}


def norms(params: dict) -> dict:
    """SPH against the FEM with and without corner masks, self- against reference convergence
    (isph_verify.verify.norms), for the uniform lid and the regularised (smooth) one; with
    ``lightning`` true, the same reference orders against the lightning reference too
    (``against_lightning``: the two references side by side)."""
    try:
        from ..fem.stokes import solve_stokes
        from ..verify import norms as nm
    except ImportError as exc:
        raise Unavailable(
            f"the cross-solver norms (isph_verify/verify/norms.py) are not importable ({exc})"
        ) from None
    t0 = time.perf_counter()
    rec = {"fem_n": params["fem_n"], "radii": params["radii"], "uniform": {}, "regularised": {}}
    light = {}
    if params.get("lightning"):
        light = {lid: _lightning_solution(lid) for lid in ("uniform", "regularised")}
        rec["against_lightning"] = {"uniform": {}, "regularised": {}}
    fem = solve_stokes(params["fem_n"], lid="uniform")
    for m in params["methods"]:
        sols = [nm.solve_sph(n, m, 1.0) for n in params["sizes"]]
        rec["uniform"][str(m)] = {
            "sizes": params["sizes"],
            "mask_study": nm.mask_order_study(sols, fem.evaluate, radii=params["radii"]),
            "self_and_reference": {
                str(r): _trim_self_ref(nm.self_and_reference(sols, fem.evaluate, corner_radius=r))
                for r in (0.0, params["self_radius"])
            },
        }
        if light:
            rec["against_lightning"]["uniform"][str(m)] = _both(
                nm, sols, params["sizes"], fem.evaluate, light["uniform"].evaluate
            )
    fem = solve_stokes(params["fem_n"], lid="regularised")
    for m in params["methods"]:
        sols = [nm.solve_sph(n, m, 1.0, lid="regularised") for n in params["reg_sizes"]]
        st = nm.reference_convergence(sols, fem.evaluate)
        rec["regularised"][str(m)] = {
            "sizes": params["reg_sizes"],
            "dx": [r["dx"] for r in st["rows"]],
            "rms": {c: [r[c]["rms"] for r in st["rows"]] for c in ("u", "v", "p")},
            "orders": {c: st["orders"][c]["rms"] for c in ("u", "v", "p")},
        }
        if light:
            rec["against_lightning"]["regularised"][str(m)] = _both(
                nm, sols, params["reg_sizes"], fem.evaluate, light["regularised"].evaluate
            )
    rec["seconds"] = time.perf_counter() - t0
    return rec


def _both(nm, sols, sizes, fem_eval, light_eval) -> dict:
    """RMS errors and orders of the same SPH runs against the FEM and the lightning
    reference (no mask)."""
    out = {"sizes": list(sizes)}
    for name, ev in (("fem", fem_eval), ("lightning", light_eval)):
        st = nm.reference_convergence(sols, ev)
        out[name] = {
            "dx": [r["dx"] for r in st["rows"]],
            "rms": {c: [r[c]["rms"] for r in st["rows"]] for c in ("u", "v", "p")},
            "orders": {c: st["orders"][c]["rms"] for c in ("u", "v", "p")},
        }
    return out


def _trim_self_ref(sr: dict) -> dict:
    """Orders and per-level RMS errors of ``self_and_reference`` (not every norm's rows)."""

    def rows(st):
        return [
            {"n": r["n"], "dx": r["dx"], **{c: r[c]["rms"] for c in ("u", "v", "p")}}
            for r in st["rows"]
        ]

    return {
        "norm": sr["norm"],
        "orders": sr["orders"],
        "why_they_differ": sr["why_they_differ"],
        "self_rows": rows(sr["self"]),
        "reference_rows": rows(sr["reference"]),
        "self_against": sr["self"]["against"],
    }


def _norms_estimate(params: dict) -> dict:
    ms = len(params["methods"])
    t = 1e-4 * params["fem_n"] ** 2 * 2
    # a lattice solve and its metrics: about 2.5e-5 s per fluid particle (full profile
    # measured 4.9 s; 1.2e-3 before the transform solves gave 160 s)
    t += ms * sum(2.5e-5 * n * n for n in params["sizes"])
    t += ms * sum(2.5e-5 * n * n for n in params["reg_sizes"])
    t += 3.0 if params.get("lightning") else 0.0
    return {"time_s": 1.0 + t, "memory_gb": 0.4}


# ---- external particle files (isph-verify compare) ----------------------------------------


def _external_canonical(params: dict) -> dict:
    """Files by content (sha256), not by path: a changed file is recomputed, a moved one
    reused."""
    files = []
    for f in params["files"]:
        try:
            with open(f, "rb") as fh:
                digest = hashlib.file_digest(fh, "sha256").hexdigest()
        except OSError as exc:
            raise InputError(
                f"--external: cannot read {str(f)[:80]!r} ({exc.__class__.__name__})"
            ) from None
        files.append(digest)
    return {"files": files, **{k: v for k, v in params.items() if k != "files"}}


def external(params: dict) -> dict:
    """``isph-verify compare`` on the files ``params["files"]`` (default options: format by
    extension, columns by name, cubic kernel, h = dx, eta = 0.1 h, the cached FEM, no mask):
    the same record (``files``, ``orders``, ``reference``, ``metrics``, ``taylor``)."""
    from ..external import readers
    from ..verify import compare, metrics

    cfg = external_config(params)
    data = [
        readers.read_particles(f, fmt, None, None, 1.0, 1.0, (0.0, 0.0), 1.0)
        for f, fmt in zip(params["files"], cfg["formats"])
    ]
    compare.check_spacings([d["spacing"] for d in data])
    names = metrics.default_metrics(cfg["mask"], pressure=all("p" in d for d in data))
    ref = compare.load_reference(cfg["reference"])
    res = compare.compare(data, ref, names, cfg["pressure_factor"], cfg["h_over_dx"])
    rec = {
        "scene": "cavity",
        "reference": compare.reference_record(cfg["reference"], ref),
        "mask": cfg["mask"],
        "metrics": names,
        "taylor": {k: cfg[k] for k in ("kernel", "h_over_dx", "eta_over_h", "pressure_factor")},
        **res,
    }
    return rec  # a NaN in it fails the case, as `compare` refuses to write it


def external_config(params: dict) -> dict:
    """The compare options of an ``external`` job, validated (InputError, one line)."""
    from ..external import readers
    from ..verify import metrics

    cfg = {
        "kernel": params.get("kernel", "cubic"),
        "h_over_dx": float(params.get("h_over_dx", 1.0)),
        "eta_over_h": float(params.get("eta_over_h", 0.1)),
        "mask": float(params.get("mask", 0.0)),
        "reference": params.get("reference", "fem"),
    }
    cfg["formats"] = [readers.detect_format(f, "auto") for f in params["files"]]
    cfg["pressure_factor"] = metrics.pressure_factor(
        cfg["kernel"], cfg["h_over_dx"], cfg["eta_over_h"]
    )
    return cfg


def _finite_or_none(obj):
    """Non-finite floats (an order that cannot be fitted) as None: JSON has no NaN."""
    if isinstance(obj, dict):
        return {k: _finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite_or_none(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _finite_or_none(obj.tolist())
    if isinstance(obj, (float, np.floating)) and not np.isfinite(obj):
        return None
    return obj


def _external_estimate(params: dict) -> dict:
    return {"time_s": 1.0 + 1.0 * len(params["files"]), "memory_gb": 0.3}


register_producer("taylor", taylor, estimate=_taylor_estimate)
register_producer("converge", converge, estimate=_converge_estimate, version="2")
register_producer(
    "table1_level", table1_level, estimate=_table1_estimate, canonical=_table1_canonical
)
register_producer("bench", bench, estimate=_bench_estimate, volatile=True)
register_producer("reference", reference, estimate=_reference_estimate)
register_producer("lightning", lightning, estimate=_lightning_estimate)
register_producer("fem_convergence", fem_convergence, estimate=_fem_convergence_estimate)
register_producer(
    "shipped",
    shipped,
    estimate=lambda p: {"time_s": 0.01, "memory_gb": 0.0},
    canonical=_shipped_canonical,
    canary=False,
)
register_producer("stability", stability, estimate=_stability_estimate)
register_producer("edges", edges, estimate=_edges_estimate)
register_producer("mms", mms, estimate=_mms_estimate)
register_producer("norms", norms, estimate=_norms_estimate, version="2")
# not a canary: keyed by content, its record names the paths it was read from (a moved file
# would look like stale code)
register_producer(
    "external", external, estimate=_external_estimate, canonical=_external_canonical, canary=False
)
