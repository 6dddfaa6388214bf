"""``rotordrop compare RECORD.toml [--map MAP.toml] [--model MODEL.toml] [--effect ...] [--window 0.005]
[--plugin FILE.py]... [--system DROP.ssp] [--report DIR [--diagnosis DIAG.json]] --json OUT.json``

Simulates the record's scenario with the model (default: the rig's baseline model, every
catalog effect off), compares it with the record and writes the comparison as JSON (CLI
contract; docs/compare.md).  ``--report DIR`` adds DIR/report.html, with the floor (what a
correct model would still leave, docs/diagnosis.md) drawn under the error per window;
``--diagnosis DIAG.json`` draws there the law that diagnosis's forms tier proposed against
the catalog's (docs/forms.md).
``--system DROP.ssp`` simulates with that SSP's FMUs (e.g. the native bearings and AMBs).
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from ..analysis.compare import default_model
from ..analysis.severity import DEFAULT_WINDOW
from ..errors import InputError
from ..fitting.assessment import assess, new_evaluator
from ..fitting.failure_instant import offset_line
from ..model_file import read_model
from ..output.history import add_entry, for_record, read_history
from ..records import read_record
from .common import (add_map_option, add_plugin_option, add_system_option, add_workers_option, load_plugins,
                     parse_effect, system_fmus_of, write_json)


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("compare", help="compare a drop record with a model's simulation of it")
    parser.add_argument("record", type=Path, help="the drop record's NAME.toml, or a DAQ file with --map")
    add_map_option(parser)
    parser.add_argument("--model", default=None, help="model TOML (default: the record rig's baseline model)")
    add_plugin_option(parser)
    parser.add_argument("--effect", action="append", default=[], metavar="NAME:key=value,...",
                        help="switch on a catalog effect in the model, e.g. contact_friction:mu=0.15 (repeatable)")
    parser.add_argument("--window", type=float, default=DEFAULT_WINDOW,
                        help="duration of the comparison windows, s (default 0.005)")
    add_workers_option(parser)
    add_system_option(parser)
    parser.add_argument("--t-fail-offset", default="fit", metavar="fit|SECONDS",
                        help="the physical failure instant relative to the record's t_fail: 'fit' (default) "
                             "measures it on the fall and fits it, with its 95 %% interval; a number trusts it")
    parser.add_argument("--report", type=Path, default=None, help="folder for an HTML report (report.html)")
    parser.add_argument("--diagnosis", type=Path, default=None, metavar="DIAG.json",
                        help="with --report: draw the law this diagnosis's (or campaign diagnosis's) forms tier "
                             "proposed against the catalog's (docs/forms.md)")
    parser.add_argument("--json", dest="json_out", type=Path, required=True, help="where to write the JSON result")
    parser.set_defaults(run=run)


def _model(args, record):
    model = read_model(args.model) if args.model else default_model(record)
    for text in args.effect:
        name, values = parse_effect(text)
        model = model.with_effect(name, values)
    if args.effect and not args.model:
        model = replace(model, name="baseline+effects")
    return model


def _offset(text: str) -> float | None:
    """--t-fail-offset: None for 'fit', else the offset in s."""
    if text == "fit":
        return None
    try:
        return float(text)
    except ValueError:
        raise InputError(f"--t-fail-offset must be 'fit' or a number of seconds, got {text!r}") from None


def _assessment(args, record, model, fmu_paths):
    """``record`` against ``model`` simulated with ``fmu_paths`` (None: the Python FMUs),
    at the failure instant fitted to the record (or the one given): the one path every
    command reports by (``fitting.assessment``)."""
    evaluator = new_evaluator(record, window=args.window, fmu_paths=fmu_paths, workers=args.workers)
    return assess(record, model, evaluator, offset=_offset(args.t_fail_offset))


def run(args) -> int:
    if not args.json_out.parent.exists():   # fail before a simulation of several seconds
        raise InputError(f"{args.json_out}: the output folder {args.json_out.parent} does not exist")
    if args.report is not None and args.report.exists() and not args.report.is_dir():
        raise InputError(f"{args.report}: --report must be a folder, this is a file")
    if args.diagnosis is not None and args.report is None:
        raise InputError(f"{args.diagnosis}: --diagnosis is drawn in the report: give --report DIR too")
    diagnosis = None
    if args.diagnosis is not None:     # checked before any simulation
        from ..output.law_section import read_diagnosis   # heavy (matplotlib): only when a report is asked for
        diagnosis = read_diagnosis(args.diagnosis)
    load_plugins(args)
    record = read_record(args.record, args.column_map)
    model = _model(args, record)
    _offset(args.t_fail_offset)        # a bad value: refused before any simulation
    with system_fmus_of(args) as fmu_paths:
        assessment = _assessment(args, record, model, fmu_paths)
    comparison = assessment.comparison
    write_json(comparison.to_json(), args.json_out)
    history = None
    if args.model:   # every comparison against a model file is kept beside it
        add_entry(args.model, comparison, source="compare", model=model)
        history = for_record(read_history(args.model), record.name)
    print(f"{record.name} vs {model.describe()}: {assessment.line()}")
    if comparison.t_fail_offset is not None:
        print(f"  {offset_line(comparison.t_fail_offset)}")
    worst_phase = comparison.worst_phase()
    if worst_phase:
        print(f"  worst phase: {worst_phase[0]} (error {worst_phase[1]:.3g})")
    worst = comparison.worst_window()
    if worst:
        print(f"  worst window: {worst['t0']:.4f}-{worst['t1']:.4f} s, {worst['phase']} (error {worst['error']:.3g})")
    if args.report is not None:
        from ..output.report import write_report   # heavy (matplotlib): only when a report is asked for
        page = write_report(comparison, args.report, history=history, diagnosis=diagnosis)
        print(f"  report: {page}")
    print(f"  written {args.json_out}")
    return 0
