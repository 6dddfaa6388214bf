"""The reader of the project's record format, "drop-record/1": ``NAME.toml`` (metadata)
plus ``NAME.csv`` (samples), see docs/records.md."""
from __future__ import annotations

import copy
import csv
import math
import re
from pathlib import Path

import numpy as np

from ..files import check_keys, read_toml
from ..rig import known_rigs
from ..rig_measurement import CHAIN_KEYS, chain_values
from .drop_record import (FORCE_COLUMNS, FORMAT, KNOWN_TOP_KEYS, PLANES, REQUIRED_COLUMNS, SAMPLING_KEYS,
                          SCENARIO_KEYS, UNITS_BY_COLUMN, DropRecord, RecordError, check_time, unit_factor)

# A decimal number, optionally signed, optionally with an exponent ("1", "-0.5", ".5",
# "2.", "1e-06").  Python's float() would also take "nan", "inf" and "1_0"; the format
# says values are decimal numbers, so those are rejected.
_NUMBER = r"[ \t]*[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?[ \t]*"
_ONE_NUMBER = re.compile(_NUMBER, re.ASCII)  # \d must not match other scripts
_NON_FINITE_WORDS = {"nan", "+nan", "-nan", "inf", "+inf", "-inf", "infinity", "+infinity", "-infinity"}


def read_drop_record(path: str | Path) -> DropRecord:
    """Read the drop record whose metadata file is ``path`` (NAME.toml).

    Raises `RecordError` (an `InputError`) naming the file and key/column/row for any
    violation of the rules in docs/records.md.  Nothing on disk is changed.
    """
    toml_path = Path(path)
    meta = _read_toml(toml_path)
    where = str(toml_path)

    fmt = meta.get("format")
    if fmt is None:
        raise RecordError(f"{where}: missing key 'format' (expected {FORMAT!r})")
    if fmt != FORMAT:
        raise RecordError(f"{where}: key 'format' is {fmt!r}, expected {FORMAT!r}")
    check_keys(meta, KNOWN_TOP_KEYS, where, RecordError)   # strict: only [notes] is free-form

    rig = _check_rig(meta, toml_path)
    scenario = _table(meta, "scenario", where, required=True)
    sampling = _table(meta, "sampling", where, required=True)
    check_keys(scenario, SCENARIO_KEYS, where, RecordError, "scenario.")
    check_keys(sampling, SAMPLING_KEYS, where, RecordError, "sampling.")
    speed0 = _meta_number(scenario, "scenario", "speed0", where)
    t_fail = _meta_number(scenario, "scenario", "t_fail", where)
    rate = _meta_number(sampling, "sampling", "rate", where)
    if rate <= 0:
        raise RecordError(f"{where}: key 'sampling.rate' must be positive, got {rate!r}")
    units = _table(meta, "units", where, required=False)
    check_keys(units, tuple(UNITS_BY_COLUMN), where, RecordError, "units.")
    notes = _table(meta, "notes", where, required=False)   # free metadata: open by design
    measurement_table = _table(meta, "measurement", where, required=False)
    check_keys(measurement_table, CHAIN_KEYS, where, RecordError, "measurement.")
    measurement = chain_values(measurement_table, where, RecordError)

    data = meta.get("data", f"{toml_path.stem}.csv")
    if not isinstance(data, str) or not data:
        raise RecordError(f"{where}: key 'data' must be a file name, got {data!r}")
    csv_path = toml_path.parent / data
    columns = _read_csv(csv_path, units, where)

    t = columns["t"]
    check_time(t, rate, str(csv_path))


    return DropRecord(
        name=toml_path.stem, t=t,
        x={p: columns[f"x_{p}"] for p in PLANES}, y={p: columns[f"y_{p}"] for p in PLANES},
        speed=columns["speed"], rig=rig, speed0=speed0, t_fail=t_fail, rate=rate,
        forces={c: columns[c] for c in FORCE_COLUMNS if c in columns},
        notes=copy.deepcopy(notes), path=toml_path,
        measurement=measurement)


def _read_toml(toml_path: Path) -> dict:
    return read_toml(toml_path, RecordError, "record")


def _check_rig(meta: dict, toml_path: Path) -> str:
    where = str(toml_path)
    rig = meta.get("rig")
    if rig is None:
        raise RecordError(f"{where}: missing key 'rig'")
    if not isinstance(rig, str) or not rig.strip():
        raise RecordError(f"{where}: key 'rig' must be a rig name or a path, got {rig!r}")
    if rig in known_rigs():
        return rig
    if (toml_path.parent / rig).is_file():
        return rig
    raise RecordError(f"{where}: key 'rig' = {rig!r} is neither a known rig "
                      f"({', '.join(known_rigs())}) nor a rig file relative to this record")


