"""What a rig builds: the rotor's mass, centre of gravity, AMB lift, static sag and
natural frequencies at standstill, and its Campbell diagram (``rotordrop rig check`` and
``rig show``, docs/rig_commands.md).

Every number comes from the rotor FMU's own finite-element model, ``rotor_fe_of(rig)``,
built exactly as the rotor FMU does (the same geometry, stations and the rig's
``max_element_length``).  ``shaft_outline(rig)`` gives the shaft as (z_start, z_end,
outer_diameter, inner_diameter) sections, for drawing.

Frequencies ("distinct") are undamped, at standstill, in one bending plane (the rotor is
axisymmetric, so the x and y planes give every frequency twice; one plane counts each
once).  ``free_free_hz`` leaves out the two rigid-body modes of the plane (translation and
tilt); ``levitated_hz`` adds the AMB stiffness (per axis) at the AMB nodes' translation.
The static sag is the rotor FMU's initial equilibrium, solved on the full FE model: the
AMB springs and the AMB lift (the reactions of the rigid rotor simply supported at the
AMBs) under gravity.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import eigh

from fmus.rotor.fe import STATION_TOLERANCE, RotorFE
from fmus.rotor.whirl import whirl_frequencies

from ..levitation import amb_nodes, rotor_fe_of
from ..rig import Rig, RigError

N_FREQUENCIES = 6
CAMPBELL_SPAN = 1.2            # the Campbell diagram runs over 0 .. 1.2 x speed0
CAMPBELL_POINTS = 61
CAMPBELL_MODES = 4             # forward and backward lines of the lowest four modes
# Stations of these roles apply forces to the rotor; two of them may not share a node.
FORCE_ROLES = ("amb", "backup_bearing")


# ----- the rotor as the FMU builds it ---------------------------------------------------------

def shaft_outline(rig: Rig) -> list[tuple[float, float, float, float]]:
    """The shaft as (z_start, z_end, outer_diameter, inner_diameter) sections, m, from
    z = 0 to z = length (``rig.shaft.sections``; a legacy uniform shaft is one of them)."""
    return [(float(s.z_start), float(s.z_end), float(s.outer_diameter), float(s.inner_diameter))
            for s in rig.shaft.sections]


def check_rig(rig: Rig) -> None:
    """Refuse a rig the rotor FMU cannot build, naming the key (RigError).  The loader
    (rotordrop.rig) already refuses missing or non-numeric keys, negative values,
    stations off the shaft and a clearance <= 0; these are the rest."""
    where = rig.source
    for table, key, value in (("material", "E", rig.material.E), ("material", "rho", rig.material.rho),
                              ("amb_model", "stiffness", rig.amb_model.stiffness),
                              ("backup_bearing_model", "journal_radius", rig.backup_bearing_model.journal_radius)):
        if not value > 0:
            raise RigError(f"{where}: [{table}].{key} must be positive, got {value!r}")
    if not -1.0 < rig.material.nu < 0.5:
        raise RigError(f"{where}: [material].nu must lie in (-1, 0.5), got {rig.material.nu!r}")
    stations = [(table, s) for table, group in (("amb", rig.ambs), ("backup_bearing", rig.backup_bearings))
                for s in group]
    for i, (table, s) in enumerate(stations):
        for other_table, other in stations[i + 1:]:
            if abs(s.z - other.z) <= STATION_TOLERANCE:
                raise RigError(f"{where}: [[{other_table}]] {other.name}: z = {other.z} m is at the node of "
                               f"[[{table}]] {s.name}; an AMB or backup bearing needs a node of its own")


# ----- what the rig builds -----------------------------------------------------------------

@dataclass
class RigSummary:
    rig: str
    source: str
    mass_kg: float
    centre_of_gravity_z_m: float
    lift_n: dict[str, float]                    # AMB name -> vertical lift, N
    static_sag_m: dict[str, list[float]]        # station -> [x, y] at rest on the AMBs, m
    free_free_hz: list[float]
    levitated_hz: list[float]
    levitated_modes: np.ndarray = field(repr=False)   # (2N, n) planar (w, psi) shapes, max |w| = 1
    node_z: np.ndarray = field(repr=False)            # m

    def to_json(self) -> dict:
        return {"rig": self.rig, "source": self.source, "mass_kg": self.mass_kg,
                "centre_of_gravity_z_m": self.centre_of_gravity_z_m, "lift_n": dict(self.lift_n),
                "static_sag_m": {k: list(v) for k, v in self.static_sag_m.items()},
                "free_free_hz": list(self.free_free_hz), "levitated_hz": list(self.levitated_hz)}


def mass_and_centre(fe: RotorFE) -> tuple[float, float]:
    """Total mass (kg) and centre of gravity z (m) from the FE mass matrix: the rigid
    translation's modal mass, and its coupling with the tilt about z = 0 over it."""
    rigid = fe.rigid_body_basis(0.0)
    translation_y, tilt_x = rigid[:, 1], rigid[:, 2]     # theta_x = +1 moves y by -z
    mass = float(translation_y @ fe.M @ translation_y)
    return mass, float(-(translation_y @ fe.M @ tilt_x) / mass)


