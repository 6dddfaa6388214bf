"""The backup bearing's parameters, apart from its physics so that a rig can be read
without the stiff integrator (and scipy.linalg) a bearing step needs: ``rotordrop.rig``
fills this class, and ``rotordrop simulate`` with the native FMUs never imports the
Python bearing."""
from __future__ import annotations

from dataclasses import dataclass, fields

from ..ranges import MAX_FRICTION, Range, check_ranges, finite, non_negative, positive

FORM_LIMIT = 10.0   # a form's coefficient beyond this changes its law tenfold over its scale: not a correction

# docs/decisions.md, "Never silently wrong": the bodies' masses, the springs in series, the
# clearance, radius and race inertia must be positive (the equations divide by them, or a
# zero spring disconnects a body); dampings and drags must not be negative (they would
# feed energy in); the housing anchor may be anywhere.
RANGES = {
    "clearance": positive("m"), "journal_radius": positive("m"),
    "contact_stiffness": positive("N/m"), "contact_damping": non_negative("N.s/m"),
    "inner_mass": positive("kg"), "bearing_stiffness": positive("N/m"), "bearing_damping": non_negative("N.s/m"),
    "mount_mass": positive("kg"), "mount_stiffness": positive("N/m"), "mount_damping": non_negative("N.s/m"),
    "inner_race_inertia": positive("kg.m2"), "inner_race_drag_torque": non_negative("N.m"),
    "inner_race_viscous_drag": non_negative("N.m.s"),
    "friction_coefficient": Range(0.0, MAX_FRICTION, "1"),
    "anchor_x": finite("m"), "anchor_y": finite("m"), "gravity": non_negative("m/s2"),
    # the forms (forms.py, docs/forms.md): dimensionless polynomial coefficients, 0 = off
    **{name: Range(-FORM_LIMIT, FORM_LIMIT, "1") for name in ("friction_load_c1", "friction_load_c2",
                                                             "friction_slip_c1", "friction_slip_c2",
                                                             "contact_form_c1", "contact_form_c2",
                                                             "mount_form_c3", "race_drag_c1", "race_drag_c2")},
    "mount_form_c1": Range(-1.0, FORM_LIMIT, "1"),   # the mount's stiffness k_mt (1 + c1) stays >= 0
    # one axis's share on top (x horizontal, y vertical): the stiffness k_mt (1 + c1 + c1_axis) stays >= 0
    # with each >= -1/2
    **{f"mount_{axis}_form_c1": Range(-0.5, FORM_LIMIT, "1") for axis in "xy"},
    **{f"mount_{axis}_form_c3": Range(-FORM_LIMIT, FORM_LIMIT, "1") for axis in "xy"},
    # the contact's damping re-tuned, c_c (1 + c1), stays >= 0 (a negative damping feeds energy
    # in); c2, the damping growing with the impact speed, as the other forms' coefficients
    "contact_rate_c1": Range(-1.0, FORM_LIMIT, "1"),
    "contact_rate_c2": Range(-FORM_LIMIT, FORM_LIMIT, "1"),
}


@dataclass
class BackupBearingParameters:
    """Parameters of one backup bearing; names follow the rig file's keys."""
    clearance: float = 0.25e-3              # radial clearance R_airgap, m
    journal_radius: float = 0.015           # R_j, m
    contact_stiffness: float = 2.0e7        # k_c, N/m
    contact_damping: float = 1500.0         # c_c, N s/m
    inner_mass: float = 0.12                # m_b, kg
    bearing_stiffness: float = 1.5e8        # k_b, N/m
    bearing_damping: float = 300.0          # c_b, N s/m
    mount_mass: float = 1.5                 # m_mt, kg
    mount_stiffness: float = 5.0e7          # k_mt, N/m
    mount_damping: float = 2000.0           # c_mt, N s/m
    inner_race_inertia: float = 2.0e-5      # J_ir, kg m^2
    inner_race_drag_torque: float = 0.005   # T_d, N m
    inner_race_viscous_drag: float = 2.0e-6  # b_ir, N m s
    friction_coefficient: float = 0.0       # mu of contact_friction, -; 0 = effect off
    anchor_x: float = 0.0                   # housing anchor o (bb_offset), m; 0 = off
    anchor_y: float = 0.0
    gravity: float = 9.81                   # m/s^2
    # the forms (forms.py): mu + c1 x + c2 x^2 with x = F_n / 100 N, u = |s| / 10 m/s; the
    # normal force + k_c 1e-5 m (c1 x + c2 x^2) with x = delta / 1e-5 m; all 0 = off
    friction_load_c1: float = 0.0           # 1
    friction_load_c2: float = 0.0           # 1
    friction_slip_c1: float = 0.0           # 1
    friction_slip_c2: float = 0.0           # 1
    contact_form_c1: float = 0.0            # 1
    contact_form_c2: float = 0.0            # 1
    mount_form_c1: float = 0.0              # 1: the mount force + k_mt c1 u per axis
    mount_form_c3: float = 0.0              # 1: the mount force + 250 N c3 (u / 5e-6 m)^3 per axis
    race_drag_c1: float = 0.0               # 1: the race drag + 0.005 N m (c1 v + c2 v^2), v = |w_b| / 1000 rad/s
    race_drag_c2: float = 0.0               # 1
    mount_x_form_c1: float = 0.0            # 1: along x only, on top of mount_form_c1 (a mount stiffer one way)
    mount_x_form_c3: float = 0.0            # 1: along x only, on top of mount_form_c3
    mount_y_form_c1: float = 0.0            # 1: along y only, on top of mount_form_c1
    mount_y_form_c3: float = 0.0            # 1: along y only, on top of mount_form_c3
    contact_rate_c1: float = 0.0            # 1: the normal force + c_c 0.1 m/s (c1 w + c2 w |w|), w = delta' / 0.1 m/s
    contact_rate_c2: float = 0.0            # 1

    def __post_init__(self):
        check_ranges(self, RANGES, "backup bearing: ")

    @classmethod
    def names(cls) -> list[str]:
        return [f.name for f in fields(cls)]

    @property
    def bore_radius(self) -> float:
        return self.journal_radius + self.clearance
