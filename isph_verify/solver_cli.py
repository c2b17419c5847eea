"""`isph-verify run`, `converge` and `plan`: the frozen-particle I-SPH solver on the command line.

Thin: parse, validate into a ``Scene``, call the library, write, exit. Imports stay minimal on
the ``run`` path (no verification, report, FEM or plotting modules: tests/test_layers.py).
"""

from __future__ import annotations

from .cli_options import add_executor_flags, executor_flags

from .errors import InputError, check_int
from .provenance import (
    npz_bytes_streamed,
    provenance,
    validate_output,
    write_json,
    write_json_npz,
)
from .scene import Scene, read_scene, with_overrides

# scene keys settable by flags: (flag, key, help)
FLAGS = [
    ("--scene", "scene", "scene kind (default cavity)"),
    ("--n", "n", "fluid particles per side (3..4000)"),
    ("--h-over-dx", "h_over_dx", "smoothing length over spacing (0.8..2.5)"),
    ("--kernel", "kernel", "cubic, quintic, wendland2"),
    ("--wall-method", "wall_method", "wall-pressure method (1, 2, 3)"),
    ("--wall-velocity", "wall_velocity", "dummy velocities: copy (default) or mirror"),
    ("--operators", "operators", "operator set (default sph: the paper's [14]-[17])"),
    ("--lid-profile", "lid_profile", "uniform (default) or regularised 16 x^2 (1 - x)^2"),
    ("--mode", "mode", "steady (direct steady state) or march (time stepping)"),
    ("--reynolds", "reynolds", "Reynolds number in [1e-12, 1] (frozen particles: Re -> 0)"),
    ("--lid-speed", "lid_speed", "lid speed U in [1e-6, 1e6]"),
    ("--courant", "courant", "C in dt = C dx^2 / nu"),
    ("--t-end", "t_end", "march end time in L^2/nu (default: until steady)"),
    ("--steady-tol", "steady_tol", "march stops when max|du|/dt < tol"),
    ("--corner", "corner", "top corner particles: static or lid"),
    ("--eta-over-h", "eta_over_h", "regularisation eta/h in [0, 1] (default 0.1)"),
    ("--fictitious-distance", "fictitious_distance", "Method 2: d/dx of the interior point"),
    ("--shepard", "shepard", "Method 2: Shepard-normalised interpolation (true/false)"),
    ("--pressure-gauge", "pressure_gauge", "mean (zero mean on fluid) or pin"),
    ("--solver", "solver", "steady solver: auto, direct, krylov"),
    ("--arrangement", "arrangement", "fluid particles: lattice (default), jittered, relaxed"),
    ("--jitter", "jitter", "disorder amplitude in dx (0..0.5; needs jittered or relaxed)"),
    ("--seed", "seed", "random seed of a disordered set (same seed, same bits)"),
    ("--body-force", "body_force", "GX,GY in nu U / L^2 (default: the scene's own)"),
]


def add_scene_flags(p, skip=()):
    """One ``--flag`` per scene key (and the optional scene TOML file)."""
    p.add_argument(
        "scene_file",
        nargs="?",
        metavar="SCENE.toml",
        help="scene TOML file (flags override its keys)",
    )
    for flag, key, text in FLAGS:
        if key not in skip:
            p.add_argument(flag, dest=key, default=None, help=text)


def scene_from_args(args, skip=()) -> Scene:
    base = read_scene(args.scene_file) if getattr(args, "scene_file", None) else Scene()
    given = {
        key: getattr(args, key)
        for _, key, _ in FLAGS
        if key not in skip and getattr(args, key, None) is not None
    }
    if isinstance(given.get("body_force"), str):
        given["body_force"] = tuple(given["body_force"].split(","))
    snaps = getattr(args, "snapshots", None)
    if snaps:
        given["snapshots"] = snaps
    return with_overrides(base, **given) if given else base


