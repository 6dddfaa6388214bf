"""The ``rotordrop`` console command (see docs/cli.md and the CLI contract).

Each sub-command lives in its own module under ``rotordrop.commands`` with two functions:
``add_parser(subparsers)`` declares its options and ``run(args) -> int`` does the work.
Exit status: 0 success, 2 bad input (one line naming the file and what is wrong), 1 failure,
130 Ctrl-C (one line; the workers stopped, nothing half-written: ``rotordrop.interrupt``).

Only the sub-command that runs is imported (with what it needs: scipy, fmpy, dask...);
the others are listed from ``SUMMARIES``, so ``rotordrop --help`` starts at once
(tests/test_cli_startup.py holds the contract of what it imports).
"""
from __future__ import annotations

import argparse
import atexit
import importlib
import os
import sys
import warnings

from .errors import InputError
from .interrupt import EXIT_STATUS, after_interrupt, handling_interrupts, interrupted, named, say_interrupted

# One BLAS thread unless the environment asks for more, set before numpy is imported: the
# command's own matrices are small (its workers run one thread each already,
# workers.cluster.SINGLE_THREAD_ENV; a threaded BLAS in the main process cost 5x under load,
# docs/masters.md), and OpenBLAS starting its threads is ~55 ms of numpy's import, an eighth
# of a whole `rotordrop simulate` (issue 33, docs/masters.md "Start-up").
for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")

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
    "campaign",
    "predict",
    "life",
)

# module -> (sub-command, one-line help) for the listing; a module not here is imported to list it
SUMMARIES = {
    "build_fmus": ("build-fmus", "build the three FMUs and the SSP of the drop system"),
    "simulate": ("simulate", "co-simulate a drop with the FMUs and write a drop record"),
    "severity": ("severity", "severity indicators (D_val, V_val, kinetic energy, impulses) of a drop record"),
    "compare": ("compare", "compare a drop record with a model's simulation of it"),
    "diagnose": ("diagnose", "name what a model lacks to explain a drop record"),
    "model": ("model", "edit a model file or calibrate it against a record"),
    "history": ("history", "print (and plot) a model's error history"),
    "demo": ("demo", "the whole validation story on the shipped demo record"),
    "sweep": ("sweep", "run many drops (grid / Monte Carlo) on dask into a resumable store"),
    "rig": ("rig", "check a rig file and show its rotor"),
    "import_record": ("import", "write a drop record from a DAQ file (CSV, HDF5, TDMS, .mat)"),   # rotordrop import (its own branch)
    "campaign": ("campaign", "diagnose, calibrate and validate a model on many drops"),
    "predict": ("predict", "severity indicators a model predicts, with 95 %% bands"),
    "life": ("life", "a backup bearing's drops: what wears, and when it crosses a limit"),
}


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's usage errors are bad input too: exit 2, one line
        self.exit(2, f"rotordrop: {message}\n")


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The parser for the command line ``argv``: every sub-command listed, the options
    declared (and its module imported) of the one ``argv`` names only; without ``argv``,
    of all of them."""
    parser = _Parser(prog="rotordrop", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    chosen = None if argv is None else next((word for word in argv if not word.startswith("-")), "")
    for module in COMMAND_MODULES:
        command, summary = SUMMARIES.get(module, (None, None))
        if chosen is None or command is None or command == chosen:
            importlib.import_module(f"rotordrop.commands.{module}").add_parser(sub)
        else:
            sub.add_parser(command, help=summary, add_help=False)   # listed; never parses (not chosen)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        status = _main(argv)
    except KeyboardInterrupt:   # one that lands while the first is reported: still 130, no traceback
        status = EXIT_STATUS
    # dask's clusters close in the interpreter's own exit (their handlers, run early,
    # print the scheduler's tracebacks): an interrupted dask run exits the usual way
    if argv is None and status == EXIT_STATUS and interrupted() and "distributed" not in sys.modules:
        _exit_now()
    return status


def _exit_now() -> None:
    """End an interrupted process once its exit handlers ran (the dask cluster closed, the
    pools' threads joined), without the interpreter's teardown: a simulation thread or a
    C callback caught mid-step by the Ctrl-C could touch Python while it is torn down
    ("Fatal Python error ... finalizing", measured once in 20 Ctrl-C of `predict`).
    Every output is written atomically or in a block a Ctrl-C cannot cut, so nothing is
    lost."""
    try:
        atexit._run_exitfuncs()
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        os._exit(EXIT_STATUS)


def _main(argv: list[str] | None) -> int:
    exiting = argv is None   # the process's own command line: it exits when this returns
    argv = sys.argv[1:] if argv is None else list(argv)
    args = None
    try:
        with handling_interrupts(exiting):   # from the start: a Ctrl-C while the command's modules load too
            args = build_parser(argv).parse_args(argv)
            action = getattr(args, "action", None)   # campaign calibrate, model add-effect...
            named(f"rotordrop {args.command}{f' {action}' if action else ''}")
            return _run(args)
    except KeyboardInterrupt:
        shown = sys.modules.get("rotordrop.progress")   # loaded: a bar no `with` closed is cleared first
        if shown is not None:
            shown.clear_all()
        say_interrupted()
        return EXIT_STATUS
    finally:
        after_interrupt(exiting)   # after a Ctrl-C (the sweep says so itself): no second one mid-exit


def _run(args) -> int:
    if getattr(args, "scheduler", None) and args.command != "sweep":
        os.environ["ROTORDROP_SCHEDULER"] = args.scheduler   # simulation pools go to dask
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _one_line_warnings(args.command, warnings.showwarning)
            return int(args.run(args) or 0)
    except InputError as err:
        print(f"rotordrop {args.command}: {err}", file=sys.stderr)
        return 2
    except Exception as err:  # noqa: BLE001 - the contract wants status 1 and a short reason
        if interrupted():   # what a Ctrl-C broke on its way out (a killed pool): still the Ctrl-C
            raise KeyboardInterrupt from None
        print(f"rotordrop {args.command}: failed: {type(err).__name__}: {err}", file=sys.stderr)
        if "--debug" in sys.argv:
            raise
        return 1


def _one_line_warnings(command: str, show):
    """A ``warnings.showwarning`` that prints what a user must know about their input
    (`RecordWarning`) as one line, "rotordrop COMMAND: warning: ...", and leaves other
    warnings to ``show``."""
    def showwarning(message, category, filename, lineno, file=None, line=None):
        from .records import RecordWarning   # here: the records (and scipy.io) only when a warning shows
        if issubclass(category, RecordWarning):
            print(f"rotordrop {command}: warning: {message}", file=sys.stderr)
        else:
            show(message, category, filename, lineno, file, line)
    return showwarning


if __name__ == "__main__":
    sys.exit(main())
