"""Speed against accuracy over the choices a user has (issue 13): the trade study.

The study is data. ``FAMILIES`` lists the configurations a user can choose (kernel x h/dx x
wall method x dummy-velocity convention, plus the scene and lid), each scanned in N;
``SCANS`` lists the one-factor scans about a base family (eta/h, Method 2's d, the corner
convention, the Courant number, the linear solver); ``PROFILES`` says which of them each
profile runs at which sizes. Adding a scene or a family is one line in ``FAMILIES``.

Every case is a study-engine case (producer ``trade_case``: a steady solve, its cost and every
error metric of ``verify.metrics`` against an independent reference), so a rerun reuses the
finished cases. March cost is measured per step (producer ``trade_march``: a few steps) and
multiplied by the plan's step count to steady (``isph.plan.estimate``).

References (never the paper's self-convergence metric):

* uniform lid, static corners: ``fem-cached``, the shipped 256 x 256 Taylor-Hood solution;
* regularised lid 16 x^2 (1 - x)^2, or lid-moving corners: ``fem`` solved at ``REG_FEM_N`` =
  128 cells per side (64 in the quick and test profiles) with that lid and corner convention
  (the lightning solver agrees with the n = 128 FEM to 3.6e-8 in psi_min, README).

Peak memory per case: the worker's resident-set high-water mark is reset before the case
(Linux ``/proc/self/clear_refs``, value 5, "reset the peak RSS to the current RSS") and read
from ``/proc/self/status`` ``VmHWM`` after it, so each case measures its own peak in any
executor (serial, worker processes, Dask). It includes the interpreter and the libraries
already loaded (about 0.1-0.2 GB: ``rss_baseline_gb`` is the resident set at the start), after
the heap freed by earlier cases is returned to the OS (``malloc_trim``), so a case run after a
larger one still measures its own memory.
Where the reset is not available, ``ru_maxrss`` of the process is used and the row says so
(``peak_rss_method``).

Laws (per family and metric), with dx = 1 / (N + 1):

* error e = C dx^p: least squares in log-log on N >= ``FIT_N_MIN`` (``uncertainty.order_band``:
  the order, its standard error, C, and the largest log residual);
* time t = t0 + a N^b and peak memory m = m0 + c N^b on N >= 50 (``scipy.optimize.least_squares``
  on relative residuals, so small and large N weigh alike; the exponent's standard error from
  the Jacobian, Bates & Watts, *Nonlinear Regression Analysis*, Wiley 1988, ch. 2).
"""

from __future__ import annotations

import math
import os
import resource
import time
from functools import lru_cache

import numpy as np

from ..errors import InputError
from .cases import Output, make_case, register_producer

FIT_N_MIN = 50
N_MAX = 4000
REG_FEM_N = 128
MASKS = (0.0, 0.1, 0.2)


# (kernel, h/dx, wall method, wall velocity): chosen to span the space (h = dx and 1.2 dx for
# the paper's cubic, every wall method, both dummy conventions, the two other kernels at the
# h they are used at). Method 2 with mirror is not a family: measured, Method 2's errors are
# the same with copy and mirror dummies to every digit (its closure does not read them).
def _family(kernel: str, h_over_dx: float, wall_method: int, wall_velocity: str) -> dict:
    return {
        "kernel": kernel,
        "h_over_dx": h_over_dx,
        "wall_method": wall_method,
        "wall_velocity": wall_velocity,
    }