def amb_lift(rig: Rig, fe: RotorFE) -> dict[str, float]:
    """Vertical lift of each AMB, N: the reactions that hold the rigid rotor's weight in
    force and moment (fmus.rotor.model.RotorModel.support_lift)."""
    if len(rig.ambs) != 2:
        raise RigError(f"{rig.source}: [[amb]]: the lift needs exactly two AMBs, found {len(rig.ambs)}")
    nodes = amb_nodes(rig, fe)
    weight = -rig.gravity * fe.planar_gravity_per_g          # planar y load, N (N m)
    z = fe.node_z[nodes]
    # force: lift_A + lift_B = -sum(weight); moment about z = 0: sum(lift z) = -sum(weight z) - sum(moments)
    total_force = -weight[0::2].sum()
    total_moment = -(weight[0::2] @ fe.node_z + weight[1::2].sum())
    lifts = np.linalg.solve(np.array([[1.0, 1.0], z]), [total_force, total_moment])
    return {a.name: float(f) for a, f in zip(rig.ambs, lifts)}


def _levitated_stiffness(fe: RotorFE, nodes, stiffness: float) -> np.ndarray:
    k = fe.planar_K.copy()
    for node in nodes:
        k[2 * node, 2 * node] += stiffness
    return k


def static_sag(rig: Rig, fe: RotorFE, lift: dict[str, float]) -> dict[str, list[float]]:
    """[x, y] of each station at rest on the AMB springs under gravity and the lift, m."""
    nodes = amb_nodes(rig, fe)
    load = -rig.gravity * fe.planar_gravity_per_g
    for amb, node in zip(rig.ambs, nodes):
        load[2 * node] += lift[amb.name]
    w = np.linalg.solve(_levitated_stiffness(fe, nodes, rig.amb_model.stiffness), load)
    sag = {}
    for role, group in (("amb", rig.ambs), ("backup_bearing", rig.backup_bearings),
                        ("sensor", rig.sensors), ("disk", rig.disks)):
        for s in group:
            sag[f"{role}_{s.name}"] = [0.0, float(w[2 * fe.node_index(s.z)])]
    return sag


