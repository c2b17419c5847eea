"""Benchmark cases (see ``bench.py``). Each returns problem size and per-phase timings."""

from __future__ import annotations

import time

from .benchmarking import case


def _operators(n_side: int, h_over_dx: float) -> dict:
    from . import operators as op
    from .kernels import get_kernel
    from .lattice import cavity_lattice, dummy_layers

    k = get_kernel("cubic")
    t = {}
    t0 = time.perf_counter()
    ps = cavity_lattice(n_side, dummy_layers(k.support * h_over_dx))
    t["lattice_s"] = time.perf_counter() - t0
    h = h_over_dx * ps.dx
    t1 = time.perf_counter()
    nl = op.neighbour_list(ps.x, k, h)
    t["neighbour_list_s"] = time.perf_counter() - t1
    t2 = time.perf_counter()
    rho = op.summation_density(nl, ps.mass)
    op.pressure_gradient(nl, ps.mass, rho)
    op.velocity_divergence(nl, ps.mass, rho)
    op.ppe_laplacian(nl, ps.mass, rho, 0.1 * h)
    op.viscous_laplacian(nl, ps.mass, rho, 1.0, 0.1 * h)
    t["operators_s"] = time.perf_counter() - t2
    return {
        "n_side": n_side,
        "h_over_dx": h_over_dx,
        "particles": ps.n,
        "pairs": nl.nnz,
        "wall_s": time.perf_counter() - t0,
        "phases": t,
    }


@case("operators_1000_h1.0", target_s=5.0, target_gb=3.0)
def operators_1000():
    """neighbour list + operators [13]-[17], 1000x1000 fluid particles, h = dx"""
    return _operators(1000, 1.0)


@case("operators_1000_h1.2")
def operators_1000_h12():
    """the same at h = 1.2 dx (21-point stencils; no target, for scale)"""
    return _operators(1000, 1.2)


def _steady(n: int, h_over_dx: float = 1.0, method: int = 1) -> dict:
    from .isph.solve import result_record, solve
    from .scene import make_scene

    t0 = time.perf_counter()
    sol = solve(make_scene(n=n, h_over_dx=h_over_dx, wall_method=method, mode="steady"))
    result_record(sol)  # centrelines and wall gradient: part of "end to end"
    return {
        "n_side": n,
        "h_over_dx": h_over_dx,
        "wall_method": method,
        "fluid_particles": n * n,
        "particles": sol.d.n,
        "pairs": sol.d.nnz,
        "iterations": sol.info["iterations"],
        "linear_solver": sol.info["linear_solver"],
        "wall_s": time.perf_counter() - t0,
        "phases": sol.timings,
    }


@case("steady_100", target_s=0.5)
def steady_100():
    """I-SPH steady state, 100x100, h = dx, Method 1, end to end"""
    return _steady(100)


@case("steady_400", target_s=3.0)
def steady_400():
    """I-SPH steady state, 400x400, h = dx, Method 1"""
    return _steady(400)


@case("steady_1000", target_s=25.0, target_gb=4.0)
def steady_1000():
    """I-SPH steady state, 1000x1000 (one million fluid particles), h = dx, Method 1"""
    return _steady(1000)


@case("steady_400_h1.2")
def steady_400_h12():
    """the same at h = 1.2 dx (coupled GMRES; no target, for scale)"""
    return _steady(400, 1.2)


@case("march_100", target_s=12.0)
def march_100():
    """I-SPH march from rest to steady, 100x100, h = dx, C = 0.25, Method 1"""
    from .isph.solve import solve
    from .scene import make_scene

    t0 = time.perf_counter()
    sol = solve(make_scene(n=100, mode="march", steady_tol=1e-6))
    return {
        "n_side": 100,
        "steps": sol.steps,
        "t_end": sol.t_end,
        "ms_per_step": 1e3 * sol.timings["march_s"] / sol.steps,
        "wall_s": time.perf_counter() - t0,
        "phases": sol.timings,
    }


SCALING_SIZES = (10, 25, 50, 100, 200, 400, 1000)
for _n in SCALING_SIZES:
    case(f"steady_n{_n}")(lambda _n=_n: _steady(_n))


@case("steady_scaling")
def steady_scaling():
    """time and peak memory of the steady solve for N = 10..1000, fitted exponents in N"""
    from .benchmarking import run_case
    from .verify.convergence import fit_order

    rows = [run_case(f"steady_n{n}") for n in SCALING_SIZES]
    big = [r for r in rows if r["n_side"] >= 100]  # below 100 the fixed costs dominate
    ns = [r["n_side"] for r in big]
    return {
        "rows": [
            {k: r[k] for k in ("n_side", "wall_s", "peak_rss_gb", "iterations")} for r in rows
        ],
        "time_exponent_in_N": fit_order(ns, [r["wall_s"] for r in big])["order"],
        "memory_exponent_in_N": fit_order(ns, [r["peak_rss_gb"] for r in big])["order"],
        "fit_range": [min(ns), max(ns)],
    }