FAMILIES: tuple[dict, ...] = (
    _family("cubic", 1.0, 1, "copy"),
    _family("cubic", 1.0, 1, "mirror"),
    _family("cubic", 1.0, 2, "copy"),
    _family("cubic", 1.2, 1, "mirror"),
    _family("cubic", 1.0, 3, "copy"),
    _family("cubic", 1.2, 1, "copy"),
    _family("cubic", 1.2, 2, "copy"),
    _family("wendland2", 1.5, 2, "copy"),
    _family("wendland2", 1.5, 1, "mirror"),
    _family("quintic", 1.0, 1, "copy"),
    _family("quintic", 1.5, 1, "copy"),
    _family("quintic", 1.5, 1, "mirror"),
)
# scene variants a family is run in (scene keys). The channel (Poiseuille) and the
# hydrostatic tank are judged against their exact solutions (reference "exact"); which
# families run in them is each profile's "scenes".
VARIANTS: dict[str, dict] = {
    "uniform": {"scene": "cavity", "lid_profile": "uniform"},
    "regularised": {"scene": "cavity", "lid_profile": "regularised"},
    "channel": {"scene": "channel"},
    "hydrostatic": {"scene": "hydrostatic"},
}
BASE = FAMILIES[0]
# one-factor scans: key -> values (the base value is in the family scan already)
SCANS: dict[str, tuple[dict, tuple]] = {
    "eta_over_h": (BASE, (0.0, 0.05, 0.2)),
    "fictitious_distance": (FAMILIES[2], (0.5, 1.5, 2.0)),
    "corner": (BASE, ("lid",)),
    "courant": (BASE, (0.05, 0.1, 1.0)),
    "solver": (BASE, ("direct", "krylov")),
}
SIZES = (25, 35, 50, 70, 100, 140, 200, 280, 400, 560, 800, 1000)
WIDE_H = 1.5  # h >= 1.5 dx: scanned to N = 400 only (wide stencils: memory and time)

PROFILES: dict[str, dict] = {
    "test": {
        "families": (0, 1),
        "sizes": (10, 14, 20, 28),
        "regularised": (0,),
        "reg_sizes": (10, 20),
        "scans": (),
        "scan_sizes": (),
        "march": (),
        "march_sizes": (),
        "march_steps": 0,
        "reg_fem_n": 32,
        "wide_max": 400,
        "fit_n_min": 10,
        "scenes": {"channel": ((0,), (10, 20))},
    },
    "quick": {
        "families": (0, 1, 2, 7),
        "sizes": (25, 50, 100, 200),
        "regularised": (0, 1),
        "reg_sizes": (25, 50, 100),
        "scans": (),
        "scan_sizes": (),
        "march": (0,),
        "march_sizes": (50, 100),
        "march_steps": 100,
        "reg_fem_n": 64,
        "wide_max": 100,
        "fit_n_min": FIT_N_MIN,
        # copy against mirror dummies off h = dx (order 1 against 2, README), and h = dx,
        # where the lattice Laplacian is lambda_V times the exact one: a constant error
        # (families, sizes); the periodic channel is solved by sparse LU (no transform
        # preconditioner for it yet: 48 s and 1.5 GB at N = 200), so it stops at N = 70 here
        "scenes": {"channel": ((0, 5), (25, 50, 70)), "hydrostatic": ((0, 2), (25, 50, 100))},
    },
    "full": {
        "families": tuple(range(len(FAMILIES))),
        "sizes": SIZES,
        "regularised": (0, 1, 2, 3),
        "reg_sizes": (25, 50, 100, 200, 400),
        "scans": tuple(SCANS),
        "scan_sizes": (100, 200),
        "march": (0, 2, 5, 7),
        "march_sizes": (50, 100, 200),
        "march_steps": 50,
        "reg_fem_n": REG_FEM_N,
        "wide_max": 400,
        "fit_n_min": FIT_N_MIN,
        "scenes": {
            "channel": ((0, 1, 3, 5, 7), (25, 50, 70, 100, 140)),
            "hydrostatic": ((0, 2, 4, 5), (25, 50, 100, 200, 400)),
        },
    },
}


