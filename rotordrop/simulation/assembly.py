"""Assemble the drop system (rotor + 2 backup bearings + 2 AMBs) from a rig and a model.

This is the only place that maps rig keys and catalog effects to FMU parameters; the
masters then know the FMUs only through the connections made here.
"""
from __future__ import annotations

from pathlib import Path

from fmus.rotor.fmu import DISK_SLOTS
from orchestrator.system import Component, Connection, SystemDescription

from ..model_file import ModelSpec
from ..rig import Rig, Scenario

BEARING_PARAMETER_KEYS = (
    "clearance", "journal_radius", "contact_stiffness", "contact_damping", "inner_mass",
    "bearing_stiffness", "bearing_damping", "mount_mass", "mount_stiffness", "mount_damping",
    "inner_race_inertia", "inner_race_drag_torque", "inner_race_viscous_drag")
JOURNAL_SIGNALS = ("x", "y", "vx", "vy", "ax", "ay")
PLANES = ("A", "B")
ROLE_KINDS = {"rotor": "rotor", "bearing_A": "backup_bearing", "bearing_B": "backup_bearing",
              "amb_A": "amb", "amb_B": "amb"}   # component role -> FMU kind (the keys of fmu_paths)


def rotor_parameters(rig: Rig, model: ModelSpec, scenario: Scenario) -> dict[str, float]:
    if len(rig.disks) > DISK_SLOTS:
        raise ValueError(f"{rig.source}: the rotor FMU holds {DISK_SLOTS} disks, the rig has {len(rig.disks)}")
    params = {"length": rig.shaft.length, "diameter": rig.shaft.diameter, "E": rig.material.E,
              "nu": rig.material.nu, "rho": rig.material.rho, "damping_beta": rig.shaft.damping_beta,
              "gravity": rig.gravity, "speed0": scenario.speed0, "t_fail": scenario.t_fail,
              "support_stiffness": rig.amb_model.stiffness, "load_z": rig.load_station_z,
              "flexible": 0.0}   # the rigid rotor; rotor_flexibility (on in the baseline) sets 1
    for station, table in (("bearing", rig.backup_bearings), ("amb", rig.ambs), ("sensor", rig.sensors)):
        for s in table:
            params[f"{station}_{s.name}.z"] = s.z
    for k in range(DISK_SLOTS):
        disk = rig.disks[k] if k < len(rig.disks) else None
        params[f"disk_{k + 1}.z"] = disk.z if disk else 0.0
        params[f"disk_{k + 1}.mass"] = disk.mass if disk else 0.0
        params[f"disk_{k + 1}.Ip"] = disk.Ip if disk else 0.0
        params[f"disk_{k + 1}.Id"] = disk.Id if disk else 0.0
    return params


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
                overrides: dict | None = None, coupling: str = "predictive") -> SystemDescription:
    rig = model.load_rig()
    scenario = scenario or Scenario.of_rig(rig)
    roles = component_parameters(rig, model, scenario, overrides)
    components = [Component(role, kind, roles[role]) for role, kind in ROLE_KINDS.items()]
    return SystemDescription(
        name=f"drop_{rig.name}", components=components, connections=drop_connections(coupling),
        fmu_paths={k: Path(v) for k, v in fmu_paths.items()}, start_time=0.0, stop_time=scenario.t_end,
        annotations={"model": model.describe(), "rig": rig.name, "measurement": measurement_settings(rig, model),
                     "scenario": {"speed0": scenario.speed0, "t_fail": scenario.t_fail, "t_end": scenario.t_end},
                     "coupling": coupling})
