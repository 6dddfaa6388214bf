"""What every DAQ file reader yields: named channels with their timing, and the units
they may be in.

A reader per format (``delimited``, ``hdf5``, ``tdms``, ``mat``) opens a file as a
`ChannelFile`: the names it holds and, by name, a `Channel` (raw values as the file has
them, NaN where a value is missing; the unit and the timing the file itself states).
Everything after that (the column map, units, sign, scale, clock, trigger) is shared code
in ``records.importing``.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from .drop_record import RecordError

# Factor to SI of each unit a channel may be given in, per kind of quantity.  Small and
# explicit on purpose: a unit not here is refused, never guessed.
LENGTH_UNITS = {"m": 1.0, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "μm": 1e-6, "mil": 25.4e-6, "in": 0.0254}
SPEED_UNITS = {"rad/s": 1.0, "rpm": 2.0 * math.pi / 60.0, "Hz": 2.0 * math.pi}   # Hz: revolutions per second
FORCE_UNITS = {"N": 1.0, "kN": 1e3}
TIME_UNITS = {"s": 1.0, "ms": 1e-3}
UNITS_OF = {"t": TIME_UNITS, "speed": SPEED_UNITS,
            **{c: LENGTH_UNITS for c in ("x_A", "y_A", "x_B", "y_B")},
            **{c: FORCE_UNITS for c in ("Fx_A", "Fy_A", "Fx_B", "Fy_B")}}

# "Sensor A-X (mm)", "Time [s]", "Speed / rpm": a name followed by its unit (a "/" only
# with a space before it: "Drop/Speed" is a TDMS or HDF5 path).
_UNIT_SUFFIX = re.compile(r"^(?P<base>.*?)\s*(?:\((?P<p>[^()]*)\)|\[(?P<b>[^\[\]]*)\]|\s+/\s*(?P<s>[^/]+))\s*$")


@dataclass(frozen=True)
class Channel:
    """One channel as read: ``values`` (float, NaN where the file has no value) in the
    file's own unit; ``unit`` if the file states one; ``start`` and ``increment`` (s) if
    the file times the channel itself (TDMS ``wf_start_offset`` / ``wf_increment``).
    Sample ``i`` is called ``{row_word} {first_row + i}`` in messages (CSV: the line)."""
    name: str
    values: np.ndarray
    unit: str | None = None
    start: float | None = None
    increment: float | None = None
    first_row: int = 1
    row_word: str = "sample"

    def row(self, index: int) -> str:
        return f"{self.row_word} {self.first_row + int(index)}"


class ChannelFile(Protocol):
    """An opened DAQ file: its path, the channel names it holds, a channel by name (a
    missing one is a `RecordError` naming the file and the channel), and metadata the file
    itself holds (``rig``, ``speed0``, ``t_fail``, ``rate``; may be empty)."""
    path: Path
    kind: str

    def names(self) -> list[str]: ...

    def channel(self, name: str) -> Channel: ...

    @property
    def metadata(self) -> dict: ...


@dataclass
class ChannelTable:
    """A `ChannelFile` whose channels are all read at once (text, MATLAB): by name."""
    path: Path
    kind: str
    channels: dict[str, Channel]
    metadata: dict = field(default_factory=dict)
    default_map: object = None   # an import_map.ImportMap the file's own conventions give, if any

    def names(self) -> list[str]:
        return list(self.channels)

    def channel(self, name: str) -> Channel:
        found = matching_name(self.names(), name)
        if found is None:
            raise RecordError(f"{self.path}: no channel {name!r} (has: {shown(self.names())})")
        return self.channels[found]


def split_unit(name: str) -> tuple[str, str | None]:
    """("Sensor A-X", "mm") for "Sensor A-X (mm)"; (name, None) without a unit suffix."""
    match = _UNIT_SUFFIX.match(name)
    if not match or not match.group("base"):
        return name.strip(), None
    unit = next(u for u in match.group("p", "b", "s") if u is not None).strip()
    return match.group("base").strip(), unit or None


def matching_name(names: list[str], wanted: str) -> str | None:
    """The name in ``names`` that is ``wanted``: the same text, else the same text once a
    unit suffix ("(mm)", "[s]") is taken off the file's name, ignoring case."""
    if wanted in names:
        return wanted
    key = wanted.strip().casefold()
    for candidates in ([n for n in names if n.strip().casefold() == key],
                       [n for n in names if split_unit(n)[0].casefold() == key]):
        if len(candidates) == 1:
            return candidates[0]
    return None


def shown(names: list[str], most: int = 12) -> str:
    """A short list of names for a message."""
    if not names:
        return "no channels"
    text = ", ".join(repr(n) for n in names[:most])
    return text + (f", ... ({len(names)} in all)" if len(names) > most else "")


def as_vector(values, where: str, name: str) -> np.ndarray:
    """A 1-D float array of ``values``; anything not numeric or not a vector is a
    `RecordError` naming ``where`` and the channel."""
    try:
        array = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise RecordError(f"{where}: channel {name!r} is not numeric") from None
    if array.ndim > 1 and sorted(array.shape)[:-1] != [1] * (array.ndim - 1):
        raise RecordError(f"{where}: channel {name!r} is not a vector (shape {array.shape})")
    return array.ravel()
