"""The physical range of every scalar parameter of the three Python FMUs, in one place.

Each parameter class (``AmbParameters``, ``BackupBearingParameters``, ``RotorParameters``)
checks its values against its ``RANGES`` when it is built, so the FMUs refuse an
out-of-range parameter at initialisation, and ``rotordrop.rig`` checks a rig file (and
every ``--set`` / model parameter, which go through the rig) against the same table.  The
ranges follow from the physics (docs/decisions.md, "Never silently wrong"): a mass, a spring
in series, a clearance, a radius, an inertia must be positive (the equations divide by
them, or a zero one disconnects a body); a damping, a drag, a noise, an effect's
magnitude must not be negative (a negative one feeds energy in); an angle or an offset
may be anything finite.  A value that is not a finite number is refused everywhere.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

MAX_FRICTION = 1.0   # Coulomb coefficient: no steel journal on a race shows more (the catalog fits 0-0.6)


@dataclass(frozen=True)
class Range:
    """``low <= value <= high`` (``<`` on a side that is ``open``), in ``unit``."""
    low: float = -math.inf
    high: float = math.inf
    unit: str = ""
    low_open: bool = False
    high_open: bool = False

    def holds(self, value: float) -> bool:
        if not math.isfinite(value):
            return False
        above = value > self.low if self.low_open else value >= self.low
        below = value < self.high if self.high_open else value <= self.high
        return above and below

    def text(self) -> str:
        unit = f" {self.unit}" if self.unit and self.unit != "1" else ""
        if self.low == -math.inf and self.high == math.inf:
            return "a finite number"
        if self.high == math.inf and self.low == 0.0:
            return f"positive (> 0{unit})" if self.low_open else f"non-negative (>= 0{unit})"
        if self.high == math.inf:
            return f"{'>' if self.low_open else '>='} {self.low:g}{unit}"
        if self.low == -math.inf:
            return f"{'<' if self.high_open else '<='} {self.high:g}{unit}"
        return (f"in {'(' if self.low_open else '['}{self.low:g}, {self.high:g}{')' if self.high_open else ']'}"
                f"{unit}")


def positive(unit: str) -> Range:
    return Range(0.0, unit=unit, low_open=True)


def non_negative(unit: str) -> Range:
    return Range(0.0, unit=unit)


def finite(unit: str) -> Range:
    return Range(unit=unit)


def out_of_range(name: str, value, allowed: Range) -> str | None:
    """The one-line reason ``value`` is not a value of parameter ``name``, or None."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return f"{name} = {value!r}: must be a number, {allowed.text()}"
    if allowed.holds(float(value)):
        return None
    return f"{name} = {value!r}: must be {allowed.text()}"


def check_ranges(values, ranges: dict[str, Range], where: str = "") -> None:
    """Raise ``ValueError`` naming the first parameter of ``values`` (an object with those
    attributes, or a dict) outside its range in ``ranges``."""
    get = values.get if isinstance(values, dict) else lambda n, d=None: getattr(values, n, d)
    for name, allowed in ranges.items():
        value = get(name, None)
        if value is None:
            continue
        reason = out_of_range(name, value, allowed)
        if reason:
            raise ValueError(f"{where}{reason}")
