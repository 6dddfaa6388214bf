"""``rotordrop life diagnose | forecast``: a backup bearing's life, from a history of its
drops (docs/life.md).

    rotordrop life diagnose HISTORY.toml --json OUT [--first N] [--model MODEL.toml]
    rotordrop life forecast HISTORY.toml --limit D_val_a=45 --limit F_peak=400 --json OUT
                            [--speed RAD_S] [--horizon N] [--diagnosis LIFE.json] [--page DIR]

``diagnose`` calibrates the bearing's set on each drop from the previous drop's model
(diagnosing a drop alone where the set does not explain it), names what drifts and gives
each parameter's trend; ``forecast`` propagates the trends through the model to the drop
at which each limit is first crossed, with a 95 % interval (``--diagnosis``: a ``life
diagnose`` JSON of the same history, so it is not tracked again).  Not to be confused with
``rotordrop history``, a model's calibration history.
"""
from __future__ import annotations

import json
from pathlib import Path

from ..errors import InputError
from ..interrupt import uninterrupted
from ..model_file import read_model
from ..parameter_units import unit_of
from ..progress import say
from .common import add_plugin_option, add_workers_option, load_plugins, write_json


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("life", help="a backup bearing's drops: what wears, and when it crosses a limit")
    actions = parser.add_subparsers(dest="action", required=True)
    diag = actions.add_parser("diagnose", help="calibrate every drop of a history, name what drifts, its trend")
    _common(diag)
    diag.set_defaults(run=run_diagnose)
    fore = actions.add_parser("forecast", help="the drop at which each limit is first crossed, with 95 %% intervals")
    _common(fore)
    fore.add_argument("--limit", action="append", default=[], required=True, metavar="NAME=VALUE",
                      help="a limit on D_val_a (each plane's, 1) or F_peak (each plane's peak mount force, N); "
                           "repeatable")
    fore.add_argument("--speed", type=float, default=None, metavar="RAD_S",
                      help="the speed of the drops to come (default: the history's last drop's)")
    fore.add_argument("--horizon", type=int, default=20, help="drops after the last to look ahead (default 20)")
    fore.add_argument("--diagnosis", type=Path, default=None, metavar="LIFE.json",
                      help="the `life diagnose` JSON of this history (default: track it again)")
    fore.add_argument("--page", type=Path, default=None, metavar="DIR", help="folder for life.html")
    fore.set_defaults(run=run_forecast)


def _common(parser) -> None:
    parser.add_argument("history", type=Path, help="the history file (rotordrop-history/1)")
    parser.add_argument("--model", type=Path, default=None, help="the new bearing's model (default: the history's)")
    parser.add_argument("--first", type=int, default=None, metavar="N", help="only the history's first N drops")
    parser.add_argument("--json", type=Path, required=True, help="where to write the JSON result")
    add_plugin_option(parser)
    add_workers_option(parser)


def _history(args):
    from ..life.history_file import read_history   # here: the records and scipy only when a command runs
    load_plugins(args)
    history = read_history(args.history, read_model(args.model) if args.model is not None else None)
    if args.first is not None:
        if not 1 <= args.first <= len(history.drops):
            raise InputError(f"--first {args.first}: {args.history} has {len(history.drops)} drops")
        history = history.upto(args.first)
    return history


def _track(args, history) -> dict:
    from ..life.track import track_history   # here: the fitting room only when a history is tracked
    tracking = track_history(history, workers=args.workers, progress=True, log=say)
    return tracking.to_json()


def run_diagnose(args) -> int:
    history = _history(args)
    data = _track(args, history)
    for line in tracking_lines(data):
        print(line)
    write_json(data, args.json)
    print(f"  written {args.json}")
    return 0


def run_forecast(args) -> int:
    from ..life.forecast import Ask, forecast, parse_limit   # here: the prediction room only for a forecast
    limits = dict(parse_limit(text) for text in args.limit)
    history = _history(args)
    if args.page is not None:
        from ..output.report import check_page_folder   # here: matplotlib only when a page is asked for
        check_page_folder(args.page, "--page")
    data = _read_tracking(args.diagnosis, history) if args.diagnosis is not None else _track(args, history)
    result = forecast(data, history.model, limits, Ask(args.speed, args.horizon),
                      records={d.number: d.record for d in history.drops}, workers=args.workers, progress=True)
    result["tracking"] = data
    for line in forecast_lines(result):
        print(line)
    write_page = None
    if args.page is not None:
        from ..output.life_page import rendered_life_page   # here: matplotlib only when a page is asked for
        write_page = rendered_life_page(result, args.page)
    with uninterrupted():   # the JSON and its page: both or neither
        write_json(result, args.json)
        if write_page is not None:
            print(f"  page: {write_page()}")
    print(f"  written {args.json}")
    return 0


