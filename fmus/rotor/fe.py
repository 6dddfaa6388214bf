"""Rotor finite-element model: Timoshenko beam elements with rigid disks.

Plain numbers in, numpy matrices out; no import from the ``rotordrop`` package, because
this module is bundled inside the rotor FMU.  SI units throughout.

Frames and degrees of freedom
-----------------------------
z runs along the rotor from end A (z = 0) to end B (z = L); x is horizontal, y is
vertical (up, gravity along -y); spin Omega is positive counter-clockwise about +z
(from +x towards +y).  Every node carries 4 lateral DOF, in this order::

    q[4*i + 0] = x_i        lateral displacement along x, m
    q[4*i + 1] = y_i        lateral displacement along y, m
    q[4*i + 2] = theta_x_i  small rotation of the cross-section about +x, rad
    q[4*i + 3] = theta_y_i  small rotation of the cross-section about +y, rad

The rotations are right-handed rotations about the axes, so in the Euler-Bernoulli
(no shear) limit ``theta_y = +dx/dz`` and ``theta_x = -dy/dz``.  (A rotation about +x
turns the +z axis towards -y.)  With shear, ``dx/dz - theta_y`` and ``dy/dz + theta_x``
are the shear strains.

The shaft is a list of sections laid end to end from z = 0, each a uniform, possibly
hollow circular tube of its own material (``SectionSpec``); the mesh has a node at every
section edge, so each element lies in one section and takes its properties.

Equations of motion: ``M q'' + (C + Omega G) q' + K q = f`` with ``C = beta K`` (shaft
damping) and G the gyroscopic matrix for unit spin (skew-symmetric).  For a rigid disk,
G couples the rotations as ``G[theta_x, theta_y] = +Ip`` and ``G[theta_y, theta_x] = -Ip``,
which follows from the angular momentum ``Ip Omega (theta_y, -theta_x, 1) +
Id (theta_x', theta_y', 0)``; with it, forward whirl (orbit in the sense of the spin)
stiffens with positive spin.

How the matrices are built
--------------------------
The rotor is axisymmetric, so each bending plane is the same planar Timoshenko beam in
the coordinates (w, psi), psi the bending rotation in the sense of the slope dw/dz:

    x-z plane: w = x, psi = +theta_y        y-z plane: w = y, psi = -theta_x

The planar element matrices (fmus/rotor/timoshenko.py) are expanded to the 4N DOF by the
two plane maps ``P_x`` and ``P_y`` (``P_y`` carries the sign of ``theta_x``); the
gyroscopic matrix couples the planes, ``G = P_x G_p P_y^T - P_y G_p P_x^T`` with ``G_p``
the planar polar-inertia matrix.  The whirl frequencies of the assembled rotor are
fmus/rotor/whirl.py's.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .timoshenko import BeamSection, planar_element_matrices, shear_coefficient_hollow_circle

DOF_PER_NODE = 4
STATION_TOLERANCE = 1e-9   # m: a station closer than this to a node is at that node


@dataclass(frozen=True)
class DiskSpec:
    """A rigid disk lumped at the node at z.  Its centre of mass may sit ``offset`` (m)
    along +z from that node, rigidly attached: the node's slope psi moves the centre by
    offset * psi, so the disk adds [[m, m e], [m e, Id + m e^2]] to the node's planar
    (w, psi) mass, m g and m g e to its weight load, and Ip (unchanged) to the
    gyroscopic matrix."""
    z: float      # axial position of the node it is lumped at, m
    mass: float   # kg
    Ip: float     # polar moment of inertia, kg m^2
    Id: float     # diametral moment of inertia (about a diameter through its centre), kg m^2
    offset: float = 0.0   # axial offset e of the centre of mass from the node, m


@dataclass(frozen=True)
class SectionSpec:
    """One shaft section: a uniform (possibly hollow) circular tube of its own material.
    Sections are laid end to end from z = 0 in the order given."""
    length: float           # m
    outer_diameter: float   # m
    inner_diameter: float   # m (0: solid)
    E: float                # Young's modulus, Pa
    nu: float               # Poisson's ratio
    rho: float              # density, kg/m^3

    @property
    def area(self) -> float:
        """A = pi (do^2 - di^2) / 4, m^2."""
        return math.pi * (self.outer_diameter ** 2 - self.inner_diameter ** 2) / 4

    @property
    def second_moment(self) -> float:
        """Area moment of inertia I = pi (do^4 - di^4) / 64, m^4."""
        return math.pi * (self.outer_diameter ** 4 - self.inner_diameter ** 4) / 64

    @property
    def mass(self) -> float:
        return self.rho * self.area * self.length

    @property
    def polar_inertia(self) -> float:
        """Spin inertia rho J L with the polar area moment J = 2 I, kg m^2."""
        return self.rho * 2 * self.second_moment * self.length

    @property
    def diametral_inertia(self) -> float:
        """Diametral moment of inertia about its own centre, kg m^2:
        m (L^2/12 + (do^2 + di^2)/16)."""
        return self.mass * (self.length ** 2 / 12 + (self.outer_diameter ** 2 + self.inner_diameter ** 2) / 16)

    def check(self, where: str = "section") -> None:
        if not (self.length > 0 and self.outer_diameter > 0):
            raise ValueError(f"{where}: length and outer diameter must be positive")
        if not 0 <= self.inner_diameter < self.outer_diameter:
            raise ValueError(f"{where}: inner diameter must be in [0, outer diameter)")
        if not (self.E > 0 and self.rho > 0 and -1 < self.nu < 0.5):
            raise ValueError(f"{where}: E and rho must be positive and -1 < nu < 0.5")


@dataclass(frozen=True)
class ShaftMaterial:
    """A shaft's material: Young's modulus E (Pa), Poisson's ratio nu, density rho (kg/m^3)."""
    E: float
    nu: float
    rho: float


