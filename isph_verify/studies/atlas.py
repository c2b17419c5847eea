"""The stability atlas: where each choice works, degrades, is refused or fails.

Every point of the atlas is one case of the study engine (producer ``atlas_point``), so the
atlas resumes, parallelises (``--jobs``, Dask) and reuses results like any study. A point is
classified:

* ``works``: finished, every number finite, accuracy against the shipped FEM reference
  (``references.solve_reference("fem-cached")``, RMS of u on x = 0.5 and v on y = 0.5,
  ``verify.metrics``) within ``DEGRADE_BAND``;
* ``degrades``: finished, finite, accuracy outside the band;
* ``refused``: an ``InputError`` before any work (exit 2 on the command line);
* ``fails``: a ``NumericalError`` (exit 3), or a non-finite number where a finite one belongs
  (never silent: the point says which).

Groups (``GROUPS``): ``limit`` (exact spectral radius and largest stable C per method, kernel,
h/dx, eta, d, N; the periodic symbol limit beside it), ``observed`` (bisected march limits),
``courant`` (the steady state against C: the velocity at the particles next to the lid
corners, and rho(C); the march refused above the limit), ``n`` (iterations, a 1-norm
condition estimate of the PPE matrix, time, memory; the largest N that fits refused above),
``eta``, ``distance`` (Method 2's d), ``jitter`` (disordered arrangements: refused until the
solver supports them, then classified like any point), ``health`` (PPE source compatibility,
gauge, true residual against the solver's stopping test, tolerance scan) and ``scale`` (lid
speed and Reynolds number: the dimensionless solution must not change).
"""

from __future__ import annotations

import time

import numpy as np

from ..errors import InputError, NumericalError
from .cases import Output, register_producer

DEGRADE_BAND = 0.05  # RMS centreline velocity error against the FEM, in lid-speed units
TOL_SCAN = (1e-2, 1e-4, 1e-6, 1e-8, 1e-10)
KERNELS = ("cubic", "quintic", "wendland2")
H_VALUES = (0.8, 1.0, 1.2, 1.5, 2.0, 2.5)


def _points_quick() -> list[dict]:
    pts = [
        {"group": "limit", "n": 10, "h_over_dx": h, "kernel": "cubic", "wall_method": 1}
        for h in H_VALUES
    ]
    pts += [
        {"group": "limit", "n": 10, "h_over_dx": 1.0, "kernel": "cubic", "wall_method": m}
        for m in (2, 3)
    ]
    pts += [
        {"group": "limit", "n": 10, "h_over_dx": 1.2, "wall_method": 1, "operators": "corrected"},
        {"group": "limit", "n": 10, "h_over_dx": 1.2, "wall_method": 1, "jitter": 0.2},
    ]
    pts += [{"group": "observed", "n": 10, "h_over_dx": 1.2, "wall_method": 1}]
    pts += [{"group": "courant", "n": 20, "courant": c} for c in (0.01, 0.1, 0.25)]
    # marches above and below the exact limit of a case that has its limit point above
    pts += [{"group": "courant", "n": 10, "courant": c, "mode": "march"} for c in (0.3, 0.5)]
    pts += [{"group": "n", "n": n} for n in (3, 10, 40)]
    pts += [{"group": "n", "n": 4000}]
    pts += [{"group": "eta", "n": 20, "eta_over_h": e} for e in (0.0, 1.0)]
    pts += [
        {"group": "distance", "n": 20, "wall_method": 2, "fictitious_distance": d}
        for d in (0.1, 3.0)
    ]
    pts += [{"group": "jitter", "n": n, "jitter": j} for n in (10, 20) for j in (0.1, 0.2)]
    pts += [{"group": "health", "n": 20, "wall_method": m} for m in (1, 2)]
    pts += [{"group": "scale", "n": 10, "lid_speed": 1e6, "reynolds": 1e-9}]
    return pts


