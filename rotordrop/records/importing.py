"""From the channels of a DAQ file to a `DropRecord`, whatever the format: the column
map applied (unit, scale, sign), lengths, missing values, the clock, and the failure
instant from ``t_fail`` or a trigger channel (docs/records.md, "Importing DAQ files").

Every refusal is a `RecordError` naming the file and the channel or row; the record is
only ever built on a uniform time grid (exact, or resampled when asked for, which its
notes then say).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..rig import known_rigs
from .channels import UNITS_OF, Channel, ChannelFile, shown
from .drop_record import (FORCE_COLUMNS, PLANES, REQUIRED_COLUMNS, UNIFORM_STEP_TOLERANCE, DropRecord, RecordError,
                          check_time)
from .import_map import ImportMap, TriggerSpec

_SIGNAL_COLUMNS = tuple(c for c in REQUIRED_COLUMNS if c != "t")


@dataclass(frozen=True)
class ImportOptions:
    resample: bool = False    # put a non-uniform clock on a uniform grid instead of refusing it
    drop_nan: bool = False    # leave out rows with a missing value instead of refusing them


@dataclass
class _Mapped:
    """A record column read through the map: the file's channel and the SI values."""
    channel: Channel
    si: np.ndarray
    label: str    # how the notes describe the mapping


def record_from_channels(source: ChannelFile, import_map: ImportMap,
                         options: ImportOptions = ImportOptions()) -> DropRecord:
    """The drop record held by ``source`` under ``import_map``."""
    where = str(source.path)
    meta = source.metadata
    _check_complete(source, import_map)
    mapped = {column: _mapped(source, column, spec, import_map)
              for column, spec in import_map.channels.items()}
    uses_trigger = import_map.t_fail is None and import_map.trigger is not None
    trigger = source.channel(import_map.trigger.column) if uses_trigger else None
    _check_lengths(where, [m.channel for m in mapped.values()] + ([trigger] if trigger else []), mapped)
    rate = import_map.rate or meta.get("rate")
    t = _time(source, mapped, rate)
    signals = {c: m.si for c, m in mapped.items() if c != "t"}
    if trigger is not None:
        signals["trigger"] = trigger.values
    notes = {"source": f"{source.path.name} ({source.kind})",
             "map": str(import_map.path) if import_map.path else "flags and names guessed by rotordrop import",
             "channels": "; ".join(m.label for m in mapped.values())}
    t, signals = _without_missing(where, t, signals, mapped, trigger, options, notes)
    rate = _clock(where, mapped.get("t"), t, rate, options, notes)
    t_fail = _failure_instant(where, import_map, meta, t, signals.get("trigger"), trigger, notes)
    if options.resample and "resampled" in notes:
        t, signals = _resampled(t, signals, rate)
    check_time(t, rate, where)
    speed0 = import_map.speed0 if import_map.speed0 is not None else meta.get("speed0")
    if speed0 is None:
        speed0 = float(signals["speed"][0])
        notes["speed0"] = "the first speed sample"
    return DropRecord(name=source.path.stem, t=t, x={p: signals[f"x_{p}"] for p in PLANES},
                      y={p: signals[f"y_{p}"] for p in PLANES}, speed=signals["speed"],
                      rig=_rig(import_map, meta, source), speed0=float(speed0), t_fail=t_fail, rate=rate,
                      forces={c: signals[c] for c in FORCE_COLUMNS if c in signals}, notes=notes,
                      path=source.path)


def _check_complete(source: ChannelFile, import_map: ImportMap) -> None:
    for column in _SIGNAL_COLUMNS:
        if column not in import_map.channels:
            where = import_map.path or source.path
            raise RecordError(f"{where}: no channel for record column '{column}' (give it in [channels] or with "
                              f"--channel {column}=NAME; {source.path.name} has {shown(source.names())})")


def _mapped(source: ChannelFile, column: str, spec, import_map: ImportMap) -> _Mapped:
    channel = source.channel(spec.column)
    unit = spec.unit or channel.unit
    allowed = UNITS_OF[column]
    if unit is None:
        unit = next(iter(allowed))     # the SI unit comes first in each table
    if unit not in allowed:
        where = import_map.path if spec.unit and import_map.path else source.path
        raise RecordError(f"{where}: channel {spec.column!r} ({column}): unknown unit {unit!r} "
                          f"(allowed: {', '.join(allowed)})")
    factor = spec.sign * spec.scale * allowed[unit]
    label = f"{column} = {channel.name!r} in {unit}" + (f" x {spec.scale:g}" if spec.scale != 1.0 else "") \
        + (" x -1" if spec.sign < 0 else "")
    return _Mapped(channel, channel.values * factor, label)


