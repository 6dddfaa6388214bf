"""Assemble the drop system (rotor + 2 backup bearings + 2 AMBs) from a rig and a model.

This is the only place that maps rig keys and catalog effects to FMU parameters; the
masters then know the FMUs only through the connections made here.
"""
from __future__ import annotations

import json
import zipfile
from functools import lru_cache
from pathlib import Path

from fmus.rotor.geometry import GEOMETRY_FILE, RotorGeometry
from orchestrator.system import Component, Connection, SystemDescription

from ..planes import PLANES
from ..errors import InputError
from ..model_file import ModelSpec
from ..rig import Rig, Scenario

BEARING_PARAMETER_KEYS = (
    "clearance", "journal_radius", "contact_stiffness", "contact_damping", "inner_mass",
    "bearing_stiffness", "bearing_damping", "mount_mass", "mount_stiffness", "mount_damping",
    "inner_race_inertia", "inner_race_drag_torque", "inner_race_viscous_drag")
JOURNAL_SIGNALS = ("x", "y", "vx", "vy", "ax", "ay")
ROLE_KINDS = {"rotor": "rotor", "bearing_A": "backup_bearing", "bearing_B": "backup_bearing",
              "amb_A": "amb", "amb_B": "amb"}   # component role -> FMU kind (the keys of fmu_paths)


class GeometryMismatch(InputError):
    """The rotor FMU given carries another rotor geometry than the model's rig."""


def rotor_parameters(rig: Rig, model: ModelSpec, scenario: Scenario) -> dict[str, float]:
    """The rotor FMU's scalar parameters; its geometry (sections, disks) is not among
    them: the FMU carries it (``rig.rotor_geometry()``, fmus/rotor/geometry.py)."""
    params = {"damping_beta": rig.shaft.damping_beta, "max_element_length": rig.shaft.max_element_length,
              "gravity": rig.gravity, "speed0": scenario.speed0, "t_fail": scenario.t_fail,
              "support_stiffness": rig.amb_model.stiffness, "load_z": rig.load_station_z,
              "flexible": 0.0}   # the rigid rotor; rotor_flexibility (on in the baseline) sets 1
    for station, table in (("bearing", rig.backup_bearings), ("amb", rig.ambs), ("sensor", rig.sensors)):
        for s in table:
            params[f"{station}_{s.name}.z"] = s.z
    return params


def fmu_geometry(rotor_fmu: str | Path) -> RotorGeometry | None:
    """The geometry a rotor FMU carries (None: it carries none, e.g. a foreign FMU, or it
    is no readable FMU: the host reports that when it loads it, naming the file)."""
    try:
        with zipfile.ZipFile(rotor_fmu) as archive:
            text = archive.read(f"resources/{GEOMETRY_FILE}")
    except (OSError, KeyError, zipfile.BadZipFile):
        return None
    return RotorGeometry.from_dict(json.loads(text))


@lru_cache(maxsize=64)
def _carried_digest(rotor_fmu: str, size: int, modified_ns: int) -> str | None:
    """The digest of the geometry the rotor FMU file carries, read once per file version
    (every drop checks it: 2 % of a diagnosis's simulation, issue 33)."""
    carried = fmu_geometry(rotor_fmu)
    return None if carried is None else carried.digest()


def check_rotor_geometry(rig: Rig, rotor_fmu: str | Path) -> None:
    """Raise GeometryMismatch unless the rotor FMU carries the rig's geometry."""
    try:
        stat = Path(rotor_fmu).stat()
        carried = _carried_digest(str(rotor_fmu), stat.st_size, stat.st_mtime_ns)
    except OSError:
        carried = None       # no such file: the host reports it when it loads it, naming the file
    wanted = rig.rotor_geometry()
    if carried is not None and carried != wanted.digest():
        raise GeometryMismatch(
            f"{rotor_fmu} carries rotor geometry {carried}, the rig {rig.name!r} ({rig.source}) is "
            f"{wanted.digest()}: build the FMUs for this rig (rotordrop build-fmus --rig ..., or "
            "simulation.fmu_cache.ensure_fmus(rig.rotor_geometry()))")


