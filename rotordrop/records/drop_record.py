"""Drop records: the exchange format for measured and simulated delevitations.

In memory a record is a `DropRecord` holding SI values only (s, m, rad/s, N), whatever
units the files used.  On disk the project's own format ("drop-record/1") is ``NAME.toml``
(metadata) plus ``NAME.csv`` (samples), read by ``records.reader`` and written by
``records.writer``; see docs/records.md for the layout and every rule the reader
enforces.  This module holds the type and the rules every record obeys
(``validate_record``), whichever file it came from.

Row numbers in error messages are 1-based line numbers of the CSV file: the header is
line 1, so the first sample is "row 2".
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..planes import PLANES, POSITION_COLUMNS
from ..rig_measurement import chain_values

FORMAT = "drop-record/1"
MAT_FORMAT = "matlab-drop/1"    # records.mat's (named here: the registry does not load that reader to name it)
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

UNIFORM_STEP_TOLERANCE = 1e-6  # relative, docs/spec/drop-record.md
POSITION_LIMIT = 0.1   # m: no journal in a backup bearing is this far off the sensor axis
                       # (clearances are below 1 mm, proximity sensors read a few mm), so a
                       # sample beyond it is a sensor or logging fault, not motion
KNOWN_TOP_KEYS = ("format", "rig", "data", "scenario", "sampling", "units", "notes", "measurement")
SCENARIO_KEYS = ("speed0", "t_fail")
SAMPLING_KEYS = ("rate",)


class RecordWarning(UserWarning):
    """A record was read, but some of its samples were set aside (the message names the
    file, the columns and how many)."""


class RecordError(InputError):
    """A drop record is malformed.  The message names the file and the key, or the column
    and row, on one line."""


@dataclass
class DropRecord:
    """One drop, in SI units.

    ``x`` and ``y`` map a bearing plane ("A", "B") to the journal-centre coordinate
    arrays (m); ``forces`` maps the mount-force channels present in the record
    ("Fx_A", "Fy_A", "Fx_B", "Fy_B") to arrays (N).  ``rig`` is the rig as written in the
    file: a known rig name or a path relative to the record's .toml.  ``extra`` is
    always empty for a record read from a file (a drop-record/1 file is strict: an unknown
    key is refused, docs/records.md "Strict keys"); a record built in memory with
    ``extra`` is refused by the writer, so free metadata goes into ``notes``.
    ``measurement`` holds the record's own ``[measurement]`` table: overrides of the
    rig's measurement chain (``chain.model.record_chain``), validated by the reader.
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
    measurement: dict = field(default_factory=dict)   # overrides of the rig's measurement chain

    # ----- helpers --------------------------------------------------------------------
    def since(self, t0: float) -> "DropRecord":
        """The samples from ``t0`` (s) on (all of them when the record starts there)."""
        first = int(np.searchsorted(self.t, t0 - 0.5 / self.rate))
        if first == 0:
            return self
        cut = {"t": self.t[first:], "x": {p: v[first:] for p, v in self.x.items()},
               "y": {p: v[first:] for p, v in self.y.items()}, "speed": self.speed[first:],
               "forces": {c: v[first:] for c, v in self.forces.items()}}
        return replace(self, **cut)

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



def unit_factor(units: dict, column: str, toml_where: str) -> float:
    """The factor that turns ``column``'s values, in the unit ``units`` gives it (SI by
    default), into SI; an unknown unit is a `RecordError` naming ``toml_where``."""
    unit = units.get(column, SI_UNIT[column])
    allowed = UNITS_BY_COLUMN[column]
    if not isinstance(unit, str) or unit not in allowed:
        raise RecordError(f"{toml_where}: unknown unit {unit!r} for column '{column}' "
                          f"(key 'units.{column}'; allowed: {', '.join(allowed)})")
    return allowed[unit]


def check_time(t: np.ndarray, rate: float, where: str) -> None:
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
    if record.extra:
        raise RecordError(f"{where}: metadata {', '.join(map(repr, record.extra))} is not a drop-record/1 key "
                          "and would be refused when read back; put free metadata in notes")
    if sorted(record.x) != sorted(PLANES) or sorted(record.y) != sorted(PLANES):
        raise RecordError(f"{where}: positions must be given for planes A and B")
    chain_values(record.measurement or {}, where, RecordError)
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
    check_time(np.asarray(record.t, dtype=float), float(record.rate), where)


_WARNED: set[str] = set()   # what was already said, so a record analysed n times warns once


def off_the_axis(values) -> np.ndarray:
    """Which position samples (m) cannot be motion: farther than POSITION_LIMIT from the
    sensor axis, or not finite."""
    return ~(np.abs(np.asarray(values)) <= POSITION_LIMIT)


def without_impossible_positions(record: DropRecord) -> DropRecord:
    """``record``, or a copy of it with the position samples that cannot be motion set
    aside: those farther than POSITION_LIMIT (m) from the sensor axis are replaced by
    linear interpolation in time between the nearest kept samples of their column, and a
    `RecordWarning` names the file, the columns and the counts.  The analyses start with
    this; the record itself is never changed.  A column with no sample left is an
    error."""
    where = str(record.path or record.name)
    kept = {"x": dict(record.x), "y": dict(record.y)}
    aside = {}
    for axis, channels in kept.items():
        for plane, values in channels.items():
            bad = off_the_axis(values)
            if not bad.any():
                continue
            column = f"{axis}_{plane}"
            if bad.all():
                raise RecordError(f"{where}: column '{column}': every sample is more than {POSITION_LIMIT} m "
                                  "off the sensor axis")
            values = np.array(values, dtype=float)
            values[bad] = np.interp(record.t[bad], record.t[~bad], values[~bad])
            channels[plane] = values
            aside[column] = np.flatnonzero(bad)
    if not aside:
        return record
    total = sum(len(index) for index in aside.values())
    parts = ", ".join(f"{column}: {len(index)} (first at t = {record.t[index[0]]:.6g} s)"
                      for column, index in aside.items())
    message = (f"{where}: {total} position sample{'s' if total > 1 else ''} more than {POSITION_LIMIT} m off the "
               f"sensor axis set aside ({parts}); each is replaced by interpolation between its neighbours")
    if message not in _WARNED:
        _WARNED.add(message)
        warnings.warn(RecordWarning(message), stacklevel=2)
    return replace(record, x=kept["x"], y=kept["y"])
