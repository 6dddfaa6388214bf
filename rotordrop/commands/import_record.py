"""``rotordrop import FILE --rig RIG [--map MAP.toml] [--channel COLUMN=NAME]... [--unit COLUMN=UNIT]...
[--sign COLUMN=-1]... [--scale COLUMN=FACTOR]... [--t-fail T | --trigger CHANNEL [--threshold V] [--edge E]]
[--rate HZ] [--speed0 W] [--delimiter D] [--decimal C] [--header-line N] [--resample] [--drop-nan]
[--save-map MAP.toml] --out NAME.toml``

Writes a drop-record/1 record (TOML and CSV, atomically) from a DAQ file: delimited text,
HDF5, LabVIEW TDMS or MATLAB ``.mat``, through a column map; flags set or override map
entries, and without a map the names that clearly match are guessed and said
(docs/records.md, "Importing DAQ files").
"""
from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path

from ..errors import InputError
from ..records import (ImportMap, ImportOptions, open_channels, read_map, record_from_channels, write_record)
from ..records.import_map import EDGES, ChannelSpec, TextOptions, guess_map, trigger_spec, with_overrides, write_map
from ..rig import known_rigs


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("import", help="write a drop record from a DAQ file (CSV, HDF5, TDMS, .mat)")
    parser.add_argument("file", type=Path, help="the DAQ file: .csv/.txt/.tsv/.dat, .h5/.hdf5, .tdms or .mat")
    parser.add_argument("--rig", default=None, help="the record's rig: a rig name or a rig TOML")
    parser.add_argument("--map", dest="map_file", type=Path, default=None, metavar="MAP.toml",
                        help="column map TOML (rotordrop-import-map/1); without it, names are guessed")
    for option, metavar, text in (
            ("--channel", "COLUMN=NAME", "record column (t, x_A, ..., speed, Fx_A, ...) = the file's channel"),
            ("--unit", "COLUMN=UNIT", "unit of that column's channel (e.g. x_A=mm, speed=rpm)"),
            ("--sign", "COLUMN=-1", "sign of that column's channel (-1 flips it, e.g. a y sensor pointing down)"),
            ("--scale", "COLUMN=FACTOR", "extra factor on that column's channel (e.g. a sensor gain)")):
        parser.add_argument(option, action="append", default=[], metavar=metavar, help=text + " (repeatable)")
    parser.add_argument("--t-fail", dest="t_fail", type=float, default=None, metavar="T", help="the failure instant, s")
    parser.add_argument("--trigger", default=None, metavar="CHANNEL",
                        help="the failure instant is where this channel first crosses --threshold")
    parser.add_argument("--threshold", type=float, default=None,
                        help="trigger threshold in the channel's own values (default: half-way between its extremes)")
    parser.add_argument("--edge", choices=EDGES, default=None, help="trigger edge (default falling)")
    parser.add_argument("--rate", type=float, default=None, help="sampling rate, Hz, for a file without time")
    parser.add_argument("--speed0", type=float, default=None, help="speed at t = 0, rad/s (default: the first sample)")
    parser.add_argument("--delimiter", default=None, help="field delimiter of a text file (default: detected)")
    parser.add_argument("--decimal", default=None, help="decimal mark of a text file (default: detected)")
    parser.add_argument("--header-line", dest="header_line", type=int, default=None,
                        help="line of the column names in a text file (default: detected)")
    parser.add_argument("--resample", action="store_true",
                        help="put a clock that is not uniform on a uniform grid (linear interpolation) instead of "
                             "refusing it")
    parser.add_argument("--drop-nan", dest="drop_nan", action="store_true",
                        help="leave out rows with a missing value instead of refusing them")
    parser.add_argument("--save-map", dest="save_map", type=Path, default=None, metavar="MAP.toml",
                        help="also save the map used (flags and guesses included), to reuse for a campaign")
    parser.add_argument("--out", type=Path, required=True, metavar="NAME.toml",
                        help="the record's NAME.toml (NAME.csv beside it)")
    parser.set_defaults(run=run)


def _pairs(items: list[str], option: str, convert=str) -> dict:
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise InputError(f"{option} {item!r}: expected COLUMN=VALUE")
        try:
            out[key.strip()] = convert(value.strip())
        except ValueError:
            raise InputError(f"{option} {item!r}: {value.strip()!r} is not a number") from None
    return out


def _named_channels(args, base: ImportMap) -> dict[str, ChannelSpec]:
    """The channels --channel sets (keeping the unit the map gives that column)."""
    out = {}
    for column, name in _pairs(args.channel, "--channel").items():
        spec = base.channels.get(column)
        out[column] = ChannelSpec(name, spec.unit if spec else None)
    return out