def section_edges(sections: Sequence[SectionSpec]) -> np.ndarray:
    """z of the section edges, m: 0, then the running sum of the section lengths."""
    edges = [0.0]
    for s in sections:
        edges.append(edges[-1] + s.length)
    return np.asarray(edges)


@dataclass(eq=False)
class RotorFE:
    """Assembled rotor model (see the module docstring for the DOF convention)."""
    node_z: np.ndarray   # (N,) node axial positions, m, increasing
    M: np.ndarray        # (4N, 4N) mass matrix, kg / kg m^2
    K: np.ndarray        # (4N, 4N) stiffness matrix, N/m / N m/rad
    G: np.ndarray        # (4N, 4N) gyroscopic matrix for unit spin (1 rad/s), kg m^2
    C: np.ndarray        # (4N, 4N) shaft damping, damping_beta * K, N s/m
    polar_inertia: float  # J_p of the whole rotor (shaft + disks), kg m^2
    mass: float           # total mass, kg
    planar_M: np.ndarray  # (2N, 2N) planar (w, psi) matrices the 4N ones are built from
    planar_K: np.ndarray
    planar_G: np.ndarray  # planar polar-inertia matrix
    planar_gravity_per_g: np.ndarray  # (2N,) planar consistent weight per unit g, kg (m)
    damping_beta: float   # s

    @property
    def n_nodes(self) -> int:
        return len(self.node_z)

    @property
    def n_dofs(self) -> int:
        return DOF_PER_NODE * self.n_nodes

    def node_index(self, z: float) -> int:
        """Index of the node at z, m; ValueError if no node lies within 1e-9 m."""
        nearest = int(np.argmin(np.abs(self.node_z - z)))
        if abs(self.node_z[nearest] - z) > STATION_TOLERANCE:
            raise ValueError(f"no rotor node at z = {z} m (nearest at {self.node_z[nearest]} m)")
        return nearest

    def dofs(self, node: int) -> tuple[int, int, int, int]:
        """Global indices of (x, y, theta_x, theta_y) of a node."""
        if not 0 <= node < self.n_nodes:
            raise IndexError(f"node {node} out of range 0..{self.n_nodes - 1}")
        first = DOF_PER_NODE * node
        return first, first + 1, first + 2, first + 3

    def gravity_force(self, g: float) -> np.ndarray:
        """Consistent nodal load vector of the rotor's weight, gravity g (m/s^2) along -y.
        N on displacements, N m on rotations."""
        _, plane_y = plane_maps(self.n_nodes)
        return plane_y @ (-g * self.planar_gravity_per_g)

    def rigid_body_basis(self, z_ref: float) -> np.ndarray:
        """(4N, 4) rigid-body motions: x and y translation at z_ref, unit theta_x and unit
        theta_y tilt about the point at z_ref.  ``T.T @ M @ T`` is the rigid rotor's mass
        matrix in the coordinates (x, y, theta_x, theta_y) of the point z_ref."""
        plane_x, plane_y = plane_maps(self.n_nodes)
        translation = np.zeros(2 * self.n_nodes)
        translation[0::2] = 1.0
        tilt = np.zeros(2 * self.n_nodes)
        tilt[0::2] = self.node_z - z_ref     # w = psi (z - z_ref), psi = 1
        tilt[1::2] = 1.0
        # theta_x = +1 is psi_y = -1 in the y-z plane (theta_x = -dy/dz)
        columns = [plane_x @ translation, plane_y @ translation, -(plane_y @ tilt), plane_x @ tilt]
        return np.column_stack(columns)


