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
        """Within the range; an infinite value only where the range closes on it
        (``may_be_infinite``: a failure instant that never comes)."""
        if math.isnan(value) or (math.isinf(value) and not (value == self.high and not self.high_open)):
            return False
        above = value > self.low if self.low_open else value >= self.low
        below = value < self.high if self.high_open else value <= self.high
        return above and below

    @property
    def interval(self) -> str:
        """The range as an interval, "(0, inf)", "[0, 1]": how the native FMUs log it."""
        def end(v):
            return "inf" if v == math.inf else "-inf" if v == -math.inf else f"{v:g}"
        return (f"{'(' if self.low_open or self.low == -math.inf else '['}{end(self.low)}, {end(self.high)}"
                f"{')' if self.high_open else ']'}")

    @property
    def bounded(self) -> bool:
        return self.low > -math.inf or self.high < math.inf

    def smallest(self) -> float:
        """The smallest double in the range: FMI's inclusive ``min``."""
        return math.nextafter(self.low, math.inf) if self.low_open else self.low

    def largest(self) -> float:
        """The largest double in the range: FMI's inclusive ``max``."""
        return math.nextafter(self.high, -math.inf) if self.high_open and self.high < math.inf else self.high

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
    return Range(0.0, unit=unit, low_open=True, high_open=True)


def non_negative(unit: str) -> Range:
    return Range(0.0, unit=unit, high_open=True)


def instant(unit: str = "s") -> Range:
    """A time from 0 on that may be +inf: an event that never comes."""
    return Range(0.0, math.inf, unit)


def finite(unit: str) -> Range:
    return Range(unit=unit, high_open=True)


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