def _read_tracking(path: Path, history) -> dict:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{path}: life diagnosis JSON not found") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise InputError(f"{path}: not a life diagnosis JSON ({err})") from None
    if not isinstance(data, dict) or data.get("format") != "rotordrop-life/1":
        raise InputError(f"{path}: not a `rotordrop life diagnose` JSON (format rotordrop-life/1)")
    records = [d["record"] for d in data.get("drops", [])]
    if records != [d.record.name for d in history.drops][:len(records)] or len(records) != len(history.drops):
        raise InputError(f"{path}: a diagnosis of drops {', '.join(records)}, not of {history.source}'s "
                         f"{', '.join(d.record.name for d in history.drops)}")
    return data


def tracking_lines(data: dict) -> list[str]:
    lines = [f"life of {data['history']} (bearing pair {data['bearing_pair'] or '?'}, ordered by "
             f"{data['ordered_by']}): the bearing's set: "
             + (", ".join(data["bearing_set"]["effects"] + data["bearing_set"]["parameters"]) or "nothing")]
    for drop in data["drops"]:
        c = drop["conditions"]
        values = ", ".join(_value_text(name, value, drop["intervals"]) for name, value in drop["values"].items())
        told = drop["diagnosis"]
        said = "" if told is None else ("; diagnosed: unexplained" if told["unexplained"] else
                                         "; diagnosed: " + ", ".join(told["missing_effects"] + told["recalibrate"]))
        lines.append(f"  drop {drop['drop']} {drop['record']}: {values} (whitened {drop['whitened_error']:.3g}); "
                     f"conditions: speed {c['speed0']:.1f} rad/s, t_fail offset {c['t_fail_offset'] * 1e3:+.3f} ms"
                     f"{said}")
    for entry in data["drift"]:
        trend = entry.get("trend")
        one = entry["one_value"]
        p = "-" if one["p_value"] is None else f"{one['p_value']:.2g}"
        text = f"  {entry['parameter']}: {'DRIFTS' if entry['drifting'] else 'steady'} (one value: p = {p})"
        if trend:
            lo, hi = trend["slope_interval"]
            text += f"; slope {trend['slope']:.4g} (95 % {lo:.4g} .. {hi:.4g}) {trend['unit']}"
        if entry.get("change_point"):
            cp = entry["change_point"]
            text += f"; one slope does not fit: change after drop {cp['after_drop']:g} (p = {cp['p_value']:.2g})"
        lines.append(text)
    for name, table in data["indicators"].items():
        trend = table["trend"]
        values = ", ".join(f"{row['value']:.4g}" for row in table["drops"])
        text = f"  {name} ({table['unit']}): {values}"
        if trend:
            text += f"; slope {trend['slope']:.3g} per drop (95 % {trend['slope_interval'][0]:.3g} .. " \
                    f"{trend['slope_interval'][1]:.3g})"
        lines.append(text)
    lines += [f"  note: {note}" for note in data["notes"]]
    lines.append(f"  drifting: {', '.join(data['drifting']) or 'nothing'}  ({data['simulations']} simulations, "
                 f"{data['wall_time']:.0f} s)")
    return lines


def _value_text(name: str, value: float, intervals: dict) -> str:
    """``part.parameter value [95 % low, high] unit``."""
    part, parameter = name.split(".", 1)
    interval = intervals.get(part, {}).get(parameter)
    unit = unit_of(part, parameter)
    shown = f"{name} {value:.5g}" + (f" [{interval[0]:.5g}, {interval[1]:.5g}]" if interval else "")
    return shown + ("" if unit in ("1", "?") else f" {unit}")


def forecast_lines(result: dict) -> list[str]:
    s = result["scenario"]
    lines = [f"forecast of {result['history']} after drop {result['last_drop']}, at {s['speed0']:.1f} rad/s "
             f"(drifting: {', '.join(n for n, d in zip(result['trend']['parameters'], result['trend']['drifting']) if d) or 'nothing'})"]
    for point in result["points"]:
        if point["measured_drop"]:
            continue
        bands = ", ".join(f"{name} {b['value']:.4g} [{b['low']:.4g}, {b['high']:.4g}]"
                          for name, b in point["indicators"].items())
        lines.append(f"  drop {point['drop']}: {bands}")
    for name, answer in result["limits"].items():
        lines.append(f"  {name} >= {answer['limit']:g}: {answer['answer']}")
    lines += [f"  note: {note}" for note in result.get("notes", [])]
    lines.append(f"  ({result['simulations']} simulations, {result['wall_time']:.0f} s)")
    return lines