def _adjusted(args, import_map: ImportMap) -> ImportMap:
    """``import_map`` with the units, signs and scales of --unit, --sign and --scale."""
    changes = {"unit": _pairs(args.unit, "--unit"), "sign": _pairs(args.sign, "--sign", float),
               "scale": _pairs(args.scale, "--scale", float)}
    channels = dict(import_map.channels)
    for key, values in changes.items():
        for column, value in values.items():
            if column not in channels:
                raise InputError(f"--{key} {column}: no channel for '{column}' (map it with --channel {column}=NAME)")
            if key == "sign" and value not in (1.0, -1.0):
                raise InputError(f"--sign {column}: must be 1 or -1, got {value:g}")
            if key == "scale" and value == 0:
                raise InputError(f"--scale {column}: must not be 0")
            channels[column] = replace(channels[column], **{key: value})
    return replace(import_map, channels=channels)


def _rig(text: str | None) -> str | None:
    """--rig as the map keeps it: a known name, or a rig file made absolute (it was given
    relative to the working folder)."""
    if text is None or text in known_rigs() or not Path(text).is_file():
        return text
    return str(Path(text).resolve())


def _flag_map(args, base: ImportMap) -> ImportMap:
    trigger = base.trigger
    if args.trigger:
        trigger = trigger_spec(args.trigger, args.threshold, args.edge or "falling", "--edge")
    elif trigger is not None and (args.threshold is not None or args.edge):
        trigger = replace(trigger, threshold=args.threshold if args.threshold is not None else trigger.threshold,
                          edge=args.edge or trigger.edge)
    if args.t_fail is not None and args.trigger:
        raise InputError("give --t-fail or --trigger, not both")
    text = TextOptions(args.delimiter or base.text.delimiter, args.decimal or base.text.decimal,
                       args.header_line or base.text.header_line)
    if args.header_line is not None and args.header_line < 1:
        raise InputError(f"--header-line must be a line number (1, 2, ...), got {args.header_line}")
    if args.rate is not None and args.rate <= 0:
        raise InputError(f"--rate must be positive, got {args.rate:g}")
    overridden = with_overrides(base, _named_channels(args, base), rig=_rig(args.rig), t_fail=args.t_fail,
                                speed0=args.speed0, rate=args.rate, text=text)
    if args.trigger:   # a trigger given now wins over the map's t_fail
        return replace(overridden, trigger=trigger, t_fail=None)
    return replace(overridden, trigger=trigger) if args.t_fail is None else replace(overridden, trigger=None)


def run(args) -> int:
    out = args.out
    if out.suffix != ".toml":
        raise InputError(f"{out}: a drop record is written as NAME.toml")
    for path in filter(None, (out, args.save_map)):   # refuse before anything is read or written
        if not (path.parent if str(path.parent) else Path(".")).is_dir():
            raise InputError(f"{path}: the output folder {path.parent} does not exist")
    base = read_map(args.map_file) if args.map_file else ImportMap()
    if base.rig and base.rig not in known_rigs() and (args.map_file.parent / base.rig).is_file():
        base = replace(base, rig=str((args.map_file.parent / base.rig).resolve()))   # so a saved map keeps it
    import_map = _flag_map(args, base)
    source = open_channels(args.file, import_map)
    if args.map_file is None:
        default = getattr(source, "default_map", None)
        if default is not None:    # the file format's own conventions (a .mat's mapping file), flags on top
            import_map = _flag_map(args, replace(default, channels={**default.channels, **import_map.channels}))
        import_map, guessed = guess_map(source.names(), import_map)
        for line in guessed:
            print(f"guessed: {line}")
    import_map = _adjusted(args, import_map)
    record = record_from_channels(source, import_map, ImportOptions(resample=args.resample, drop_nan=args.drop_nan))
    record = replace(record, name=out.stem, path=None, rig=_relative_rig(record.rig, out))
    if not record.speed0 > 0:     # nothing written: every analysis would refuse it (rig.Scenario)
        raise InputError(f"{args.file}: speed0 = {record.speed0:g} rad/s: must be positive (a drop spins; "
                         f"{record.notes.get('speed0', 'as given')})")
    write_record(record, out)
    if args.save_map:
        write_map(replace(import_map, rig=_relative_rig(import_map.rig, args.save_map) if import_map.rig else None),
                  args.save_map)
        print(f"map saved: {args.save_map}")
    print(f"{args.file} -> {out}: {record.n_samples} samples at {record.rate:g} Hz, rig {record.rig}, "
          f"t_fail {record.t_fail:.9g} s, speed0 {record.speed0:.6g} rad/s")
    for key in ("channels", "t_fail", "speed0", "dropped_rows", "resampled"):
        if key in record.notes:
            print(f"  {key}: {record.notes[key]}")
    return 0


def _relative_rig(rig: str, written: Path) -> str:
    """A rig file's path relative to the folder of the file ``written`` that names it."""
    if rig in known_rigs() or not Path(rig).is_absolute():
        return rig
    return os.path.relpath(rig, Path(written).resolve().parent)