def _points_full() -> list[dict]:
    pts = [
        {"group": "limit", "n": n, "h_over_dx": h, "kernel": k, "wall_method": m}
        for n in (10, 20)
        for k in KERNELS
        for h in H_VALUES
        for m in (1, 2, 3)
    ]
    # every scene, the fourth wall method, both velocity closures, both operator sets and
    # disordered arrangements: the same exact limit
    pts += [
        {
            "group": "limit",
            "n": 10,
            "h_over_dx": h,
            "wall_method": m,
            "wall_velocity": w,
            "operators": o,
        }
        for h in (1.0, 1.2)
        for m in (1, 4)
        for w in ("copy", "mirror")
        for o in ("sph", "corrected")
    ]
    pts += [
        {"group": "limit", "n": 10, "h_over_dx": 1.2, "scene": sc, "wall_method": m}
        for sc in ("channel", "hydrostatic")
        for m in (1, 2, 3, 4)
    ]
    pts += [
        {"group": "limit", "n": 16, "h_over_dx": h, "scene": "taylor-green"}
        for h in (1.0, 1.2, 1.5)
    ]
    pts += [
        {"group": "limit", "n": 10, "h_over_dx": 1.2, "jitter": j, "arrangement": a}
        for j in (0.1, 0.3)
        for a in ("jittered", "relaxed")
    ]
    pts += [{"group": "limit", "n": 20, "eta_over_h": e} for e in (0.0, 0.25, 0.5, 1.0)]
    pts += [
        {"group": "limit", "n": 20, "wall_method": 2, "fictitious_distance": d}
        for d in (0.1, 0.5, 2.0, 3.0)
    ]
    pts += [{"group": "limit", "n": n} for n in (3, 5, 40, 100)]
    pts += [
        {"group": "observed", "n": n, "h_over_dx": h, "wall_method": m}
        for n, h, m in (
            (10, 1.0, 1),
            (10, 1.2, 1),
            (20, 1.0, 1),
            (10, 1.0, 2),
            (10, 1.0, 3),
            (10, 1.5, 1),
        )
    ]
    pts += [
        {"group": "courant", "n": n, "courant": c}
        for n in (20, 50)
        for c in (1e-3, 0.01, 0.05, 0.1, 0.25, 0.35)
    ]
    pts += [
        {"group": "courant", "n": 20, "courant": c, "mode": "march", "wall_method": m}
        for c in (0.3, 0.5, 1.0)
        for m in (1, 2, 3)
    ]
    pts += [{"group": "n", "n": n} for n in (3, 4, 5, 10, 20, 50, 100, 200, 400, 4000)]
    pts += [{"group": "eta", "n": 20, "eta_over_h": e} for e in (0.0, 0.1, 0.25, 0.5, 1.0)]
    pts += [
        {"group": "distance", "n": 20, "wall_method": 2, "fictitious_distance": d}
        for d in (0.1, 0.25, 0.5, 1.0, 2.0, 3.0)
    ]
    pts += [
        {"group": "jitter", "n": n, "jitter": j}
        for n in (10, 20, 40)
        for j in (0.05, 0.1, 0.2, 0.3, 0.5)
    ]
    pts += [{"group": "jitter", "n": 20, "jitter": 0.2, "arrangement": "relaxed"}]
    pts += [{"group": "health", "n": n, "wall_method": m} for n in (20, 50) for m in (1, 2, 3)]
    pts += [
        {"group": "scale", "n": 10, "lid_speed": s, "reynolds": r}
        for s in (1e-6, 1.0, 1e6)
        for r in (1e-9, 1e-3, 1.0)
    ]
    return pts


def _points_test() -> list[dict]:
    """Four cheap points, one per kind of claim the report checks (tests, --profile test)."""
    return [
        {"group": "limit", "n": 10, "h_over_dx": 1.0, "kernel": "cubic", "wall_method": 1},
        {"group": "observed", "n": 8, "h_over_dx": 1.0, "wall_method": 1},
        {"group": "courant", "n": 10, "courant": 0.5, "mode": "march"},
        {"group": "jitter", "n": 10, "jitter": 0.2},
    ]


PROFILES = {"quick": _points_quick, "full": _points_full, "test": _points_test}
GROUPS = ("limit", "observed", "courant", "n", "eta", "distance", "jitter", "health", "scale")
_SCENE_KEYS = (
    "n",
    "h_over_dx",
    "kernel",
    "wall_method",
    "courant",
    "eta_over_h",
    "fictitious_distance",
    "lid_speed",
    "reynolds",
    "mode",
    "scene",
    "operators",
    "wall_velocity",
)


def points(profile: str) -> list[dict]:
    """The atlas points of ``profile`` (quick | full | test)."""
    if profile not in PROFILES:
        raise InputError(f"--profile: unknown {str(profile)[:80]!r}; valid: quick, full")
    return PROFILES[profile]()