# --- whole-process cases: the rows of the performance table (issue 18) --------------------
#
# Each runs ``python -m isph_verify.cli ...`` in a fresh empty directory, as a new user runs
# it, and is judged on wall time and the process's own peak RSS. The limit beside it is a
# floor from this machine's measured rates (``benchmarking.machine_rates``): the import of
# the solver stack, plus memory traffic / bandwidth, plus transform flops / the DST rate at a
# length that factors well. Traffic counts each sparse operator application as 12 bytes per
# stored entry (8 value + 4 column index; Williams et al., "Roofline", Commun. ACM 2009) and
# the Krylov basis of GMRES as one read and one update of every stored vector per iteration
# (16 bytes per entry, its^2 / 2 vector visits; Saad, Iterative Methods for Sparse Linear
# Systems, SIAM 2003, sec. 6.5). It is a lower bound of what the algorithm as built moves,
# not of the problem, so wall / limit says how far the implementation is from its hardware.

from .benchmarking import cli_case  # noqa: E402 - the cases below use it; kept beside them


def _dst_flops(n: int) -> float:
    """Flops of one 2-D DST-I of an n x n array: 2 n real FFTs of length L = 2 (n + 1),
    2.5 L log2 L each (the split-radix count; Johnson & Frigo, IEEE Trans. Signal Process.
    2007), at the best length: the limit does not pay for a prime factor."""
    from math import log2

    L = 2 * (n + 1)
    return 2 * n * 2.5 * L * log2(L)


CACHE_BYTES = 16 * 2**20  # a working set per iteration below this streams from cache


def _limit(rates, bytes_, flops, what: dict, per_iteration: float = float("inf")) -> dict:
    t_imp = rates["import_solver_stack_s"]
    cached = per_iteration <= CACHE_BYTES and "cache_bandwidth_gb_s" in rates
    bw = rates["cache_bandwidth_gb_s"] if cached else rates["bandwidth_gb_s"]
    what = {**what, "bandwidth": "cache" if cached else "memory"}
    t_mem = bytes_ / (bw * 1e9)
    t_fft = flops / (rates["dst_gflops"] * 1e9)
    return {
        "limit_s": t_imp + t_mem + t_fft,
        "imports_s": t_imp,
        "memory_s": t_mem,
        "transform_s": t_fft,
        "bytes": bytes_,
        "flops": flops,
        **what,
    }


def _steady_limit(out: dict, rates: dict) -> dict:
    info = out.get("info", {})
    pairs, nf = info.get("pairs", 0), info.get("fluid", 0)
    n = round(nf**0.5)
    its = info.get("iterations", 0)
    coupled = info.get("linear_solver") == "krylov-coupled"
    # build: neighbour list (2 x 4 B indices + 2 x 8 B offsets per pair) and six operators
    # (12 B per entry), each written once and read once
    build = 2 * pairs * (24 + 6 * 12)
    # per iteration: Schur: G (2), D (2), L (1) applications; coupled adds V (2) and the
    # preconditioner's D (2); transforms: forward + inverse for u and v
    per_it = (9 if coupled else 5) * pairs * 12
    nz = (3 if coupled else 1) * nf
    krylov = 16 * nz * its * its / 2
    flops = its * 4 * _dst_flops(n)
    return _limit(
        rates,
        build + its * per_it + krylov,
        flops,
        {"iterations": its, "model": "coupled GMRES" if coupled else "Schur GMRES"},
    )


def _march_limit(out: dict, rates: dict) -> dict:
    info = out.get("info", {})
    pairs, nf = info.get("pairs", 0), info.get("fluid", 0)
    n = round(nf**0.5)
    steps = out.get("steps", 0)
    # per step: V (u and v), G (2), D (2), the PPE right-hand side; one transform solve of
    # the PPE (forward + inverse) and the state vectors read and written
    per_step = 7 * pairs * 12 + 10 * nf * 8
    lim = _limit(
        rates,
        2 * pairs * 96 + steps * per_step,
        steps * 2 * _dst_flops(n),
        {"steps": steps, "model": "explicit march, transform PPE solve"},
        per_iteration=per_step,
    )
    pair = rates.get("dct_pair_102_us")
    if pair is not None and n == 100 and steps:
        # the floor of this march at its own grid length (102 = 2 3 17, not a smooth length):
        # the imports and, per step, one measured DCT-II pair and the measured sparse
        # products (when the rates have them), every elementwise update and set-up free
        lim["ppe_transforms_s"] = steps * pair * 1e-6
        lim["floor_s"] = rates["import_solver_stack_s"] + lim["ppe_transforms_s"]
        products = rates.get("march_products_100_us")
        if products is not None:
            lim["products_s"] = steps * products * 1e-6
            lim["floor_s"] += lim["products_s"]
    return lim


