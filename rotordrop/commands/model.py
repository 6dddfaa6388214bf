"""``rotordrop model add-effect | remove-effect | show | calibrate``: edit and fit model files.

    rotordrop model add-effect MODEL.toml NAME [key=value ...] [--plugin FILE.py]
    rotordrop model remove-effect MODEL.toml NAME
    rotordrop model show MODEL.toml
    rotordrop model calibrate MODEL.toml RECORD.toml [--effect NAME] [--parameter KEY]...
                              [--ratio 5] [--system DROP.ssp] --out FITTED.toml

``add-effect`` creates MODEL.toml from the rig's baseline model if it does not exist.
``calibrate`` fits the effect's parameters and the chosen rig parameters through the
co-simulation (bounded least squares, docs/diagnosis.md), writes the fitted model
atomically and appends the comparisons before and after to the fitted model's history
(FITTED.history.json, continuing MODEL's history).  ``--system DROP.ssp`` simulates with
that SSP's FMUs (e.g. the native bearings and AMBs).
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path


from ..prediction.calibration_file import single_record_calibration, write_calibration
from ..effects import get_effect
from ..errors import InputError
from ..interrupt import uninterrupted
from ..fitting.calibrate import calibrate
from ..fitting.assessment import assess
from ..fitting.evaluator import EVALUATION_MAX_STEP, Evaluator
from ..fitting.failure_instant import offset_line, with_joint_interval
from ..model_file import ModelSpec, read_model, write_model
from ..parameter_units import fitted_line
from ..output.history import add_entry, read_history, write_history
from ..progress import progress
from ..records import read_record
from .common import add_plugin_option, add_system_option, add_workers_option, load_plugins, system_fmus_of


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("model", help="edit a model file or calibrate it against a record")
    actions = parser.add_subparsers(dest="action", required=True)

    add = actions.add_parser("add-effect", help="switch a catalog effect on in a model file")
    add.add_argument("model", type=Path, help="model TOML (created from the baseline if missing)")
    add.add_argument("name", help="effect name (see docs/effects.md)")
    add.add_argument("values", nargs="*", metavar="key=value", help="effect parameter values (SI units)")
    add.add_argument("--rig", default="reference", help="rig of a new model file (default: reference)")
    add_plugin_option(add)
    add.set_defaults(run=run_add)

    remove = actions.add_parser("remove-effect", help="switch an effect off in a model file")
    remove.add_argument("model", type=Path)
    remove.add_argument("name")
    add_plugin_option(remove)
    remove.set_defaults(run=run_remove)

    show = actions.add_parser("show", help="print a model file's description")
    show.add_argument("model", type=Path)
    add_plugin_option(show)
    show.set_defaults(run=run_show)

    cal = actions.add_parser("calibrate", help="fit effect and rig parameters of a model to a drop record")
    cal.add_argument("model", type=Path, help="model TOML to start from")
    cal.add_argument("record", type=Path, help="the drop record's NAME.toml")
    cal.add_argument("--effect", default=None, help="effect whose parameters to fit (switched on if missing)")
    cal.add_argument("--parameter", action="append", default=[], metavar="KEY",
                     help="rig parameter to fit (repeatable), e.g. contact_stiffness")
    cal.add_argument("--ratio", type=float, default=5.0, help="rig parameters stay within x/÷ this (default 5)")
    cal.add_argument("--max-evaluations", type=int, default=12, help="least-squares evaluations (default 12)")
    cal.add_argument("--out", type=Path, required=True, help="where to write the fitted model TOML")
    add_plugin_option(cal)
    add_workers_option(cal)
    add_system_option(cal)
    cal.set_defaults(run=run_calibrate)


def parse_values(items: list[str]) -> dict:
    values = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise InputError(f"expected key=value, got {item!r}")
        try:
            values[key.strip()] = float(text)
        except ValueError:
            raise InputError(f"{key.strip()} = {text!r} is not a number") from None
    return values


def _read_or_baseline(path: Path, rig: str):
    if path.exists():
        return read_model(path)
    if not path.parent.exists():
        raise InputError(f"{path}: the folder {path.parent} does not exist")
    model = ModelSpec(rig=rig, name=path.stem, base_dir=str(path.parent))
    model.load_rig()
    return model


def run_add(args) -> int:
    load_plugins(args)
    model = _read_or_baseline(args.model, args.rig)
    try:
        model = model.with_effect(args.name, parse_values(args.values))
    except InputError as err:
        raise InputError(f"{args.model}: {err}") from None
    write_model(model, args.model)
    print(f"{args.model}: {model.describe()}")
    return 0


def run_remove(args) -> int:
    load_plugins(args)
    model = read_model(args.model)
    get_effect(args.name)
    if not model.has_effect(args.name):
        raise InputError(f"{args.model}: the model has no effect {args.name!r}")
    model = model.without_effect(args.name)
    write_model(model, args.model)
    print(f"{args.model}: {model.describe()}")
    return 0


def run_show(args) -> int:
    load_plugins(args)
    print(f"{args.model}: {read_model(args.model).describe()}")
    return 0


def run_calibrate(args) -> int:
    if args.out.suffix != ".toml":
        raise InputError(f"{args.out}: the fitted model must be a .toml path")
    if not args.out.parent.exists():
        raise InputError(f"{args.out}: the output folder {args.out.parent} does not exist")
    if args.ratio <= 1.0:
        raise InputError(f"--ratio must be > 1, got {args.ratio}")
    load_plugins(args)
    model = read_model(args.model)
    record = read_record(args.record)
    with system_fmus_of(args) as fmu_paths:
        fit, before, after = _fit_and_record(args, model, record, fmu_paths)
    print(f"{record.name}: calibrated in {fit.simulations} simulations")
    print(f"  start:  {before.line()}")
    print(f"  fitted: {after.line()}")
    for name, values in fit.values.items():
        print(f"  {fitted_line(name, values, fit.intervals.get(name))}")
    print(f"  {offset_line(with_joint_interval(after.t_fail_offset, fit.t_fail_offset_interval))}")
    print(f"  written {args.out}")
    return 0


def _fit_and_record(args, model, record, fmu_paths):
    """Calibrate ``model`` to ``record`` simulating with ``fmu_paths`` (None: the Python
    FMUs), write the fitted model and its history; return the Calibration and the
    assessments of the start and the fitted model (``fitting.assessment``: what
    ``rotordrop compare`` of each says)."""
    with progress(f"calibration to {record.name}"):
        evaluator = Evaluator(record, workers=args.workers, fmu_paths=fmu_paths, max_step=EVALUATION_MAX_STEP)
        fit = calibrate(record, model, effect=args.effect, parameters=args.parameter, ratio=args.ratio,
                        max_nfev=args.max_evaluations, evaluator=evaluator)
        fitted = replace(fit.model, name=args.out.stem, base_dir=str(args.out.parent))
        # assessed first (they simulate; still inside the --system block), then written
        before, after = (assess(record, m, evaluator.sibling()).compared() for m in (model, fitted))
    with uninterrupted():   # the fitted model, its calibration and history: all of them or none
        write_model(fitted, args.out)
        write_calibration(single_record_calibration(fit, record), args.out)   # what `rotordrop predict` propagates
        record_history(args.model, args.out, [(before, "calibrate: start"), (after, "calibrate: fitted")],
                       intervals=fit.intervals)
    return fit, before, after


def record_history(model_path: Path, out_path: Path, assessments, intervals=None) -> list[dict]:
    """Append ``assessments`` ((``fitting.assessment.Assessment``, source) pairs, computed
    first: they simulate) to out_path's history, which continues model_path's (a
    calibrated model keeps the lineage of its start); ``intervals`` (the fit's 95 %
    intervals) go with the last entry."""
    if Path(out_path).resolve() != Path(model_path).resolve() and not read_history(out_path):
        write_history(out_path, read_history(model_path))
    added = []
    for k, (assessment, source) in enumerate(assessments):
        added.append(add_entry(out_path, assessment.comparison, source=source, model=assessment.model,
                               intervals=intervals if k == len(assessments) - 1 else None))
    return added