def component_parameters(rig: Rig, model: ModelSpec, scenario: Scenario,
                         overrides: dict | None = None) -> dict[str, dict[str, float]]:
    """FMU parameter values of every component role, effects applied, then any
    ``overrides`` ({role: {FMU parameter: value}}, e.g. the rotor's mode_cutoff)."""
    bb = rig.backup_bearing_model
    bearing = {k: getattr(bb, k) for k in BEARING_PARAMETER_KEYS}
    bearing["gravity"] = rig.gravity
    lift = rig.amb_lift()
    roles = {"rotor": rotor_parameters(rig, model, scenario)}
    for plane in PLANES:
        roles[f"bearing_{plane}"] = dict(bearing)
        roles[f"amb_{plane}"] = {"stiffness": rig.amb_model.stiffness, "damping": rig.amb_model.damping,
                                 "lift_x": 0.0, "lift_y": lift[plane], "t_fail": scenario.t_fail}
    for effect, values in model.effects_on():
        for role, settings in effect.fmu_parameters(values).items():
            roles[role].update(settings)
    for role, settings in (overrides or {}).items():
        roles[role].update(settings)
    return roles


# How the bearings and AMBs see the rotor inside a step and what they report over it:
#   predictive     step-mean force; journal predicted with its acceleration and corrected
#                  by the rotor's effective mass at the bearing (the default)
#   quadratic      step-mean force; journal predicted with its acceleration
#   linear         step-mean force; journal extrapolated linearly
#   instantaneous  the force at the step end, held (plain zero-order hold), no prediction
COUPLINGS = ("predictive", "quadratic", "linear", "instantaneous")


def drop_connections(coupling: str = "predictive") -> list[Connection]:
    if coupling not in COUPLINGS:
        raise ValueError(f"unknown coupling {coupling!r}; choose from {COUPLINGS}")
    signals = JOURNAL_SIGNALS if coupling in ("predictive", "quadratic") else JOURNAL_SIGNALS[:4]
    force = "force_now" if coupling == "instantaneous" else "force"
    conns = []
    for plane in PLANES:
        bearing, amb, station = f"bearing_{plane}", f"amb_{plane}", f"bearing_{plane}"
        for signal in signals:
            conns.append(Connection("rotor", f"{station}.{signal}", bearing, f"journal.{signal}"))
            conns.append(Connection("rotor", f"amb_{plane}.{signal}", amb, f"rotor.{signal}"))
        conns.append(Connection("rotor", "spin", bearing, "journal.spin"))
        if coupling == "predictive":
            conns.append(Connection("rotor", f"{station}.effective_mass", bearing, "journal.effective_mass"))
        conns.append(Connection(bearing, f"{force}.x", "rotor", f"{station}.force_x"))
        conns.append(Connection(bearing, f"{force}.y", "rotor", f"{station}.force_y"))
        conns.append(Connection(bearing, "torque", "rotor", f"{station}.torque"))
        conns.append(Connection(amb, f"{force}.x", "rotor", f"amb_{plane}.force_x"))
        conns.append(Connection(amb, f"{force}.y", "rotor", f"amb_{plane}.force_y"))
    return conns


def measurement_settings(rig: Rig, model: ModelSpec) -> dict:
    settings = {"rate": rig.measurement.rate, "position_noise": rig.measurement.position_noise,
                "speed_noise": rig.measurement.speed_noise, "force_noise": rig.measurement.force_noise,
                "clearance": rig.backup_bearing_model.clearance}
    settings["effects"] = {effect.name: dict(values) for effect, values in model.effects_on()
                           if effect.kind == "measurement"}
    return settings


def drop_system(model: ModelSpec, fmu_paths: dict[str, Path], scenario: Scenario | None = None,
                overrides: dict | None = None, coupling: str = "predictive",
                check_geometry: bool = True) -> SystemDescription:
    """The drop system of ``model`` over ``fmu_paths`` ({FMU kind: file}); the rotor FMU
    must carry the model's rig geometry (GeometryMismatch otherwise; ``check_geometry``
    False skips that, for a check of the ports only)."""
    rig = model.load_rig()
    if check_geometry:
        check_rotor_geometry(rig, fmu_paths["rotor"])
    scenario = scenario or Scenario.of_rig(rig)
    roles = component_parameters(rig, model, scenario, overrides)
    components = [Component(role, kind, roles[role]) for role, kind in ROLE_KINDS.items()]
    return SystemDescription(
        name=f"drop_{rig.name}", components=components, connections=drop_connections(coupling),
        fmu_paths={k: Path(v) for k, v in fmu_paths.items()}, start_time=0.0, stop_time=scenario.t_end,
        annotations={"model": model.describe(), "rig": rig.name, "rotor_geometry": rig.rotor_geometry().digest(),
                     "measurement": measurement_settings(rig, model),
                     "scenario": {"speed0": scenario.speed0, "t_fail": scenario.t_fail, "t_end": scenario.t_end},
                     "coupling": coupling})