def family_name(keys: dict) -> str:
    """Short stable name of a family, e.g. ``cubic h=1dx M1 copy`` (+ ``/regularised``)."""
    name = (
        f"{keys['kernel']} h={keys['h_over_dx']:g}dx M{keys['wall_method']} {keys['wall_velocity']}"
    )
    lid = keys.get("lid_profile", "uniform")
    scene = keys.get("scene", "cavity")
    return (
        name + ("" if scene == "cavity" else f" {scene}") + ("" if lid == "uniform" else f" /{lid}")
    )


def metric_names() -> list[str]:
    """Every metric a trade case reports (canonical names, ``verify.metrics``)."""
    from ..verify.metrics import REGIONS, canonical_name

    out = []
    for r in MASKS:
        out += [canonical_name("centreline_u", r, None), canonical_name("centreline_v", r, None)]
    out.append("centreline_u_y05")
    for base in ("field_u", "field_v"):
        for r in MASKS:
            out += [canonical_name(base, r, None)] + [canonical_name(base, r, g) for g in REGIONS]
    for base in ("field_p", "field_p_raw"):
        out += [canonical_name(base, 0.1, g) for g in (None, "interior", "wall")]
    return out


# --------------------------------------------------------------------------------------------
# producers


def _release_free_heap() -> bool:
    """Return the heap that earlier cases freed to the OS (glibc ``malloc_trim(0)``).

    Without it a worker that ran a large case first keeps that case's freed heap resident
    (measured: 0.43 GB after an N = 600 solve), and every later case's peak reads that
    baseline instead of its own memory (the full study's memory law then fitted the baseline,
    exponent at its bound). False where glibc is not there."""
    import ctypes
    import gc

    gc.collect()
    try:
        return bool(ctypes.CDLL("libc.so.6").malloc_trim(0) >= 0)
    except (OSError, AttributeError):
        return False


def _hwm_reset() -> str:
    trimmed = _release_free_heap()
    how = " (freed heap returned first: malloc_trim)" if trimmed else ""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return "VmHWM after clear_refs reset" + how
    except OSError:
        return "ru_maxrss of the process (no reset available)"


def _status_gb(field: str) -> float:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(field + ":"):
                    return int(line.split()[1]) * 1024 / 1e9
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / 1e9


@lru_cache(maxsize=4)
def _reference(name: str, lid: str, corner: str, n: int):
    from ..references import solve_reference
    from ..scene import make_scene

    scene = make_scene(n=10, lid_profile=lid, corner=corner)
    return solve_reference(name, scene, **({"n": n} if name == "fem" else {}))


def reference_for(keys: dict, fem_n: int = REG_FEM_N) -> dict:
    """Which reference a scene is judged against (module docstring): ``{"name", "n"}``."""
    if keys.get("scene", "cavity") != "cavity":
        return {"name": "exact", "n": 0}
    if keys.get("lid_profile", "uniform") == "uniform" and keys.get("corner", "static") == "static":
        return {"name": "fem-cached", "n": 256}
    return {"name": "fem", "n": int(fem_n)}


class _OnLattice:
    """A reference evaluated once at the fluid particles; ``evaluate`` of any subset of them
    is a lookup (other points go to the reference itself)."""

    def __init__(self, ref, x: np.ndarray, dx: float):
        self.ref, self.x, self.dx = ref, x, dx
        self.vals = np.column_stack(ref.evaluate(x))
        ij = np.rint(x / dx).astype(np.int64)
        self.side = int(ij.max()) + 2
        self.table = np.full((self.side, self.side), -1, dtype=np.int64)
        self.table[ij[:, 0], ij[:, 1]] = np.arange(len(x))

    def evaluate(self, pts):
        pts = np.asarray(pts, dtype=np.float64)
        ij = np.rint(pts / self.dx).astype(np.int64) if np.all(np.isfinite(pts)) else None
        if ij is not None and ((ij >= 0) & (ij < self.side)).all():
            k = self.table[ij[:, 0], ij[:, 1]]
            if (k >= 0).all() and np.array_equal(self.x[k], pts):
                return tuple(self.vals[k, c] for c in range(3))
        return self.ref.evaluate(pts)


