"""Drop records: the exchange format for measured and simulated delevitations.

A record is ``NAME.toml`` (metadata) plus ``NAME.csv`` (samples); see docs/records.md for
the layout and every rule the reader enforces.  In memory a record is a `DropRecord`
holding SI values only (s, m, rad/s, N), whatever units the files used.

Row numbers in error messages are 1-based line numbers of the CSV file: the header is
line 1, so the first sample is "row 2".
"""
from __future__ import annotations

import copy
import csv
import math
import os
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import tomli_w

from .errors import InputError
from .files import read_toml
from .rig import known_rigs

FORMAT = "drop-record/1"
PLANES = ("A", "B")
POSITION_COLUMNS = ("x_A", "y_A", "x_B", "y_B")
REQUIRED_COLUMNS = ("t",) + POSITION_COLUMNS + ("speed",)
FORCE_COLUMNS = ("Fx_A", "Fy_A", "Fx_B", "Fy_B")

# Factor that turns a value in the given unit into SI, per kind of channel.
POSITION_UNITS = {"m": 1.0, "mm": 1e-3, "um": 1e-6}
SPEED_UNITS = {"rad/s": 1.0, "rpm": 2.0 * math.pi / 60.0}
FORCE_UNITS = {"N": 1.0}
TIME_UNITS = {"s": 1.0}
UNITS_BY_COLUMN = {"t": TIME_UNITS, "speed": SPEED_UNITS}
UNITS_BY_COLUMN.update({c: POSITION_UNITS for c in POSITION_COLUMNS})
UNITS_BY_COLUMN.update({c: FORCE_UNITS for c in FORCE_COLUMNS})
SI_UNIT = {"t": "s", "speed": "rad/s", **{c: "m" for c in POSITION_COLUMNS},
           **{c: "N" for c in FORCE_COLUMNS}}

UNIFORM_STEP_TOLERANCE = 1e-6  # relative, drop-record.md
KNOWN_TOP_KEYS = ("format", "rig", "data", "scenario", "sampling", "units", "notes")
SCENARIO_KEYS = ("speed0", "t_fail")
SAMPLING_KEYS = ("rate",)

# A decimal number, optionally signed, optionally with an exponent ("1", "-0.5", ".5",
# "2.", "1e-06").  Python's float() would also take "nan", "inf" and "1_0"; the format
# says values are decimal numbers, so those are rejected.
_NUMBER = r"[ \t]*[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?[ \t]*"
_ONE_NUMBER = re.compile(_NUMBER, re.ASCII)  # \d must not match other scripts
_NON_FINITE_WORDS = {"nan", "+nan", "-nan", "inf", "+inf", "-inf", "infinity", "+infinity", "-infinity"}


class RecordError(InputError):
    """A drop record is malformed.  The message names the file and the key, or the column
    and row, on one line."""


