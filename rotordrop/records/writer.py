"""The writer of the project's record format, "drop-record/1" (docs/records.md): both
files written completely or not at all."""
from __future__ import annotations

import copy
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import tomli_w

from ..rig import known_rigs
from .drop_record import FORMAT, SI_UNIT, DropRecord, RecordError, validate_record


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
    if record.measurement:
        meta["measurement"] = copy.deepcopy(record.measurement)
    meta["units"] = {name: SI_UNIT[name] for name in columns}
    if record.notes:
        meta["notes"] = copy.deepcopy(record.notes)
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
        shutil.copy2(existing, name)
    return name


def _unlink_quietly(name: str) -> None:
    try:
        os.unlink(name)
    except FileNotFoundError:
        pass