def _canonical(params: dict) -> dict:
    from .producers import scene_params

    p = dict(params)
    keys = p.pop("scene_keys", None)
    ref = p.pop("reference", None)
    if not isinstance(keys, dict) or not isinstance(ref, dict) or p:
        raise InputError("trade_case: params are {scene_keys: {...}, reference: {name, n}}")
    return {
        "scene_keys": scene_params(keys),
        "reference": {"name": str(ref["name"]), "n": int(ref["n"])},
    }


def _estimate(params: dict) -> dict:
    from .producers import run_estimate

    return run_estimate(params["scene_keys"])


def trade_case(params: dict) -> Output:
    """One steady solve: its cost and every metric of ``metric_names()`` (module docstring).

    Parameters
    ----------
    params : ``{"scene_keys": scene keys, "reference": {"name", "n"}}``.

    Returns
    -------
    Output
        record ``{config, errors, timings (the cost), reference, info}``; no arrays.
    """
    from ..fields import centreline_record
    from ..isph.solve import solve
    from ..scene import make_scene
    from ..verify.metrics import evaluate_metrics

    scene = make_scene(**params["scene_keys"])
    ref_spec = params["reference"]
    ref = (
        _reference(ref_spec["name"], scene.lid_profile, scene.corner, ref_spec["n"])
        if ref_spec["name"] != "exact"
        else None
    )
    method = _hwm_reset()
    base = _status_gb("VmRSS")
    c0 = time.process_time()
    sol = solve(scene)
    process_s = time.process_time() - c0
    peak = _status_gb("VmHWM")
    d = sol.d
    x = d.ps.x[: d.nF]
    particles = {
        "x": x,
        "u": sol.u[:, 0],
        "v": sol.u[:, 1],
        "p": sol.p[: d.nF],
        "h": scene.h_over_dx * scene.dx,
    }
    taylor = {
        "kernel": scene.kernel,
        "h_over_dx": scene.h_over_dx,
        "eta_over_h": scene.eta_over_h,
        "density_ratio": float(np.median(d.rho[: d.nF])),
    }
    if ref is None:
        from ..scenes import SCENES

        ref = SCENES.get(scene.scene).exact(scene)
    errors = evaluate_metrics(
        metric_names(),
        particles,
        centreline_record(sol.evaluate),
        _OnLattice(ref, x, scene.dx),
        taylor,
    )
    # NaN (an empty region at tiny N, a non-finite input) is stored as null, read back as NaN
    errors = {k: (float(v) if math.isfinite(v) else None) for k, v in errors.items()}
    keys = {k: v for k, v in scene.keys().items() if v is not None}
    cost = {
        "time_s": float(sol.timings["total_s"]),
        "process_s": float(process_s),
        "peak_rss_gb": float(peak),
        "rss_baseline_gb": float(base),
        "peak_rss_method": method,
        "particles": int(sol.info["particles"]),
        "nnz": int(sol.info["pairs"]),
        "iterations": int(sol.info.get("iterations", 0)),
    }
    # the cost goes under "timings": the engine's canary does not compare volatile keys
    return Output(
        {
            "config": keys,
            "errors": errors,
            "timings": cost,
            "reference": ref_spec,
            "info": {k: v for k, v in sol.info.items() if k != "stability"},
        }
    )