def scene_of(params: dict, **extra):
    """The Scene of an atlas point (its scene keys, defaults filled; ``extra`` overrides)."""
    return _scene(params, **extra)


def _scene(params: dict, **extra):
    from ..scene import make_scene

    keys = {k: params[k] for k in _SCENE_KEYS if k in params}
    if "jitter" in params:  # a disordered set, in any group (jitter scan, limits)
        keys.update(arrangement=params.get("arrangement", "jittered"), jitter=params["jitter"])
    keys.setdefault("mode", "steady")
    keys.update(extra)
    return make_scene(**keys)


_REF = {}


def _reference():
    if "fem" not in _REF:
        from ..references import solve_reference

        _REF["fem"] = solve_reference("fem-cached")
    return _REF["fem"]


def accuracy(sol) -> dict:
    """RMS centreline errors against the shipped FEM (units of the lid speed)."""
    from ..verify.metrics import evaluate_metrics

    rec = sol.record()
    d = sol.d
    s = sol.scene.lid_speed
    x = d.ps.x[: d.nF]
    parts = {"x": x, "u": sol.u[:, 0] / s, "v": sol.u[:, 1] / s, "h": d.h}
    cl = {
        k: {c: (np.asarray(v, float) / s if c in ("u", "v") else v) for c, v in line.items()}
        for k, line in rec["centreline"].items()
    }
    m = evaluate_metrics(["centreline_u", "centreline_v"], parts, cl, _reference())
    return {
        "rms_u": m["centreline_u"],
        "rms_v": m["centreline_v"],
        "error": float(np.max([m["centreline_u"], m["centreline_v"]])),
    }


def corner_velocity(sol) -> float:
    """|u| at the fluid particles next to the two lid corners (their mean; lid units)."""
    d = sol.d
    ij = d.ps.ij[: d.nF]
    n = d.ps.n_side
    sel = (ij[:, 1] == ij[:, 1].max()) & ((ij[:, 0] == ij[:, 0].min()) | (ij[:, 0] == n))
    if not sel.any():
        sel = (ij[:, 1] == ij[:, 1].max()) & (
            (ij[:, 0] == ij[:, 0].min()) | (ij[:, 0] == ij[:, 0].max())
        )
    return float(np.mean(np.hypot(sol.u[sel, 0], sol.u[sel, 1]))) / sol.scene.lid_speed


def _limit(d, system) -> dict:
    from ..isph.stability import StepOperator, max_stable_courant, viscous_courant
    from ..verify.vonneumann import symbol_limit

    t0 = time.perf_counter()
    lim = max_stable_courant(StepOperator(d, system))
    s = d.scene
    sym = symbol_limit(s.kernel, s.h_over_dx, s.eta_over_h, grid=129)
    return {
        "max_courant": lim["max_courant"],
        "viscous_courant": viscous_courant(d),
        "symbol_courant": sym["max_courant"],
        "rho_at_max": lim["rho_at_max"],
        # the stable set is [min_courant, max_courant]: 0 unless the step amplifies as C -> 0
        "min_courant": lim.get("min_courant", 0.0),
        "rho_small_courant": lim.get("rho_small_courant"),
        "limit_converged": lim["converged"],
        "limit_matvecs": lim["matvecs"],
        "timings": {"limit_s": time.perf_counter() - t0},
    }


def _steady(params: dict, **extra) -> dict:
    from ..isph.solve import solve

    scene = _scene(params, **extra)
    t0 = time.perf_counter()
    sol = solve(scene)
    out = {
        "seconds": time.perf_counter() - t0,
        "iterations": sol.info.get("iterations"),
        "residual": sol.info.get("residual"),
        "corner_velocity": corner_velocity(sol),
    }
    out.update(accuracy(sol))
    return out, sol


