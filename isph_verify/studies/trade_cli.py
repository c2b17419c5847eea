"""`isph-verify trade` (speed against accuracy over the configurations) and `isph-verify
advise` (what to run for a target error), on the study engine (``studies.trade``).

Exit status: 0 done, 2 bad input (nothing written), 4 some trade case failed (recorded; the
record is still written with the rest).
"""

from __future__ import annotations

from ..cli_options import add_executor_flags, executor_flags

import json
import sys
from pathlib import Path

from ..errors import InputError, check_choice, check_finite_number

EXIT_FAILED = 4
DEFAULT_OUT = "trade.json"


def add_parser(sub) -> None:
    p = sub.add_parser(
        "trade",
        help="speed against accuracy over the configurations: Pareto "
        "fronts and fitted error/time/memory laws",
        description="Scan kernel x h/dx x wall method x dummy velocity in N, "
        "one-factor scans (eta/h, d, corner, Courant, solver), "
        "errors against the FEM reference, cost per case; reuses "
        "finished cases on rerun.",
    )
    p.add_argument(
        "--profile", default="quick", help="quick (~25 s cold) or full (~8 min serially)"
    )
    p.add_argument("--out", default=DEFAULT_OUT, help=f"trade JSON (default {DEFAULT_OUT})")
    p.add_argument(
        "--cases",
        default=None,
        help="folder of the per-case result files (default: <out stem>_cases)",
    )
    add_executor_flags(p)
    p.add_argument("--fresh", action="store_true", help="recompute every case")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_trade)

    a = sub.add_parser(
        "advise",
        help="the cheapest configuration that meets a target error",
        description="From the trade study's fitted laws: the cheapest "
        "configuration meeting --target-error (or the most accurate "
        "within --budget-s), its expected cost, and the runner-up.",
    )
    a.add_argument("--target-error", required=True, metavar="E", help="error wanted, > 0")
    a.add_argument(
        "--metric",
        default="centreline_u",
        help="metric (verify.metrics names: centreline_u, field_u, field_u:interior, ...)",
    )
    a.add_argument("--mask", default="0", help="corner mask radius R (0, 0.1 or 0.2 studied)")
    a.add_argument("--budget-s", default=None, metavar="S", help="wall-time budget, s")
    a.add_argument("--max-memory-gb", default=None, metavar="M", help="memory limit, GB")
    a.add_argument(
        "--trade",
        default=DEFAULT_OUT,
        help=f"trade JSON (default {DEFAULT_OUT}; `isph-verify trade` writes it)",
    )
    a.add_argument(
        "--scene-out",
        default=None,
        metavar="FILE",
        help="also write the advised scene as TOML (for `isph-verify run FILE`)",
    )
    a.add_argument(
        "--scene", default="cavity", help="the scene the advice is for (cavity, channel, ...)"
    )
    a.add_argument(
        "--lid-profile", default="uniform", help="the cavity's lid: uniform or regularised"
    )
    a.add_argument("--json", action="store_true", help="print the advice as JSON")
    a.set_defaults(func=_advise)


def _trade(args) -> int:
    from ..provenance import provenance, validate_output, write_json
    from .executors import make_executor
    from .trade import PROFILES, default_folder, nan_to_null, run_trade

    profile = check_choice("--profile", args.profile, tuple(PROFILES))
    jobs, dask_local, scheduler = executor_flags(args)
    out = validate_output(args.out, ".json")
    folder = Path(args.cases) if args.cases else Path(default_folder(out))
    if folder.exists() and not folder.is_dir():
        raise InputError(f"--cases: {str(folder)[:80]!r} exists and is not a folder")
    executor = make_executor(jobs, dask_local, scheduler)
    try:
        record, result = run_trade(profile, folder, executor, quiet=args.quiet, fresh=args.fresh)
    finally:
        executor.close()
    record["cases"] = str(folder)
    write_json(out, nan_to_null({**record, **provenance()}))
    _print_trade(record)
    print(result.line)
    print(f"wrote {out}")
    return EXIT_FAILED if result.failed else 0


def _print_trade(record: dict) -> None:
    print(f"{'family':34s} {'order u':>8s} {'+-':>6s} {'t exp':>6s} {'m exp':>6s}")
    for law in record["laws"]:
        if law["metric"] == "centreline_u":
            print(
                f"{law['family']:34s} {law['error_order']:8.3f} "
                f"{law['error_order_stderr']:6.3f} {law['time_exponent']:6.2f} "
                f"{law['memory_exponent']:6.2f}"
            )


def load_trade(path) -> dict:
    """A trade record, read strictly (NaN refused by ``read_json``; null errors are NaN)."""
    from ..provenance import read_json

    p = Path(path)
    if not p.is_file():
        raise InputError(
            f"--trade: {str(path)[:80]!r} does not exist (run `isph-verify trade` first)"
        )
    rec = read_json(p, "--trade")
    if not isinstance(rec, dict) or not isinstance(rec.get("laws"), list):
        raise InputError(f"--trade: {str(path)[:80]!r} is not a trade record (no 'laws')")
    from .trade import null_to_nan

    rec["laws"] = null_to_nan(rec["laws"])
    return rec


def _advise(args) -> int:
    from ..provenance import validate_output, write_text
    from .advise import advise, to_toml

    target = check_finite_number("--target-error", args.target_error, 0.0, 1.0, low_open=True)
    mask = check_finite_number("--mask", args.mask, 0.0, 0.5)
    budget = (
        None
        if args.budget_s is None
        else check_finite_number("--budget-s", args.budget_s, 0.0, 1e9, low_open=True)
    )
    mem = (
        None
        if args.max_memory_gb is None
        else check_finite_number("--max-memory-gb", args.max_memory_gb, 0.0, 1e6, low_open=True)
    )
    from ..verify.metrics import parse_metric

    parse_metric(args.metric)
    scene_out = (
        None if args.scene_out is None else validate_output(args.scene_out, ".toml", "--scene-out")
    )
    lid = check_choice("--lid-profile", args.lid_profile, ("uniform", "regularised"))
    rec = load_trade(args.trade)
    adv = advise(rec, target, args.metric, mask, budget, mem, args.scene, lid)
    if scene_out is not None:
        write_text(scene_out, to_toml(adv["config"]))
    if args.json:
        print(json.dumps(adv, indent=1, default=_inf))
    else:
        print(adv["statement"])
        for alt in adv["alternatives"][:1]:
            e = alt["expected"]
            print(
                f"runner-up: {alt['family']} at N = {alt['config']['n']} ({alt['basis']}: "
                f"error {e['error']:.3g}, {e['time_s']:.3g} s, {e['peak_rss_gb']:.3g} GB)"
            )
        print(
            "scene: "
            + " ".join(
                f"--{k.replace('_', '-')} {v}"
                for k, v in adv["config"].items()
                if k in ("n", "kernel", "h_over_dx", "wall_method", "wall_velocity", "mode")
            )
        )
    if scene_out is not None:
        print(f"wrote {scene_out}", file=sys.stderr)
    return 0


def _inf(x):
    return str(x)
