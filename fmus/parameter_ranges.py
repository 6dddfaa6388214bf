"""The physical ranges of the FMUs' parameters by FMU kind, for the faces that declare
them (the native FMUs' generated C and model descriptions, fmus/native/ports.py; the
ports table of docs/ports.md, fmus/describe.py).  The ranges themselves have one home:
each parameter class's ``RANGES`` (``fmus.amb.model``, ``fmus.backup_bearing.parameters``,
``fmus.rotor.parameters``, in the terms of ``fmus.ranges``), which the Python FMUs and
``rotordrop.rig`` check.  Here they are only gathered, with the two parameters that exist
on an FMU face and in no parameter class.  A parameter whose range is any finite number
(a lift, an offset, a side load, a phase) has no bound to declare and is left out.
"""
from __future__ import annotations

from .amb.model import RANGES as AMB
from .backup_bearing.parameters import RANGES as BEARING
from .ranges import Range, out_of_range
from .rotor.parameters import RANGES as ROTOR

# parameters of an FMU face that no parameter class holds
FACE_ONLY = {"rotor": {"flexible": Range(0.0, 1.0, "1")},                       # a flag
             "backup_bearing": {"relative_tolerance": Range(0.0, 1.0, "1", True, True)}}   # of its integrator
BY_KIND = {"rotor": ROTOR, "backup_bearing": BEARING, "amb": AMB}


def parameter_ranges(kind: str) -> dict[str, Range]:
    """The bounded ranges of an FMU kind's parameters (none for a kind not known)."""
    table = {**BY_KIND.get(kind, {}), **FACE_ONLY.get(kind, {})}
    return {name: span for name, span in table.items() if span.bounded}


def check_parameter(kind: str, name: str, value: float, unit: str = "") -> None:
    """Raise ValueError naming the parameter and its range if value is outside it."""
    span = parameter_ranges(kind).get(name)
    if span is not None and out_of_range(name, value, span):
        raise ValueError(f"{name} = {value:g}{' ' + unit if unit else ''} is outside its physical range "
                         f"{span.interval}")
