"""`isph-verify reference`: a reference solution of the Stokes cavity, as files.

``--method fem`` (default): the Taylor-Hood grid reference. ``--method lightning``: the
mesh-free lightning Stokes solver (``isph_verify.references.lightning``), written with the
same JSON keys; the FEM-only options (--n, --corner, --solver, --grading, --maxiter) must
keep their defaults with it, and its own options (--n-poles, --degree) are refused with fem.

Writes ``OUT`` (JSON: scene, psi_min, vortex centre, centreline and bottom-wall records,
sizes, iterations, timings, provenance), ``OUT`` with suffix ``.npz`` (mesh and nodal fields,
plus the P2 dof vectors to rebuild the interpolants) and, unless ``--no-vtu``, ``.vtu``
for ParaView. Every parameter is validated before any work starts, so bad input
leaves no file behind.
"""

from __future__ import annotations

import time


from ..errors import InputError
from ..provenance import validate_output, write_json_npz
from ..resources import check_memory
from .record import memory_estimate_gb, reference_record, write_vtu
from .mesh import GRADING_RANGE
from .stokes import CORNERS, LIDS, N_RANGE, SOLVERS, TOL_RANGE, fem_setup, solve_stokes

METHODS = ("fem", "lightning")
# FEM-only options and their defaults: lightning solves the continuous problem
FEM_ONLY = {"n": "64", "corner": "static", "solver": "minres", "grading": "0", "maxiter": "1000"}
LN_TOL, LN_POLES, LN_DEGREE = (1e-14, 1e-1), (0, 200), (4, 200)


def add_parser(sub):
    p = sub.add_parser(
        "reference",
        help="reference solution of the Stokes cavity: FEM "
        "(Taylor-Hood P2/P1) or lightning (rational)",
        description=__doc__.split("\n\n")[0] + " " + __doc__.split("\n\n")[1],
    )
    p.add_argument(
        "--method",
        default="fem",
        help=f"reference solver: {' | '.join(METHODS)} (default fem); the "
        "options marked FEM only must keep their defaults with lightning",
    )
    p.add_argument(
        "--n",
        default="64",
        help=f"FEM only: cells per side, integer in [{N_RANGE[0]}, {N_RANGE[1]}] (default 64)",
    )
    p.add_argument(
        "--corner",
        default="static",
        help=f"FEM only: lid-corner nodes belong to: {' | '.join(CORNERS)} (default static)",
    )
    p.add_argument(
        "--lid",
        default="uniform",
        help=f"lid profile: {' | '.join(LIDS)} (16 x^2 (1-x)^2) (default uniform)",
    )
    p.add_argument(
        "--solver",
        default="minres",
        help=f"FEM only: linear solver: {' | '.join(SOLVERS)} (default minres; direct is "
        "SuperLU, practical up to n ~ 64)",
    )
    p.add_argument(
        "--grading",
        default="0",
        help=f"FEM only: corner grading g in [{GRADING_RANGE[0]:g}, {GRADING_RANGE[1]:g}]: "
        "cell size x (1 - g) at the lid corners (default 0 = uniform)",
    )
    p.add_argument(
        "--tol",
        default="1e-8",
        help=f"FEM: MINRES relative residual in [{TOL_RANGE[0]:g}, "
        f"{TOL_RANGE[1]:g}]; lightning: weighted boundary error in "
        f"[{LN_TOL[0]:g}, {LN_TOL[1]:g}] (default 1e-8)",
    )
    p.add_argument(
        "--n-poles",
        default=None,
        help=f"lightning only: poles per corner in [{LN_POLES[0]}, {LN_POLES[1]}] "
        "(default 40 uniform lid, 20 regularised)",
    )
    p.add_argument(
        "--degree",
        default=None,
        help=f"lightning only: polynomial degree in [{LN_DEGREE[0]}, "
        f"{LN_DEGREE[1]}] (default 40 uniform lid, 30 regularised)",
    )
    p.add_argument(
        "--maxiter", default="1000", help="FEM only: MINRES iteration cap (default 1000)"
    )
    p.add_argument(
        "--out", default="reference.json", help="JSON output; fields go beside it (.npz, .vtu)"
    )
    p.add_argument(
        "--no-vtu", action="store_true", help="skip the VTU file (lightning writes none)"
    )
    p.add_argument(
        "--grid",
        default="0",
        help="also sample u, v, p, psi on a GRID x GRID lattice into the NPZ "
        "(integer in [0, 2001]; 0 = none)",
    )
    p.add_argument(
        "--grid-only",
        action="store_true",
        help="NPZ with only the --grid samples (compact; the cached reference)",
    )
    p.add_argument(
        "--ignore-memory-check",
        action="store_true",
        help="solve even when the memory estimate exceeds what is available",
    )
    p.set_defaults(func=run)


