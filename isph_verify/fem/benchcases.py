"""Benchmark cases of the FEM reference (see ``isph_verify/bench.py``).

Each case is the whole reference computation except file writing: mesh, assembly,
preconditioner set-up, MINRES to the default tolerance, stream function and the summary
scalars and lines (psi_min, vortex centre, centrelines, bottom wall, Moffatt eddies).
"""

from __future__ import annotations

import time

from ..benchmarking import case


def _reference(n: int) -> dict:
    from . import post
    from .stokes import solve_stokes

    t0 = time.perf_counter()
    sol = solve_stokes(n)
    t = time.perf_counter()
    rec = post.summary(sol)
    phases = {k: v for k, v in sol.timings.items() if k != "total_s"}
    phases["post_s"] = time.perf_counter() - t
    return {
        "n": n,
        "dofs": sol.dofs,
        "iterations": sol.iterations,
        "tol": sol.scene.tol,
        "psi_min": rec["psi_min"],
        "vortex_centre": rec["vortex_centre"],
        "wall_s": time.perf_counter() - t0,
        "phases": phases,
    }


@case("fem_128", target_s=2.0)
def fem_128():
    """Taylor-Hood Stokes cavity, n = 128 (148k unknowns): solve + post-processing"""
    return _reference(128)


@case("fem_256", target_s=10.0, target_gb=1.5)
def fem_256():
    """Taylor-Hood Stokes cavity, n = 256 (590k unknowns): solve + post-processing"""
    return _reference(256)