def trade_march(params: dict) -> dict:
    """March cost: the measured time per step over ``steps`` steps times the plan's step
    count from rest to steady (``isph.plan.estimate``).

    Parameters
    ----------
    params : ``{"scene_keys": scene keys (mode march), "steps": int}``.

    Returns
    -------
    dict
        ``config``, ``steps_measured``, ``per_step_s``, ``steps_to_steady``, ``march_s``.
    """
    from ..isph.plan import estimate
    from ..isph.solve import solve
    from ..scene import make_scene

    scene = make_scene(**{**params["scene_keys"], "mode": "march"})
    steps = int(params["steps"])
    sol = solve(make_scene(**{**scene.keys(), "t_end": steps * scene.dt}))
    per_step = float(sol.timings["march_s"]) / max(int(sol.steps), 1)
    plan_steps = int(estimate(scene)["steps"])
    return {
        "config": {k: v for k, v in scene.keys().items() if v is not None},
        "steps_measured": int(sol.steps),
        "steps_to_steady": plan_steps,
        "timings": {
            "per_step_s": per_step,
            "march_s": per_step * plan_steps,
            "setup_s": float(sol.timings["total_s"] - sol.timings["march_s"]),
        },
    }


def _march_canonical(params: dict) -> dict:
    from .producers import scene_params

    return {
        "scene_keys": scene_params({**params["scene_keys"], "mode": "march"}),
        "steps": int(params["steps"]),
    }


register_producer("trade_case", trade_case, estimate=_estimate, version="1", canonical=_canonical)
register_producer(
    "trade_march",
    trade_march,
    version="1",
    canonical=_march_canonical,
    estimate=lambda p: {"time_s": 0.01 * p["steps"], "memory_gb": 0.0},
)


# --------------------------------------------------------------------------------------------
# the study


def _sizes(keys: dict, sizes, wide_max: int = 400) -> list[int]:
    return [n for n in sizes if keys["h_over_dx"] < WIDE_H or n <= wide_max]


def plan_study(profile: str = "quick") -> list[dict]:
    """The cases of a profile: ``[{"group", "family", "case" (Case)}]`` in a fixed order."""
    if profile not in PROFILES:
        raise InputError(f"--profile: unknown {str(profile)[:80]!r}; valid: quick, full")
    s = PROFILES[profile]
    out = []

    def add(group, keys, n, scan=None):
        keys = {**keys, "n": n, "mode": "steady"}
        ref = reference_for(keys, s["reg_fem_n"])
        case = make_case("trade_case", {"scene_keys": keys, "reference": ref})
        out.append({"group": group, "family": family_name(keys), "scan": scan, "case": case})

    for i in s["families"]:
        for n in _sizes(FAMILIES[i], s["sizes"], s["wide_max"]):
            add("family", {**FAMILIES[i], **VARIANTS["uniform"]}, n)
    for i in s["regularised"]:
        for n in _sizes(FAMILIES[i], s["reg_sizes"], s["wide_max"]):
            add("family", {**FAMILIES[i], **VARIANTS["regularised"]}, n)
    for variant, (fams, sizes) in s.get("scenes", {}).items():
        for i in fams:
            for n in _sizes(FAMILIES[i], sizes, s["wide_max"]):
                add("family", {**FAMILIES[i], **VARIANTS[variant]}, n)
    for key in s["scans"]:
        base, values = SCANS[key]
        for v in values:
            for n in s["scan_sizes"]:
                add("scan", {**base, **VARIANTS["uniform"], key: v}, n, scan={key: v})
    for i in s["march"]:
        for n in s["march_sizes"]:
            keys = {**FAMILIES[i], "n": n}
            case = make_case("trade_march", {"scene_keys": keys, "steps": s["march_steps"]})
            out.append({"group": "march", "family": family_name(keys), "scan": None, "case": case})
    return out


def run_trade(profile: str, folder, executor=None, quiet: bool = True, fresh: bool = False):
    """Run (or reuse) the cases of ``profile`` in ``folder`` and assemble the trade record.

    Parameters
    ----------
    profile : "test", "quick" or "full".
    folder : where the case files live (the study engine's folder).
    executor : a study executor (default serial).
    quiet : no progress bar.
    fresh : recompute every case.

    Returns
    -------
    (dict, StudyResult)
        The trade record (``assemble``) and what the engine did.
    """
    from .engine import run_study, write_summary

    plan = plan_study(profile)
    result = run_study([p["case"] for p in plan], folder, executor, quiet=quiet, fresh=fresh)
    write_summary(result, f"trade {profile}")
    by_key = {r.case.key: r for r in result.results}
    record = assemble(plan, by_key, profile)
    record["study"] = {
        "line": result.line,
        "seconds": result.seconds,
        "executor": result.executor,
        "canary": result.canary,
    }
    return record, result


