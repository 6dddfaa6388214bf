"""``rotordrop history MODEL.toml [--record R] [--add RECORD.toml] [--plot OUT.png]
[--report DIR]``

Prints the model's history (MODEL.history.json): the error overall and per phase of each
model version against each record.  ``--add`` compares the model with a record first and
appends the comparison; ``--plot`` writes the error-per-version plot as a PNG;
``--report DIR`` writes the comparison report of the model against ``--record`` (a
record TOML) with the history section.
"""
from __future__ import annotations

from pathlib import Path

from ..analysis.compare import compare
from ..errors import InputError
from ..model_file import read_model
from ..output.history import add_entry, for_record, history_path, latest_per_version, plot_history_png, read_history, \
    table_lines
from ..records import read_record
from .common import add_plugin_option, load_plugins


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("history", help="print (and plot) a model's error history")
    parser.add_argument("model", type=Path, help="model TOML; its history is MODEL.history.json beside it")
    parser.add_argument("--record", default=None, help="only this record (its name, or its TOML path)")
    parser.add_argument("--add", type=Path, default=None, metavar="RECORD.toml",
                        help="compare the model with this record and append the comparison")
    parser.add_argument("--plot", type=Path, default=None, metavar="OUT.png", help="write the history plot")
    parser.add_argument("--report", type=Path, default=None, metavar="DIR",
                        help="write DIR/report.html: the model against --record, with the history")
    add_plugin_option(parser)
    parser.set_defaults(run=run)


def _record_name(text: str | None) -> str | None:
    if text is None:
        return None
    return Path(text).stem if text.endswith(".toml") else text


def run(args) -> int:
    load_plugins(args)
    if args.report is not None and not (args.record and args.record.endswith(".toml")):
        raise InputError("--report needs --record RECORD.toml (the record to compare the model with)")
    if not args.model.exists():
        raise InputError(f"{args.model}: model file not found")
    if args.add is not None:
        model = read_model(args.model)
        entry = add_entry(args.model, compare(read_record(args.add), model), source="history --add", model=model)
        print(f"added version {entry['version']} against {entry['record']}: error {entry['error']:.4g}")
    entries = for_record(read_history(args.model), _record_name(args.record))
    print(f"history of {args.model} ({history_path(args.model).name}):")
    for line in table_lines(entries):
        print(f"  {line}")
    if args.plot is not None:
        if not entries:
            raise InputError(f"{history_path(args.model)}: no history entries to plot")
        print(f"  plot: {plot_history_png(latest_per_version(entries), args.plot)}")
    if args.report is not None:
        from ..output.report import write_report   # heavy (matplotlib): only when a report is asked for
        comparison = compare(read_record(args.record), read_model(args.model))
        print(f"  report: {write_report(comparison, args.report, history=latest_per_version(entries))}")
    return 0
