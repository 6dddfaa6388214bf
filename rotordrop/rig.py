"""Rig descriptions: the TOML file of a test rig, parsed into typed, validated parameters
(every field: docs/rigs.md; the rotor's geometry, shaft sections and disks, in
``rig_geometry.py``).

A rig is named (``reference`` is shipped with the package, see ``rigs/``) or given as a
path to a TOML file of the same layout as ``rigs/reference.toml``.  Every scalar of the
rig's tables can be addressed by a *parameter key* so that a model file or a calibration
can override it: ``table.key`` always works (``backup_bearing_model.contact_stiffness``),
and the bare key works where it is unique (``contact_stiffness``).  The AMB model's
``stiffness`` and ``damping`` are also reachable as ``amb_stiffness`` / ``amb_damping``.
"""
from __future__ import annotations

import copy
import math
import numbers
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from fmus.amb.model import RANGES as AMB_RANGES, AmbParameters
from fmus.backup_bearing.parameters import RANGES as BEARING_RANGES, BackupBearingParameters
from fmus.ranges import Range, non_negative, out_of_range, positive

from fmus.rotor.geometry import RotorGeometry

from .files import check_keys, nearest, read_toml
from .errors import InputError
from .rig_measurement import CHAIN_KEYS, Measurement, chain_values
from .rig_geometry import (MATERIAL_KEYS, Disk, Material, RigError, Shaft, ShaftSection, Station, disks_from,
                           material_from, rotor_geometry, shaft_from, stations_from)

__all__ = ["Disk", "Material", "Measurement", "Rig", "RigError", "Scenario", "ScenarioError", "Shaft", "ShaftSection",
           "Station", "known_rigs", "load_rig", "parameter_range", "resolve_parameter_key", "rig_from_dict"]


SCALAR_TABLES = ("material", "shaft", "amb_model", "backup_bearing_model", "scenario", "measurement")
ALIASES = {"amb_stiffness": "amb_model.stiffness", "amb_damping": "amb_model.damping"}
REQUIRED_KEYS = {
    "material": ("E", "nu", "rho"),
    "shaft": ("damping_beta",),   # and length + diameter or [[shaft.section]] (rig_geometry.py)
    "amb_model": ("stiffness", "damping"),
    "backup_bearing_model": (
        "clearance", "journal_radius", "contact_stiffness", "contact_damping", "inner_mass",
        "bearing_stiffness", "bearing_damping", "mount_mass", "mount_stiffness", "mount_damping",
        "inner_race_inertia", "inner_race_drag_torque", "inner_race_viscous_drag"),
    "scenario": ("speed0", "t_fail", "t_end"),
    "measurement": ("rate", "position_noise", "speed_noise", "force_noise"),
}
STATION_TABLES = ("disk", "amb", "backup_bearing", "sensor")
BEARING_NAMES = ("A", "B")
TOP_KEYS = ("name", "gravity", "material", "shaft", "disk", "amb", "amb_model", "backup_bearing",
            "backup_bearing_model", "sensor", "scenario", "measurement")
TABLE_KEYS = {"material": MATERIAL_KEYS, "amb_model": REQUIRED_KEYS["amb_model"],
              "backup_bearing_model": REQUIRED_KEYS["backup_bearing_model"], "scenario": REQUIRED_KEYS["scenario"],
              "measurement": REQUIRED_KEYS["measurement"] + CHAIN_KEYS}
# The physical range of every scalar a rig file, a model's [parameters] or a --set can
# give (docs/decisions.md, "Never silently wrong"); the FMU parameter classes' own for the
# AMB and bearing models, so the rig and the FMUs refuse the same values.  The material
# and the shaft are checked by rig_geometry, the measurement chain by chain_values.
PARAMETER_RANGES: dict[str, Range] = {
    "gravity": non_negative("m/s2"),
    **{f"amb_model.{k}": AMB_RANGES[k] for k in REQUIRED_KEYS["amb_model"]},
    **{f"backup_bearing_model.{k}": BEARING_RANGES[k] for k in REQUIRED_KEYS["backup_bearing_model"]},
    "scenario.speed0": positive("rad/s"), "scenario.t_fail": positive("s"), "scenario.t_end": positive("s"),
    "measurement.rate": positive("Hz"), "measurement.position_noise": non_negative("m"),
    "measurement.speed_noise": non_negative("rad/s"), "measurement.force_noise": non_negative("N"),
    "material.E": positive("Pa"), "material.rho": positive("kg/m3"), "material.nu": Range(-1.0, 0.5, "1", True, True),
    "shaft.damping_beta": non_negative("s"), "shaft.max_element_length": positive("m"),
    "shaft.length": positive("m"), "shaft.diameter": positive("m"),
}