def assemble(plan, by_key, profile: str) -> dict:
    """The trade record from the finished cases: rows, Pareto fronts, laws, march costs."""
    rows, march, failed = [], [], []
    for p in plan:
        r = by_key[p["case"].key]
        if r.record is None:
            failed.append({"family": p["family"], "params": p["case"].params, "message": r.message})
            continue
        if p["group"] == "march":
            march.append(
                {
                    "family": p["family"],
                    **{k: r.record[k] for k in ("config", "steps_measured", "steps_to_steady")},
                    **r.record["timings"],
                }
            )
            continue
        rec = r.record
        rows.append(
            {
                "config": rec["config"],
                "errors": rec["errors"],
                "cost": rec["timings"],
                "family": p["family"],
                "group": p["group"],
                "scan": p["scan"],
                "reference": rec["reference"],
            }
        )
    cavity = [i for i, r in enumerate(rows) if r["config"].get("scene", "cavity") == "cavity"]
    uniform = [
        i
        for i in cavity
        if rows[i]["config"].get("lid_profile") == "uniform"
        and rows[i]["config"].get("corner") == "static"
    ]
    regular = [i for i in cavity if rows[i]["config"].get("lid_profile") == "regularised"]
    scenes = sorted({r["config"].get("scene", "cavity") for r in rows} - {"cavity"})
    return {
        "profile": profile,
        "metrics": metric_names(),
        "families": sorted({r["family"] for r in rows if r["group"] == "family"}),
        "references": {
            "uniform": "fem-cached (shipped 256 x 256 Taylor-Hood FEM)",
            "regularised": f"fem (Taylor-Hood, n = {PROFILES[profile]['reg_fem_n']}"
            ", regularised lid)",
            **dict.fromkeys(scenes, "exact (the scene's own solution)"),
        },
        "rows": rows,
        "pareto": pareto_fronts(rows, uniform),
        "pareto_regularised": pareto_fronts(rows, regular),
        "pareto_scenes": {
            sc: pareto_fronts(
                rows, [i for i, r in enumerate(rows) if r["config"].get("scene") == sc]
            )
            for sc in scenes
        },
        "laws": fit_laws(rows, PROFILES[profile]["fit_n_min"]),
        "march": march,
        "failed": failed,
        "peak_rss": "per case: the worker's VmHWM after resetting it (clear_refs 5) "
        "before the case; includes the interpreter (rss_baseline_gb)",
    }


# --------------------------------------------------------------------------------------------
# Pareto fronts and laws


def pareto_front(cost, err) -> list[int]:
    """Indices of the points that no other point beats in both cost and error, by cost.

    Parameters
    ----------
    cost, err : sequences of equal length; pairs with a non-finite value are never on it.

    Returns
    -------
    list of int
    """
    cost, err = np.asarray(cost, float), np.asarray(err, float)
    ok = np.flatnonzero(np.isfinite(cost) & np.isfinite(err))
    order = ok[np.lexsort((err[ok], cost[ok]))]
    front, best = [], np.inf
    for k in order:  # a loop over configurations (tens), not particles
        if err[k] < best:
            front.append(int(k))
            best = err[k]
    return front


