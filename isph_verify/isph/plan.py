"""What a scene requires, before anything runs: modelled and skipped, sizes, estimates.

Estimates are calibrated on this project's own benchmarks (2-core machine): about 210 bytes
and 0.55 microseconds of build time per neighbour pair, and a steady Krylov solve of about
1e-5 s per fluid particle (40-45 iterations, flat in N).
"""

from __future__ import annotations

import numpy as np

from ..kernels import get_kernel
from ..lattice import dummy_layers
from ..scene import Scene
from ..moments import lattice_offsets
from .auto_solver import auto_solver

BYTES_PER_PAIR = 210.0
BUILD_S_PER_PAIR = 0.55e-6
STEADY_S_PER_FLUID = 1.0e-5
STEP_S_PER_PAIR = 1.2e-8  # one march step: 8 sparse products + one LU solve, per pair
# Sparse LU of the steady saddle system (``steady.solve_steady`` "direct": --solver direct,
# or ``auto`` at small N, ``auto_solver``): its fill grows faster than the unknowns. Power
# laws through the measured periodic channel's LU, SuperLU with MMD on K^T K (``steady``):
# N = 140, h = 1.2 dx (58,800 unknowns, 21-point stencil) 25 s and 1.4 GB above the
# interpreter; N = 100 and 140 at h = dx and 1.2 dx give the exponents (time 1.6 in the
# unknowns, memory 1.36; both about linear in the stencil). An estimate for scheduling and
# the up-front memory refusal.
LU_REF_UNKNOWNS, LU_REF_STENCIL = 58_800, 21
LU_REF_S, LU_REF_GB = 25.0, 1.4
LU_TIME_EXPONENT, LU_MEMORY_EXPONENT = 1.6, 1.36
# Off the lattice (``arrangement`` jittered or relaxed): a tree neighbour search and the
# coupled GMRES with the PPE's null vector instead of the transform Schur path. Measured at
# 400 x 400 and 1000 x 1000, jitter 0.2, against the lattice (README, "Third pass"): whole
# run 3.6x and 7.6x, peak memory 1.85x and 2.1x.
OFF_LATTICE_BUILD, OFF_LATTICE_SOLVE, OFF_LATTICE_MEMORY = 2.0, 5.0, 2.1


def _counts(scene: Scene, layers: int) -> tuple:
    """(fluid, wall, dummy) particles of the scene's set (closed form for the cavity) and
    whether it is periodic."""
    if scene.scene == "cavity":
        side = scene.n + 2 + 2 * layers
        return scene.n**2, 4 * (scene.n + 1), side * side - (scene.n + 2) ** 2, False
    from ..scenes import SCENES

    ps = SCENES.get(scene.scene).particles(scene)  # arrays only, no neighbour list
    return len(ps.fluid), len(ps.wall), len(ps.dummy), ps.period is not None


def estimate(scene: Scene) -> dict:
    k = get_kernel(scene.kernel)
    layers = dummy_layers(k.support * scene.h_over_dx)
    nf, nw, nd, periodic = _counts(scene, layers)
    layers = layers if nd else 0
    particles = nf + nw + nd
    stencil = len(lattice_offsets(k, scene.h_over_dx)) + 1
    pairs = particles * stencil
    est = {
        "fluid": nf,
        "wall": nw,
        "dummy": nd,
        "dummy_layers": layers,
        "particles": particles,
        "stencil_points": stencil,
        "pairs": pairs,
        "operator_nonzeros": {
            "V": scene.n**2 * stencil,
            "G (x, y)": 2 * scene.n**2 * stencil,
            "D (x, y)": 2 * (scene.n + 2) ** 2 * stencil,
            "L": (scene.n + 2) ** 2 * stencil,
        },
        "memory_gb": pairs * BYTES_PER_PAIR / 1e9,
        "build_s": pairs * BUILD_S_PER_PAIR,
    }
    off = scene.arrangement != "lattice"
    if off:
        est["memory_gb"] *= OFF_LATTICE_MEMORY
        est["build_s"] *= OFF_LATTICE_BUILD
    if scene.mode == "steady":
        est["solver_path"] = steady_path(scene, periodic)
        if est["solver_path"] == "direct":
            unknowns = 3 * nf + nw
            est["solve_s"] = direct_seconds(unknowns, stencil)
            est["memory_gb"] += direct_memory_gb(unknowns, stencil)
        else:
            est["solve_s"] = nf * STEADY_S_PER_FLUID * (OFF_LATTICE_SOLVE if off else 1.0)
    else:
        # the slowest Stokes mode of the unit cavity decays like exp(-52 t) (nu = 1)
        t_end = scene.t_end if scene.t_end else np.log(1.0 / scene.steady_tol) / 52.0 + 0.1
        est["steps"] = int(np.ceil(t_end / scene.dt))
        est["solve_s"] = est["steps"] * pairs * STEP_S_PER_PAIR
    return est


def scenes_cost(scenes) -> dict:
    """Summed time (build + solve) and largest memory of the scenes' estimates: the cost of
    a study producer that solves them one after another."""
    t, m = 0.0, 0.0
    for e in map(estimate, scenes):
        t += e["build_s"] + e["solve_s"]
        m = max(m, e["memory_gb"])
    return {"time_s": t, "memory_gb": m}


