"""`isph-verify bench`: speed and memory of the hot paths, written as JSON.

Performance targets are checked here, never by timing assertions in the test suite; the cases
and the fresh-process runner are in ``isph_verify.benchmarking``. By default the rows of the
performance table (whole-process commands, as a user runs them) with each one's limit
estimate; ``--compare REV`` runs every case for this checkout and git revision REV side by
side, interleaved in fresh processes, and reports the ratio.
"""

from __future__ import annotations

from .benchmarking import CASES, _load_cases, run_beside_rate
from .errors import InputError, NumericalError
from .provenance import provenance, write_json


def add_parser(sub):
    p = sub.add_parser("bench", help="benchmarks (wall time, peak memory, problem size) as JSON")
    p.add_argument(
        "cases",
        nargs="*",
        help="case names (default: the performance table's rows); --list shows them",
    )
    p.add_argument("--list", action="store_true", help="list the cases and their targets")
    p.add_argument("--out", default="bench.json", help="JSON output file (default bench.json)")
    p.add_argument(
        "--compare",
        metavar="REV",
        default=None,
        help="also run every case for git revision REV (a temporary worktree, its "
        "own code), interleaved, and report this / REV wall-time ratios",
    )
    p.add_argument(
        "--repeat",
        type=int,
        default=1,
        help="runs per case (and side, with --compare), the fastest kept (1..20); a case "
        "relative to an import is run beside as many imports",
    )
    p.set_defaults(func=run)


def _table():
    from .benchcases import TABLE

    return list(TABLE)


def _fmt(rec: dict) -> str:
    if "error" in rec:
        return f"error: {rec['error']}"
    verdict = "ok" if rec["meets_target"] else "MISSED"
    lim = rec.get("limit")
    lim_s = f"limit {lim['limit_s']:6.2f} s ({rec['wall_over_limit']:4.1f}x)" if lim else ""
    if lim and "floor_s" in lim:  # the measured floor of the algorithm (benchcases)
        lim_s += f" floor {lim['floor_s']:.2f} s"
    rel = rec.get("target_rel")
    rel_s = f" {rec['wall_s'] / rel['base_s']:.2f}x {rel['of']}" if rel else ""
    return f"{rec['wall_s']:8.2f} s {rec['peak_rss_gb']:6.2f} GB  {lim_s:28s} {verdict}{rel_s}"


def run(args) -> int:
    from .benchmarking import compare, machine_rates, relative_targets
    from .provenance import validate_output

    _load_cases()
    if args.list:
        for c in CASES.values():
            if c.name.startswith("steady_n"):  # parts of steady_scaling
                continue
            tgt = ", ".join(
                t
                for t in (
                    c.target_s and f"<= {c.target_s:g} s",
                    c.target_gb and f"<= {c.target_gb:g} GB",
                    c.target_rel and f"<= {c.target_rel[1]:g} x {c.target_rel[0]}",
                )
                if t
            )
            print(f"{c.name:22s} {tgt:34s} {c.about}")
        return 0
    if not 1 <= args.repeat <= 20:
        raise InputError(f"--repeat: {args.repeat} is outside 1..20")
    validate_output(args.out, ".json")
    names = args.cases or _table()
    unknown = [n for n in names if n not in CASES]
    if unknown:
        raise InputError(f"cases: unknown case {unknown[0][:80]!r}; valid: {', '.join(CASES)}")
    if args.compare is not None:
        result = compare(args.compare, names, repeat=args.repeat)
        write_json(args.out, {**result, **provenance()})
        return 0
    rates = machine_rates()
    print("rates: " + ", ".join(f"{k} {v:.3g}" for k, v in rates.items()), flush=True)
    records = []
    for n in names:
        rec = run_beside_rate(n, rates, args.repeat)
        records.append(rec)
        relative_targets(records, rates)
        print(f"{n:22s} {_fmt(rec)}", flush=True)
    write_json(args.out, {"cases": records, "rates": rates, **provenance()})
    # a missed target is a finding recorded in the JSON (exit 0); a case that could not run
    # is a failure of the benchmark (exit 3, one line); exit 1 is never used
    failed = [r["case"] for r in records if "error" in r]
    if failed:
        raise NumericalError(
            f"bench: case {failed[0]} failed ({len(failed)} of {len(records)}); see {args.out}"
        )
    return 0