class ScenarioError(InputError):
    """A drop scenario out of its physical range (a ``ValueError`` too: ``InputError`` is one)."""


@dataclass(frozen=True)
class Scenario:
    """What happens in one drop: the spin held until the failure instant, and how long
    the drop is followed.  Every drop (simulated, predicted, swept, fitted) is built as
    one, so this is where a speed or a failure instant out of range is refused:
    ``speed0 > 0``, ``0 < t_fail < t_end`` (docs/decisions.md, "Never silently wrong")."""
    speed0: float  # rad/s, spin at t = 0 (held by the drive until t_fail)
    t_fail: float  # s, instant the AMBs and the drive let go
    t_end: float   # s, end of the simulation or record

    def __post_init__(self):
        for name in ("speed0", "t_fail", "t_end"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
                raise ScenarioError(f"scenario: {name} = {value!r}: must be a finite number")
        if self.speed0 <= 0:
            raise ScenarioError(f"scenario: speed0 = {self.speed0!r} rad/s: must be positive (> 0 rad/s, the spin "
                                "the drive holds until t_fail)")
        if self.t_fail <= 0:
            raise ScenarioError(f"scenario: t_fail = {self.t_fail!r} s: must be positive (0 < t_fail < t_end: the "
                                "AMBs fail after the drop starts, so it has levitated samples)")
        if self.t_end <= self.t_fail:
            raise ScenarioError(f"scenario: t_end = {self.t_end!r} s: must be after t_fail = {self.t_fail!r} s "
                                "(0 < t_fail < t_end: the AMBs fail before the drop ends)")

    @classmethod
    def of_rig(cls, rig: "Rig", speed0=None, t_fail=None, t_end=None) -> "Scenario":
        """The rig's scenario with any of its values replaced."""
        s = rig.scenario
        return cls(s.speed0 if speed0 is None else float(speed0),
                   s.t_fail if t_fail is None else float(t_fail),
                   s.t_end if t_end is None else float(t_end))


@dataclass(frozen=True)
class Rig:
    """A test rig.  ``amb_model`` and ``backup_bearing_model`` are the FMUs' own parameter
    classes (``fmus.amb.model.AmbParameters``, ``fmus.backup_bearing.model.
    BackupBearingParameters``) filled from the rig file; the values the rig does not set
    (effects, the AMB lift and t_fail) keep their defaults there and are set per drop by
    ``rotordrop.simulation.assembly``."""
    name: str
    gravity: float
    material: Material
    shaft: Shaft
    disks: tuple[Disk, ...]
    ambs: tuple[Station, ...]
    amb_model: AmbParameters
    backup_bearings: tuple[Station, ...]
    backup_bearing_model: BackupBearingParameters
    sensors: tuple[Station, ...]
    scenario: Scenario
    measurement: Measurement
    source: str              # where the rig came from (file path), for error messages
    raw: dict                # the parsed TOML, kept to apply parameter overrides

    # ----- derived quantities -------------------------------------------------------
    @property
    def shaft_mass(self) -> float:
        return self.shaft.mass

    @property
    def rotor_mass(self) -> float:
        return self.shaft_mass + sum(d.mass for d in self.disks)

    def disk(self, name: str) -> Disk:
        for d in self.disks:
            if d.name == name:
                return d
        raise RigError(f"{self.source}: no disk named {name!r}")

    @property
    def load_station_z(self) -> float:
        """Axial position where unbalance and side load act: the flywheel node, else the
        heaviest disk's, else (no disks) the middle of the shaft."""
        if not self.disks:
            return self.shaft.length / 2.0
        try:
            return self.disk("flywheel").z
        except RigError:
            heaviest = max(self.disks, key=lambda d: d.mass)
            return heaviest.z

    def amb_lift(self) -> dict[str, float]:
        """Vertical static lift of each AMB, N: the support reactions of the rotor simply
        supported at the two AMB nodes under its own weight (docs/spec/physics.md section 2)."""
        if len(self.ambs) != 2:
            raise RigError(f"{self.source}: the lift needs exactly two AMBs, found {len(self.ambs)}")
        a, b = self.ambs
        g = self.gravity
        weights = [(s.mass * g, s.z_centre) for s in self.shaft.sections]
        weights += [(d.mass * g, d.z_cm) for d in self.disks]
        moment_about_a = sum(w * (z - a.z) for w, z in weights)
        reaction_b = moment_about_a / (b.z - a.z)
        reaction_a = sum(w for w, _ in weights) - reaction_b
        return {a.name: reaction_a, b.name: reaction_b}

    def rotor_geometry(self) -> RotorGeometry:
        """The shaft sections and disks as the rotor FMU carries them."""
        return rotor_geometry(self.shaft, self.disks)

    # ----- parameter access ---------------------------------------------------------
    def parameter(self, key: str) -> float:
        table, name = resolve_parameter_key(self.raw, key, self.source)
        return float(self.raw[table][name]) if table else float(self.raw[name])

    def with_parameters(self, overrides: dict[str, float]) -> "Rig":
        """A copy of this rig with some scalar parameters replaced."""
        raw = copy.deepcopy(self.raw)
        for key, value in overrides.items():
            table, name = resolve_parameter_key(raw, key, self.source)
            if table:
                raw[table][name] = float(value)
            else:
                raw[name] = float(value)
        return rig_from_dict(raw, self.source)

    def parameter_keys(self) -> list[str]:
        return _parameter_keys(self.raw, aliases=False)


def _is_scalar(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def resolve_parameter_key(raw: dict, key: str, source: str) -> tuple[str | None, str]:
    """Map a parameter key (``table.key``, unique bare key or alias) to (table, key)."""
    key = ALIASES.get(key, key)
    if key == "gravity":
        return None, "gravity"
    if "." in key:
        table, name = key.split(".", 1)
        if table in SCALAR_TABLES and _is_scalar(raw.get(table, {}).get(name)):
            return table, name
        raise RigError(f"{source}: unknown rig parameter {key!r} ({nearest(key, _parameter_keys(raw))})")
    owners = [t for t in SCALAR_TABLES if _is_scalar(raw.get(t, {}).get(key))]
    if len(owners) == 1:
        return owners[0], key
    if not owners:
        bare = sorted({k.split(".")[-1] for k in _parameter_keys(raw)})
        raise RigError(f"{source}: unknown rig parameter {key!r} ({nearest(key, bare)})")
    raise RigError(f"{source}: rig parameter {key!r} is ambiguous; say one of "
                   + ", ".join(f"{t}.{key}" for t in owners))


def _parameter_keys(raw: dict, aliases: bool = True) -> list[str]:
    keys = ["gravity", *(ALIASES if aliases else ())]
    for table in SCALAR_TABLES:
        keys += [f"{table}.{k}" for k, v in raw.get(table, {}).items() if _is_scalar(v)]
    return keys


def parameter_range(key: str) -> Range | None:
    """The physical range of rig parameter ``key`` (``table.key``, a bare key unique among
    the ranged ones, or an alias); None when it has none here (the rig checks it)."""
    key = ALIASES.get(key, key)
    if key in PARAMETER_RANGES:
        return PARAMETER_RANGES[key]
    owners = [k for k in PARAMETER_RANGES if k.split(".")[-1] == key]
    return PARAMETER_RANGES[owners[0]] if len(owners) == 1 else None


def _number(raw: dict, table: str, key: str, source: str) -> float:
    try:
        value = raw[table][key]
    except KeyError:
        raise RigError(f"{source}: missing key [{table}].{key}") from None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise RigError(f"{source}: [{table}].{key} must be a finite number, got {value!r}")
    allowed = PARAMETER_RANGES.get(f"{table}.{key}")
    if allowed is not None and not allowed.holds(float(value)):
        raise RigError(f"{source}: [{table}].{key} must be {allowed.text()}, got {value!r}")
    return float(value)


def _check_rig_keys(raw: dict, source: str) -> None:
    """Every table of a rig file is strict: an unknown key is refused (files.check_keys)."""
    check_keys(raw, TOP_KEYS, source, RigError)
    for table, known in TABLE_KEYS.items():
        if isinstance(raw.get(table), dict):
            check_keys(raw[table], known, source, RigError, f"{table}.")


def rig_from_dict(raw: dict, source: str) -> Rig:
    """Validate a parsed rig TOML and build the typed rig."""
    _check_rig_keys(raw, source)
    for table, keys in REQUIRED_KEYS.items():
        if not isinstance(raw.get(table), dict):
            raise RigError(f"{source}: missing table [{table}]")
        for key in keys:
            _number(raw, table, key, source)
    g = raw.get("gravity", 9.81)
    if not isinstance(g, (int, float)) or isinstance(g, bool):
        raise RigError(f"{source}: gravity must be a number")
    reason = out_of_range("gravity", g, PARAMETER_RANGES["gravity"])
    if reason:
        raise RigError(f"{source}: {reason}")

    def section(cls, table, **more):
        return cls(**{k: float(raw[table][k]) for k in REQUIRED_KEYS[table]}, **more)

    material = material_from(raw["material"], f"{source}: [material]")
    rig = Rig(
        name=str(raw.get("name", Path(source).stem)), gravity=float(g),
        material=material, shaft=shaft_from(raw, source, material),
        disks=disks_from(raw, source), ambs=stations_from(raw, "amb", source),
        amb_model=section(AmbParameters, "amb_model"),
        backup_bearings=stations_from(raw, "backup_bearing", source),
        backup_bearing_model=section(BackupBearingParameters, "backup_bearing_model", gravity=float(g)),
        sensors=stations_from(raw, "sensor", source), scenario=_scenario(raw, source),
        measurement=section(Measurement, "measurement", **chain_values(raw["measurement"], source)),
        source=source, raw=raw)
    _check_geometry(rig)
    return rig


def _scenario(raw: dict, source: str) -> Scenario:
    try:
        return Scenario(*(float(raw["scenario"][k]) for k in REQUIRED_KEYS["scenario"]))
    except ScenarioError as err:
        raise RigError(f"{source}: [{str(err).replace('scenario: ', 'scenario].', 1)}") from None


def _check_geometry(rig: Rig) -> None:
    length = rig.shaft.length
    for table, stations in (("disk", rig.disks), ("amb", rig.ambs),
                            ("backup_bearing", rig.backup_bearings), ("sensor", rig.sensors)):
        for s in stations:
            if not 0.0 <= s.z <= length:
                raise RigError(f"{rig.source}: [[{table}]] {s.name}: z = {s.z} m is off the shaft (0..{length})")
    for table, stations in (("amb", rig.ambs), ("backup_bearing", rig.backup_bearings), ("sensor", rig.sensors)):
        names = [s.name for s in stations]
        if sorted(names) != sorted(BEARING_NAMES):
            raise RigError(f"{rig.source}: [[{table}]] must name exactly A and B, found {names}")


def known_rigs() -> list[str]:
    """Names of the rigs shipped with the package."""
    folder = resources.files("rotordrop") / "rigs"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def rig_path(name_or_path: str | Path = "reference", relative_to: Path | None = None) -> Path:
    """The file a rig name or path stands for (``load_rig``'s), without reading it: a
    shipped rig by name, or a path resolved against ``relative_to`` when relative."""
    text_name = str(name_or_path)
    if text_name in known_rigs():
        return Path(str(resources.files("rotordrop") / "rigs" / f"{text_name}.toml"))
    path = Path(text_name)
    if relative_to is not None and not path.is_absolute():
        path = Path(relative_to) / path
    if not text_name.endswith(".toml") and not path.exists():
        raise RigError(f"unknown rig {text_name!r}: not one of {known_rigs()} and not a rig file")
    return path


def load_rig(name_or_path: str | Path = "reference", relative_to: Path | None = None) -> Rig:
    """Load a shipped rig by name, or a rig TOML by path (relative paths are resolved
    against ``relative_to`` when given, e.g. the folder of a drop record)."""
    path = rig_path(name_or_path, relative_to)
    return rig_from_dict(read_toml(path, RigError, "rig"), str(path))
