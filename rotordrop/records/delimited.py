"""Delimited text exports (CSV, semicolon or tab separated, decimal point or comma, lines
of metadata above the column names) opened as channels.  What is not given in the map's
[text] table or by flags is detected: the delimiter, the header line and the decimal
mark (docs/records.md, "Importing DAQ files")."""
from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np

from .channels import Channel, ChannelTable, split_unit
from .drop_record import RecordError
from .import_map import TextOptions

KIND = "delimited text"
# Tab and semicolon first: a file that writes decimal commas must separate its fields with
# something else, and a comma then splits every number in two just as consistently.
_DELIMITERS = ("\t", ";", ",", "|")
_MISSING = {"", "nan", "+nan", "-nan", "na", "n/a", "null"}
_DECIMAL_COMMA = re.compile(r"^\s*[+-]?\d+,\d*(?:[eE][+-]?\d+)?\s*$")
_SAMPLE_LINES = 50


def open_delimited(path: str | Path, text: TextOptions = TextOptions()) -> ChannelTable:
    """The channels of a delimited text file; a file that cannot be read or laid out as a
    header and rows of numbers is a `RecordError` naming the file (and the line)."""
    path = Path(path)
    lines = _lines(path)
    delimiter = text.delimiter or _detect_delimiter(path, lines)
    if delimiter == "\\t":
        delimiter = "\t"
    try:
        rows = list(csv.reader(lines, delimiter=delimiter))
    except csv.Error as err:
        raise RecordError(f"{path}: not valid delimited text ({' '.join(str(err).split())})") from None
    width = len(rows[-1])
    header_index = text.header_line - 1 if text.header_line else _detect_header(path, rows, width)
    if header_index >= len(rows) - 2:
        raise RecordError(f"{path}: the header line {header_index + 1} leaves fewer than 2 rows of samples")
    header = [name.strip() or f"column {j + 1}" for j, name in enumerate(rows[header_index])]
    body = rows[header_index + 1:]
    for i, row in enumerate(body):
        if len(row) != len(header):
            raise RecordError(f"{path}: row {header_index + i + 2} has {len(row)} fields, the header "
                              f"(line {header_index + 1}) has {len(header)}")
    decimal = text.decimal or ("," if delimiter != "," and any(_DECIMAL_COMMA.match(f) for f in body[0]) else ".")
    first_row = header_index + 2
    channels = {}
    for j, name in enumerate(header):
        if name in channels:
            continue    # a repeated name: the first column of that name is the channel
        values = _numbers(path, name, [row[j] for row in body], decimal, first_row)
        channels[name] = Channel(name, values, unit=split_unit(name)[1], first_row=first_row, row_word="row")
    return ChannelTable(path, KIND, channels)


def _lines(path: Path) -> list[str]:
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise RecordError(f"{path}: data file not found") from None
    except OSError as err:
        raise RecordError(f"{path}: cannot be read ({' '.join(str(err).split())})") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = raw.decode("cp1252", errors="replace")   # Windows DAQ software writes "µm" in cp1252
    lines = text.splitlines()
    while lines and not lines[-1].strip():
        lines.pop()
    if len(lines) < 3:
        raise RecordError(f"{path}: needs a header line and at least 2 rows of samples, has {len(lines)} lines")
    return lines


def _detect_delimiter(path: Path, lines: list[str]) -> str:
    """The first of _DELIMITERS that splits the last lines into the same number (>= 2)
    of fields each."""
    sample = lines[-_SAMPLE_LINES:]
    for delimiter in _DELIMITERS:
        widths = {len(row) for row in csv.reader(sample, delimiter=delimiter)}
        if len(widths) == 1 and widths.pop() >= 2:
            return delimiter
    raise RecordError(f"{path}: cannot tell the delimiter (tried tab, ';', ',', '|'); give it with --delimiter "
                      "or [text] delimiter in the map")


def _is_number(field: str) -> bool:
    text = field.strip().replace(",", ".")
    if text.casefold() in _MISSING:
        return True
    try:
        float(text)
    except ValueError:
        return False
    return True


def _detect_header(path: Path, rows: list[list[str]], width: int) -> int:
    """The line of column names: the one just above the first row of ``width`` numbers."""
    for i, row in enumerate(rows):
        if len(row) == width and all(map(_is_number, row)):
            if i == 0 or len(rows[i - 1]) != width:
                raise RecordError(f"{path}: no header line of {width} column names above the first row of "
                                  f"samples (line {i + 1}); give it with --header-line")
            return i - 1
    raise RecordError(f"{path}: no row of {width} numbers found; give the header line with --header-line")


def _numbers(path: Path, name: str, fields: list[str], decimal: str, first_row: int) -> np.ndarray:
    """The column as floats, NaN for a missing value; any other text is a `RecordError`
    naming the channel and the row (the file's line).  float() converts the whole column
    in one pass; only a column it refuses is scanned field by field."""
    written = fields
    if decimal != ".":
        fields = [f.replace(decimal, ".") for f in fields]
    try:
        return np.fromiter(map(float, fields), dtype=np.float64, count=len(fields))
    except ValueError:
        pass
    values = np.empty(len(fields))
    for i, text in enumerate(fields):
        try:
            values[i] = float(text)
        except ValueError:
            if text.strip().casefold() not in _MISSING:
                raise RecordError(f"{path}: row {first_row + i}: channel {name!r}: {written[i].strip()[:40]!r} is not "
                                  "a number") from None
            values[i] = np.nan
    return values
