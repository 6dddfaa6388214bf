"""``rotordrop predict MODEL --speed0 X [--t-fail T] [--t-end T] [--set effect.param=value]...
[--speeds a,b,c] [--calibration FILE] [--record REC] --json OUT [--report DIR]``

The severity indicators a (calibrated) model predicts for a drop at ``--speed0`` X, each
with its 95 % band stated part by part (docs/predictions.md).  The calibration beside
the model (``MODEL.calibration.json``, written by ``rotordrop campaign calibrate``) gives
the parameter covariance; without one the input part is 0 and the output says so.
``--report DIR`` plots each indicator against speed with its band (at the calibration
drops' speeds and X, or ``--speeds``), the measured drops as points, and the relation of
V_val to the impact forces across the drops.
"""
from __future__ import annotations

import math
from pathlib import Path

from ..campaign.relation import indicator_relation
from ..errors import InputError
from ..interrupt import uninterrupted
from ..model_file import read_model
from ..prediction.calibration_file import read_calibration, read_calibration_file
from ..prediction.dense_curve import DENSE_POINTS, dense_speeds, value_curve
from ..prediction.measured import measured_drops
from ..prediction.plan import METHODS, PredictionOptions
from ..prediction.predict import predict_many
from ..prediction.settings import check_setting, parse_setting
from ..records import read_record
from ..rig import Scenario
from .common import add_plugin_option, add_workers_option, load_plugins, write_json

SHOWN = ("D_val_a.A", "D_val_a.B", "V_val_a.A", "V_val_a.B", "impact_velocity_max", "impulse_max",
         "kinetic_energy_max", "F_peak_max")


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("predict", help="severity indicators a model predicts, with 95 %% bands")
    parser.add_argument("model", type=Path, help="the model TOML (e.g. a calibration's fitted.toml)")
    parser.add_argument("--speed0", type=float, required=True, help="spin speed held until failure, rad/s")
    parser.add_argument("--t-fail", dest="t_fail", type=float, default=None, help="failure instant, s (default: the rig's)")
    parser.add_argument("--t-end", dest="t_end", type=float, default=None, help="end of the drop, s (default: the rig's)")
    parser.add_argument("--set", dest="settings", action="append", default=[], metavar="EFFECT.PARAM=VALUE",
                        help="fix a parameter (rig.KEY=VALUE for a rig parameter); it leaves the covariance")
    parser.add_argument("--speeds", default=None, metavar="A,B,C",
                        help="speeds (rad/s) of the curve on the page (default: the calibration drops' and X)")
    parser.add_argument("--calibration", type=Path, default=None, metavar="MODEL.calibration.json",
                        help="the calibration file (default: the one beside MODEL, if any)")
    parser.add_argument("--record", type=Path, default=None,
                        help="a drop record the prediction at X is compared with (the data part, E = S - D)")
    parser.add_argument("--method", choices=METHODS, default="central",
                        help="the input propagation: central differences along the principal axes (2P "
                             "simulations) or Monte Carlo (--samples)")
    parser.add_argument("--samples", type=int, default=64, help="Monte Carlo draws (default 64)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the draws, nudges and noise")
    parser.add_argument("--json", dest="json_out", type=Path, required=True, help="where to write the JSON")
    parser.add_argument("--report", type=Path, default=None, help="folder for the HTML page")
    parser.add_argument("--dense", type=int, default=DENSE_POINTS, metavar="N",
                        help=f"with --report: the value (no band) at N more speeds between the lowest and highest "
                             f"predicted one, one simulation each (default {DENSE_POINTS}; 0: none)")
    add_plugin_option(parser)
    add_workers_option(parser)
    parser.set_defaults(run=run)


