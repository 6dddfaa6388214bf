"""The physical range of the FMUs' parameters: one table.

The native FMUs are generated from it (fmus/native/ports.py): their C refuses a value
outside its range at fmi2ExitInitializationMode / fmi3ExitInitializationMode, logging one
line that names the parameter, its value and its range, and their modelDescription.xml
carries the range as ``min``/``max``.  The module imports nothing, so that the Python
faces (fmus/*/fmu.py, packed into pythonfmu FMUs) can read the same table.

A range is an interval: ``(0, inf)`` strictly positive (a mass, a stiffness that the
physics divides by or that holds the system together, a clearance, a tolerance),
``[0, inf)`` non-negative (a damping, a drag, a friction coefficient, an effect that is
off at 0), ``[0, 1]`` a flag or a fraction, ``[0, inf]`` a time that may be +inf (a
failure that never comes).  A parameter not in the table (a lift, an offset, a side
load, a phase, an axial position: any sign is physical) is only required to be a number.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

RANGES = {
    "rotor": {
        "damping_beta": "[0, inf)",         # s, stiffness-proportional damping: 0 undamped
        "max_element_length": "(0, inf)",  # m
        "flexible": "[0, 1]",               # a flag
        "mode_cutoff": "(0, inf)",          # Hz
        "gravity": "[0, inf)",              # m/s2, along -y
        "speed0": "(0, inf)",               # rad/s, the drive's spin: a rotor that drops spins
        "t_fail": "[0, inf]",               # s, +inf: the drive never lets go
        "support_stiffness": "(0, inf)",    # N/m, holds the initial equilibrium
        "unbalance": "[0, inf)",            # kg.m, a magnitude (its direction is the phase)
        "windage": "[0, inf)",              # N.m.s, a drag
    },
    "backup_bearing": {
        "clearance": "(0, inf)",            # m
        "journal_radius": "(0, inf)",       # m
        "contact_stiffness": "(0, inf)",    # N/m: 0 would let the journal through the race
        "contact_damping": "[0, inf)",      # N.s/m
        "inner_mass": "(0, inf)",           # kg
        "bearing_stiffness": "(0, inf)",    # N/m
        "bearing_damping": "[0, inf)",      # N.s/m
        "mount_mass": "(0, inf)",           # kg
        "mount_stiffness": "(0, inf)",      # N/m
        "mount_damping": "[0, inf)",        # N.s/m
        "inner_race_inertia": "(0, inf)",   # kg.m2
        "inner_race_drag_torque": "[0, inf)",   # N.m
        "inner_race_viscous_drag": "[0, inf)",  # N.m.s
        "friction_coefficient": "[0, inf)",     # 1, Coulomb mu: 0 frictionless
        "gravity": "[0, inf)",              # m/s2
        "relative_tolerance": "(0, 1)",     # 1, of the internal integrator
    },
    "amb": {
        "stiffness": "(0, inf)",            # N/m, the controller's bearing stiffness
        "damping": "[0, inf)",              # N.s/m
        "t_fail": "[0, inf]",               # s, +inf: never fails
        "decay_time": "[0, inf)",           # s, 0: instant loss
        "negative_stiffness": "[0, inf)",   # N/m, k_neg >= 0 (the sign is in the law), 0 off
    },
}


@dataclass(frozen=True)
class Range:
    """An interval of the real line, its ends included or not."""
    low: float
    high: float
    low_included: bool
    high_included: bool
    text: str

    @classmethod
    def parse(cls, text: str) -> "Range":
        opening, closing = text[0], text[-1]
        if opening not in "[(" or closing not in "])" or text.count(",") != 1:
            raise ValueError(f"a range is written [a, b], (a, b), [a, b) or (a, b]: {text!r}")
        low, high = (float(part) for part in text[1:-1].split(","))
        if not low <= high:
            raise ValueError(f"empty range {text!r}")
        return cls(low, high, opening == "[", closing == "]", text)

    def holds(self, value: float) -> bool:
        above = value >= self.low if self.low_included else value > self.low
        below = value <= self.high if self.high_included else value < self.high
        return above and below

    def smallest(self) -> float:
        """The smallest value in the range (a double): FMI's inclusive ``min``."""
        return self.low if self.low_included else math.nextafter(self.low, math.inf)

    def largest(self) -> float:
        """The largest value in the range (a double): FMI's inclusive ``max``."""
        return self.high if self.high_included else math.nextafter(self.high, -math.inf)


def parameter_ranges(kind: str) -> dict[str, Range]:
    """The ranges of an FMU kind's parameters (none for a kind not in the table)."""
    return {name: Range.parse(text) for name, text in RANGES.get(kind, {}).items()}


def check_parameter(kind: str, name: str, value: float, unit: str = "") -> None:
    """Raise ValueError naming the parameter and its range if value is outside it."""
    span = parameter_ranges(kind).get(name)
    if span is not None and not span.holds(value):
        raise ValueError(f"{name} = {value:g}{' ' + unit if unit else ''} is outside its physical range {span.text}")