def _point(params: dict) -> dict:
    from ..isph.plan import estimate
    from ..isph.solve import discretise

    g = params["group"]
    rec: dict = {}
    if g == "limit":
        d, system, _ = discretise(_scene(params, mode="march"))
        rec.update(_limit(d, system))
        if rec["max_courant"] == 0.0:
            raise NumericalError("no stable time step: the step operator grows at every C")
        if not rec["limit_converged"]:  # the guard refuses such a C as unverified (exit 3)
            raise NumericalError(
                "the ARPACK eigen-solve of the limit search did not converge "
                f"(power-iteration estimate C <= {rec['max_courant']:.6g})"
            )
        return rec
    if g == "observed":
        from ..isph.discretisation import build
        from ..isph.stability import observed_max_courant
        from ..isph.walls import system_for

        d, system, _ = discretise(_scene(params, mode="march"))
        rec.update(_limit(d, system))
        cp = rec["max_courant"]

        def make(c):
            dd = build(_scene(params, mode="march", courant=c))
            return dd, system_for(dd)

        rec["observed_courant"] = observed_max_courant(
            make, 0.98 * cp, 1.02 * cp, steps=1000, rtol=2.5e-4
        )
        rec["observed_over_predicted"] = rec["observed_courant"] / cp - 1.0
        return rec
    if g == "courant" and params.get("mode") == "march":
        from ..isph.stability import check_time_step

        d, system, _ = discretise(_scene(params))
        rec.update(check_time_step(d, params["courant"], system))  # InputError above
        return rec
    if g == "n":
        from ..resources import check_memory

        scene = _scene(params)
        e = estimate(scene)
        rec["memory_gb_estimate"] = e["memory_gb"]
        check_memory(
            e["memory_gb"], "n", largest=lambda n: estimate(_scene({**params, "n": n}))["memory_gb"]
        )
        out, sol = _steady(params)
        rec.update(out)
        rec["condition_estimate"] = _condition(sol)
        return rec
    if g == "health":
        return _health(params)
    if g == "scale":
        out, sol = _steady(params)
        _, sol0 = _steady({**params, "lid_speed": 1.0, "reynolds": 1e-3})
        rec.update(out)
        rec["dimensionless_difference"] = float(np.abs(sol.u / sol.scene.lid_speed - sol0.u).max())
        return rec
    out, sol = _steady(params)
    rec.update(out)
    if g in ("eta", "distance", "courant"):
        from ..isph.solve import discretise as disc

        d, system, _ = disc(_scene(params, mode="march"))
        if g != "courant":
            rec.update(_limit(d, system))
        else:
            from ..isph.stability import StepOperator, spectral_radius

            r = spectral_radius(StepOperator(d, system), params["courant"])
            rec["spectral_radius"] = r["rho"]
    return rec


CONDITION_EXACT_MAX = 2000  # unknowns up to this: ||A^-1||_1 exactly, from every column


