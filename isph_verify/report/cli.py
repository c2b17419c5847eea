"""`isph-verify report`: the HTML verification report (see ``isph_verify.report``).

Exit status 0 when the report was written, even if some job failed: a failed job is a finding
shown in its section and counted in the summary (ERROR), and the HTML is the deliverable
(unlike ``sweep``, whose result files are: it exits 4). 2 bad input, nothing written.
"""

from __future__ import annotations

from ..cli_options import add_executor_flags, executor_flags

import sys

from .profiles import PROFILES


def add_parser(sub):
    p = sub.add_parser(
        "report",
        help="build the self-contained HTML verification report",
        description="Run (or reuse from the results cache) every producer of a "
        "profile on the study engine, then render one "
        "self-contained HTML file from their result files.",
    )
    # "test" is a hidden tiny profile for the test suite; argparse choices would list it
    p.add_argument(
        "--profile",
        default="quick",
        help=f"{' or '.join(PROFILES)} (default quick: coarse, < 90 s cold; full: "
        "the paper's resolutions and beyond)",
    )
    p.add_argument(
        "--out", default="reports/index.html", help="HTML output file (default reports/index.html)"
    )
    p.add_argument(
        "--results",
        default=None,
        help="results cache folder (default: results/ beside the output file)",
    )
    p.add_argument("--fresh", action="store_true", help="recompute every result file")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_executor_flags(p)
    p.add_argument(
        "--no-canary",
        action="store_true",
        help="do not recompute one reused result to check the stored ones",
    )
    p.add_argument(
        "--external",
        nargs="+",
        metavar="FILE",
        default=None,
        help="particle files of another SPH code (CSV, NPZ, VTU; as `isph-verify "
        "compare` reads them): adds a section with their errors and orders",
    )
    p.add_argument(
        "--sections",
        default=None,
        metavar="IDS",
        help="comma-separated section ids to render (default all; only the jobs they "
        "read run): operators, paper, grid, speed, stability, scenes, disorder",
    )
    p.set_defaults(func=run)


def run(args) -> int:
    from .build import build_report

    jobs, dask_local, scheduler = executor_flags(args)
    res = build_report(
        args.profile,
        args.out,
        args.results,
        fresh=args.fresh,
        quiet=args.quiet,
        jobs=jobs,
        dask_local=dask_local,
        scheduler=scheduler,
        external=args.external,
        canary=not args.no_canary,
        sections=None if args.sections is None else args.sections.split(","),
    )
    c = res["counts"]
    if res["canary"] and not args.quiet:
        k = res["canary"]
        print(
            f"canary {k['case']}: {k['status']}"
            + (f" ({k['difference'][:100]})" if k["difference"] else ""),
            file=sys.stderr,
        )
    line = (
        f"report ({args.profile}): {c['pass']} checks pass, {c['fail']} fail, "
        f"{c['waiting'] + c['error']} waiting; {res['line']}; {res['seconds']:.1f} s "
        f"-> {res['out']}"
    )
    print(line)
    if res["missing"] and not args.quiet:
        print("  inputs not available: " + ", ".join(sorted(set(res["missing"]))), file=sys.stderr)
    return 0
