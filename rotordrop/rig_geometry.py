"""The rotor's geometry in a rig file: material, shaft sections, disks, stations.

A shaft is either the legacy solid, uniform ``[shaft] length + diameter`` (one section)
or a list ``[[shaft.section]]`` of sections laid end to end from z = 0, each with
``length``, ``outer_diameter``, ``inner_diameter`` (default 0) and optionally its own
``E``, ``nu``, ``rho`` (else the ``[material]``'s).  docs/rigs.md describes every key.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from fmus.rotor.fe import DiskSpec, SectionSpec
from fmus.rotor.geometry import RotorGeometry

from .errors import InputError
from .files import check_keys

DEFAULT_MAX_ELEMENT_LENGTH = 0.05   # m
SHAFT_KEYS = ("length", "diameter", "damping_beta", "max_element_length", "section")
SECTION_KEYS = ("length", "outer_diameter", "inner_diameter", "E", "nu", "rho")
MATERIAL_KEYS = ("E", "nu", "rho")
DISK_KEYS = ("name", "z", "mass", "Ip", "Id", "offset")
STATION_KEYS = ("name", "z")   # [[amb]], [[backup_bearing]], [[sensor]]


class RigError(InputError):
    """A rig file or rig parameter is invalid.  The message names the file and key."""


@dataclass(frozen=True)
class Material:
    E: float      # Pa
    nu: float     # -
    rho: float    # kg/m^3

    @property
    def G(self) -> float:
        """Shear modulus, Pa."""
        return self.E / (2.0 * (1.0 + self.nu))


@dataclass(frozen=True)
class Disk:
    name: str
    z: float      # m, the node it is lumped at
    mass: float   # kg
    Ip: float     # polar moment of inertia, kg m^2
    Id: float     # diametral moment of inertia about its centre of mass, kg m^2
    offset: float = 0.0   # m, axial offset of its centre of mass from the node at z

    @property
    def z_cm(self) -> float:
        """Axial position of the disk's centre of mass, m."""
        return self.z + self.offset


@dataclass(frozen=True)
class Station:
    """A named axial position on the rotor (AMB, backup bearing or sensor plane)."""
    name: str
    z: float      # m


@dataclass(frozen=True)
class ShaftSection:
    """A uniform, possibly hollow, circular tube from z_start to z_end."""
    z_start: float         # m
    length: float          # m
    outer_diameter: float  # m
    inner_diameter: float  # m (0: solid)
    material: Material

    @property
    def z_end(self) -> float:
        return self.z_start + self.length

    @property
    def z_centre(self) -> float:
        return (self.z_start + self.z_end) / 2.0

    # the section's properties are the FE section's (fmus.rotor.fe.SectionSpec): one formula each
    @property
    def area(self) -> float:
        """Cross-section area, m^2."""
        return self.spec().area

    @property
    def second_moment(self) -> float:
        """Area moment of inertia, m^4."""
        return self.spec().second_moment

    @property
    def mass(self) -> float:
        """kg."""
        return self.spec().mass

    @property
    def polar_inertia(self) -> float:
        """Spin inertia, kg m^2."""
        return self.spec().polar_inertia

    @property
    def diametral_inertia(self) -> float:
        """About its own centre of mass, kg m^2."""
        return self.spec().diametral_inertia

    def spec(self) -> SectionSpec:
        m = self.material
        return SectionSpec(self.length, self.outer_diameter, self.inner_diameter, m.E, m.nu, m.rho)


@dataclass(frozen=True)
class Shaft:
    sections: tuple[ShaftSection, ...]
    damping_beta: float                  # s, C = beta K
    max_element_length: float = DEFAULT_MAX_ELEMENT_LENGTH   # m

    @property
    def length(self) -> float:
        return self.sections[-1].z_end

    @property
    def mass(self) -> float:
        return sum(s.mass for s in self.sections)

    @property
    def edges(self) -> tuple[float, ...]:
        """z of the section edges, m, from 0 to the length."""
        return (0.0, *(s.z_end for s in self.sections))

    @property
    def diameter(self) -> float:
        """The diameter of a one-section solid shaft (the legacy form), m."""
        if len(self.sections) != 1 or self.sections[0].inner_diameter != 0:
            raise AttributeError("Shaft.diameter is defined for a one-section solid shaft only; "
                                 "use Shaft.sections")
        return self.sections[0].outer_diameter