def pareto_fronts(rows: list[dict], subset: list[int]) -> dict:
    """``{metric: {"time": [row indices], "memory": [row indices]}}`` over ``subset``."""
    out = {}
    for m in metric_names():
        e = [rows[i]["errors"].get(m, float("nan")) for i in subset]
        e = [float("nan") if v is None else v for v in e]
        t = [rows[i]["cost"]["time_s"] for i in subset]
        g = [rows[i]["cost"]["peak_rss_gb"] for i in subset]
        out[m] = {
            "time": [subset[k] for k in pareto_front(t, e)],
            "memory": [subset[k] for k in pareto_front(g, e)],
        }
    return out


def fit_offset_power(n, y, n_min: int = FIT_N_MIN, max_exponent: float = 4.0) -> dict:
    """Fit y = y0 + a N^b on N >= ``n_min`` (relative least squares, module docstring).

    Parameters
    ----------
    n, y : sizes and measured costs (time in s or memory in GB).
    n_min : smallest N used.
    max_exponent : upper bound of b (4 for time; 3 for memory: particles ~ N^2, a direct
        factorisation's fill ~ N^2 log N).

    Returns
    -------
    dict
        ``offset`` y0 >= 0, ``constant`` a, ``exponent`` b, ``exponent_stderr`` (NaN when the
        fit has no residual degrees of freedom), ``residual`` (max relative misfit),
        ``n_range``. NaN everywhere with fewer than 2 usable points.
    """
    from scipy.optimize import least_squares

    n, y = np.asarray(n, float), np.asarray(y, float)
    use = (n >= n_min) & np.isfinite(y) & (y > 0)
    n, y = n[use], y[use]
    nan = float("nan")
    if len(n) < 2 or len(np.unique(n)) < 2:
        return {
            "offset": nan,
            "constant": nan,
            "exponent": nan,
            "exponent_stderr": nan,
            "residual": nan,
            "n_range": [float(n.min()) if len(n) else nan, float(n.max()) if len(n) else nan],
        }
    slope, icpt = np.polyfit(np.log(n), np.log(y), 1)
    if len(n) == 2:  # no room for an offset: a pure power law through both points
        x = np.array([0.0, np.exp(icpt), slope])
        se = nan
    else:

        def resid(p):
            return (p[0] + p[1] * n ** p[2]) / y - 1.0

        x0 = np.array([0.5 * y.min(), np.exp(icpt) / 2, min(max(slope, 0.1), max_exponent)])
        sol = least_squares(
            resid, x0, bounds=([0.0, 0.0, 0.0], [np.inf, np.inf, max_exponent]), x_scale="jac"
        )
        x = sol.x
        dof = len(n) - 3
        se = nan
        if dof > 0:
            s2 = float(np.sum(sol.fun**2)) / dof
            try:
                cov = np.linalg.inv(sol.jac.T @ sol.jac) * s2
                se = float(np.sqrt(cov[2, 2])) if cov[2, 2] >= 0 else nan
            except np.linalg.LinAlgError:
                se = nan
    model = x[0] + x[1] * n ** x[2]
    return {
        "offset": float(x[0]),
        "constant": float(x[1]),
        "exponent": float(x[2]),
        "exponent_stderr": se,
        "residual": float(np.max(np.abs(model / y - 1.0))),
        "n_range": [float(n.min()), float(n.max())],
    }


def fit_error_law(n, err, n_min: int = FIT_N_MIN) -> dict:
    """e = C dx^p with dx = 1 / (N + 1) on N >= ``n_min`` (``uncertainty.order_band``)."""
    from ..verify.uncertainty import order_band

    n, e = np.asarray(n, float), np.asarray(err, float)
    use = n >= n_min
    if use.sum() < 2:
        use = np.ones(len(n), bool)
    nan = float("nan")
    if len(np.unique(n[use])) < 2:
        return {
            "error_order": nan,
            "error_order_stderr": nan,
            "error_constant": nan,
            "fit_residual": nan,
            "n_range": [nan, nan],
            "band": [nan, nan],
        }
    ob = order_band(1.0 / (n[use] + 1.0), e[use])
    return {
        "error_order": ob["order"],
        "error_order_stderr": ob["stderr"],
        "error_constant": ob["constant"],
        "fit_residual": ob["residual"],
        "n_range": [float(n[use].min()), float(n[use].max())],
        "band": ob["band"],
    }