def _fem_limit(out: dict, rates: dict) -> dict:
    dofs, its = out.get("dofs", 0), out.get("iterations", 0)
    # Taylor-Hood P2-P1 on triangles: ~40 stored entries per unknown row over the blocks
    # (assembled once: ~5 passes over the matrix incl. COO -> CSR); per MINRES iteration the
    # K product plus an AMG V-cycle of about two fine-level operator passes
    nnz = 40 * dofs
    return _limit(
        rates,
        5 * nnz * 12 + its * 3 * nnz * 12,
        0.0,
        {"iterations": its, "model": "MINRES + AMG, matrix passes"},
    )


TABLE = []  # the performance table's rows, in order: the default of `isph-verify bench`


def _row(name, argv, about, **kw):
    cli_case(name, argv, about, **kw)
    TABLE.append(name)


_row(
    "run_100",
    ["run", "--n", "100", "--out", "{out}"],
    "run --n 100 steady, h = dx (target: <= 1.6 x the solver-stack import)",
    limit=_steady_limit,
    target_rel=("import_solver_stack_s", 1.6),
)
_row(
    "run_399",
    ["run", "--n", "399", "--out", "{out}"],
    "run --n 399 steady, h = dx (400 = 2^4 5^2: fast transforms)",
    limit=_steady_limit,
)
_row(
    "run_400",
    ["run", "--n", "400", "--out", "{out}"],
    "run --n 400 steady, h = dx (401 prime; target also t(400) / t(399) <= 1.3)",
    target_s=1.5,
    limit=_steady_limit,
    target_rel=("run_399", 1.3),
)
_row(
    "run_400_h1.2",
    ["run", "--n", "400", "--h-over-dx", "1.2", "--out", "{out}"],
    "run --n 400 steady, h = 1.2 dx (coupled GMRES)",
    target_s=3.0,
    limit=_steady_limit,
)
_row(
    "run_400_h1.5",
    ["run", "--n", "400", "--h-over-dx", "1.5", "--out", "{out}"],
    "run --n 400 steady, h = 1.5 dx (coupled GMRES)",
    target_s=3.0,
    limit=_steady_limit,
)
_row(
    "run_1000",
    ["run", "--n", "1000", "--out", "{out}"],
    "run --n 1000 steady, h = dx (one million fluid particles)",
    target_s=8.0,
    target_gb=1.5,
    limit=_steady_limit,
)
_row(
    "run_100_march",
    ["run", "--n", "100", "--mode", "march", "--out", "{out}"],
    "run --n 100 --mode march to steady",
    target_s=3.0,
    limit=_march_limit,
)
_row(
    "reference_256",
    ["reference", "--n", "256", "--out", "{out}"],
    "reference --n 256 (FEM, Taylor-Hood)",
    target_s=5.0,
    limit=_fem_limit,
)
_row(
    "reference_512",
    ["reference", "--n", "512", "--out", "{out}"],
    "reference --n 512 (FEM, Taylor-Hood)",
    target_s=30.0,
    target_gb=6.0,
    limit=_fem_limit,
)
# issue 18's "today's sections" are those the report had when it was filed and still has in
# kind: operators, the paper reproduced, the grid reference (the speed and stability sections
# have since become the trade study and the atlas, the "with" row below)
_row(
    "report_quick",
    ["report", "--quiet", "--fresh", "--sections", "operators,paper,grid", "--out", "{out}.html"],
    "report quick, cold, the sections of issue 18's filing (operators, paper, grid)",
    target_s=15.0,
)
_row(
    "report_quick_all",
    ["report", "--quiet", "--fresh", "--out", "{out}.html"],
    "report quick, cold, every section (with the trade, atlas, scenes and disorder sections)",
    target_s=90.0,
)

# --- disordered sets (issue 14): the steady solve off the lattice, against the lattice -------
# Not rows of the table; `bench run_400 run_400_jitter0.2` measures the ratio in one run.
JITTER = ["--arrangement", "jittered", "--jitter", "0.2", "--seed", "1"]
cli_case(
    "run_400_jitter0.2",
    ["run", "--n", "400", *JITTER, "--out", "{out}"],
    "run --n 400 steady at jitter 0.2 dx (coupled GMRES; target <= 3 x run_400)",
    limit=_steady_limit,
    target_rel=("run_400", 3.0),
)
cli_case(
    "run_1000_jitter0.2",
    ["run", "--n", "1000", *JITTER, "--out", "{out}"],
    "run --n 1000 steady at jitter 0.2 dx (one million disordered fluid particles)",
    target_s=60.0,
    limit=_steady_limit,
)

# --- the periodic channel (issue 18): the largest single cases of the trade and disorder studies
cli_case(
    "run_channel_140_h1.2",
    ["run", "--scene", "channel", "--n", "140", "--h-over-dx", "1.2", "--out", "{out}"],
    "run --scene channel --n 140 steady, h = 1.2 dx (periodic x: Fourier-x / banded-y inverse)",
)
