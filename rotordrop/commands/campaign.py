"""``rotordrop campaign diagnose | calibrate | validate``: many drops of one machine.

    rotordrop campaign diagnose CAMPAIGN.toml | RECORD.toml... [--model MODEL.toml] --json OUT
    rotordrop campaign calibrate MODEL.toml CAMPAIGN.toml | RECORD.toml... [--effect NAME]...
                                 [--parameter KEY]... --out FITTED.toml [--json OUT]
    rotordrop campaign validate FITTED.toml CAMPAIGN.toml | RECORD.toml... --json OUT [--report DIR]
    rotordrop campaign example DIR      # the shipped campaign C01-C04, ready to run

A campaign is a ``rotordrop-campaign/1`` file or the records themselves (docs/campaigns.md).
``calibrate`` writes the fitted model, its calibration (FITTED.calibration.json: the
parameters' covariance, what ``rotordrop predict`` propagates) and one history entry
before and after per drop (FITTED.history.json).
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from ..campaign.calibrate import JointFitOptions, calibrate_campaign, evaluators_for
from ..prediction.calibration_file import calibration_path, read_calibration, write_calibration
from ..campaign.campaign_file import campaign_from_paths
from ..campaign.diagnose import diagnose_campaign
from ..campaign.forms import campaign_form_lines
from ..campaign.validate import headline_rows, validate_campaign
from ..errors import InputError
from ..fitting.assessment import assess
from ..interrupt import uninterrupted
from ..parameter_units import fitted_line, units_map
from ..fitting.failure_instant import offset_line, offset_report
from ..model_file import read_model, write_model
from ..output.page_kit import check_page_folder
from ..output.validation_page import write_validation_page
from ..progress import progress, say
from .common import (add_plugin_option, add_policy_option, add_system_option, add_workers_option, load_plugins,
                     policy_of, system_fmus_of, write_json)
from .model import record_history


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("campaign", help="diagnose, calibrate and validate a model on many drops")
    actions = parser.add_subparsers(dest="action", required=True)

    diag = actions.add_parser("diagnose", help="diagnose every drop, fit what they name jointly, check it holds")
    diag.add_argument("sources", nargs="+", type=Path, help="a campaign TOML, or the drop records")
    diag.add_argument("--model", type=Path, default=None, help="model to start from (default: the campaign's)")
    diag.add_argument("--json", type=Path, required=True, help="where to write the campaign diagnosis JSON")
    add_policy_option(diag)
    _common(diag, run_diagnose)

    cal = actions.add_parser("calibrate", help="fit a model's shared parameters to all drops at once")
    cal.add_argument("model", type=Path, help="model TOML to start from")
    cal.add_argument("sources", nargs="+", type=Path, help="a campaign TOML, or the drop records")
    cal.add_argument("--effect", action="append", default=[], metavar="NAME",
                     help="effect to fit (repeatable; default: the campaign's [shared] effects)")
    cal.add_argument("--parameter", action="append", default=[], metavar="KEY", help="rig parameter to fit")
    cal.add_argument("--ratio", type=float, default=5.0, help="rig parameters stay within x/÷ this (default 5)")
    cal.add_argument("--max-evaluations", type=int, default=12, help="least-squares evaluations (default 12)")
    cal.add_argument("--out", type=Path, required=True, help="where to write the fitted model TOML")
    cal.add_argument("--json", type=Path, default=None, help="also write the calibration as JSON")
    _common(cal, run_calibrate)

    val = actions.add_parser("validate", help="hold each drop out, predict it from the others (V&V 20 table)")
    val.add_argument("model", type=Path, help="the campaign's fitted model TOML (with its .calibration.json)")
    val.add_argument("sources", nargs="+", type=Path, help="a campaign TOML, or the drop records")
    val.add_argument("--json", type=Path, required=True, help="where to write the validation JSON")
    val.add_argument("--report", type=Path, default=None, help="folder for validation.html")
    _common(val, run_validate)

    example = actions.add_parser("example", help="write the shipped example campaign (C01-C04) into a folder")
    example.add_argument("out", type=Path, help="folder to write campaign.toml, baseline.toml and the records into")
    example.set_defaults(run=run_example)


def _common(parser, run) -> None:
    add_plugin_option(parser)
    add_workers_option(parser)
    add_system_option(parser)
    parser.set_defaults(run=run)


def _campaign(args, model_path):
    load_plugins(args)
    model = read_model(model_path) if model_path is not None else None
    return campaign_from_paths(args.sources, model)


def run_diagnose(args) -> int:
    policy = policy_of(args)
    campaign = _campaign(args, args.model)
    _check_output(args.json, ".json")
    with system_fmus_of(args) as fmu_paths, progress("campaign diagnose"):
        result = diagnose_campaign(campaign, workers=args.workers, progress=True, log=say, fmu_paths=fmu_paths,
                                   policy=policy)
    write_json(result.to_json(), args.json)
    verdict = ", ".join(result.missing_effects + result.recalibrate) or "nothing missing"
    print(f"{campaign.name}: {verdict}" + ("; unexplained by the shared model" if result.unexplained else ""))
    for row in result.drops:
        print(f"  {row['record']}: alone {', '.join(row['missing_effects'] + row['recalibrate']) or '-'}"
              + (f"; joint model whitened {row['joint_whitened']:.3g}" if "joint_whitened" in row else ""))
    for name in result.inconsistent:
        print(f"  inconsistent across drops: {name} (the model's form, not its parameters, is in question)")
    for line in campaign_form_lines(result.form):
        print(f"  {line}")
    print(f"  written {args.json}")
    return 0


def run_calibrate(args) -> int:
    _check_output(args.out, ".toml")
    if args.json is not None:
        _check_output(args.json, ".json")
    if args.ratio <= 1.0:
        raise InputError(f"--ratio must be > 1, got {args.ratio}")
    campaign = _campaign(args, args.model)
    with system_fmus_of(args) as fmu_paths, progress("campaign calibrate"):
        evaluators = evaluators_for(campaign, args.workers, fmu_paths=fmu_paths)
        fit = calibrate_campaign(campaign, args.effect, args.parameter, evaluators=evaluators,
                                 options=JointFitOptions(ratio=args.ratio, max_nfev=args.max_evaluations,
                                                         progress=True))
        fitted = replace(fit.model, name=args.out.stem, base_dir=str(args.out.parent))
        # both at the drop's failure instant as the campaign fitted it: a nuisance of the record;
        # assessed first (they simulate), then written
        assessed = [[(assess(record, m, evaluator, offset=drop["t_fail_offset"]).compared(), source)
                     for m, source in ((campaign.model, "campaign calibrate: start"),
                                       (fitted, "campaign calibrate: fitted"))]
                    for record, evaluator, drop in zip(campaign.records, evaluators, fit.drops)]
    with uninterrupted():   # the fitted model, its calibration, history and JSON: all of them or none
        write_model(fitted, args.out)
        write_calibration(fit.calibration_file(), args.out)
        for entries in assessed:
            record_history(args.model, args.out, entries, intervals=fit.intervals)
        if args.json is not None:
            write_json({"campaign": campaign.name, "parameters": fit.values, "units": units_map(fit.values),
                        "intervals": fit.intervals, "drops": fit.drops, "whitened_error": fit.whitened,
                        "simulations": fit.simulations}, args.json)
    _print_fit(campaign, fit, args.out)
    return 0


def run_validate(args) -> int:
    _check_output(args.json, ".json")
    if args.report is not None:
        check_page_folder(args.report, "--report")
    calibration = read_calibration(args.model)
    if calibration is None:
        raise InputError(f"{calibration_path(args.model)}: not found; validate a model written by "
                         "'rotordrop campaign calibrate'")
    campaign = _campaign(args, args.model)
    if len(campaign.records) < 2:
        raise InputError(f"{campaign.source or campaign.name}: a leave-one-out validation needs at least two drops")
    with system_fmus_of(args) as fmu_paths, progress("campaign validate"):
        result = validate_campaign(campaign, calibration, workers=args.workers, progress=True,
                                   log=say, fmu_paths=fmu_paths)
    data = result.to_json()
    calibration.model_form = {k: v for k, v in result.model_form.items()}
    with uninterrupted():   # the validation and the allowance it writes into the calibration
        write_json(data, args.json)
        written = write_calibration(calibration, args.model)
    if args.report is not None:   # a view of the JSON (seconds of plotting): written after it, atomically
        print(f"  written {write_validation_page(data, args.report)}")
    print(f"{campaign.name}: coverage " + ", ".join(f"{k} {v:.0%}" for k, v in result.coverage.items()))
    for line in headline_rows(result):
        print(line)
    print(f"  written {args.json}; the model-form allowance written into {written}")
    return 0


def run_example(args) -> int:
    from ..campaign.example import MODEL_FILE, RECORDS, write_example   # light, but only this action needs it
    path = write_example(args.out)
    print(f"written {path} ({len(RECORDS)} drops: {', '.join(RECORDS)}, beside it) and {path.parent / MODEL_FILE}")
    print(f"  rotordrop campaign calibrate {path.parent / MODEL_FILE} {path} --effect contact_friction "
          "--effect side_load --out fitted.toml")
    return 0


def _print_fit(campaign, fit, out: Path) -> None:
    print(f"{campaign.name}: {len(fit.drops)} drops, whitened {fit.whitened:.3g} ({fit.simulations} simulations)")
    for name, values in fit.values.items():
        print(f"  {fitted_line(name, values, fit.intervals.get(name))}")
    for drop in fit.drops:
        report = offset_report(drop["t_fail_offset"], drop["t_fail_offset_interval"], drop["t_fail"])
        print(f"  {drop['record']}: error {drop['error_before']:.4g} -> {drop['error']:.4g} "
              f"(whitened {drop['whitened_before']:.3g} -> {drop['whitened']:.3g}); {offset_line(report)}")
    print(f"  written {out} (and {out.stem}.calibration.json, {out.stem}.history.json)")


def _check_output(path: Path, suffix: str) -> None:
    if path.suffix != suffix:
        raise InputError(f"{path}: must be a {suffix} path")
    if not path.parent.exists():
        raise InputError(f"{path}: the output folder {path.parent} does not exist")