def _condition(sol) -> float:
    """1-norm condition number of the gauged PPE matrix: ||A||_1 exactly (its largest column
    sum) times ||A^-1||_1, the inverse applied by a sparse LU of the same gauged matrix:
    exactly (every column of A^-1) up to ``CONDITION_EXACT_MAX`` unknowns, above that the
    block estimate of Higham & Tisseur (SIAM J. Matrix Anal. Appl. 2000,
    ``scipy.sparse.linalg.onenormest``, a lower bound) with numpy's global generator seeded
    for the call and restored: scipy draws its random start columns from that generator, so
    unseeded the same point gave 2144 or 2618 (n = 3) in different processes."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from ..isph.walls import system_for

    system = system_for(sol.d)
    A = system.A.tocsr()
    n = A.shape[0]
    if not system.shift_gauge:  # the pinned row P_g = 0, as the march's LU path builds it
        keep = np.ones(n)
        keep[system.gauge] = 0.0
        A = (
            sp.diags(keep) @ A
            + sp.csr_matrix(([1.0], ([system.gauge], [system.gauge])), shape=A.shape)
        ).tocsr()
    lu = spla.splu(A.tocsc())
    norm_a = float(abs(A).sum(axis=0).max())
    if n <= CONDITION_EXACT_MAX:
        return norm_a * float(np.abs(lu.solve(np.eye(n))).sum(axis=0).max())
    inv = spla.LinearOperator(
        (n, n),
        matvec=lambda b: lu.solve(np.ravel(b)),
        rmatvec=lambda b: lu.solve(np.ravel(b), trans="T"),
        dtype=float,
    )
    from ..resources import seeded_legacy_rng

    with seeded_legacy_rng():
        return norm_a * float(spla.onenormest(inv))


def _health(params: dict) -> dict:
    """PPE source compatibility, gauge, true residual against the solver's stopping test, and
    the tolerance scan (GMRES tolerance -> velocity error against a 1e-12 solve)."""
    from ..isph.solve import discretise
    from ..isph.steady import solve_steady

    d, system, _ = discretise(_scene(params))
    rec = {"gauge": system.method.gauge, "gauge_particle": int(system.gauge)}
    ref = solve_steady(d, system, "direct")
    n_eq = system.n_eq
    src = d.divergence(ref.u, n_eq)  # = dt (L - D G) p at the steady state
    rec["source_compatibility"] = float(abs(src.sum()) / max(np.abs(src).sum(), 1e-300))
    rec["direct_true_residual"] = true_residual(d, system, ref.u, ref.p)
    scan = []
    for tol in TOL_SCAN:
        s = solve_steady(d, system, "krylov", rtol=tol)
        scan.append(
            {
                "tol": tol,
                "iterations": int(s.iterations),
                "solver_residual": float(s.residual),
                "true_residual": true_residual(d, system, s.u, s.p),
                "velocity_error": float(np.abs(s.u - ref.u).max()),
            }
        )
    rec["tolerance_scan"] = scan
    return rec


def true_residual(d, system, u, p) -> float:
    """||r|| / ||b|| of the steady equations in all particle pressures p: momentum
    V u + f - G p = 0 on the fluid, continuity D u + D_B u_B - dt (L - D G) p = 0 on the
    equation rows (the gauge row of pin methods excluded: it is replaced by P_g = 0)."""
    f = d.forcing
    gx, gy = d.Gx @ p, d.Gy @ p
    mom = np.concatenate([d.VFF @ u[:, 0] + f[:, 0] - gx, d.VFF @ u[:, 1] + f[:, 1] - gy])
    n_eq = system.n_eq
    DxF, DyF = d.DxF[:n_eq], d.DyF[:n_eq]
    cont = (
        DxF @ u[:, 0]
        + DyF @ u[:, 1]
        + d.div_wall[:n_eq]
        - d.dt * (d.L[:n_eq] @ p - DxF @ gx - DyF @ gy)
    )
    if not system.shift_gauge:
        cont[system.gauge] = 0.0
    b = np.concatenate([f[:, 0], f[:, 1], d.div_wall[:n_eq]])
    return float(np.linalg.norm(np.concatenate([mom, cont])) / np.linalg.norm(b))


def atlas_point(params: dict) -> Output:
    """One atlas point, classified (module docstring); never raises for the input or the
    numerics of the point itself: those are its outcome."""
    t0 = time.perf_counter()
    rec = {"params": dict(params)}
    try:
        rec.update(_point(params))
    except InputError as exc:
        rec.update(outcome="refused", message=str(exc))
    except NumericalError as exc:
        rec.update(outcome="fails", message=str(exc))
    else:
        bad = [k for k, v in _numbers(rec) if not np.isfinite(v)]
        if bad:
            rec.update(outcome="fails", message="non-finite: " + ", ".join(bad[:5]))
        elif "error" in rec and rec["error"] > DEGRADE_BAND:
            rec.update(
                outcome="degrades",
                message=f"centreline error {rec['error']:.3g} > {DEGRADE_BAND:g}",
            )
        else:
            rec.update(outcome="works", message="")
    rec["seconds"] = time.perf_counter() - t0
    return Output(_json(rec))


def _numbers(obj, prefix=""):
    if isinstance(obj, dict):
        for k, v in obj.items():
            if k != "params":
                yield from _numbers(v, f"{prefix}{k}.")
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _numbers(v, f"{prefix}{i}.")
    elif isinstance(obj, (float, np.floating)) and not isinstance(obj, bool):
        yield prefix.rstrip("."), float(obj)


def _json(obj):
    """Non-finite numbers as strings (the JSON writers refuse NaN; the outcome says why)."""
    if isinstance(obj, dict):
        return {k: _json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return float(obj) if np.isfinite(obj) else repr(float(obj))
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def canonical(params: dict) -> dict:
    """Validate an atlas point's params (group known, keys known)."""
    p = dict(params)
    if p.get("group") not in GROUPS:
        raise InputError(
            f"group: unknown {str(p.get('group'))[:80]!r}; valid: " + ", ".join(GROUPS)
        )
    allowed = set(_SCENE_KEYS) | {"group", "jitter", "arrangement"}
    extra = sorted(set(p) - allowed)
    if extra:
        raise InputError(f"atlas point: unknown key {extra[0][:80]!r}")
    return p


