"""Study producers for disordered particle sets (issue 14): convergence under disorder, the
off-lattice Taylor statistics, and what the corrected operators cost.

Convergence is measured two ways, after Quinlan, Basa & Lastiwka (Int. J. Numer. Meth. Engng
66, 2006), whose analysis splits the SPH error into a smoothing part O(h^2) and a
discretisation part O((dx/h)^k) that does not shrink at fixed h/dx on a disordered set:

* ``h_mode = "fixed"``: refine at fixed h/dx;
* ``h_mode = "growing"``: h proportional to dx^(1 - alpha), i.e. h/dx = c dx^(-alpha), with
  c chosen so that h/dx = ``h_over_dx`` at the coarsest size (alpha = 0.5 by default: both
  error parts then shrink, h ~ dx^0.5 -> 0 and dx/h ~ dx^0.5 -> 0).

Scenes (``scene``, default the cavity):

* ``"cavity"``: the steady cavity (any wall method), its velocity compared with the shipped
  256 x 256 FEM solution (``references.solve_reference("fem-cached")``) by the metrics of
  ``verify.metrics`` (``field_u@R``, ``field_v@R``: RMS over the fluid particles with discs of
  radius R about the singular lid corners removed); dx = 1/(N + 1);
* ``"taylor-green"``: the periodic vortex marched to ``t_end`` (default 0.01), against its exact
  field at the time reached (``field_u``, ``field_v``: RMS over the particles) and its exact
  decay rate 8 pi^2 (``decay_rate``: |measured / exact - 1|, ``isph.scene_errors``); dx = 1/N;
* ``"channel"``: steady Poiseuille flow against the exact **physical** profile 6 y (1 - y)
  (``field_u``, ``field_v``), not the lambda_V-scaled profile that the lattice tests compare
  with: under disorder there is no lattice factor to scale by, and the user wants the physical
  flow (``field_u_scaled``, the error against 6 y (1 - y) / lambda_V, is kept alongside);
  dx = 1/(N + 1).

Orders are least-squares slopes of log error against log dx.
"""

from __future__ import annotations

import time

import numpy as np

from ..errors import InputError, check_choice, check_finite_number
from .cases import register_producer

H_MODES = ("fixed", "growing")
ARRANGEMENT_KEYS = ("lattice", "jittered", "relaxed")
H_OVER_DX_MAX = 2.5  # the scene's range
SCENES = ("cavity", "taylor-green", "channel")
METRICS = {
    "cavity": ("field_u", "field_v"),
    "taylor-green": ("field_u", "field_v", "decay_rate"),
    "channel": ("field_u", "field_v"),
}


def spacing(scene: str, n: int) -> float:
    """The lattice spacing of ``scene`` at N (the periodic box: 1/N; walls: 1/(N + 1))."""
    return 1.0 / n if scene == "taylor-green" else 1.0 / (n + 1)


def h_over_dx_schedule(
    sizes, h_over_dx: float, h_mode: str, alpha: float, scene: str = "cavity"
) -> list[float]:
    """h/dx for each N: constant (``fixed``), or c dx^(-alpha) with h/dx = ``h_over_dx`` at
    the smallest N (``growing``, h proportional to dx^(1 - alpha); dx = ``spacing(scene, N)``).

    Parameters
    ----------
    sizes : sequence of int
    h_over_dx : float
    h_mode : str
        ``"fixed"`` or ``"growing"``.
    alpha : float
        In [0, 0.95].
    scene : str
        Whose spacing (``spacing``).

    Returns
    -------
    list of float
    """
    check_choice("h_mode", h_mode, H_MODES)
    alpha = check_finite_number("alpha", alpha, 0.0, 0.95)
    if h_mode == "fixed":
        return [float(h_over_dx)] * len(sizes)
    dx0 = spacing(scene, min(sizes))
    out = [float(h_over_dx * (spacing(scene, n) / dx0) ** (-alpha)) for n in sizes]
    if max(out) > H_OVER_DX_MAX:
        raise InputError(
            f"sizes: h/dx reaches {max(out):.3g} > {H_OVER_DX_MAX} with alpha = "
            f"{alpha:g}; valid: a smaller range of N or a smaller alpha"
        )
    return out


def fitted_order(dx, err) -> float:
    """Least-squares slope of log(err) against log(dx) (NaN if any error is not positive)."""
    dx, err = np.asarray(dx, float), np.asarray(err, float)
    if len(dx) < 2 or not np.all(np.isfinite(err)) or np.any(err <= 0):
        return float("nan")
    return float(np.polyfit(np.log(dx), np.log(err), 1)[0])


