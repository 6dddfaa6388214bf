"""What an FMU offers, read from its model description: its variables (causality, type,
unit), unit definitions and default step size."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from fmpy import read_model_description

from ..system import SystemDescription
from .values import BASE_UNIT_KEYS

# FMI 3.0 variable types as the SSP (and FMI 2.0) types they carry
FMI3_TYPES = {"Float64": "Real", "Float32": "Real", **{f"{sign}Int{bits}": "Integer" for sign in ("", "U")
                                                       for bits in (8, 16, 32, 64)}}

@dataclass(frozen=True)
class Variable:
    name: str
    causality: str
    type: str               # Real, Integer, Boolean, String, Enumeration (FMI 3.0's as these: FMI3_TYPES)
    unit: str | None


@dataclass(frozen=True)
class FmuInterface:
    path: Path
    fmi_version: str
    co_simulation: bool
    variables: dict          # name -> Variable, in modelDescription order
    units: dict              # unit name -> {base unit key: value}, only non-defaults
    default_step_size: float | None

    def ports(self) -> dict[str, str]:
        """{variable name: causality}, the form ``SystemDescription.validate`` takes."""
        return {v.name: v.causality for v in self.variables.values()}


_interface_cache: dict = {}


def fmu_interface(path: str | Path) -> FmuInterface:
    """Read (and cache, keyed on path, size and mtime) an FMU's model description.
    Raises ``OSError`` / fmpy's exceptions on an unreadable FMU; callers wrap them."""
    path = Path(path).resolve()
    stat = path.stat()
    key = (str(path), stat.st_size, stat.st_mtime_ns)
    cached = _interface_cache.get(key)
    if cached is not None:
        return cached
    md = read_model_description(str(path), validate=False)
    variables = {}
    for v in md.modelVariables:
        unit = v.unit
        if unit is None and v.declaredType is not None:
            unit = getattr(v.declaredType, "unit", None)
        variables[v.name] = Variable(v.name, v.causality, FMI3_TYPES.get(v.type, v.type), unit or None)
    units = {}
    for u in md.unitDefinitions or []:
        base = {}
        if u.baseUnit is not None:
            for k in BASE_UNIT_KEYS:
                if getattr(u.baseUnit, k):
                    base[k] = getattr(u.baseUnit, k)
            if u.baseUnit.factor != 1.0:
                base["factor"] = u.baseUnit.factor
            if u.baseUnit.offset != 0.0:
                base["offset"] = u.baseUnit.offset
        units[u.name] = base
    step = None
    if md.defaultExperiment is not None and md.defaultExperiment.stepSize is not None:
        step = float(md.defaultExperiment.stepSize)
    interface = FmuInterface(path, md.fmiVersion, md.coSimulation is not None, variables, units, step)
    if len(_interface_cache) > 64:
        _interface_cache.clear()
    _interface_cache[key] = interface
    return interface


def ports_of_system(system: SystemDescription):
    """A ``ports_of(kind)`` for ``system.validate`` reading each FMU's model description."""
    def ports_of(kind):
        return fmu_interface(system.fmu_paths[kind]).ports()
    return ports_of