@dataclass
class DropRecord:
    """One drop, in SI units.

    ``x`` and ``y`` map a bearing plane ("A", "B") to the journal-centre coordinate
    arrays (m); ``forces`` maps the mount-force channels present in the record
    ("Fx_A", "Fy_A", "Fx_B", "Fy_B") to arrays (N).  ``rig`` is the rig as written in the
    file: a known rig name or a path relative to the record's .toml.  ``extra`` holds
    metadata this module does not interpret (unknown top-level keys and tables, unknown
    keys of [scenario] / [sampling]); the writer writes it back unchanged.
    """
    name: str
    t: np.ndarray                       # s
    x: dict[str, np.ndarray]            # m, per plane
    y: dict[str, np.ndarray]            # m, per plane
    speed: np.ndarray                   # rotor spin, rad/s
    rig: str
    speed0: float                       # rad/s at t = 0
    t_fail: float                       # s, AMB failure instant
    rate: float                         # Hz
    forces: dict[str, np.ndarray] = field(default_factory=dict)  # N, per channel
    notes: dict = field(default_factory=dict)
    path: Path | None = None            # the .toml it was read from
    extra: dict = field(default_factory=dict)

    # ----- helpers --------------------------------------------------------------------
    @property
    def dt(self) -> float:
        """Sampling step, s."""
        return 1.0 / self.rate

    @property
    def n_samples(self) -> int:
        return int(len(self.t))

    @property
    def duration(self) -> float:
        """Time from the first to the last sample, s."""
        return float(self.t[-1] - self.t[0]) if len(self.t) else 0.0

    @property
    def t_end(self) -> float:
        return float(self.t[-1])

    def plane_xy(self, plane: str) -> tuple[np.ndarray, np.ndarray]:
        """(x, y) of the journal centre at bearing plane ``plane``, m."""
        if plane not in self.x:
            raise KeyError(f"record {self.name!r} has no bearing plane {plane!r}")
        return self.x[plane], self.y[plane]

    @property
    def positions(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        return {p: self.plane_xy(p) for p in self.x}

    def plane_force(self, plane: str) -> tuple[np.ndarray, np.ndarray] | None:
        """(Fx, Fy) mount force at plane ``plane``, N; None unless both channels exist."""
        fx, fy = self.forces.get(f"Fx_{plane}"), self.forces.get(f"Fy_{plane}")
        return None if fx is None or fy is None else (fx, fy)

    @property
    def mount_forces(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Planes with both force channels -> (Fx, Fy), N."""
        out = {}
        for plane in PLANES:
            pair = self.plane_force(plane)
            if pair is not None:
                out[plane] = pair
        return out

    def columns(self) -> dict[str, np.ndarray]:
        """All channels by CSV column name, SI, in the canonical column order."""
        cols = {"t": self.t}
        for plane in PLANES:
            if plane in self.x:
                cols[f"x_{plane}"] = self.x[plane]
                cols[f"y_{plane}"] = self.y[plane]
        cols["speed"] = self.speed
        for name in FORCE_COLUMNS:
            if name in self.forces:
                cols[name] = self.forces[name]
        return cols


# ----- reading ----------------------------------------------------------------------------
def read_record(path: str | Path) -> DropRecord:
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

    rig = _check_rig(meta, toml_path)
    scenario = _table(meta, "scenario", where, required=True)
    sampling = _table(meta, "sampling", where, required=True)
    speed0 = _meta_number(scenario, "scenario", "speed0", where)
    t_fail = _meta_number(scenario, "scenario", "t_fail", where)
    rate = _meta_number(sampling, "sampling", "rate", where)
    if rate <= 0:
        raise RecordError(f"{where}: key 'sampling.rate' must be positive, got {rate!r}")
    units = _table(meta, "units", where, required=False)
    notes = _table(meta, "notes", where, required=False)

    data = meta.get("data", f"{toml_path.stem}.csv")
    if not isinstance(data, str) or not data:
        raise RecordError(f"{where}: key 'data' must be a file name, got {data!r}")
    csv_path = toml_path.parent / data
    columns = _read_csv(csv_path, units, where)

    t = columns["t"]
    _check_time(t, rate, str(csv_path))

    extra = {k: copy.deepcopy(v) for k, v in meta.items() if k not in KNOWN_TOP_KEYS}
    for table_name, table, known in (("scenario", scenario, SCENARIO_KEYS),
                                     ("sampling", sampling, SAMPLING_KEYS)):
        unknown = {k: copy.deepcopy(v) for k, v in table.items() if k not in known}
        if unknown:
            extra[table_name] = unknown

    return DropRecord(
        name=toml_path.stem, t=t,
        x={p: columns[f"x_{p}"] for p in PLANES}, y={p: columns[f"y_{p}"] for p in PLANES},
        speed=columns["speed"], rig=rig, speed0=speed0, t_fail=t_fail, rate=rate,
        forces={c: columns[c] for c in FORCE_COLUMNS if c in columns},
        notes=copy.deepcopy(notes), path=toml_path, extra=extra)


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

    wanted = [c for c in REQUIRED_COLUMNS + FORCE_COLUMNS if c in index]
    out = {}
    for name in wanted:
        factor = _unit_factor(units, name, toml_where)
        j = index[name]
        fields = [row[j] for row in body]
        values = _parse_column(fields, name, where)
        out[name] = values * factor if factor != 1.0 else values
    return out


def _unit_factor(units: dict, column: str, toml_where: str) -> float:
    unit = units.get(column, SI_UNIT[column])
    allowed = UNITS_BY_COLUMN[column]
    if not isinstance(unit, str) or unit not in allowed:
        raise RecordError(f"{toml_where}: unknown unit {unit!r} for column '{column}' "
                          f"(key 'units.{column}'; allowed: {', '.join(allowed)})")
    return allowed[unit]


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


def _check_time(t: np.ndarray, rate: float, where: str) -> None:
    steps = np.diff(t)
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        i = int(bad[0]) + 1  # sample index of the offending sample
        raise RecordError(f"{where}: column 't' row {i + 2}: t is not strictly increasing "
                          f"({t[i - 1]!r} then {t[i]!r})")
    deviation = np.abs(steps * rate - 1.0)
    bad = np.flatnonzero(deviation > UNIFORM_STEP_TOLERANCE)
    if bad.size:
        i = int(bad[0]) + 1
        raise RecordError(f"{where}: column 't' row {i + 2}: non-uniform time step "
                          f"{steps[i - 1]!r} s, expected 1/rate = {1.0 / rate!r} s "
                          f"(tolerance {UNIFORM_STEP_TOLERANCE:g} relative)")


def _one_line(err: Exception) -> str:
    return " ".join(str(err).split())


# ----- writing ----------------------------------------------------------------------------
def validate_record(record: DropRecord) -> None:
    """Check that ``record`` satisfies the reader's rules, so that a written record can be
    read back.  Raises `RecordError`."""
    where = f"record {record.name!r}"
    for key in ("speed0", "t_fail", "rate"):
        value = getattr(record, key)
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) \
                or not math.isfinite(value):
            raise RecordError(f"{where}: {key} must be a finite number, got {value!r}")
    if record.rate <= 0:
        raise RecordError(f"{where}: rate must be positive")
    if sorted(record.x) != sorted(PLANES) or sorted(record.y) != sorted(PLANES):
        raise RecordError(f"{where}: positions must be given for planes A and B")
    unknown = set(record.forces) - set(FORCE_COLUMNS)
    if unknown:
        raise RecordError(f"{where}: unknown force channels {sorted(unknown)}")
    columns = record.columns()
    n = len(record.t)
    if n < 2:
        raise RecordError(f"{where}: needs at least 2 samples")
    for name, values in columns.items():
        arr = np.asarray(values, dtype=float)
        if arr.shape != (n,):
            raise RecordError(f"{where}: column '{name}' has shape {arr.shape}, expected ({n},)")
        if not np.isfinite(arr).all():
            raise RecordError(f"{where}: column '{name}' row {int(np.argmin(np.isfinite(arr))) + 2}"
                              ": value is not finite")
    _check_time(np.asarray(record.t, dtype=float), float(record.rate), where)


def _relocated_rig(record: DropRecord, folder: Path) -> str:
    """The rig entry for a record written into ``folder``: a relative rig path is
    re-expressed relative to the new folder so it still points at the same file."""
    rig = record.rig
    if rig in known_rigs() or Path(rig).is_absolute() or record.path is None:
        return rig
    target = (Path(record.path).parent / rig).resolve()
    try:
        return os.path.relpath(target, folder.resolve())
    except ValueError:  # different drive on Windows
        return str(target)


def write_record(record: DropRecord, path: str | Path) -> Path:
    """Write ``record`` as ``path`` (NAME.toml) plus NAME.csv in the same folder, SI units,
    floats written with repr so they read back bit-identical.

    Both files are written completely or not at all: each goes to a temporary file in the
    destination folder, then is renamed into place (CSV first).  If renaming the TOML
    fails, the CSV is put back as it was (restored from a hard link or copy when a record
    was being overwritten, removed otherwise).  Returns the path of the TOML.
    """
    validate_record(record)
    toml_path = Path(path)
    if toml_path.suffix != ".toml":
        raise RecordError(f"{toml_path}: a drop record is written as NAME.toml")
    folder = toml_path.parent if str(toml_path.parent) else Path(".")
    csv_path = toml_path.with_suffix(".csv")

    columns = {k: np.asarray(v, dtype=float).tolist() for k, v in record.columns().items()}
    csv_text = ",".join(columns) + "\n" + "".join(
        ",".join(map(repr, row)) + "\n" for row in zip(*columns.values()))

    meta = {"format": FORMAT, "rig": _relocated_rig(record, folder), "data": csv_path.name}
    meta["scenario"] = {"speed0": float(record.speed0), "t_fail": float(record.t_fail)}
    meta["sampling"] = {"rate": float(record.rate)}
    extra = copy.deepcopy(record.extra)
    for table in ("scenario", "sampling"):
        for key, value in extra.pop(table, {}).items():
            meta[table].setdefault(key, value)
    meta["units"] = {name: SI_UNIT[name] for name in columns}
    if record.notes:
        meta["notes"] = copy.deepcopy(record.notes)
    for key, value in extra.items():
        if key not in meta:
            meta[key] = value
    try:
        toml_text = tomli_w.dumps(meta)
    except TypeError as err:
        raise RecordError(f"{toml_path}: metadata cannot be written as TOML ({err})") from None

    temps: list[str] = []
    backup: str | None = None
    csv_placed = False
    try:
        tmp_csv = _write_temp(folder, csv_path.name, csv_text, temps)
        tmp_toml = _write_temp(folder, toml_path.name, toml_text, temps)
        if csv_path.exists():
            backup = _backup_of(csv_path, folder, temps)
        os.replace(tmp_csv, csv_path)
        csv_placed = True
        os.replace(tmp_toml, toml_path)
        csv_placed = False  # both in place: nothing to undo
    except BaseException:
        if csv_placed:  # the CSV is new but the TOML is not: undo the CSV
            if backup is not None:
                os.replace(backup, csv_path)
            else:
                _unlink_quietly(str(csv_path))
        raise
    finally:
        for name in temps:
            _unlink_quietly(name)
    return toml_path


def _write_temp(folder: Path, final_name: str, text: str, temps: list[str]) -> str:
    fd, name = tempfile.mkstemp(dir=folder, prefix=f".{final_name}.", suffix=".tmp")
    temps.append(name)
    with os.fdopen(fd, "w", encoding="utf-8", newline="") as handle:
        handle.write(text)
        handle.flush()
        os.fchmod(handle.fileno(), 0o644)  # mkstemp makes 0600; a record is ordinary data
        os.fsync(handle.fileno())
    return name


def _backup_of(existing: Path, folder: Path, temps: list[str]) -> str:
    """A second name for the current content of ``existing`` (hard link when possible),
    so a failed write can put it back."""
    fd, name = tempfile.mkstemp(dir=folder, prefix=f".{existing.name}.", suffix=".bak")
    os.close(fd)
    temps.append(name)
    os.unlink(name)
    try:
        os.link(existing, name)
    except OSError:
        import shutil
        shutil.copy2(existing, name)
    return name


def _unlink_quietly(name: str) -> None:
    try:
        os.unlink(name)
    except FileNotFoundError:
        pass