def _order(rows: list, metric: str) -> float | None:
    """The fitted order of ``metric`` over the rows; None when an error is exactly zero (the
    channel's v on the lattice, where the Krylov path gives v = 0 by symmetry: there is no
    order to fit). Any other non-positive or non-finite error gives NaN, which the engine
    refuses to record."""
    err = [r[metric] for r in rows]
    if all(np.isfinite(err)) and min(err) == 0.0:
        return None
    return fitted_order([r["dx"] for r in rows], err)


def _levels(params: dict, name: str, jitter: float) -> tuple[list, list, list]:
    """(sizes, seeds, h/dx per size) of a convergence case: one seed on the lattice."""
    sizes = [int(n) for n in params["sizes"]]
    seeds = [int(s) for s in params.get("seeds", [0])] if jitter > 0 else [0]
    hs = h_over_dx_schedule(
        sizes,
        params.get("h_over_dx", 1.2),
        params.get("h_mode", "fixed"),
        params.get("alpha", 0.5),
        name,
    )
    return sizes, seeds, hs


COST_OPERATORS = ("sph", "corrected")


def _cost_scene(params: dict, operators: str):
    """The steady jittered cavity whose costs ``cost`` measures for one operator set."""
    from ..scene import make_scene

    return make_scene(
        n=int(params["n"]),
        h_over_dx=float(params.get("h_over_dx", 1.2)),
        arrangement="jittered",
        jitter=float(params["jitter"]),
        seed=int(params.get("seed", 0)),
        operators=operators,
        mode="steady",
    )


def _arrangement(label: str) -> tuple[str, float]:
    """``"lattice"``, ``"jittered:J"`` or ``"relaxed:J"`` -> (arrangement, jitter)."""
    name, _, j = str(label).partition(":")
    check_choice("arrangement", name, ARRANGEMENT_KEYS)
    jit = 0.0 if name == "lattice" else check_finite_number("jitter", float(j or "nan"), 0.0, 0.5)
    return name, jit


def _case_scene(name: str, params: dict, n: int, hdx: float, arrangement, jitter, seed):
    from ..scene import make_scene

    keys = {
        "n": n,
        "h_over_dx": hdx,
        "arrangement": arrangement,
        "jitter": jitter,
        "seed": seed,
        "operators": params.get("operators", "sph"),
    }
    if name == "cavity":  # the keys (and their order) of the original cavity producer
        return make_scene(**keys, wall_method=int(params.get("wall_method", 1)), mode="steady")
    if name == "taylor-green":
        return make_scene(scene=name, **keys, mode="march", t_end=float(params.get("t_end", 0.01)))
    return make_scene(
        scene=name, **keys, wall_method=int(params.get("wall_method", 1)), mode="steady"
    )


def _exact_values(sol) -> dict:
    """The error metrics of a scene with an exact solution (``isph.scene_errors``)."""
    from ..isph.scene_errors import exact_errors

    e = exact_errors(sol)
    out = {"field_u": e["errors"]["u"]["rms"], "field_v": e["errors"]["v"]["rms"]}
    if "decay_rate" in e:
        rate = e["decay_rate"]
        out["decay_rate_signed"] = rate["measured"] / rate["exact"] - 1.0
        out["decay_rate"] = abs(out["decay_rate_signed"])
    if "errors_scaled" in e:
        out["field_u_scaled"] = e["errors_scaled"]["u"]["rms"]
        out["laplacian_factor"] = e["laplacian_factor"]
    return out