def add_parser(sub):
    p = sub.add_parser("run", help="solve one scene (steady or march), write JSON + NPZ")
    add_scene_flags(p)
    p.add_argument(
        "--snapshots",
        nargs="+",
        default=None,
        help="march: times (L^2/nu) at which to keep the x = 0.5 profiles",
    )
    p.add_argument(
        "--out",
        default=None,
        help="result JSON (NPZ of fields beside it); default: the scene's `out` or result.json",
    )
    p.add_argument(
        "--vtu",
        action="store_true",
        help="also write the particle fields as VTU for ParaView (needs meshio: "
        "pip install 'isph-verify[vtk]')",
    )
    add_memory_flag(p)
    p.set_defaults(func=run)

    c = sub.add_parser("converge", help="the paper's Table 1a/1b convergence study")
    add_scene_flags(c, skip=("n",))
    c.add_argument(
        "--sizes",
        nargs="+",
        default=["10", "17", "25", "35", "50", "70", "100"],
        help="particles per side of each level (distinct)",
    )
    c.add_argument(
        "--reference-n",
        default=None,
        help="size of the reference (h = dx, same method), >= every size; "
        "default: the largest size",
    )
    c.add_argument("--out", default="converge.json", help="JSON output")
    c.add_argument(
        "--results",
        default=None,
        help="folder of the levels' result files (study engine: reused, resumable; "
        "default: <out stem>_results beside the output)",
    )
    add_executor_flags(c)
    c.add_argument("--quiet", action="store_true", help="no progress bar")
    add_memory_flag(c)
    c.set_defaults(func=converge)

    pl = sub.add_parser("plan", help="print what a scene models and skips, sizes and estimates")
    add_scene_flags(pl)
    pl.set_defaults(func=plan)


def add_memory_flag(p):
    p.add_argument(
        "--ignore-memory-check",
        action="store_true",
        help="run even when the plan's memory estimate exceeds what is available",
    )


def check_memory(scene: Scene, args, what: str = "memory") -> None:
    """Refuse (exit 2) a scene whose memory estimate does not fit, before any allocation."""
    from .resources import check_memory as check
    from .isph.plan import estimate

    check(
        estimate(scene)["memory_gb"],
        what,
        largest=lambda n: estimate(with_overrides(scene, n=n))["memory_gb"],
        override=getattr(args, "ignore_memory_check", False),
    )


def _outputs(out):
    """The result JSON and the NPZ beside it, both validated before any work."""
    out = validate_output(out, ".json")
    npz = validate_output(out.with_suffix(".npz"), ".npz", what="--out (its NPZ)")
    return out, npz


def run(args) -> int:
    from .isph.solve import discretise, particle_fields, result_record, solve, static_fields

    scene = scene_from_args(args)
    out, npz = _outputs(args.out if args.out is not None else (scene.out or "result.json"))
    vtu = validate_output(out.with_suffix(".vtu"), ".vtu", "--vtu") if args.vtu else None
    if vtu is not None:
        from .vtk import require_meshio

        require_meshio("--vtu")
    check_memory(scene, args)
    from concurrent.futures import Future, ThreadPoolExecutor

    # A worker thread forms what does not need the solution while the solve runs on this
    # one: the provenance (git, package versions) and the NPZ's first members (positions,
    # kinds, lattice indices; zlib releases the GIL), then the rest of the NPZ while the
    # record (centreline sampling) is formed. The same record and arrays as one after the
    # other (tested).
    # (the solve's own second thread and its transforms' workers: ``isph_verify.threads``)
    with ThreadPoolExecutor(1) as pool:
        discretisation = discretise(scene)
        prov = pool.submit(provenance)
        solved: Future = Future()
        static = static_fields(discretisation[0])
        compressing = pool.submit(npz_bytes_streamed, static, solved)
        try:
            sol = solve(scene, discretisation)
        except BaseException as exc:
            solved.set_exception(exc)  # the worker stops instead of waiting for fields
            raise
        del discretisation
        fields = particle_fields(sol)
        solved.set_result({k: v for k, v in fields.items() if k not in static})
        rec = result_record(sol, prov.result())
        rec["fields_npz"] = npz.name
        if vtu is not None:
            rec["fields_vtu"] = vtu.name
        compressed = compressing.result()
    write_json_npz(out, rec, fields, compressed=compressed)
    if vtu is not None:
        from .vtk import write_particles_vtu

        write_particles_vtu(vtu, fields)
    info = sol.info
    what = (
        f"steady ({info['linear_solver']}, {info['iterations']} iterations, residual "
        f"{info['residual']:.2e})"
        if scene.mode == "steady"
        else f"march ({sol.steps} steps to t = {sol.t_end:.4g} L^2/nu, "
        f"{'steady' if info['converged'] else 'not steady'})"
    )
    method = f"method {scene.wall_method}" if sol.info.get("wall_method", 1) != 0 else "no walls"
    print(
        f"{scene.scene}, n = {scene.n}, h/dx = {scene.h_over_dx:g}, {method}: {what}; "
        f"{sol.timings['total_s']:.2f} s -> {out}"
    )
    return 0


