"""The ``rotordrop`` console command (see docs/cli.md and the CLI contract).

Each sub-command lives in its own module under ``rotordrop.commands`` with two functions:
``add_parser(subparsers)`` declares its options and ``run(args) -> int`` does the work.
Exit status: 0 success, 2 bad input (one line naming the file and what is wrong), 1 failure.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys
import warnings

from .errors import InputError
from .records import RecordWarning

COMMAND_MODULES = (
    "build_fmus",
    "simulate",
    "severity",
    "compare",
    "diagnose",
    "model",
    "history",
    "demo",
    "sweep",
    "rig",
    "import_record",
)


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's usage errors are bad input too: exit 2, one line
        self.exit(2, f"rotordrop: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="rotordrop", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMAND_MODULES:
        importlib.import_module(f"rotordrop.commands.{name}").add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if getattr(args, "scheduler", None) and args.command != "sweep":
        os.environ["ROTORDROP_SCHEDULER"] = args.scheduler   # simulation pools go to dask
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _one_line_warnings(args.command, warnings.showwarning)
            return int(args.run(args) or 0)
    except InputError as err:
        print(f"rotordrop {args.command}: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"rotordrop {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as err:  # noqa: BLE001 - the contract wants status 1 and a short reason
        print(f"rotordrop {args.command}: failed: {type(err).__name__}: {err}", file=sys.stderr)
        if "--debug" in sys.argv:
            raise
        return 1


def _one_line_warnings(command: str, show):
    """A ``warnings.showwarning`` that prints what a user must know about their input
    (`RecordWarning`) as one line, "rotordrop COMMAND: warning: ...", and leaves other
    warnings to ``show``."""
    def showwarning(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, RecordWarning):
            print(f"rotordrop {command}: warning: {message}", file=sys.stderr)
        else:
            show(message, category, filename, lineno, file, line)
    return showwarning


if __name__ == "__main__":
    sys.exit(main())
