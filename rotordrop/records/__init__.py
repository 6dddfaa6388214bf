"""Drop records: the `DropRecord` type, its readers and its writer.

``read_record(path)`` picks the reader from ``READERS`` by the file's suffix; a reader is
a function ``read(path) -> DropRecord`` that raises `RecordError` (an `InputError`)
naming the file and what is wrong.  A new record format is one more entry::

    from rotordrop.records import RecordFormat, register_reader
    register_reader(RecordFormat("my-format/1", (".h5",), read_my_drop))

Two formats are registered: the project's own, "drop-record/1" (``NAME.toml`` +
``NAME.csv``), the one ``write_record`` writes, and MATLAB drops, "matlab-drop/1"
(``NAME.mat`` with an optional ``NAME.mapping.toml``, ``records.mat``); see
docs/records.md.  A reader never changes a record; the
analyses set aside position samples that cannot be motion (farther than
``POSITION_LIMIT`` off the sensor axis) with a `RecordWarning`
(``without_impossible_positions``).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from . import mat
from .drop_record import (FORMAT, POSITION_LIMIT, DropRecord, RecordError, RecordWarning, validate_record,
                          without_impossible_positions)
from .reader import read_drop_record
from .writer import write_record


@dataclass(frozen=True)
class RecordFormat:
    """A record file format: its name, the file suffixes it is read from (lower case,
    with the dot) and its reader."""
    name: str
    suffixes: tuple[str, ...]
    read: Callable[[Path], DropRecord]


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


def read_record(path: str | Path) -> DropRecord:
    """Read the drop record at ``path`` with the reader of its format (by suffix)."""
    return reader_for(path).read(Path(path))


register_reader(RecordFormat(FORMAT, (".toml",), read_drop_record))
register_reader(RecordFormat(mat.FORMAT, (".mat",), mat.read_mat_drop))

__all__ = ["FORMAT", "POSITION_LIMIT", "READERS", "DropRecord", "RecordError", "RecordFormat", "RecordWarning",
           "read_record", "reader_for", "register_reader", "validate_record", "without_impossible_positions",
           "write_record"]
