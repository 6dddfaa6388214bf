"""The reader of MATLAB drops, "matlab-drop/1": ``NAME.mat`` (one vector per channel,
read with ``scipy.io.loadmat``) and, beside it, an optional ``NAME.mapping.toml`` that
says which MATLAB variable is which record column, in which unit, and gives the
metadata the ``.mat`` does not hold (docs/records.md)::

    format = "rotordrop-mat-mapping/1"
    rig = "reference"
    [scenario]
    speed0 = 1047.2           # rad/s
    t_fail = 0.05             # s
    [sampling]
    rate = 20000.0            # Hz; default: 1 / the step of the time vector
    [columns]                 # record column = MATLAB variable
    t = "time"
    x_A = "X_de"
    [units]                   # record column = unit of its MATLAB variable
    x_A = "um"

Without a mapping file (or for what it leaves out) a column is the variable of the same
name, the metadata are the scalar variables ``rig``, ``speed0``, ``t_fail`` and ``rate``,
and the units come from a struct variable ``units`` (``units.x_A = 'um'``), else SI.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..files import check_keys, read_toml
from ..rig import known_rigs
from .channels import Channel, ChannelTable
from .hdf5 import Hdf5Channels, is_hdf5_file
from .drop_record import (FORCE_COLUMNS, MAT_FORMAT, PLANES, POSITION_COLUMNS, SI_UNIT, DropRecord, RecordError,
                          check_time, unit_factor)
from .import_map import ChannelSpec, ImportMap

FORMAT = MAT_FORMAT
MAPPING_FORMAT = "rotordrop-mat-mapping/1"
MAPPING_KEYS = ("format", "rig", "scenario", "sampling", "columns", "units")
MAPPING_SUFFIX = ".mapping.toml"
REQUIRED = ("t",) + POSITION_COLUMNS + ("speed",)


def mapping_path(mat_path: Path) -> Path:
    return mat_path.with_name(mat_path.stem + MAPPING_SUFFIX)


def read_mat_drop(path: str | Path) -> DropRecord:
    """Read ``NAME.mat`` (and its ``NAME.mapping.toml`` if there is one) into a
    `DropRecord` in SI units.  Raises `RecordError` naming the file and the variable,
    key or column for anything missing, malformed or in an unknown unit."""
    mat_path = Path(path)
    variables = _load(mat_path)
    mapping_file = mapping_path(mat_path)
    mapping = _read_mapping(mapping_file) if mapping_file.is_file() else {}
    where = str(mapping_file if mapping else mat_path)
    names = {column: mapping.get("columns", {}).get(column, column) for column in REQUIRED + FORCE_COLUMNS}
    units = {**_struct(variables.get("units"), mat_path), **mapping.get("units", {})}
    columns = {}
    for column, variable in names.items():
        if variable not in variables:
            if column in REQUIRED:
                raise RecordError(f"{mat_path}: no variable {variable!r} for column '{column}'"
                                  + (f" (mapped in {mapping_file})" if variable != column else ""))
            continue
        columns[column] = _vector(variables[variable], variable, mat_path) * unit_factor(units, column, where)
    n = columns["t"].size
    for column, values in columns.items():
        if values.size != n:
            raise RecordError(f"{mat_path}: variable {names[column]!r} ('{column}') has {values.size} samples, "
                              f"the time vector {n}")
    if n < 2:
        raise RecordError(f"{mat_path}: needs at least 2 samples, found {n}")
    meta = _metadata(mapping, variables, mat_path, where, columns["t"])
    check_time(columns["t"], meta["rate"], str(mat_path))
    return DropRecord(
        name=mat_path.stem, t=columns["t"],
        x={p: columns[f"x_{p}"] for p in PLANES}, y={p: columns[f"y_{p}"] for p in PLANES},
        speed=columns["speed"], rig=meta["rig"], speed0=meta["speed0"], t_fail=meta["t_fail"], rate=meta["rate"],
        forces={c: columns[c] for c in FORCE_COLUMNS if c in columns},
        notes={"source": f"{mat_path.name} ({FORMAT})"}, path=mat_path)


def _load(mat_path: Path) -> dict:
    import scipy.io   # here: reading a MATLAB file is the only use, and scipy.io is slow to import
    try:
        raw = scipy.io.loadmat(str(mat_path), squeeze_me=True, simplify_cells=True)
    except FileNotFoundError:
        raise RecordError(f"{mat_path}: record file not found") from None
    except (OSError, ValueError, TypeError, NotImplementedError,
            scipy.io.matlab.MatReadError) as err:   # scipy's ways of refusing a file
        raise RecordError(f"{mat_path}: not a readable MATLAB file ({' '.join(str(err).split())})") from None
    return {k: v for k, v in raw.items() if not k.startswith("__")}


def _read_mapping(mapping_file: Path) -> dict:
    mapping = read_toml(mapping_file, RecordError, "mapping")
    if mapping.get("format") != MAPPING_FORMAT:
        raise RecordError(f"{mapping_file}: key 'format' must be {MAPPING_FORMAT!r}, got {mapping.get('format')!r}")
    check_keys(mapping, MAPPING_KEYS, str(mapping_file), RecordError)
    for table, known in (("columns", tuple(SI_UNIT)), ("units", tuple(SI_UNIT)), ("scenario", ("speed0", "t_fail")),
                         ("sampling", ("rate",))):
        if not isinstance(mapping.get(table, {}), dict):
            raise RecordError(f"{mapping_file}: key '{table}' must be a table [{table}]")
        check_keys(mapping.get(table, {}), known, str(mapping_file), RecordError, f"{table}.")
    for column, variable in mapping.get("columns", {}).items():
        if not isinstance(variable, str) or not variable:
            raise RecordError(f"{mapping_file}: [columns].{column} must be a MATLAB variable name")
    return mapping


def _struct(value, mat_path: Path) -> dict:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise RecordError(f"{mat_path}: variable 'units' must be a struct of unit names")
    return value


def _vector(value, variable: str, mat_path: Path) -> np.ndarray:
    try:
        values = np.asarray(value, dtype=float).ravel()
    except (TypeError, ValueError):
        raise RecordError(f"{mat_path}: variable {variable!r} is not numeric") from None
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        raise RecordError(f"{mat_path}: variable {variable!r} sample {int(bad[0]) + 1}: value is not finite")
    return values


def _metadata(mapping: dict, variables: dict, mat_path: Path, where: str, t: np.ndarray) -> dict:
    def number(table: str, key: str, default=None):
        value = mapping.get(table, {}).get(key, variables.get(key, default))
        if value is None:
            raise RecordError(f"{where}: missing '{table}.{key}' (a key of the mapping file or a scalar "
                              f"variable {key!r} of the .mat)")
        value = np.asarray(value).squeeze()[()] if isinstance(value, np.ndarray) else value
        if isinstance(value, bool) or not isinstance(value, (int, float, np.number)) or not math.isfinite(value):
            raise RecordError(f"{where}: '{table}.{key}' must be a finite number, got {value!r}")
        return float(value)
    rig = mapping.get("rig", variables.get("rig"))
    if not isinstance(rig, str) or not rig.strip():
        raise RecordError(f"{where}: missing 'rig' (a rig name or a rig file relative to {mat_path.name})")
    if rig not in known_rigs() and not (mat_path.parent / rig).is_file():
        raise RecordError(f"{where}: 'rig' = {rig!r} is neither a known rig ({', '.join(known_rigs())}) "
                          f"nor a rig file relative to this record")
    rate = number("sampling", "rate", 1.0 / float(np.median(np.diff(t))) if t.size > 1 else None)
    if rate <= 0:
        raise RecordError(f"{where}: 'sampling.rate' must be positive, got {rate!r}")
    return {"rig": rig, "speed0": number("scenario", "speed0"), "t_fail": number("scenario", "t_fail"),
            "rate": rate}


_METADATA = ("speed0", "t_fail", "rate")


def open_mat_channels(path: str | Path) -> ChannelTable:
    """The vectors of ``NAME.mat`` as channels, for ``rotordrop import`` and a column map.
    The reader's rules give the default map: the mapping file beside it if there is one,
    else each record column is the variable of its name, in the unit of the ``units``
    struct; the scalars ``rig``, ``speed0``, ``t_fail`` and ``rate`` are the file's
    metadata."""
    mat_path = Path(path)
    if _is_hdf5(mat_path):   # MATLAB v7.3 files are HDF5, which scipy does not read: datasets by name
        return Hdf5Channels(mat_path, kind="MATLAB v7.3 (HDF5)")
    variables = _load(mat_path)
    units = _struct(variables.get("units"), mat_path)
    channels, metadata = {}, {}
    for name, value in variables.items():
        if name == "rig" and isinstance(value, str):
            metadata["rig"] = value
        elif name in _METADATA and np.ndim(value) == 0 and isinstance(np.asarray(value)[()], (int, float, np.number)):
            metadata[name] = float(np.asarray(value)[()])
        elif isinstance(value, np.ndarray) and value.dtype.kind in "iuf" and value.size >= 2:
            channels[name] = Channel(name, np.asarray(value, dtype=float).ravel(), unit=units.get(name))
    mapping_file = mapping_path(mat_path)
    if mapping_file.is_file():
        mapping = _read_mapping(mapping_file)
        names = mapping.get("columns", {})
        default = ImportMap(
            channels={c: ChannelSpec(names.get(c, c), mapping.get("units", {}).get(c, units.get(c)))
                      for c in REQUIRED + FORCE_COLUMNS if c in REQUIRED or names.get(c, c) in channels},
            rig=mapping.get("rig"), speed0=mapping.get("scenario", {}).get("speed0"),
            t_fail=mapping.get("scenario", {}).get("t_fail"), rate=mapping.get("sampling", {}).get("rate"),
            path=mapping_file)
    else:
        default = ImportMap(channels={c: ChannelSpec(c) for c in REQUIRED + FORCE_COLUMNS if c in channels})
    return ChannelTable(mat_path, "MATLAB", channels, metadata, default)


def _is_hdf5(mat_path: Path) -> bool:
    return mat_path.is_file() and is_hdf5_file(mat_path)