# ----- mesh and assembly ------------------------------------------------------------

def beam_section(spec: SectionSpec) -> BeamSection:
    """The element properties of a shaft section (its shear coefficient: a hollow circle's)."""
    return BeamSection(E=spec.E, shear_modulus=spec.E / (2 * (1 + spec.nu)), rho=spec.rho, area=spec.area,
                       second_moment=spec.second_moment,
                       kappa=shear_coefficient_hollow_circle(spec.nu, spec.inner_diameter / spec.outer_diameter))


def build_mesh(length: float, station_z: Sequence[float], max_element_length: float) -> np.ndarray:
    """Node positions, m: both ends and every station, each interval split into equal
    elements no longer than max_element_length."""
    if length <= 0 or max_element_length <= 0:
        raise ValueError("length and max_element_length must be positive")
    for z in station_z:
        if not -STATION_TOLERANCE <= z <= length + STATION_TOLERANCE:
            raise ValueError(f"station z = {z} m is off the shaft (0..{length} m)")
    key_points = [0.0]
    for z in sorted([*station_z, length]):
        z = min(max(float(z), 0.0), length)
        if z - key_points[-1] > STATION_TOLERANCE:
            key_points.append(z)
        elif z == length:          # snap a station within tolerance of the end onto it
            key_points[-1] = length
    nodes = [0.0]
    for start, end in zip(key_points[:-1], key_points[1:]):
        # the 1e-12 keeps an interval of exactly k * max_element_length at k elements
        count = max(1, math.ceil((end - start) / max_element_length - 1e-12))
        nodes.extend(np.linspace(start, end, count + 1)[1:])
    return np.asarray(nodes)


