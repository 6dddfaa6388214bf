"""Drop records: the `DropRecord` type, its readers and its writer.

``read_record(path)`` picks the reader from ``READERS`` by the file's suffix; a reader is
a function ``read(path) -> DropRecord`` that raises `RecordError` (an `InputError`)
naming the file and what is wrong.  A new record format is one more entry::

    from rotordrop.records import RecordFormat, register_reader
    register_reader(RecordFormat("my-format/1", (".h5",), read_my_drop))

The project's own format is "drop-record/1" (``NAME.toml`` + ``NAME.csv``), the one
``write_record`` writes.  DAQ files are read through a column map (``records.import_map``,
the shared ``records.importing``): MATLAB drops, "matlab-drop/1" (``NAME.mat``, read
without a map by the rules of ``records.mat``), delimited text ("delimited-text/1",
``.csv``/``.txt``/``.tsv``/``.dat``), HDF5 ("hdf5-drop/1", ``records.hdf5``) and LabVIEW
TDMS ("tdms-drop/1", ``records.tdms``).  A format that can be read through a map has a
``channels(path, import_map) -> ChannelFile``; ``read_record(path, column_map)`` and
``import_record`` use it, and its plain ``read(path)`` takes the map ``NAME.map.toml``
beside the file.  See docs/records.md.  A reader never changes a record; the
analyses set aside position samples that cannot be motion (farther than
``POSITION_LIMIT`` off the sensor axis) with a `RecordWarning`
(``without_impossible_positions``).
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from .drop_record import (FORMAT, MAT_FORMAT, POSITION_LIMIT, DropRecord, RecordError, RecordWarning,
                          off_the_axis, validate_record, without_impossible_positions)
from .writer import write_record

# the readers' modules are loaded when first asked for: a command that writes a drop-record/1
# record and reads none (``simulate``) pays at its start for neither the DAQ files' readers
# (~10 ms) nor the record reader
_LAZY = {"ImportMap": "import_map", "read_map": "import_map", "ImportOptions": "importing",
         "record_from_channels": "importing", "ChannelFile": "channels"}


def __getattr__(name: str):
    if name in _LAZY:
        module = importlib.import_module(f"{__name__}.{_LAZY[name]}")
        return getattr(module, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _module(name: str):
    return importlib.import_module(f"{__name__}.{name}")


@dataclass(frozen=True)
class RecordFormat:
    """A record file format: its name, the file suffixes it is read from (lower case,
    with the dot) and its reader."""
    name: str
    suffixes: tuple[str, ...]
    read: Callable[[Path], DropRecord]
    channels: Callable[[Path, ImportMap], ChannelFile] | None = None   # for formats read through a column map


READERS: dict[str, RecordFormat] = {}   # format name -> RecordFormat


def register_reader(record_format: RecordFormat) -> RecordFormat:
    """Add a record format; a suffix another format already reads is refused."""
    for other in READERS.values():
        taken = set(other.suffixes) & set(record_format.suffixes)
        if other.name != record_format.name and taken:
            raise RecordError(f"record format {record_format.name!r}: suffix {sorted(taken)[0]} "
                              f"is already read as {other.name!r}")
    READERS[record_format.name] = record_format
    return record_format


def reader_for(path: str | Path) -> RecordFormat:
    """The format whose suffixes include ``path``'s; any other file is read as the
    project's own format, whose reader then says what is wrong with it."""
    suffix = Path(path).suffix.lower()
    for record_format in READERS.values():
        if suffix in record_format.suffixes:
            return record_format
    return READERS[FORMAT]


def read_record(path: str | Path, column_map: str | Path | ImportMap | None = None) -> DropRecord:
    """Read the drop record at ``path`` with the reader of its format (by suffix), through
    ``column_map`` (a map file or an `ImportMap`) if one is given."""
    if column_map is not None:
        return import_record(path, column_map)
    return reader_for(path).read(Path(path))


def open_channels(path: str | Path, import_map: ImportMap | None = None) -> ChannelFile:
    """The channels of the DAQ file at ``path`` (its format by suffix), through
    ``import_map`` (default: an empty map)."""
    import_map = import_map if import_map is not None else _module("import_map").ImportMap()
    record_format = reader_for(path)
    if record_format.channels is None:
        raise RecordError(f"{path}: {record_format.name} files are not read through a column map (a "
                          f"drop-record/1 record is read as it is; DAQ files: {', '.join(_map_suffixes())})")
    return record_format.channels(Path(path), import_map)


def import_record(path: str | Path, column_map: str | Path | ImportMap,
                  options: ImportOptions | None = None) -> DropRecord:
    """The drop record the DAQ file at ``path`` holds under ``column_map`` (``options``:
    default ``ImportOptions()``)."""
    maps, importing = _module("import_map"), _module("importing")
    import_map = column_map if isinstance(column_map, maps.ImportMap) else maps.read_map(column_map)
    options = options if options is not None else importing.ImportOptions()
    return importing.record_from_channels(open_channels(path, import_map), import_map, options)


def map_beside(path: str | Path) -> Path:
    """Where a DAQ file's own column map is looked for: ``NAME.map.toml`` beside it."""
    return Path(path).with_name(Path(path).stem + ".map.toml")


def _read_with_map_beside(path: Path) -> DropRecord:
    beside = map_beside(path)
    if not beside.is_file():
        record = path.with_suffix(".toml")
        hint = f"; or read the record {record.name} whose data this is" if record.is_file() else ""
        raise RecordError(f"{path}: a {reader_for(path).name} file is read through a column map: give --map MAP.toml "
                          f"or put {beside.name} beside it (docs/records.md){hint}")
    return import_record(path, beside)


def _map_suffixes() -> list[str]:
    return [s for f in READERS.values() if f.channels is not None for s in f.suffixes]


register_reader(RecordFormat(FORMAT, (".toml",), lambda path: _module("reader").read_drop_record(path)))
register_reader(RecordFormat(MAT_FORMAT, (".mat",), lambda path: _module("mat").read_mat_drop(path),
                             lambda path, _: _module("mat").open_mat_channels(path)))
register_reader(RecordFormat("delimited-text/1", (".csv", ".txt", ".tsv", ".dat"), _read_with_map_beside,
                             lambda path, import_map: _module("delimited").open_delimited(path, import_map.text)))
register_reader(RecordFormat("hdf5-drop/1", (".h5", ".hdf5", ".he5"), _read_with_map_beside,
                             lambda path, _: _module("hdf5").Hdf5Channels(path)))
register_reader(RecordFormat("tdms-drop/1", (".tdms",), _read_with_map_beside,
                             lambda path, _: _module("tdms").TdmsChannels(path)))

__all__ = ["FORMAT", "POSITION_LIMIT", "READERS", "DropRecord", "ImportMap", "ImportOptions", "RecordError",
           "RecordFormat", "RecordWarning", "import_record", "map_beside", "open_channels", "read_map", "read_record",
           "reader_for", "record_from_channels", "register_reader", "validate_record",
           "off_the_axis", "without_impossible_positions", "write_record"]
