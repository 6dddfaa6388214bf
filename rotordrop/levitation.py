"""The rotor levitated on its AMBs, as the rig builds it: the rotor FMU's finite-element
model of the rig's rotor (``rotor_fe_of``), the AMB nodes, and the levitated rotor's free
modes (``levitated_modes``) and settling (``levitation_settling``): what a record's
levitated samples ring with before the failure, for every fit on them (the mains-hum test,
the probes' zeros and drifts: ``rotordrop.chain``) and for ``rig show``
(``analysis.rig_summary``).

Units: m, s, 1/s, rad/s.
"""
from __future__ import annotations

import math

from .rig import Rig


def settling_of(record, rig: Rig) -> tuple[tuple, float]:
    """(the levitated rotor's free modes still ringing, complex 1/s; the settling time left
    out at the record's start, s: one decay time constant of ``levitation_settling``): the
    nuisances of every fit on the levitated samples of ``record`` (its ``speed0``)."""
    tau, omega = levitation_settling(rig)
    if not math.isfinite(tau):
        return levitated_modes(rig, record.speed0), 0.0
    return levitated_modes(rig, record.speed0) + (complex(-1.0 / tau, omega),), tau


def levitation_settling(rig: Rig) -> tuple[float, float]:
    """(decay time constant, s; damped angular frequency, rad/s) of the levitated rotor's
    translational mode on its AMBs: each bearing carries its share m of the rotor (its
    lift / g) on the AMB's stiffness k and damping c, so the free response decays as
    exp(-t c / 2m) at sqrt(k/m - (c/2m)^2).  A simulated drop starts from rest at t = 0
    and settles into its spin response with it (a rig in service has settled long before).
    (inf, 0) when the AMBs have no damping or stiffness."""
    k, c = rig.amb_model.stiffness, rig.amb_model.damping
    mass = max(rig.amb_lift().values()) / rig.gravity
    if c <= 0 or k <= 0 or mass <= 0:
        return math.inf, 0.0
    rate = c / (2.0 * mass)
    return 1.0 / rate, math.sqrt(max(k / mass - rate * rate, 0.0))


LIGHT_DAMPING = 0.1  # damping ratio below which a free mode rings through the levitated window


def levitated_modes(rig: Rig, speed: float) -> tuple[complex, ...]:
    """The lightly damped free modes of the rotor levitated on its AMBs at ``speed``
    (rad/s): the complex eigenvalues (1/s) of the rig's FE rotor with the AMB stiffness
    and damping at their nodes (``fmus.rotor.whirl``) whose damping ratio is below
    LIGHT_DAMPING, one per distinct frequency.  A simulated drop starts from rest and
    rings in its modes while it settles into its spin response.  The well-damped
    rigid-body modes (on the reference rig at 1047 rad/s: 40, 47 and 61 Hz, damping ratios
    0.26-0.36) have died down over the settling time ``detect_hum`` leaves out (the
    translational one, ``levitation_settling``, stays a column); the lightly damped ones
    ring through the window (261 and 265 Hz, ratio 0.04, for the first bending pair), so
    their free response is a nuisance of the hum test: a line where the rotor rings
    cannot be told from its ringing, and is not claimed as hum (on D03, an unbalance, a
    50 Hz fifth harmonic was found at 250 Hz without these columns)."""
    key = (repr(sorted(rig.raw.items())), float(speed))
    if key not in _MODES:
        from fmus.rotor.whirl import complex_whirl_eigenvalues   # scipy.linalg: only where a record is tested
        fe = rotor_fe_of(rig)
        roots = complex_whirl_eigenvalues(fe, abs(float(speed)), amb_nodes(rig, fe), rig.amb_model.stiffness,
                                          rig.amb_model.damping)
        modes, seen = [], []
        for root in sorted(roots, key=lambda r: abs(r.imag)):
            hz = abs(root.imag) / (2.0 * math.pi)
            if hz > 1e-6 and -root.real < LIGHT_DAMPING * abs(root) and all(abs(hz - other) > 0.1 for other in seen):
                modes.append(complex(root))
                seen.append(hz)
        _MODES[key] = tuple(modes)
    return _MODES[key]


_MODES: dict = {}




def station_z(rig: Rig) -> list[float]:
    """The axial positions, m, the rotor FMU puts nodes at: bearings, AMBs, sensors, the
    load node, the disks (fmus.rotor.model.RotorModel._build_fe)."""
    return ([s.z for s in (*rig.backup_bearings, *rig.ambs, *rig.sensors)] + [rig.load_station_z]
            + [d.z for d in rig.disks])


def rotor_fe_of(rig: Rig):
    """The rotor FMU's finite-element model of the rig's rotor: the geometry it carries
    (``Rig.rotor_geometry``), the same stations and element limit."""
    from fmus.rotor.fe import build_rotor_fe_sections   # scipy.linalg: not at a simulation's start-up
    geometry = rig.rotor_geometry()
    return build_rotor_fe_sections(geometry.sections, rig.shaft.damping_beta, geometry.disks, station_z(rig),
                                   rig.shaft.max_element_length)


# ----- checks the loader does not make ----------------------------------------------------

def amb_nodes(rig: Rig, fe) -> list[int]:
    """The FE nodes of the AMBs (``fe``: ``rotor_fe_of(rig)``)."""
    return [fe.node_index(a.z) for a in rig.ambs]