def run(args) -> int:
    from ..errors import check_choice, check_int

    t0 = time.perf_counter()
    if check_choice("--method", args.method, METHODS) == "lightning":
        return _run_lightning(args, t0)
    for name in ("n_poles", "degree"):
        if getattr(args, name) is not None:
            raise InputError(f"--{name.replace('_', '-')}: applies to --method lightning only")
    scene = fem_setup(
        args.n, args.corner, args.lid, args.solver, args.grading, args.tol, args.maxiter
    )
    grid = check_int("--grid", args.grid, 0, 2001)
    if args.grid_only and not grid:
        raise InputError("--grid-only: needs --grid in [2, 2001]")
    out = validate_output(args.out, ".json")
    validate_output(out.with_suffix(".npz"), ".npz")
    check_memory(
        memory_estimate_gb(scene.n),
        "memory",
        largest=memory_estimate_gb,
        sizes=N_RANGE,
        size_name="--n",
        override=args.ignore_memory_check,
    )
    sol = solve_stokes(
        **{
            k: getattr(scene, k)
            for k in ("n", "corner", "lid", "solver", "grading", "tol", "maxiter")
        }
    )
    record, arrays = reference_record(sol, grid=grid)
    if args.grid_only:
        arrays = {k: v for k, v in arrays.items() if k.startswith("grid_")}
    record["command"] = (
        "isph-verify reference "
        + " ".join(
            f"--{k.replace('_', '-')} {getattr(args, k)}"
            for k in ("n", "corner", "lid", "solver", "grading", "tol", "maxiter", "grid")
        )
        + (" --grid-only" if args.grid_only else "")
        + (" --no-vtu" if args.no_vtu else "")
        + f" --out {out.name}"
    )
    t = time.perf_counter()
    record["fields"] = {"npz": out.with_suffix(".npz").name}
    if not args.no_vtu:
        vtu = write_vtu(out.with_suffix(".vtu"), sol)
        record["fields"]["vtu"] = vtu.name if vtu else None
    record["timings"]["write_s"] = time.perf_counter() - t
    record["timings"]["total_s"] = time.perf_counter() - t0
    write_json_npz(out, record, arrays)
    print(
        f"n = {scene.n}: psi_min = {record['psi_min']:.8f} at "
        f"({record['vortex_centre'][0]:.6f}, {record['vortex_centre'][1]:.6f}); "
        f"{record['dofs']} dofs, {record['iterations']} iterations, "
        f"{record['timings']['total_s']:.2f} s -> {out}"
    )
    return 0


def _run_lightning(args, t0: float) -> int:
    """``--method lightning``: validate, solve, write JSON and NPZ (no VTU: no mesh)."""
    from ..errors import check_int
    from ..references import lightning

    for name, default in FEM_ONLY.items():
        if str(getattr(args, name)) != default:
            raise InputError(
                f"--{name}: applies to --method fem only (keep the default "
                f"{default} with lightning)"
            )
    grid = check_int("--grid", args.grid, 0, 2001)
    if args.grid_only and not grid:
        raise InputError("--grid-only: needs --grid in [2, 2001]")
    out = validate_output(args.out, ".json")
    validate_output(out.with_suffix(".npz"), ".npz")
    sol = lightning.solve_lightning(args.lid, args.n_poles, args.degree, args.tol)
    record, arrays = lightning.reference_record(sol, grid=grid)
    if args.grid_only:
        arrays = {k: v for k, v in arrays.items() if k.startswith("grid_")}
    record["command"] = (
        f"isph-verify reference --method lightning --lid {sol.lid} "
        f"--n-poles {sol.n_poles} --degree {sol.degree} --tol {args.tol} "
        f"--grid {grid}" + (" --grid-only" if args.grid_only else "") + f" --out {out.name}"
    )
    t = time.perf_counter()
    record["fields"] = {"npz": out.with_suffix(".npz").name, "vtu": None}
    record["timings"]["write_s"] = time.perf_counter() - t
    record["timings"]["total_s"] = time.perf_counter() - t0
    write_json_npz(out, record, arrays)
    info = record["lightning"]
    print(
        f"lightning ({sol.lid} lid): psi_min = {record['psi_min']:.10f} at "
        f"({record['vortex_centre'][0]:.8f}, {record['vortex_centre'][1]:.8f}); "
        f"{info['poles']} poles, degree {sol.degree}, {info['boundary_points']} boundary "
        f"points, boundary error {info['max_weighted_error']:.1e}, "
        f"{record['timings']['total_s']:.2f} s -> {out}"
    )
    return 0
