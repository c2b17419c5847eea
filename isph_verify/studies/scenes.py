"""Study producers of the scenes with exact solutions and of the regularised-lid cavity.

* ``scene_errors``: one scene kind over sizes and variants (wall method, wall-velocity
  closure, h/dx): the ``errors`` (and ``errors_scaled``, ``decay_rate``) of every run.
* ``regularised_lid``: the regularised-lid cavity for every wall method and closure against a
  reference (FEM ``fem`` with ``reference_n`` cells, or ``lightning``): rms velocity error
  over the fluid particles.
"""

from __future__ import annotations

import time

import numpy as np

from .cases import register_producer


def scene_errors(params: dict) -> dict:
    """Rows {variant keys, n, errors[, errors_scaled, laplacian_factor, decay_rate],
    seconds} of ``params['scene']`` for every size and variant."""
    from ..isph.solve import result_record, solve
    from ..scene import make_scene

    rows = []
    base = dict(params.get("keys", {}))
    for var in params["variants"]:
        for n in params["sizes"]:
            t0 = time.perf_counter()
            rec = result_record(solve(make_scene(scene=params["scene"], n=n, **base, **var)))
            row = dict(var, n=n, seconds=time.perf_counter() - t0)
            for k in ("errors", "errors_scaled", "laplacian_factor", "decay_rate"):
                if k in rec:
                    row[k] = rec[k]
            rows.append(row)
    return {"scene": params["scene"], "keys": base, "rows": rows}


def regularised_lid(params: dict) -> dict:
    """Rows {wall_method, wall_velocity, n, rms} against the reference's velocity."""
    from ..isph.solve import solve
    from ..references import solve_reference
    from ..scene import make_scene

    t0 = time.perf_counter()
    name = params.get("reference", "fem")
    opts = {"n": params["reference_n"]} if name == "fem" else {}
    ref = solve_reference(name, make_scene(lid_profile="regularised"), **opts)
    t_ref = time.perf_counter() - t0
    rows = []
    for m in params["wall_methods"]:
        for closure in params["closures"]:
            for n in params["sizes"]:
                sol = solve(
                    make_scene(n=n, lid_profile="regularised", wall_method=m, wall_velocity=closure)
                )
                ue, ve, _ = ref.evaluate(sol.d.ps.x[: sol.d.nF])
                e = (sol.u[:, 0] - ue) ** 2 + (sol.u[:, 1] - ve) ** 2
                rows.append(
                    {
                        "wall_method": m,
                        "wall_velocity": closure,
                        "n": n,
                        "rms": float(np.sqrt(np.mean(e))),
                    }
                )
    return {
        "reference": name,
        "reference_n": params.get("reference_n"),
        "timings": {"reference_s": t_ref},
        "rows": rows,
    }


def _scene_errors_estimate(params: dict) -> dict:
    from ..isph.plan import scenes_cost
    from ..scene import make_scene

    base = dict(params.get("keys", {}))
    scenes = [
        make_scene(scene=params["scene"], n=n, **base, **var)
        for var in params["variants"]
        for n in params["sizes"]
    ]
    return {"time_s": scenes_cost(scenes)["time_s"], "memory_gb": 0.3}


def _regularised_lid_estimate(params: dict) -> dict:
    from ..isph.plan import scenes_cost
    from ..scene import make_scene

    scenes = [
        make_scene(n=n, lid_profile="regularised", wall_method=m, wall_velocity=c)
        for m in params["wall_methods"]
        for c in params["closures"]
        for n in params["sizes"]
    ]
    fem = 1e-4 * int(params.get("reference_n") or 0) ** 2  # the FEM reference (lightning: 0)
    return {"time_s": fem + scenes_cost(scenes)["time_s"], "memory_gb": 0.3}


register_producer("scene_errors", scene_errors, estimate=_scene_errors_estimate, version="1")
register_producer(
    "regularised_lid", regularised_lid, estimate=_regularised_lid_estimate, version="1"
)
