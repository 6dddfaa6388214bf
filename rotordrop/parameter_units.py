"""The unit of every parameter a diagnosis or calibration fits, printed beside its value
in the text, the JSON (a ``units`` map) and the report, so no figure stands without one.

An effect's parameters carry their units in the catalog (``effects.EffectParameter``);
the rig's scalar parameters carry theirs here, as the reference rig's file states them in
its comments (SI throughout); the failure-instant offset is in seconds.

    unit_of("contact_friction", "mu")   -> "1"
    unit_of("clearance", "clearance")   -> "m"
    with_unit("side_load", "Fx", 16.7)  -> "Fx=16.7 N"
"""
from __future__ import annotations

from .effects import CATALOG

# rig parameter (bare key, as the rig file and `--set` name it) -> unit
RIG_PARAMETER_UNITS = {
    "gravity": "m/s^2",
    "E": "Pa", "nu": "1", "rho": "kg/m^3",
    "length": "m", "diameter": "m", "damping_beta": "s",
    "stiffness": "N/m", "damping": "N.s/m", "amb_stiffness": "N/m", "amb_damping": "N.s/m",
    "clearance": "m", "journal_radius": "m", "contact_stiffness": "N/m", "contact_damping": "N.s/m",
    "inner_mass": "kg", "bearing_stiffness": "N/m", "bearing_damping": "N.s/m", "mount_mass": "kg",
    "mount_stiffness": "N/m", "mount_damping": "N.s/m", "inner_race_inertia": "kg.m^2",
    "inner_race_drag_torque": "N.m", "inner_race_viscous_drag": "N.m.s",
    "speed0": "rad/s", "t_fail": "s", "t_end": "s",
    "rate": "Hz", "position_noise": "m", "speed_noise": "rad/s", "force_noise": "N",
    "probe_bandwidth": "Hz", "t_fail_offset": "s",
}


def unit_of(name: str, parameter: str) -> str:
    """The unit of ``parameter`` of the candidate ``name`` (an effect, or a rig parameter
    key such as ``clearance`` or ``backup_bearing_model.clearance``); "?" where none is
    known (a user's effect states its own)."""
    effect = CATALOG.get(name)
    if effect is not None:
        for p in effect.parameters:
            if p.name == parameter:
                return p.unit
    return RIG_PARAMETER_UNITS.get(parameter.rsplit(".", 1)[-1], "?")


def unit_suffix(name: str, parameter: str) -> str:
    """" unit" to print after a value ("" for a dimensionless one)."""
    unit = unit_of(name, parameter)
    return "" if unit == "1" else f" {unit}"


def with_unit(name: str, parameter: str, value: float, digits: int = 4) -> str:
    """``parameter=value unit`` for the text output (a dimensionless one bare)."""
    return f"{parameter}={value:.{digits}g}" + unit_suffix(name, parameter)


def fitted_line(name: str, values: dict, intervals: dict | None = None) -> str:
    """``name: k = v unit (95 % lo .. hi), ...``: a fitted part's values for the text
    output, each with its unit and, where known, its 95 % interval."""
    intervals = intervals or {}

    def one(k, v):
        unit = unit_suffix(name, k)
        span = f" (95 % {intervals[k][0]:.5g} .. {intervals[k][1]:.5g}{unit})" if k in intervals else ""
        return f"{k} = {v:.5g}{unit}{span}"
    return f"{name}: " + ", ".join(one(k, v) for k, v in values.items())


def units_map(values: dict) -> dict:
    """{name: {parameter: unit}} for a {name: {parameter: value}} table: the JSON's
    ``units``."""
    return {name: {k: unit_of(name, k) for k in params} for name, params in values.items()}
