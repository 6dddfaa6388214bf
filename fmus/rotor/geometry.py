"""The rotor's geometry as the rotor FMU carries it: shaft sections and rigid disks.

FMI 2.0 parameters are scalars, and a rotor has any number of sections and disks, so
the geometry does not travel as parameters: ``fmus.build`` writes it as JSON into the
rotor FMU's ``resources/`` (``GEOMETRY_FILE``), and the FMI face reads it from there
when it builds its model.  Any FMI host can load such an FMU (resources are plain FMI
2.0); the geometry is fixed per build, the tunable scalars (damping, stations, loads,
...) stay parameters.  A build without a rig carries the reference rig's geometry
(``REFERENCE_GEOMETRY``; tests/test_rotor_geometry.py holds it equal to
rotordrop/rigs/reference.toml).

No import from ``rotordrop``: this module is packed inside the rotor FMU.

The JSON (format ``rotordrop-rotor-geometry/1``), SI units::

    {"format": "rotordrop-rotor-geometry/1",
     "sections": [{"length": m, "outer_diameter": m, "inner_diameter": m,
                   "E": Pa, "nu": 1, "rho": kg/m3}, ...],     # end to end from z = 0
     "disks": [{"name": str, "z": m, "mass": kg, "Ip": kg m2, "Id": kg m2,
                "offset": m}, ...]}
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

from .fe import DiskSpec, SectionSpec

GEOMETRY_FORMAT = "rotordrop-rotor-geometry/1"
GEOMETRY_FILE = "rotor_geometry.json"   # in the rotor FMU's resources/
SECTION_KEYS = ("length", "outer_diameter", "inner_diameter", "E", "nu", "rho")
DISK_KEYS = ("z", "mass", "Ip", "Id", "offset")


@dataclass(frozen=True)
class RotorGeometry:
    sections: tuple[SectionSpec, ...]
    disks: tuple[DiskSpec, ...]
    disk_names: tuple[str, ...] = ()

    @property
    def length(self) -> float:
        return sum(s.length for s in self.sections)

    def to_dict(self) -> dict:
        names = self.disk_names or tuple(f"disk_{k + 1}" for k in range(len(self.disks)))
        return {"format": GEOMETRY_FORMAT,
                "sections": [{k: float(getattr(s, k)) for k in SECTION_KEYS} for s in self.sections],
                "disks": [{"name": name, **{k: float(getattr(d, k)) for k in DISK_KEYS}}
                          for name, d in zip(names, self.disks)]}

    def to_json(self) -> str:
        """Canonical text (sorted keys, repr floats): equal geometries give equal bytes."""
        return json.dumps(self.to_dict(), sort_keys=True, indent=1) + "\n"

    def digest(self) -> str:
        """16 hex digits of the SHA-256 of the canonical JSON."""
        return hashlib.sha256(self.to_json().encode()).hexdigest()[:16]

    @classmethod
    def from_dict(cls, data: dict) -> "RotorGeometry":
        if data.get("format") != GEOMETRY_FORMAT:
            raise ValueError(f"rotor geometry: format {data.get('format')!r}, expected {GEOMETRY_FORMAT!r}")
        sections = tuple(SectionSpec(**{k: float(s[k]) for k in SECTION_KEYS}) for s in data["sections"])
        disks = tuple(DiskSpec(**{k: float(d.get(k, 0.0)) for k in DISK_KEYS}) for d in data["disks"])
        names = tuple(str(d.get("name", f"disk_{k + 1}")) for k, d in enumerate(data["disks"]))
        for k, spec in enumerate(sections):
            spec.check(f"rotor geometry section {k + 1}")
        return cls(sections, disks, names)

    @classmethod
    def read(cls, path: str | Path) -> "RotorGeometry":
        return cls.from_dict(json.loads(Path(path).read_text()))


_STEEL = dict(E=2.1e11, nu=0.3, rho=7850.0)
REFERENCE_GEOMETRY = RotorGeometry(
    sections=(SectionSpec(0.600, 0.030, 0.0, **_STEEL),),
    disks=(DiskSpec(0.300, 3.9952, 0.011686, 0.0061426),     # flywheel
           DiskSpec(0.120, 0.66586, 3.7455e-4, 2.7605e-4),   # AMB sleeve A
           DiskSpec(0.480, 0.66586, 3.7455e-4, 2.7605e-4)),  # AMB sleeve B
    disk_names=("flywheel", "amb_sleeve_A", "amb_sleeve_B"))


def geometry_in(resources: str | Path | None) -> RotorGeometry:
    """The geometry packed in an FMU's resources folder; the reference geometry when
    there is none (the face instantiated from the source tree, e.g. by fmus.describe)."""
    if resources:
        path = Path(resources) / GEOMETRY_FILE
        if path.is_file():
            return RotorGeometry.read(path)
    return REFERENCE_GEOMETRY