def _table(meta: dict, name: str, where: str, required: bool) -> dict:
    table = meta.get(name)
    if table is None:
        if required:
            raise RecordError(f"{where}: missing table [{name}]")
        return {}
    if not isinstance(table, dict):
        raise RecordError(f"{where}: key '{name}' must be a table [{name}]")
    return table


def _meta_number(table: dict, table_name: str, key: str, where: str) -> float:
    if key not in table:
        raise RecordError(f"{where}: missing key '{table_name}.{key}'")
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise RecordError(f"{where}: key '{table_name}.{key}' must be a finite number, got {value!r}")
    return float(value)


def _read_csv(csv_path: Path, units: dict, toml_where: str) -> dict[str, np.ndarray]:
    where = str(csv_path)
    try:
        text = csv_path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise RecordError(f"{toml_where}: data file {csv_path} not found (key 'data')") from None
    except IsADirectoryError:
        raise RecordError(f"{toml_where}: data file {csv_path} is a folder (key 'data')") from None
    except (OSError, UnicodeDecodeError) as err:
        raise RecordError(f"{where}: cannot be read ({_one_line(err)})") from None

    lines = text.splitlines()
    while lines and not lines[-1].strip():  # a final newline or trailing blank lines
        lines.pop()
    if not lines:
        raise RecordError(f"{where}: empty file, expected a header line")
    try:
        # Each line is parsed on its own so that row numbers are line numbers.
        rows = list(csv.reader(lines, strict=True))
    except csv.Error as err:
        raise RecordError(f"{where}: not valid CSV ({_one_line(err)})") from None
    header = [name.strip() for name in rows[0]]
    body = rows[1:]

    index = {}
    for j, name in enumerate(header):
        if name in index and name in UNITS_BY_COLUMN:
            raise RecordError(f"{where}: column '{name}' appears twice in the header")
        index.setdefault(name, j)
    for name in REQUIRED_COLUMNS:
        if name not in index:
            raise RecordError(f"{where}: missing required column '{name}' "
                              f"(header: {','.join(header)})")
    if len(body) < 2:
        raise RecordError(f"{where}: needs at least 2 sample rows, found {len(body)}")
    width = len(header)
    for i, row in enumerate(body):
        if len(row) != width:
            raise RecordError(f"{where}: row {i + 2} has {len(row)} fields, the header has {width}")

    for name in units:   # a unit for a column the data does not have is a mistake (a typo, a wrong file)
        if name not in index:
            raise RecordError(f"{toml_where}: key 'units.{name}' gives a unit to column '{name}', which {where} "
                              f"does not have (header: {','.join(header)})")
    wanted = [c for c in REQUIRED_COLUMNS + FORCE_COLUMNS if c in index]
    out = {}
    for name in wanted:
        factor = unit_factor(units, name, toml_where)
        j = index[name]
        fields = [row[j] for row in body]
        values = _parse_column(fields, name, where)
        out[name] = values * factor if factor != 1.0 else values
    return out


def _parse_column(fields: list[str], column: str, where: str) -> np.ndarray:
    """Strict decimal parsing of one column.  The fast path lets float() convert the whole
    column and only then rules out what float() accepts beyond decimal numbers
    (underscores, non-ASCII digits, NaN/inf); a per-field scan runs only to name the first
    bad row."""
    joined = "\n".join(fields)
    values = None
    if "_" not in joined and joined.isascii():
        try:
            values = np.fromiter(map(float, fields), dtype=np.float64, count=len(fields))
        except ValueError:
            values = None
    if values is None or not np.isfinite(values).all():
        for i, text in enumerate(fields):
            if not _ONE_NUMBER.fullmatch(text):
                raise RecordError(f"{where}: column '{column}' row {i + 2}: {_describe_bad(text)}")
        # Every field is a decimal number, so a non-finite value is an overflow ("1e999").
        values = np.array([float(text) for text in fields])
        if np.isfinite(values).all():
            return values
        i = int(np.argmin(np.isfinite(values)))
        raise RecordError(f"{where}: column '{column}' row {i + 2}: value {fields[i].strip()!r} "
                          "is out of range (not finite)")
    return values


def _describe_bad(text: str) -> str:
    stripped = text.strip()
    if not stripped:
        return "empty value"
    if stripped.lower() in _NON_FINITE_WORDS:
        return f"invalid value {stripped!r} (NaN and inf are not allowed)"
    return f"invalid value {stripped[:40]!r} (not a decimal number)"



def _one_line(err: Exception) -> str:
    return " ".join(str(err).split())