def plane_maps(n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """(4N, 2N) maps from planar (w, psi) coordinates to the global DOF: the x-z plane
    (x = w, theta_y = psi) and the y-z plane (y = w, theta_x = -psi)."""
    plane_x = np.zeros((DOF_PER_NODE * n_nodes, 2 * n_nodes))
    plane_y = np.zeros_like(plane_x)
    for node in range(n_nodes):
        plane_x[4 * node + 0, 2 * node] = 1.0
        plane_x[4 * node + 3, 2 * node + 1] = 1.0
        plane_y[4 * node + 1, 2 * node] = 1.0
        plane_y[4 * node + 2, 2 * node + 1] = -1.0
    return plane_x, plane_y


def _element_sections(node_z: np.ndarray, sections: Sequence[SectionSpec]) -> list[BeamSection]:
    """The section of each element: the one holding the element's midpoint (the mesh has
    a node at every section edge, so an element lies in one section)."""
    edges = section_edges(sections)
    properties = [beam_section(s) for s in sections]
    midpoints = (node_z[:-1] + node_z[1:]) / 2
    owner = np.clip(np.searchsorted(edges, midpoints, side="right") - 1, 0, len(sections) - 1)
    return [properties[k] for k in owner]


def _assemble_planar(node_z: np.ndarray, sections: Sequence[SectionSpec], disks: Sequence[DiskSpec]):
    size = 2 * len(node_z)
    mass, stiffness, polar = (np.zeros((size, size)) for _ in range(3))
    weight = np.zeros(size)
    element_sections = _element_sections(node_z, sections)
    for element, (element_length, section) in enumerate(zip(np.diff(node_z), element_sections)):
        m_e, k_e, g_e, load_e = planar_element_matrices(element_length, section)
        span = slice(2 * element, 2 * element + 4)
        mass[span, span] += m_e
        stiffness[span, span] += k_e
        polar[span, span] += g_e
        weight[span] += section.rho * section.area * load_e
    for disk in disks:
        node = int(np.argmin(np.abs(node_z - disk.z)))
        if abs(node_z[node] - disk.z) > STATION_TOLERANCE:
            raise ValueError(f"disk at z = {disk.z} m is not at a node; pass it in station_z")
        w, psi, e = 2 * node, 2 * node + 1, disk.offset
        mass[w, w] += disk.mass
        mass[psi, psi] += disk.Id + disk.mass * e * e if e else disk.Id
        if e:
            mass[w, psi] += disk.mass * e
            mass[psi, w] += disk.mass * e
            weight[psi] += disk.mass * e
        polar[psi, psi] += disk.Ip
        weight[w] += disk.mass
    return mass, stiffness, polar, weight


def build_rotor_fe_sections(sections: Sequence[SectionSpec], damping_beta: float,
                            disks: Sequence[DiskSpec], station_z: Sequence[float],
                            max_element_length: float = 0.05) -> RotorFE:
    """Assemble the rotor: shaft sections laid end to end from z = 0 (each a uniform,
    possibly hollow tube of its own material), stiffness-proportional damping
    damping_beta (s), rigid disks.  Mesh: nodes at both ends, every section edge, every
    station and every disk, each interval split into equal elements no longer than
    max_element_length (m)."""
    sections = tuple(sections)
    if not sections:
        raise ValueError("a rotor needs at least one shaft section")
    for k, spec in enumerate(sections):
        spec.check(f"shaft section {k + 1}")
    edges = section_edges(sections)
    length = float(edges[-1])
    node_z = build_mesh(length, [*station_z, *(d.z for d in disks), *edges[1:-1]], max_element_length)
    planar_m, planar_k, planar_g, weight = _assemble_planar(node_z, sections, disks)
    plane_x, plane_y = plane_maps(len(node_z))

    def both_planes(planar):
        return plane_x @ planar @ plane_x.T + plane_y @ planar @ plane_y.T

    stiffness = both_planes(planar_k)
    gyroscopic = plane_x @ planar_g @ plane_y.T - plane_y @ planar_g @ plane_x.T
    shaft_mass = sum(s.mass for s in sections)
    shaft_polar = sum(s.polar_inertia for s in sections)
    return RotorFE(node_z=node_z, M=both_planes(planar_m), K=stiffness, G=gyroscopic,
                   C=damping_beta * stiffness,
                   polar_inertia=shaft_polar + sum(d.Ip for d in disks),
                   mass=shaft_mass + sum(d.mass for d in disks),
                   planar_M=planar_m, planar_K=planar_k, planar_G=planar_g,
                   planar_gravity_per_g=weight, damping_beta=damping_beta)


def build_rotor_fe(length: float, diameter: float, material: ShaftMaterial, damping_beta: float,
                   disks: Sequence[DiskSpec], station_z: Sequence[float],
                   max_element_length: float = 0.05) -> RotorFE:
    """The rotor of a uniform solid shaft (length, diameter in m) of one material:
    ``build_rotor_fe_sections`` with one section."""
    m = material
    return build_rotor_fe_sections([SectionSpec(length, diameter, 0.0, m.E, m.nu, m.rho)], damping_beta,
                                   disks, station_z, max_element_length)
