"""The column map, "rotordrop-import-map/1": which channel of a DAQ file is which record
column, in which unit, scale and sign, and where the failure instant comes from
(docs/records.md, "Importing DAQ files")::

    format = "rotordrop-import-map/1"
    rig = "reference"                     # optional; --rig sets it too
    [channels]        # column: a CSV header, an HDF5 dataset path, or TDMS "group/channel"
    t     = { column = "Time [s]", unit = "s" }
    x_A   = { column = "Sensor A-X", unit = "mm" }
    y_A   = { column = "Sensor A-Y", unit = "mm", sign = -1 }
    speed = { column = "Speed", unit = "rpm" }
    [trigger]         # or t_fail = 0.05 at the top level
    column = "AMB enable"
    threshold = 2.5
    edge = "falling"

One map serves every format.  A map is read (``read_map``), built from command-line
flags on top of another (``with_overrides``), proposed from a file's names
(``guess_map``) and saved for a campaign (``write_map``).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import tomli_w

from ..files import check_keys, read_toml, write_text_atomically
from .channels import UNITS_OF, split_unit
from .drop_record import RecordError

MAP_FORMAT = "rotordrop-import-map/1"
EDGES = ("falling", "rising", "either")
CHANNEL_KEYS = ("column", "unit", "scale", "sign")
TOP_KEYS = ("format", "rig", "speed0", "t_fail", "rate", "channels", "trigger", "text")
TEXT_KEYS = ("delimiter", "decimal", "header_line")
TRIGGER_KEYS = ("column", "threshold", "edge")


@dataclass(frozen=True)
class ChannelSpec:
    """A record column's source: the file's ``column``, its ``unit`` (None: the unit the
    file states, else SI) and ``value_SI = sign * scale * value * unit factor``."""
    column: str
    unit: str | None = None
    scale: float = 1.0
    sign: float = 1.0


@dataclass(frozen=True)
class TriggerSpec:
    """The failure instant is where ``column`` first crosses ``threshold`` (in the
    channel's own values; None: half-way between its extremes) on ``edge``."""
    column: str
    threshold: float | None = None
    edge: str = "falling"


@dataclass(frozen=True)
class TextOptions:
    """How a delimited text file is laid out; None: detected."""
    delimiter: str | None = None
    decimal: str | None = None
    header_line: int | None = None   # 1-based line of the column names


@dataclass(frozen=True)
class ImportMap:
    channels: dict[str, ChannelSpec] = field(default_factory=dict)
    trigger: TriggerSpec | None = None
    t_fail: float | None = None       # s
    rig: str | None = None
    speed0: float | None = None       # rad/s; default: the first speed sample
    rate: float | None = None         # Hz, for files with neither a time channel nor their own timing
    text: TextOptions = TextOptions()
    path: Path | None = None          # the map file, for messages


def read_map(path: str | Path) -> ImportMap:
    """Read a map file; every malformed key is a `RecordError` naming the file and key."""
    path = Path(path)
    where = str(path)
    raw = read_toml(path, RecordError, "column map")
    if raw.get("format") != MAP_FORMAT:
        raise RecordError(f"{where}: key 'format' must be {MAP_FORMAT!r}, got {raw.get('format')!r}")
    check_keys(raw, TOP_KEYS, where, RecordError)
    channels = {}
    channel_table = _table(raw, "channels", where)
    check_keys(channel_table, tuple(UNITS_OF), where, RecordError, "channels.")   # record columns
    for name, entry in channel_table.items():
        if isinstance(entry, str):
            entry = {"column": entry}
        if not isinstance(entry, dict):
            raise RecordError(f"{where}: [channels].{name} must be a column name or {{ column = ..., unit = ... }}")
        channels[name] = _channel_spec(entry, where, f"channels.{name}")
    trigger = None
    if "trigger" in raw:
        entry = _table(raw, "trigger", where)
        check_keys(entry, TRIGGER_KEYS, where, RecordError, "trigger.")
        trigger = trigger_spec(_text(entry, "column", where, "trigger.column"),
                               _number(entry, "threshold", where, "trigger.threshold"),
                               entry.get("edge", "falling"), f"{where}: key 'trigger.edge'")
    if trigger is not None and "t_fail" in raw:
        raise RecordError(f"{where}: give t_fail or [trigger], not both")
    text_table = _table(raw, "text", where)
    check_keys(text_table, TEXT_KEYS, where, RecordError, "text.")
    header_line = text_table.get("header_line")
    if header_line is not None and (not isinstance(header_line, int) or isinstance(header_line, bool)
                                    or header_line < 1):
        raise RecordError(f"{where}: key 'text.header_line' must be a line number (1, 2, ...)")
    text = TextOptions(_text(text_table, "delimiter", where, "text.delimiter", required=False),
                       _text(text_table, "decimal", where, "text.decimal", required=False), header_line)
    return ImportMap(channels=channels, trigger=trigger, t_fail=_number(raw, "t_fail", where, "t_fail"),
                     rig=_text(raw, "rig", where, "rig", required=False),
                     speed0=_number(raw, "speed0", where, "speed0"), rate=_positive(raw, "rate", where),
                     text=text, path=path)


def trigger_spec(column: str, threshold: float | None, edge, where: str) -> TriggerSpec:
    if edge not in EDGES:
        raise RecordError(f"{where}: edge must be one of {', '.join(EDGES)}, got {edge!r}")
    return TriggerSpec(column, threshold, edge)


def map_as_toml(import_map: ImportMap) -> dict:
    """The map as the TOML tables ``read_map`` reads back to the same map."""
    out: dict = {"format": MAP_FORMAT}
    for key in ("rig", "speed0", "t_fail", "rate"):
        if getattr(import_map, key) is not None:
            out[key] = getattr(import_map, key)
    text = {k: getattr(import_map.text, k) for k in TEXT_KEYS if getattr(import_map.text, k) is not None}
    if text:
        out["text"] = text
    out["channels"] = {}
    for name, spec in import_map.channels.items():
        entry = {"column": spec.column}
        if spec.unit is not None:
            entry["unit"] = spec.unit
        if spec.scale != 1.0:
            entry["scale"] = spec.scale
        if spec.sign != 1.0:
            entry["sign"] = int(spec.sign)
        out["channels"][name] = entry
    if import_map.trigger is not None:
        trigger = {"column": import_map.trigger.column, "edge": import_map.trigger.edge}
        if import_map.trigger.threshold is not None:
            trigger["threshold"] = import_map.trigger.threshold
        out["trigger"] = trigger
    return out


def write_map(import_map: ImportMap, path: str | Path) -> Path:
    """Save ``import_map`` as a map file (atomically), to be reused for a campaign."""
    return write_text_atomically(path, tomli_w.dumps(map_as_toml(import_map)), RecordError)


def with_overrides(import_map: ImportMap, channels: dict[str, ChannelSpec] | None = None, **values) -> ImportMap:
    """``import_map`` with the channels and top-level values given (None values leave the
    map's); a channel given replaces the map's entry for that record column."""
    merged = dict(import_map.channels)
    merged.update(channels or {})
    kept = {k: v for k, v in values.items() if v is not None}
    return replace(import_map, channels=merged, **kept)


# --- guessing -----------------------------------------------------------------------------
_TIME_WORDS = {"t", "time", "zeit", "timestamp", "time_s"}
_SPEED_WORDS = {"speed", "rpm", "omega", "spin", "rotorspeed", "rotor_speed", "n"}
_COMPACT = re.compile(r"(?P<f1>f?)(?P<a1>[xy])(?P<p1>[ab]?)|(?P<p2>[ab])(?P<f2>f?)(?P<a2>[xy])")
_TRIGGER_WORDS = {"enable", "trigger", "trig", "enabled", "amb_enable", "fail", "failure"}


def _tokens(name: str) -> list[str]:
    base = split_unit(name.rsplit("/", 1)[-1])[0]   # the last part of an HDF5 / TDMS path
    return [t for t in re.split(r"[^a-z0-9]+", base.casefold()) if t]


def _kind_of(name: str) -> str | None:
    """The record column ``name`` clearly is, or None."""
    tokens = _tokens(name)
    joined = "_".join(tokens)
    if joined in _TIME_WORDS or tokens[:1] == ["time"]:
        return "t"
    if joined in _SPEED_WORDS or (tokens and tokens[0] in ("speed", "rpm", "omega")):
        return "speed"
    if set(tokens) & _TRIGGER_WORDS:
        return "trigger"
    planes = {t for t in tokens if t in ("a", "b")}
    axes = set()
    force = bool({"f", "force"} & set(tokens))
    for token in tokens:   # "xa", "fxa", "ax", "afx": axis and plane in one word
        match = _COMPACT.fullmatch(token)
        if match:
            planes.update(filter(None, [match.group("p1") or match.group("p2")]))
            axes.add(match.group("a1") or match.group("a2"))
            force = force or bool(match.group("f1") or match.group("f2"))
    if len(planes) == 1 and len(axes) == 1:
        return f"{'F' if force else ''}{axes.pop()}_{planes.pop().upper()}"
    return None


def guess_map(names: list[str], known: ImportMap) -> tuple[ImportMap, list[str]]:
    """``known`` completed with the names that clearly match a record column it leaves
    out (exactly one name per column), and a line per guess saying what was guessed."""
    by_kind: dict[str, list[str]] = {}
    taken = {spec.column for spec in known.channels.values()}
    for name in names:
        kind = _kind_of(name)
        if kind is not None and name not in taken:
            by_kind.setdefault(kind, []).append(name)
    channels, said = dict(known.channels), []
    for column in UNITS_OF:
        found = by_kind.get(column, [])
        if column in channels or not found:
            continue
        if len(found) > 1:
            said.append(f"{column}: not guessed, several names match ({', '.join(map(repr, found))})")
            continue
        unit = split_unit(found[0])[1]
        if column == "speed" and _tokens(found[0]) == ["rpm"]:
            unit = "rpm"
        channels[column] = ChannelSpec(found[0], unit)
        said.append(f"{column} = {found[0]!r}" + (f" in {unit}" if unit else " (in the unit the file states, else SI)"))
    trigger = known.trigger
    if trigger is None and known.t_fail is None and len(by_kind.get("trigger", [])) == 1:
        trigger = TriggerSpec(by_kind["trigger"][0])
        said.append(f"trigger = {trigger.column!r} (falling edge through half its range)")
    return replace(known, channels=channels, trigger=trigger), said


# --- small readers of map values ----------------------------------------------------------
def _channel_spec(entry: dict, where: str, key: str) -> ChannelSpec:
    check_keys(entry, CHANNEL_KEYS, where, RecordError, f"{key}.")
    sign = _number(entry, "sign", where, f"{key}.sign")
    if sign is not None and sign not in (1.0, -1.0):
        raise RecordError(f"{where}: key '{key}.sign' must be 1 or -1, got {entry['sign']!r}")
    scale = _number(entry, "scale", where, f"{key}.scale")
    if scale is not None and scale == 0:
        raise RecordError(f"{where}: key '{key}.scale' must not be 0")
    return ChannelSpec(_text(entry, "column", where, f"{key}.column"),
                       _text(entry, "unit", where, f"{key}.unit", required=False),
                       1.0 if scale is None else scale, 1.0 if sign is None else sign)


def _table(raw: dict, name: str, where: str) -> dict:
    table = raw.get(name, {})
    if not isinstance(table, dict):
        raise RecordError(f"{where}: key '{name}' must be a table [{name}]")
    return table


def _text(table: dict, key: str, where: str, name: str, required: bool = True) -> str | None:
    value = table.get(key)
    if value is None and not required:
        return None
    if not isinstance(value, str) or not value:
        raise RecordError(f"{where}: key '{name}' must be a non-empty string, got {value!r}")
    return value


def _number(table: dict, key: str, where: str, name: str) -> float | None:
    value = table.get(key)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise RecordError(f"{where}: key '{name}' must be a finite number, got {value!r}")
    return float(value)


def _positive(table: dict, key: str, where: str) -> float | None:
    value = _number(table, key, where, key)
    if value is not None and value <= 0:
        raise RecordError(f"{where}: key '{key}' must be positive, got {value!r}")
    return value