def _check_lengths(where: str, channels: list[Channel], mapped: dict) -> None:
    lengths = [c.values.size for c in channels]
    usual = max(set(lengths), key=lengths.count)     # the length most channels have
    for channel, length in zip(channels, lengths):
        if length != usual:
            column = next((c for c, m in mapped.items() if m.channel is channel), "trigger")
            raise RecordError(f"{where}: channel {channel.name!r} ({column}) has {length} samples, "
                              f"the others {usual}")
    if usual < 2:
        raise RecordError(f"{where}: needs at least 2 samples, found {usual}")


def _time(source: ChannelFile, mapped: dict, rate: float | None) -> np.ndarray:
    """The sample times, s: the time channel, else the channels' own timing, else ``rate``."""
    if "t" in mapped:
        return mapped["t"].si
    timed = [m.channel for m in mapped.values() if m.channel.increment is not None]
    n = next(iter(mapped.values())).channel.values.size
    if timed:
        first = timed[0]
        for other in timed[1:]:
            if not np.isclose(other.increment, first.increment, rtol=1e-9) or \
                    not np.isclose(other.start or 0.0, first.start or 0.0, rtol=0, atol=first.increment * 1e-6):
                raise RecordError(f"{source.path}: channel {other.name!r} is timed differently from "
                                  f"{first.name!r} (increment {other.increment!r} vs {first.increment!r} s)")
        return (first.start or 0.0) + np.arange(n) * first.increment
    if rate is not None:
        return np.arange(n) / rate
    raise RecordError(f"{source.path}: no time: map a 't' channel, or give the sampling rate (rate = ... in the "
                      "map, or --rate), the file's channels carry no timing of their own")


def _without_missing(where, t, signals, mapped, trigger, options, notes):
    """Rows with a missing value: refused, or left out with ``--drop-nan``."""
    channels = {**{c: m.channel for c, m in mapped.items()}, **({"trigger": trigger} if trigger else {})}
    arrays = {"t": t, **signals}
    missing = np.zeros(t.size, dtype=bool)
    for values in arrays.values():
        missing |= ~np.isfinite(values)
    if not missing.any():
        return t, signals
    first = int(np.argmax(missing))
    column = next(c for c, values in arrays.items() if not np.isfinite(values[first]))
    channel = channels[column]
    if not options.drop_nan:
        raise RecordError(f"{where}: {channel.row(first)}: channel {channel.name!r} has no finite value "
                          "(NaN, inf or empty); --drop-nan leaves such rows out")
    keep = ~missing
    notes["dropped_rows"] = (f"{int(missing.sum())} rows with a missing value left out (--drop-nan), "
                             f"the first {channel.row(first)}")
    return t[keep], {c: values[keep] for c, values in signals.items()}


def _clock(where, time_channel: _Mapped | None, t: np.ndarray, rate: float | None, options, notes) -> float:
    """The record's rate, Hz; a clock that is not uniform is refused with its size and
    place, or noted for resampling with ``--resample``."""
    steps = np.diff(t)
    name = repr(time_channel.channel.name) if time_channel else "time"
    row = time_channel.channel.row if time_channel else (lambda i: f"sample {i + 1}")
    bad = np.flatnonzero(~(steps > 0))
    if bad.size:
        i = int(bad[0]) + 1
        raise RecordError(f"{where}: {row(i)}: channel {name}: time does not increase ({t[i - 1]!r} s then "
                          f"{t[i]!r} s)")
    given = rate is not None
    if not given:    # the median step: robust to a few irregular ones
        rate = 1.0 / float(np.median(steps))
    deviation = np.abs(steps * rate - 1.0)
    irregular = np.flatnonzero(deviation > UNIFORM_STEP_TOLERANCE)
    if not irregular.size:   # uniform: the mean step is the most accurate
        return float(rate) if given else (t.size - 1) / float(t[-1] - t[0])
    first, worst = int(irregular[0]), int(irregular[np.argmax(deviation[irregular])])
    message = (f"clock not uniform: {irregular.size} of {steps.size} steps differ from 1/rate = {1.0 / rate:.6g} s by "
               f"more than {UNIFORM_STEP_TOLERANCE:g} relative; the first, {_step(steps, first, rate)}, ends at "
               f"{row(first + 1)} (t = {t[first + 1]:.6g} s)")
    if worst != first:
        message += f"; the largest, {_step(steps, worst, rate)}, at {row(worst + 1)} (t = {t[worst + 1]:.6g} s)"
    if not options.resample:
        raise RecordError(f"{where}: channel {name}: {message}; --resample puts the record on a uniform grid")
    notes["resampled"] = f"{message}; resampled onto a uniform grid at {rate:.6g} Hz by linear interpolation"
    return float(rate)


