"""The rotor's parameters, apart from its physics (the FE model and scipy.linalg) so that
a drop can be set up, and a native rotor looked up in the cache, without importing them
(``rotordrop simulate`` with the native FMUs never steps the Python rotor)."""
from __future__ import annotations

from dataclasses import dataclass, fields

from ..ranges import check_ranges, finite, instant, non_negative, positive
from .geometry import REFERENCE_GEOMETRY

# docs/decisions.md, "Never silently wrong".  The FMU takes a still rotor (speed0 = 0) and a
# failure at t = 0; a drop scenario (rotordrop.rig.Scenario) asks more: speed0 > 0, 0 < t_fail.
RANGES = {"damping_beta": non_negative("s"), "max_element_length": positive("m"), "mode_cutoff": positive("Hz"),
          "gravity": non_negative("m/s2"), "speed0": non_negative("rad/s"), "t_fail": instant("s"),
          "support_stiffness": positive("N/m"), "unbalance": non_negative("kg.m"), "unbalance_phase": finite("rad"),
          "side_load_x": finite("N"), "side_load_y": finite("N"), "windage": non_negative("N.m.s"),
          "load_z": non_negative("m")}


@dataclass
class RotorParameters:
    """Rotor geometry, loads and options (SI).  ``sections`` is a tuple of SectionSpec
    (end to end from z = 0), ``disks`` a tuple of DiskSpec; both default to the
    reference rig's."""
    sections: tuple = REFERENCE_GEOMETRY.sections
    damping_beta: float = 1.0e-5
    disks: tuple = REFERENCE_GEOMETRY.disks
    bearing_z: tuple = (0.04, 0.56)     # backup-bearing stations A, B
    amb_z: tuple = (0.12, 0.48)         # AMB stations A, B
    sensor_z: tuple = (0.04, 0.56)      # sensor planes A, B
    load_z: float = 0.3                 # flywheel node: unbalance and side load act here
    max_element_length: float = 0.05
    flexible: bool = True               # rotor_flexibility
    mode_cutoff: float = 1.0e4          # highest retained free-free mode, Hz (0.11 um orbit change vs full FE, docs/rotor.md)
    gravity: float = 9.81
    speed0: float = 1047.2              # spin held by the drive until t_fail, rad/s
    t_fail: float = 0.05
    support_stiffness: float = 3.0e5    # AMB stiffness for the initial equilibrium, N/m
    unbalance: float = 0.0              # u, kg m (unbalance effect); 0 = off
    unbalance_phase: float = 0.0        # rad
    side_load_x: float = 0.0            # N (side_load effect)
    side_load_y: float = 0.0
    windage: float = 0.0                # b_w, N m s (windage effect)

    def __post_init__(self):
        check_ranges(self, RANGES, "rotor: ")

    @classmethod
    def names(cls) -> list[str]:
        return [f.name for f in fields(cls)]