def _value(entry: dict, key: str, where: str, minimum: float | None = 0.0, strict: bool = False,
           default: float | None = None) -> float:
    if key not in entry:
        if default is not None:
            return default
        raise RigError(f"{where}: missing key {key}")
    value = entry[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise RigError(f"{where}.{key} must be a finite number, got {value!r}")
    if minimum is not None and (value <= minimum if strict else value < minimum):
        raise RigError(f"{where}.{key} must be {'positive' if strict else 'non-negative'}, got {value!r}")
    return float(value)


def _unknown(entry: dict, allowed: tuple[str, ...], where: str, prefix: str) -> None:
    check_keys(entry, allowed, where, RigError, prefix)


def material_from(entry: dict, where: str, base: Material | None = None) -> Material:
    values = {}
    for key in MATERIAL_KEYS:
        default = getattr(base, key) if base is not None else None
        values[key] = _value(entry, key, where, minimum=0.0 if key in ("E", "rho") else None, strict=True,
                             default=default)
    if not -1.0 < values["nu"] < 0.5:
        raise RigError(f"{where}.nu must be in (-1, 0.5), got {values['nu']!r}")
    return Material(**values)


def shaft_from(raw: dict, source: str, material: Material) -> Shaft:
    table = raw["shaft"]
    _unknown(table, SHAFT_KEYS, f"{source}: [shaft]", "shaft.")
    beta = _value(table, "damping_beta", f"{source}: [shaft]")
    max_element = _value(table, "max_element_length", f"{source}: [shaft]", strict=True,
                         default=DEFAULT_MAX_ELEMENT_LENGTH)
    if "section" not in table:
        where = f"{source}: [shaft]"
        length = _value(table, "length", where, strict=True)
        diameter = _value(table, "diameter", where, strict=True)
        return Shaft((ShaftSection(0.0, length, diameter, 0.0, material),), beta, max_element)
    if "length" in table or "diameter" in table:
        raise RigError(f"{source}: [shaft] has both length/diameter and [[shaft.section]]: "
                       "give the sections only (or the legacy length and diameter only)")
    entries = table["section"]
    if not isinstance(entries, list) or not entries or not all(isinstance(e, dict) for e in entries):
        raise RigError(f"{source}: [[shaft.section]] must be a non-empty array of tables")
    sections, z = [], 0.0
    for k, entry in enumerate(entries, start=1):
        where = f"{source}: [[shaft.section]] {k}"
        _unknown(entry, SECTION_KEYS, where, "shaft.section.")
        length = _value(entry, "length", where, strict=True)
        outer = _value(entry, "outer_diameter", where, strict=True)
        inner = _value(entry, "inner_diameter", where, default=0.0)
        if inner >= outer:
            raise RigError(f"{where}: inner_diameter {inner} m must be less than outer_diameter {outer} m")
        own = material_from(entry, where, base=material)
        sections.append(ShaftSection(z, length, outer, inner, own))
        z += length
    return Shaft(tuple(sections), beta, max_element)


def _positions(raw: dict, table: str, source: str) -> list[tuple[dict, Station]]:
    entries = raw.get(table)
    if not isinstance(entries, list) or not entries:
        raise RigError(f"{source}: missing [[{table}]] entries")
    out = []
    for i, entry in enumerate(entries):
        if not isinstance(entry, dict) or "name" not in entry or "z" not in entry:
            raise RigError(f"{source}: [[{table}]] entry {i + 1} needs 'name' and 'z'")
        if table != "disk":   # a disk's other keys: disks_from
            _unknown(entry, STATION_KEYS, f"{source}: [[{table}]] {entry['name']}", f"{table}.")
        z = entry["z"]
        if not isinstance(z, (int, float)) or isinstance(z, bool):
            raise RigError(f"{source}: [[{table}]] {entry['name']}: z must be a number")
        out.append((entry, Station(str(entry["name"]), float(z))))
    return out


def stations_from(raw: dict, table: str, source: str) -> tuple[Station, ...]:
    return tuple(station for _, station in _positions(raw, table, source))


def disks_from(raw: dict, source: str) -> tuple[Disk, ...]:
    """The rig's ``[[disk]]`` entries, any number (none: a bare shaft)."""
    if "disk" not in raw:
        return ()
    disks = []
    for entry, station in _positions(raw, "disk", source):
        where = f"{source}: [[disk]] {station.name}"
        _unknown(entry, DISK_KEYS, where, "disk.")
        values = {key: _value(entry, key, where) for key in ("mass", "Ip", "Id")}
        values["offset"] = _value(entry, "offset", where, minimum=None, default=0.0)
        disks.append(Disk(station.name, station.z, **values))
    names = [d.name for d in disks]
    if len(set(names)) != len(names):
        raise RigError(f"{source}: [[disk]] names must be unique, found {names}")
    return tuple(disks)


def rotor_geometry(shaft: Shaft, disks: tuple[Disk, ...]) -> RotorGeometry:
    """The geometry the rotor FMU carries (fmus/rotor/geometry.py)."""
    return RotorGeometry(sections=tuple(s.spec() for s in shaft.sections),
                         disks=tuple(DiskSpec(d.z, d.mass, d.Ip, d.Id, d.offset) for d in disks),
                         disk_names=tuple(d.name for d in disks))