def _step(steps: np.ndarray, index: int, rate: float) -> str:
    """A step of the clock described: its size, and a gap or jitter."""
    missing = int(round(steps[index] * rate)) - 1
    return f"{steps[index]:.6g} s (" + (f"a gap of {missing} missing samples)" if missing >= 1 else "jitter)")


def _resampled(t: np.ndarray, signals: dict, rate: float) -> tuple[np.ndarray, dict]:
    n = int(np.floor((t[-1] - t[0]) * rate + 1e-9)) + 1
    grid = t[0] + np.arange(n) / rate
    return grid, {c: np.interp(grid, t, values) for c, values in signals.items()}


def _failure_instant(where, import_map: ImportMap, meta: dict, t, trigger_values, trigger: Channel | None,
                     notes: dict) -> float:
    if import_map.t_fail is not None:
        notes["t_fail"] = "given (--t-fail or the map's t_fail)"
        return float(import_map.t_fail)
    if trigger is not None:
        t_fail, said = trigger_crossing(where, import_map.trigger, trigger.name, t, trigger_values)
        notes["t_fail"] = said
        return t_fail
    if meta.get("t_fail") is not None:
        notes["t_fail"] = "the file's own t_fail"
        return float(meta["t_fail"])
    raise RecordError(f"{import_map.path or where}: no failure instant: give --t-fail T or --trigger CHANNEL "
                      "(or t_fail / [trigger] in the map)")


def trigger_crossing(where: str, spec: TriggerSpec, name: str, t: np.ndarray, values: np.ndarray) -> tuple[float, str]:
    """The first time after the start at which ``values`` crosses the threshold on the
    edge asked for, interpolated linearly between the two samples around it, and a
    sentence saying so."""
    threshold = spec.threshold if spec.threshold is not None else 0.5 * (float(values.min()) + float(values.max()))
    above = values > threshold
    if spec.edge == "falling":
        crossings = np.flatnonzero(above[:-1] & ~above[1:])
    elif spec.edge == "rising":
        crossings = np.flatnonzero(~above[:-1] & above[1:])
    else:
        crossings = np.flatnonzero(above[:-1] != above[1:])
    if not crossings.size:
        raise RecordError(f"{where}: trigger channel {name!r} never crosses {threshold:g} on a {spec.edge} edge "
                          f"(its values run from {values.min():g} to {values.max():g})")
    i = int(crossings[0])
    v0, v1 = float(values[i]), float(values[i + 1])
    t_fail = float(t[i] + (threshold - v0) / (v1 - v0) * (t[i + 1] - t[i]))
    return t_fail, (f"trigger channel {name!r}, first {spec.edge} crossing of {threshold:g} after the start, "
                    f"interpolated between samples: t = {t_fail:.9g} s")


def _rig(import_map: ImportMap, meta: dict, source: ChannelFile) -> str:
    """A known rig's name, or the absolute path of a rig file (given relative to the map
    file, or to the data file for the file's own; ``rotordrop import`` makes --rig absolute)."""
    rig = import_map.rig or meta.get("rig")
    if import_map.rig is None:
        base = source.path.parent
    else:
        base = import_map.path.parent if import_map.path else Path.cwd()
    if not isinstance(rig, str) or not rig.strip():
        raise RecordError(f"{import_map.path or source.path}: no rig: give --rig RIG (a rig name or a rig TOML), "
                          "or rig = ... in the map")
    if rig in known_rigs():
        return rig
    path = (base / rig) if not Path(rig).is_absolute() else Path(rig)
    if not path.is_file():
        raise RecordError(f"{import_map.path or source.path}: rig {rig!r} is neither a known rig "
                          f"({', '.join(known_rigs())}) nor a rig file")
    return str(path.resolve())