def steady_path(scene: Scene, periodic: bool) -> str:
    """``"direct"`` or ``"krylov"``: the path ``steady.solve_steady`` takes for the scene
    (sparse LU for ``solver = "direct"``, for ``auto`` as ``auto_solver.auto_solver`` says:
    up to 19 particles per side on the lattice, 40 off it; and for periodic sets other than
    the channel, whose FFT-x inverse ``periodic_inverse`` is)."""
    if scene.solver == "direct" or (
        scene.solver == "auto" and auto_solver(scene.n, scene.on_lattice) == "direct"
    ):
        return "direct"
    return "direct" if periodic and scene.scene != "channel" else "krylov"


def direct_seconds(unknowns: int, stencil: int) -> float:
    """Estimated sparse-LU time of a steady system (``LU_REF_S`` scaled by power laws)."""
    return LU_REF_S * (unknowns / LU_REF_UNKNOWNS) ** LU_TIME_EXPONENT * stencil / LU_REF_STENCIL


def direct_memory_gb(unknowns: int, stencil: int) -> float:
    """Estimated memory of the sparse-LU factors of a steady system."""
    return LU_REF_GB * (unknowns / LU_REF_UNKNOWNS) ** LU_MEMORY_EXPONENT * stencil / LU_REF_STENCIL


def stability_summary(scene: Scene) -> dict:
    """The exact stability of a march scene: rho of the step operator at its C (refused like
    ``run`` when above 1) and the largest stable C (``stability.max_stable_courant``)."""
    from .solve import discretise
    from .stability import StepOperator, check_time_step, max_stable_courant

    d, system, _ = discretise(scene)
    rec = check_time_step(d, scene.courant, system)
    lim = max_stable_courant(StepOperator(d, system))
    return {
        **rec,
        "max_courant": lim["max_courant"],
        "limit_seconds": lim["seconds"],
        "limit_converged": lim["converged"],
    }


def describe(scene: Scene, stability: bool = False) -> str:
    """The plan's text; with ``stability`` a march scene's step is checked first (exact
    spectral radius, refused above the limit as ``run`` refuses it) and its limit reported."""
    e = estimate(scene)
    st = stability_summary(scene) if stability and scene.mode == "march" else None
    m = scene.wall_method
    lines = [
        f"scene: n = {scene.n}, h/dx = {scene.h_over_dx:g}, kernel {scene.kernel}, "
        f"wall method {m}, mode {scene.mode}, corner {scene.corner}",
        "modelled:",
        f"  particles      {e['particles']:,} ({e['fluid']:,} fluid, {e['wall']:,} wall, "
        f"{e['dummy']:,} dummy in {e['dummy_layers']} layer(s): the kernel support needs)",
        f"  neighbour list once (cKDTree), {e['pairs']:,} pairs, "
        f"{e['stencil_points']}-point stencils",
        "  density [13] once; operators [14]-[17] once: "
        + ", ".join(f"{k} {v:,} nnz" for k, v in e["operator_nonzeros"].items()),
    ]
    from ..scenes import SCENES

    kind = SCENES.get(scene.scene)
    lines.insert(1, f"scene kind: {scene.scene} (isolates {kind.isolates})")
    for topic, what in kind.models(scene).items():
        if scene.scene != "cavity" or topic == "lid":
            lines.append(f"  {topic + ':':<14} {what}")
    if scene.scene != "cavity" and scene.wall_method == 4:
        lines.append(
            f"  {'':<14} Method 4 (Adami et al. 2012) with wall_velocity = "
            f"{scene.wall_velocity} (the paper pairs it with mirror)"
        )
    if scene.mode == "steady":
        lines.append(
            "  steady state of the scheme, solved directly "
            f"(solver {scene.solver}; same dt = {scene.dt:.3g} L^2/nu inside the PPE)"
        )
    else:
        lines.append(
            f"  march: {e['steps']:,} steps of dt = {scene.dt:.3g} L^2/nu; the PPE matrix "
            "is factorised once; the time-step limit is checked first (ARPACK)"
        )
        if st is not None:
            lines.append(
                f"  stable step: spectral radius of the step operator "
                f"{st['spectral_radius']:.6f} at C = {scene.courant:g}; largest stable "
                f"C = {st['max_courant']:.6g} (dt <= "
                f"{st['max_courant'] * scene.dt / scene.courant:.4g} L^2/nu; "
                f"{st['seconds'] + st['limit_seconds']:.2f} s)"
            )
    lines += [
        "skipped (a frozen zero-Re scene does not need them):",
        "  advection and the position updates [8], [12]; neighbour rebuilds;",
        "  density updates; refactorising the PPE matrix",
    ]
    if m != 2:
        lines.append("  the fictitious-point interpolation (Method 2 only)")
    if e["wall"] == 0:
        lines.append(
            "  walls, dummies and the wall method (no walls: the wall_method key is not used)"
        )
    lines.append(
        f"estimate: {e['memory_gb']:.2f} GB, build {e['build_s']:.2f} s, "
        f"solve {e['solve_s']:.2f} s (calibrated on this project's benchmarks)"
    )
    return "\n".join(lines)