def converge_sizes(sizes, reference_n):
    """Distinct sizes, a reference at least as large as every size, and two levels to fit."""
    sizes = [check_int("--sizes", s, 3, 4000) for s in sizes]
    if len(set(sizes)) != len(sizes):
        raise InputError(f"--sizes: sizes must be distinct, got {' '.join(map(str, sizes))}")
    n_ref = max(sizes) if reference_n is None else check_int("--reference-n", reference_n, 3, 4000)
    if n_ref < max(sizes):
        raise InputError(
            f"--reference-n: {n_ref} is below the largest size {max(sizes)}; "
            "the reference must be the finest run"
        )
    if len([s for s in sizes if s != n_ref]) < 2:
        raise InputError(
            f"--sizes: need at least two sizes besides the reference (n = {n_ref}) to fit an order"
        )
    return sorted(sizes), n_ref


def converge_cases(scene: Scene, sizes, n_ref: int):
    """The study-engine cases of a convergence study: the reference level and one level per
    size (producer ``table1_level``; equal levels share one case)."""
    from .studies.cases import make_case
    from .verify.table1 import level_scenes

    ref, scenes = level_scenes(scene, sizes, n_ref)
    import dataclasses

    def keys(sc):  # the scene's own keys (not the derived dx, dt, units), no output path
        return {f.name: getattr(sc, f.name) for f in dataclasses.fields(sc) if f.name != "out"}

    ref_case = make_case("table1_level", {**keys(ref), "sample_n": n_ref})
    return ref_case, [make_case("table1_level", {**keys(sc), "sample_n": n_ref}) for sc in scenes]


def converge(args) -> int:
    """The Table 1 study on the study engine: each level is a case (reused from --results,
    run in this process, local processes or on Dask), then the record is assembled."""
    from pathlib import Path

    from .studies import store
    from .studies.engine import run_study
    from .studies.executors import make_executor
    from .verify.table1 import assemble

    scene = scene_from_args(args, skip=("n",))
    sizes, n_ref = converge_sizes(args.sizes, args.reference_n)
    out = validate_output(args.out, ".json")
    jobs, dask_local, scheduler = executor_flags(args)
    check_memory(with_overrides(scene, n=max(sizes + [n_ref]), mode="steady"), args)
    folder = Path(args.results) if args.results else out.with_name(out.stem + "_results")
    ref_case, cases = converge_cases(scene, sizes, n_ref)
    executor = make_executor(jobs, dask_local, scheduler)
    try:
        study = run_study([ref_case, *cases], folder, executor, quiet=args.quiet)
    finally:
        executor.close()
    by_key = {r.case.key: r for r in study.results}
    failed = [r for r in study.results if r.status == "failed"]
    if failed:
        from .errors import NumericalError

        raise NumericalError(
            f"converge: level {failed[0].case.params.get('n')} failed ({failed[0].message[:160]})"
        )

    def level(case):
        rec = by_key[case.key].record
        return rec, store.load_arrays(folder, rec)

    rec = assemble(scene, sizes, n_ref, level(ref_case), [level(c) for c in cases])
    rec["study"] = {"results": str(folder), "line": study.line, "executor": study.executor}
    rec.update(provenance())
    write_json(out, rec)
    for r in rec["rows"]:
        extra = (
            f"  paper {r['paper_rms_u']:.2e} {r['paper_rms_v']:.2e}" if "paper_rms_u" in r else ""
        )
        print(f"{r['n']:5d}  rms_u {r['rms_u']:.3e}  rms_v {r['rms_v']:.3e}{extra}")
    ru, rv = rec["rates"]["u"]["order"], rec["rates"]["v"]["order"]
    bands = []
    for c in ("u", "v"):
        band = (rec["uncertainty"][c] or {}).get("band") or [None, None]
        bands.append("n/a" if None in band else f"[{band[0]:.3f}, {band[1]:.3f}]")
    print(
        f"fitted orders: u {ru:.3f} {bands[0]}, v {rv:.3f} {bands[1]} (95 %); {study.line} -> {out}"
    )
    return 0


def plan(args) -> int:
    from .isph.plan import describe

    scene = scene_from_args(args)
    print(describe(scene, stability=True))
    return 0