def planar_modes(fe: RotorFE, nodes=(), stiffness: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Undamped natural frequencies (Hz, ascending) and mass-normalised shapes of one
    bending plane at standstill, with springs (N/m) on the translation of ``nodes``."""
    squared, shapes = eigh(_levitated_stiffness(fe, nodes, stiffness), fe.planar_M)
    return np.sqrt(np.clip(squared, 0.0, None)) / (2 * math.pi), shapes


def free_free_hz(fe: RotorFE, n: int = N_FREQUENCIES) -> list[float]:
    """The first n bending frequencies of the free rotor, Hz: one plane's modes without
    its two rigid-body modes (translation and tilt)."""
    frequencies, _ = planar_modes(fe)
    return [float(f) for f in frequencies[2:2 + n]]


def summarize(rig: Rig) -> RigSummary:
    """Check the rig (check_rig) and compute what it builds."""
    check_rig(rig)
    fe = rotor_fe_of(rig)
    mass, centre = mass_and_centre(fe)
    lift = amb_lift(rig, fe)
    frequencies, shapes = planar_modes(fe, amb_nodes(rig, fe), rig.amb_model.stiffness)
    shapes = shapes[:, :N_FREQUENCIES]
    shapes = shapes / np.abs(shapes[0::2]).max(axis=0)
    signs = np.sign(shapes[0::2][np.argmax(np.abs(shapes[0::2]), axis=0), np.arange(shapes.shape[1])])
    return RigSummary(rig=rig.name, source=rig.source, mass_kg=mass, centre_of_gravity_z_m=centre,
                      lift_n=lift, static_sag_m=static_sag(rig, fe, lift), free_free_hz=free_free_hz(fe),
                      levitated_hz=[float(f) for f in frequencies[:N_FREQUENCIES]],
                      levitated_modes=shapes * signs, node_z=fe.node_z.copy())


# ----- Campbell diagram ---------------------------------------------------------------------

@dataclass
class Campbell:
    speed_rad_s: np.ndarray     # (S,)
    forward_hz: np.ndarray      # (S, CAMPBELL_MODES) damped whirl frequencies, NaN where absent
    backward_hz: np.ndarray
    operating_speed_rad_s: float
    critical_speeds: list[dict]  # {"mode", "direction", "speed_rad_s", "rpm", "frequency_hz", "margin"}
    operating_forward_hz: np.ndarray    # (CAMPBELL_MODES,) whirl frequencies at the operating speed
    operating_backward_hz: np.ndarray


def campbell(rig: Rig, fe: RotorFE | None = None, modes: int = CAMPBELL_MODES,
             points: int = CAMPBELL_POINTS) -> Campbell:
    """Damped whirl frequencies (shaft damping beta K, AMB stiffness and damping) over
    0 .. 1.2 x speed0, each direction's k-th lowest frequency one line, and where the
    lines cross the synchronous (1x) line: the critical speeds."""
    fe = fe or rotor_fe_of(rig)
    nodes = amb_nodes(rig, fe)
    speed0 = abs(rig.scenario.speed0)
    speeds = np.linspace(0.0, CAMPBELL_SPAN * speed0 if speed0 > 0 else 1.0, points)
    all_speeds = np.append(speeds, speed0)          # the last row: the operating speed
    lines = {"forward": np.full((points + 1, modes), np.nan), "backward": np.full((points + 1, modes), np.nan)}
    for i, speed in enumerate(all_speeds):
        found = whirl_frequencies(fe, float(speed), nodes, rig.amb_model.stiffness, rig.amb_model.damping,
                                  n=4 * modes)
        for direction, table in lines.items():
            values = [f for f, d in found if d == direction][:modes]
            table[i, :len(values)] = np.asarray(values) / (2 * math.pi)
    forward, backward = lines["forward"], lines["backward"]
    critical = critical_speeds(speeds, forward[:-1], backward[:-1])
    for c in critical:   # separation margin from the operating speed, as API 684 states it
        c["margin"] = abs(speed0 - c["speed_rad_s"]) / speed0 if speed0 > 0 else math.nan
    return Campbell(speeds, forward[:-1], backward[:-1], speed0, critical, forward[-1], backward[-1])


def critical_speeds(speeds, forward_hz, backward_hz) -> list[dict]:
    """Crossings of each line with the 1x line (frequency = speed), linearly interpolated."""
    found = []
    synchronous = speeds / (2 * math.pi)
    for direction, table in (("forward", forward_hz), ("backward", backward_hz)):
        for mode in range(table.shape[1]):
            gap = table[:, mode] - synchronous
            for i in range(len(speeds) - 1):
                if np.isfinite(gap[i]) and np.isfinite(gap[i + 1]) and gap[i] > 0 >= gap[i + 1]:
                    s = speeds[i] + (speeds[i + 1] - speeds[i]) * gap[i] / (gap[i] - gap[i + 1])
                    found.append({"mode": mode + 1, "direction": direction, "speed_rad_s": float(s),
                                  "rpm": float(s * 60 / (2 * math.pi)), "frequency_hz": float(s / (2 * math.pi))})
    return sorted(found, key=lambda c: c["speed_rad_s"])