def parse_speeds(text: str) -> list[float]:
    try:
        speeds = [float(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise InputError(f"--speeds {text!r}: expected numbers separated by commas") from None
    if not speeds or not all(math.isfinite(s) and s > 0 for s in speeds):
        raise InputError(f"--speeds {text!r}: expected positive speeds in rad/s (a drop spins: speed0 > 0)")
    return speeds


def check_outputs(args) -> None:
    if args.dense < 0:
        raise InputError(f"--dense {args.dense}: expected a number of speeds, 0 or more")
    for option, path in (("--json", args.json_out), ("--report", args.report)):
        if path is not None and not Path(path).parent.exists():
            raise InputError(f"{path}: {option}'s folder {Path(path).parent} does not exist")
    if args.report is not None and args.report.exists() and not args.report.is_dir():
        raise InputError(f"{args.report}: --report must be a folder, this is a file")


def run(args) -> int:
    load_plugins(args)
    check_outputs(args)
    model = read_model(args.model)
    calibration = read_calibration_file(args.calibration) if args.calibration else read_calibration(args.model)
    calibration_folder = (args.calibration or args.model).parent
    settings = {}
    for text in args.settings:
        name, parameter, value = parse_setting(text)
        check_setting(model, name, parameter, value)
        settings[(name, parameter)] = value
    record = read_record(args.record) if args.record else None
    rig = model.load_rig()
    t_fail = args.t_fail if args.t_fail is not None or record is None else float(record.t_fail)
    t_end = args.t_end if args.t_end is not None or record is None else float(record.t[-1])
    at = Scenario.of_rig(rig, args.speed0, t_fail, t_end)   # ScenarioError: speed0 > 0, 0 < t_fail < t_end
    speeds = curve_speeds(args, calibration)
    scenarios = [at] + [Scenario(s, at.t_fail, at.t_end) for s in speeds if s != at.speed0]
    options = PredictionOptions(method=args.method, samples=args.samples, settings=settings, seed=args.seed)
    predictions = predict_many(model, calibration, scenarios, [record] + [None] * (len(scenarios) - 1),
                               workers=args.workers, progress=True, options=options)
    result = predictions[0].to_json()
    result["calibration_file"] = str(args.calibration) if args.calibration else \
        (str(args.model.with_name(f"{args.model.stem}.calibration.json")) if calibration else None)
    measured, notes = measured_drops(calibration, calibration_folder, at.t_end - at.t_fail)
    result["notes"] += notes
    if len(predictions) > 1 or args.report:
        result["curve"] = sorted((p.to_json() for p in predictions), key=lambda p: p["scenario"]["speed0"])
    dense = dense_speeds([s.speed0 for s in scenarios], args.dense) if args.report else []
    if dense:
        result["dense_curve"] = value_curve(model, at, dense, settings, workers=args.workers, progress=True)
    result["measured"] = [{k: v for k, v in m.items() if k != "severity"} for m in measured]
    source = measured or [{"record": f"predicted {p.scenario.speed0:g} rad/s", "severity": p.severity}
                          for p in predictions]
    result["relation"] = indicator_relation([m["severity"] for m in source], [m["record"] for m in source])
    result["relation"]["source"] = "measured drops" if measured else "the model's predictions (no readable drop)"
    write_page = None
    if args.report:   # drawn first (seconds, a Ctrl-C may stop it), written with the JSON
        from ..prediction.page import rendered_page   # here: matplotlib only when a page is asked for
        write_page = rendered_page(result, args.report)
    with uninterrupted():   # the JSON and its page: both or neither
        write_json(result, args.json_out)
        page = write_page() if write_page else None
    print_summary(result, args)
    if page:
        print(f"  page {page}")
    return 0


def curve_speeds(args, calibration) -> list[float]:
    if args.speeds:
        return parse_speeds(args.speeds)
    if args.report and calibration is not None:
        return sorted({float(d["speed0"]) for d in calibration.drops if "speed0" in d})
    return []


def print_summary(result: dict, args) -> None:
    scenario = result["scenario"]
    print(f"{args.model}: predicted at {scenario['speed0']:g} rad/s (t_fail {scenario['t_fail']:g} s, "
          f"t_end {scenario['t_end']:g} s), {result['simulations']} simulations, 95 % bands:")
    for name in SHOWN:
        entry = result["indicators"].get(name)
        if entry is None:
            continue
        parts = ", ".join(f"{k} {v:.3g}" for k, v in entry["parts"].items() if v is not None)
        line = f"  {name:20s} {entry['value']:.4g} +- {entry['half_width']:.3g} {entry['unit']}  (u: {parts})"
        if "E" in entry:
            line += f"; D {entry['D']:.4g}, E {entry['E']:.3g}, u_val {entry['u_val']:.3g}"
        print(line)
    for note in result["notes"]:
        print(f"  note: {note}")
    if "dense_curve" in result:
        print(f"  the value at {result['dense_curve']['simulations']} more speeds for the page's curves "
              "(one simulation each, no band)")
    print(f"  written {args.json_out}")