def fit_laws(rows: list[dict], n_min: int = FIT_N_MIN) -> list[dict]:
    """One law per family (group "family") and metric (module docstring); ``n_min`` is the
    smallest N of the fits (50; the tiny test profile uses less)."""
    fams: dict[str, list[dict]] = {}
    for r in rows:
        if r["group"] == "family":
            fams.setdefault(r["family"], []).append(r)
    out = []
    for fam in sorted(fams):
        rs = sorted(fams[fam], key=lambda r: r["config"]["n"])
        n = [r["config"]["n"] for r in rs]
        t = fit_offset_power(n, [r["cost"]["time_s"] for r in rs], n_min)
        m = fit_offset_power(n, [r["cost"]["peak_rss_gb"] for r in rs], n_min, 3.0)
        keys = {
            k: rs[0]["config"][k]
            for k in ("scene", "lid_profile", "kernel", "h_over_dx", "wall_method", "wall_velocity")
        }
        for metric in metric_names():
            e = [_num(r["errors"].get(metric)) for r in rs]
            law = fit_error_law(n, e, n_min)
            out.append(
                {
                    "family": fam,
                    "metric": metric,
                    "keys": keys,
                    **law,
                    "time_exponent": t["exponent"],
                    "time_constant": t["constant"],
                    "time_offset": t["offset"],
                    "time_exponent_stderr": t["exponent_stderr"],
                    "time_fit_residual": t["residual"],
                    "memory_exponent": m["exponent"],
                    "memory_constant": m["constant"],
                    "memory_offset": m["offset"],
                    "memory_fit_residual": m["residual"],
                    "measured": [
                        {
                            "n": ni,
                            "error": ei,
                            "time_s": r["cost"]["time_s"],
                            "peak_rss_gb": r["cost"]["peak_rss_gb"],
                        }
                        for ni, ei, r in zip(n, e, rs)
                    ],
                }
            )
    return out


def _num(v) -> float:
    return float("nan") if v is None else float(v)


def predict(law: dict, n: float) -> dict:
    """Error, time and memory of a law's family at size N (the fitted laws)."""
    dx = 1.0 / (n + 1.0)

    def power(prefix):
        return law[f"{prefix}_offset"] + law[f"{prefix}_constant"] * n ** law[f"{prefix}_exponent"]

    return {
        "error": law["error_constant"] * dx ** law["error_order"],
        "time_s": power("time"),
        "peak_rss_gb": power("memory"),
    }


def n_for_error(law: dict, target: float) -> float:
    """The smallest real N whose law error is <= target (inf if the law does not decrease)."""
    p, c = law["error_order"], law["error_constant"]
    if not (math.isfinite(p) and math.isfinite(c) and p > 0 and c > 0):
        return math.inf
    return max((c / target) ** (1.0 / p) - 1.0, 3.0)


def default_folder(out) -> str:
    """The case folder of a trade JSON ``out``: ``<stem>_cases`` beside it."""
    base, _ = os.path.splitext(str(out))
    return base + "_cases"


def nan_to_null(obj):
    """``obj`` with every non-finite float replaced by None (JSON null: "not measurable",
    e.g. an order fitted to fewer than two sizes); readers turn null back into NaN, which
    fails every check."""
    if isinstance(obj, dict):
        return {k: nan_to_null(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [nan_to_null(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def null_to_nan(obj):
    """The inverse of ``nan_to_null`` for numbers (None -> NaN, at any depth)."""
    if isinstance(obj, dict):
        return {k: null_to_nan(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [null_to_nan(v) for v in obj]
    return float("nan") if obj is None else obj