def convergence(params: dict) -> dict:
    """Error against N for one scene, arrangement and operator set (a study-engine producer).

    Parameters
    ----------
    params : dict
        ``arrangement`` ("lattice" | "jittered:J" | "relaxed:J"), ``operators``, ``sizes``,
        ``h_mode``, ``h_over_dx``, ``alpha``, ``seeds`` (list; errors averaged over them),
        ``scene`` (``SCENES``, default "cavity"), ``wall_method`` (default 1; not used by
        Taylor-Green), ``radius`` (cavity corner discs, default 0.1), ``t_end``
        (Taylor-Green, default 0.01).

    Returns
    -------
    dict
        ``rows`` (one per N: ``n``, ``dx``, ``h_over_dx``, the scene's ``METRICS`` (seed
        means) and their per-seed values, ``disorder`` (kernel-sum RMS),
        ``ppe_incompatibility`` (the march's: its largest over the steps), ``solve_s``), and
        ``orders`` {metric: fitted order}.
    """
    from ..isph.solve import solve
    from ..references import solve_reference
    from ..verify.metrics import evaluate_metrics

    name = check_choice("scene", params.get("scene", "cavity"), SCENES)
    arrangement, jitter = _arrangement(params["arrangement"])
    sizes, seeds, hs = _levels(params, name, jitter)
    radius = float(params.get("radius", 0.1))
    cavity_names = [f"field_u@{radius:g}", f"field_v@{radius:g}"]
    metrics = METRICS[name]
    extra = {"taylor-green": ("decay_rate_signed",), "channel": ("field_u_scaled",)}
    keys = metrics + extra.get(name, ())
    ref = None
    rows = []
    for n, hdx in zip(sizes, hs):
        per: dict = {m: [] for m in keys}
        dis, inc, secs = [], [], []
        for seed in seeds:
            scene = _case_scene(name, params, n, hdx, arrangement, jitter, seed)
            if name == "cavity":
                ref = ref or solve_reference("fem-cached", scene)
            t0 = time.perf_counter()
            sol = solve(scene)
            secs.append(time.perf_counter() - t0)
            if name == "cavity":
                d = sol.d
                parts = {"x": d.ps.x[: d.nF], "u": sol.u[:, 0], "v": sol.u[:, 1], "h": d.h}
                got = evaluate_metrics(cavity_names, parts, None, ref)
                vals = {m.split("@")[0]: got[m] for m in cavity_names}
            else:
                vals = _exact_values(sol)
            for m in keys:
                per[m].append(vals[m])
            lam = vals.get("laplacian_factor")
            dis.append(sol.info["disorder"]["kernel_sum_rms"])
            pi = sol.info.get("ppe_incompatibility", {})  # steady: relative; march: per step
            inc.append(pi.get("relative", pi.get("relative_max", 0.0)))
        row = {
            "n": n,
            "dx": spacing(name, n),
            "h_over_dx": hdx,
            "seeds": seeds,
            "disorder": float(np.mean(dis)),
            "ppe_incompatibility": float(np.max(inc)),
            "timings": {"solve_s": float(np.mean(secs))},
        }
        for m in keys:
            row[m] = float(np.mean(per[m]))
            row[m + "_per_seed"] = [float(v) for v in per[m]]
        if lam is not None:  # lambda_V of [16] on the lattice at this h/dx (the channel)
            row["laplacian_factor"] = float(lam)
        rows.append(row)
    orders = {m: _order(rows, m) for m in metrics}
    out = {
        "study": "disorder-convergence",
        "arrangement": params["arrangement"],
        "operators": params.get("operators", "sph"),
        "h_mode": params.get("h_mode", "fixed"),
        "alpha": float(params.get("alpha", 0.5)),
        "metric_radius": radius,
        "reference": "fem-cached",
        "rows": rows,
        "orders": orders,
    }
    if name != "cavity":  # (the cavity's record is unchanged: its cached results stay valid)
        out["scene"] = name
        out["reference"] = "exact"
        del out["metric_radius"]
        if name == "taylor-green":
            out["t_end"] = float(params.get("t_end", 0.01))
    return out


def taylor(params: dict) -> dict:
    """Off-lattice Taylor statistics against jitter and the operator error against N.

    Parameters
    ----------
    params : dict
        ``jitters`` (list), ``n_side``, ``h_over_dx``, ``seed``, ``sizes`` (operator error).

    Returns
    -------
    dict
        ``statistics``: one ``taylor_disorder`` result per (operators, jitter) plus the relaxed
        set; ``operator_error``: ``operator_error_vs_n`` rows per (operators, jitter).
    """
    from ..verify.taylor_disorder import operator_error_vs_n, taylor_disorder

    hdx = float(params.get("h_over_dx", 1.2))
    stats, errs = [], []
    for ops in ("sph", "corrected"):
        for j in params["jitters"]:
            arr = "jittered" if j > 0 else "lattice"
            stats.append(
                taylor_disorder(
                    int(params.get("n_side", 24)),
                    h_over_dx=hdx,
                    arrangement=arr,
                    jitter=j,
                    seed=int(params.get("seed", 0)),
                    operators=ops,
                )
            )
            errs.append(
                {
                    "operators": ops,
                    "jitter": j,
                    "rows": operator_error_vs_n(
                        j,
                        sizes=tuple(params.get("sizes", (25, 50))),
                        operators=ops,
                        h_over_dx=hdx,
                        seed=int(params.get("seed", 0)),
                    ),
                }
            )
        stats.append(
            taylor_disorder(
                int(params.get("n_side", 24)),
                h_over_dx=hdx,
                arrangement="relaxed",
                jitter=max(params["jitters"]),
                seed=int(params.get("seed", 0)),
                operators=ops,
            )
        )
    return {"study": "disorder-taylor", "statistics": stats, "operator_error": errs}