def estimate_point(params: dict) -> dict:
    n = params.get("n", 20)
    if params.get("group") == "n":
        return _size_point_estimate(n)
    if params.get("group") == "limit":
        return {"time_s": _limit_seconds(params), "memory_gb": 0.0}
    cost = {
        "observed": 1.0,
        "courant": 0.3,
        "n": 0.1 + 2e-5 * n * n,
        "health": 1.0,
        "scale": 0.5,
    }.get(params.get("group"), 0.3)
    return {"time_s": cost * (n / 20.0) ** 1.0, "memory_gb": 0.0}


def assemble(records: list[dict], profile: str) -> dict:
    """The atlas record: every point, the heatmaps' data and the table of extremes."""
    pts = list(records)
    counts = {
        o: sum(r.get("outcome") == o for r in pts)
        for o in ("works", "degrades", "refused", "fails")
    }
    lim = [r for r in pts if r["params"]["group"] == "limit" and "max_courant" in r]
    # C x h/dx stability map (method 1, cubic, smallest N): stable iff C <= the exact limit
    hs = sorted(
        {
            r["params"].get("h_over_dx", 1.0)
            for r in lim
            if r["params"].get("wall_method", 1) == 1
            and r["params"].get("kernel", "cubic") == "cubic"
        }
    )
    cs = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.5, 2.0]
    grid = []
    for h in hs:
        lims = [
            r["max_courant"]
            for r in lim
            if r["params"].get("h_over_dx", 1.0) == h
            and r["params"].get("wall_method", 1) == 1
            and r["params"].get("kernel", "cubic") == "cubic"
            and r["params"].get("n") == min(p["params"]["n"] for p in lim)
        ]
        grid.append([1 if lims and c <= lims[0] else 0 for c in cs])
    nrows = sorted((r for r in pts if r["params"]["group"] == "n"), key=lambda r: r["params"]["n"])
    extremes = [
        {
            "group": r["params"]["group"],
            "point": {k: v for k, v in r["params"].items() if k != "group"},
            "outcome": r["outcome"],
            "message": r.get("message", ""),
            "error": r.get("error"),
            "max_courant": r.get("max_courant"),
        }
        for r in pts
    ]
    return {
        "profile": profile,
        "degrade_band": DEGRADE_BAND,
        "counts": counts,
        "points": pts,
        "stability_map": {"h_over_dx": hs, "courant": cs, "stable": grid},
        "n_iterations": [
            [
                r["params"]["n"],
                r.get("iterations"),
                r.get("condition_estimate"),
                r.get("seconds"),
                r.get("memory_gb_estimate"),
                r["outcome"],
            ]
            for r in nrows
        ],
        "extremes": extremes,
    }


def _limit_seconds(params: dict) -> float:
    """The stable-limit search (``stability.max_stable_courant``) of one point: its dense or
    ARPACK spectra cost about the stencil's area times the state size, more for the explicit
    pressure closures of Methods 2 and 3. Fitted on the full atlas (1 s at N = 20, h = dx,
    cubic, Method 1; 20x at the quintic's h = 2.5 dx support, 7.5 dx; Methods 2, 3 about
    2x): a scheduling estimate, not a bound."""
    from ..kernels import get_kernel

    reach = get_kernel(params.get("kernel", "cubic")).support * params.get("h_over_dx", 1.0)
    method = 1.0 if params.get("wall_method", 1) == 1 else 2.0
    return 1.0 * (reach / 2.0) ** 2 * method * (params.get("n", 20) / 20.0) ** 2


def _size_point_estimate(n: int) -> dict:
    """A size point costs one steady solve (the plan's estimate), or nothing when the plan
    refuses it for memory (N = 4000): the engine's order and ETA use this. Its memory stays
    0 here: the refusal is the point's own finding, not the engine's."""
    from ..resources import available_memory_gb
    from .producers import run_estimate

    try:
        e = run_estimate({"n": n})
    except InputError:
        return {"time_s": 0.1, "memory_gb": 0.0}
    avail = available_memory_gb()
    if avail is not None and e["memory_gb"] > avail:
        return {"time_s": 0.1, "memory_gb": 0.0}
    return {"time_s": 0.1 + e["time_s"], "memory_gb": 0.0}


# version 2: dense spectra of small step operators, the stable window (min_courant)
register_producer(
    "atlas_point", atlas_point, estimate=estimate_point, version="2", canonical=canonical
)
