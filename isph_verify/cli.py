"""`isph-verify`: one command line, one subcommand per job.

Each subcommand lives in a module with ``add_parser(subparsers)``; the parser's ``func`` runs
the job. Only the module of the subcommand being run is imported (``isph-verify run`` loads no
FEM, report or plotting code). Exit status: 0 success; 2 bad input (one line naming the
parameter, nothing written); 3 numerical failure (non-convergence, divergence: one line with
the residuals); 4 a study finished with failed cases; 1 never (it would be a bug).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

# Our hot paths are sparse (single-threaded) with small dense Krylov updates, where a threaded
# BLAS only adds contention (measured: GMRES 20x slower on a loaded 2-core machine). Must be
# set before numpy is first imported; an explicit user setting wins.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from .errors import InputError, NumericalError  # noqa: E402

# subcommand -> the module whose add_parser defines it (a module may define several)
COMMANDS = {
    "taylor": "isph_verify.verify.taylor_cli",
    "bench": "isph_verify.bench",
    "run": "isph_verify.solver_cli",
    "converge": "isph_verify.solver_cli",
    "plan": "isph_verify.solver_cli",
    "reference": "isph_verify.fem.cli",
    "report": "isph_verify.report.cli",
    "compare": "isph_verify.compare_cli",
    "sweep": "isph_verify.studies.cli",
    "trade": "isph_verify.studies.trade_cli",
    "advise": "isph_verify.studies.trade_cli",
    "atlas": "isph_verify.studies.atlas_cli",
}


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit 2) instead of usage + message."""

    def error(self, message):  # noqa: D401 - argparse API
        self.exit(2, f"{self.prog}: error: {message[:200]}\n")


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser; with ``only``, just that subcommand's module is imported."""
    parser = _Parser(prog="isph-verify", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    modules = [COMMANDS[only]] if only in COMMANDS else list(dict.fromkeys(COMMANDS.values()))
    for module in modules:
        importlib.import_module(module).add_parser(sub)
    if only in COMMANDS:  # the others are listed (so `isph-verify X --help` still parses)
        known = set(sub.choices)
        for name in COMMANDS:
            if name not in known:
                sub.add_parser(name, help=f"(see `isph-verify {name} --help`)")
    return parser


def _command(argv) -> str | None:
    for a in argv:
        if not a.startswith("-"):
            return a
    return None


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else [str(a) for a in argv]
    args = build_parser(_command(argv)).parse_args(argv)
    try:
        from .threads import available

        available()  # a bad ISPH_VERIFY_THREADS is refused before any work
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"isph-verify {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except NumericalError as exc:
        print(f"isph-verify {args.command}: numerical failure: {exc}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print("isph-verify: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader of stdout has gone (``| head``): what it read is all it wanted. Point
        # stdout at /dev/null so the interpreter's final flush does not raise again.
        _silence_stdout()
        return 0


def _silence_stdout() -> None:
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