def cost(params: dict) -> dict:
    """What the corrected operators cost on one disordered set: build and solve time, operator
    non-zeros, peak traced memory of the build, and the predicted stable step of the march.

    Parameters
    ----------
    params : dict
        ``n``, ``jitter``, ``h_over_dx``, ``seed``.

    Returns
    -------
    dict
        ``rows``: one per operator set with ``build_s``, ``solve_s``, ``nnz`` (V, L, Gx, Dx),
        ``build_peak_mb`` (tracemalloc), ``predicted_max_courant`` and ``min_courant`` (the
        stable window of the march's C, ``stability.max_stable_courant``),
        ``rho_small_courant``, ``iterations``, ``solver``.
    """
    import tracemalloc

    from ..isph.discretisation import build
    from ..isph.solve import solve
    from ..isph.stability import StepOperator, max_stable_courant
    from ..isph.walls import system_for

    rows = []
    for ops in COST_OPERATORS:
        scene = _cost_scene(params, ops)
        tracemalloc.start()
        t0 = time.perf_counter()
        d = build(scene)
        build_s = time.perf_counter() - t0
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        system = system_for(d)
        t1 = time.perf_counter()
        sol = solve(scene, (d, system, {"build_s": build_s}))
        solve_s = time.perf_counter() - t1
        lim = max_stable_courant(StepOperator(d, system))
        rows.append(
            {
                "operators": ops,
                "build_s": build_s,
                "solve_s": solve_s,
                "nnz": int(d.V.nnz + d.L.nnz + d.Gx.nnz + d.Gy.nnz + d.Dx.nnz + d.Dy.nnz),
                "build_peak_mb": peak / 2**20,
                "predicted_max_courant": float(lim["max_courant"]),
                # the stable set is [min_courant, max_courant]; min_courant > 0 when the step
                # amplifies as C -> 0 (rho at small C above 1: stability.SMALL_COURANT)
                "min_courant": float(lim.get("min_courant", 0.0)),
                "rho_small_courant": float(lim.get("rho_small_courant", float("nan"))),
                "iterations": sol.info["iterations"],
                "solver": sol.info["linear_solver"],
            }
        )
    return {
        "study": "disorder-cost",
        "n": int(params["n"]),
        "jitter": float(params["jitter"]),
        "rows": rows,
    }


def _convergence_estimate(params: dict) -> dict:
    from ..isph.plan import scenes_cost

    name = params.get("scene", "cavity")
    arrangement, jitter = _arrangement(params["arrangement"])
    sizes, seeds, hs = _levels(params, name, jitter)
    return scenes_cost(
        _case_scene(name, params, n, hdx, arrangement, jitter, seed)
        for n, hdx in zip(sizes, hs)
        for seed in seeds
    )


# The stable-window search of the march's C on a disordered set (``stability``
# ``max_stable_courant``: dense spectra up to 3000 unknowns, ARPACK scans beyond): measured
# about 100 s per operator set at N = 100 (2 x 10^4 unknowns), scaled like N^3 (unknowns^1.5).
WINDOW_SEARCH_S_AT_100 = 100.0


def _cost_estimate(params: dict) -> dict:
    from ..isph.plan import scenes_cost

    e = scenes_cost(_cost_scene(params, ops) for ops in COST_OPERATORS)
    e["time_s"] += len(COST_OPERATORS) * WINDOW_SEARCH_S_AT_100 * (int(params["n"]) / 100) ** 3
    return e


def _taylor_estimate(params: dict) -> dict:
    # 2 operator sets x (each jitter + the relaxed set) Taylor statistics on an n_side^2
    # patch and the operator error at each size: operator builds only (about 4 s at the full
    # profile's sizes 25 ... 200)
    sizes = params.get("sizes", (25, 50))
    per = sum(int(n) ** 2 for n in sizes) * 2e-5
    return {"time_s": 2 * (len(params["jitters"]) + 1) * per / 2, "memory_gb": 0.1}


register_producer("disorder_convergence", convergence, estimate=_convergence_estimate, version="1")
register_producer("disorder_taylor", taylor, estimate=_taylor_estimate, version="1")
# measured costs; version 2: the stable window of the march (min_courant)
register_producer("disorder_cost", cost, estimate=_cost_estimate, version="2", volatile=True)
