"""Stepped, hollow shafts and disks with offsets (rig file, FE model, rotor FMU).

Oracles: closed-form Timoshenko and Euler-Bernoulli beams for a uniform hollow tube,
Cowper's shear coefficient limits, rigid-body mechanics (mass, centre of mass, inertia,
parallel-axis theorem), and ROSS (tests/data/ross_stepped.json, made by
benchmarks/ross_reference.py) for the shipped stepped rig.  Tolerances are stated where
they are used, with why.
"""
from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from fmus.rotor.fe import DiskSpec, SectionSpec, ShaftMaterial, build_rotor_fe, build_rotor_fe_sections
from fmus.rotor.timoshenko import shear_coefficient_hollow_circle, shear_coefficient_solid_circle
from fmus.rotor.whirl import whirl_frequencies
from fmus.rotor.geometry import REFERENCE_GEOMETRY
from rotordrop.analysis.severity import rotor_mass_properties
from rotordrop.files import read_toml
from rotordrop.rig import RigError, load_rig, rig_from_dict

STEEL = dict(E=2.1e11, nu=0.3, rho=7850.0)
ROSS_FILE = Path(__file__).parent / "data" / "ross_stepped.json"
N_COMPARED = 6   # first distinct frequencies compared with ROSS


def raw_rig(name="reference") -> dict:
    return read_toml(load_rig(name).source, RigError, "rig")


def rig_stations(rig) -> list[float]:
    return [s.z for s in (*rig.ambs, *rig.backup_bearings, *rig.sensors)]


def fe_of_rig(rig, damping_beta=None, drop_offsets=False):
    geometry = rig.rotor_geometry()
    disks = [replace(d, offset=0.0) for d in geometry.disks] if drop_offsets else geometry.disks
    beta = rig.shaft.damping_beta if damping_beta is None else damping_beta
    return build_rotor_fe_sections(geometry.sections, beta, disks, rig_stations(rig), rig.shaft.max_element_length)


def tube(length, outer, inner, n_elements, **material):
    spec = SectionSpec(length, outer, inner, **{**STEEL, **material})
    return build_rotor_fe_sections([spec], 0.0, [], [], length / n_elements)


def planar_frequencies(fe, fixed=()) -> np.ndarray:
    """Undamped natural frequencies (rad/s) of one bending plane, planar DOF ``fixed`` removed."""
    keep = [i for i in range(2 * fe.n_nodes) if i not in set(fixed)]
    values = scipy.linalg.eigh(fe.planar_K[np.ix_(keep, keep)], fe.planar_M[np.ix_(keep, keep)], eigvals_only=True)
    return np.sqrt(np.clip(values, 0.0, None))


# ----- (1) the rig file --------------------------------------------------------------

def test_reference_rig_keeps_its_meaning_one_solid_section():
    rig = load_rig("reference")
    (section,) = rig.shaft.sections
    assert (section.z_start, section.length, section.outer_diameter, section.inner_diameter) == (0.0, 0.6, 0.03, 0.0)
    assert rig.shaft.diameter == 0.03 and rig.shaft.max_element_length == 0.05
    assert rig.shaft_mass == pytest.approx(7850 * math.pi * 0.03 ** 2 / 4 * 0.6, rel=1e-15)
    # the FMU's built-in default is this rig's geometry, byte for byte
    assert REFERENCE_GEOMETRY.to_json() == rig.rotor_geometry().to_json()


def test_sections_form_of_the_reference_shaft_gives_the_same_rotor_bit_for_bit():
    raw = raw_rig()
    raw["shaft"] = {"damping_beta": raw["shaft"]["damping_beta"],
                    "section": [{"length": 0.6, "outer_diameter": 0.03}]}
    legacy, sections = load_rig("reference"), rig_from_dict(raw, "sections.toml")
    a, b = fe_of_rig(legacy), fe_of_rig(sections)
    for name in ("node_z", "M", "K", "G", "planar_gravity_per_g"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert (a.mass, a.polar_inertia) == (b.mass, b.polar_inertia)
    # and the old entry point is the same code path
    old = build_rotor_fe(0.6, 0.03, ShaftMaterial(**STEEL), damping_beta=legacy.shaft.damping_beta,
                         disks=legacy.rotor_geometry().disks, station_z=rig_stations(legacy))
    assert np.array_equal(old.K, a.K) and np.array_equal(old.M, a.M)


def test_stepped_rig_lays_sections_end_to_end_with_their_own_geometry():
    rig = load_rig("stepped")
    edges = rig.shaft.edges
    assert edges[0] == 0.0 and rig.shaft.length == pytest.approx(0.72, abs=1e-12)
    assert all(s.z_start == pytest.approx(z, abs=1e-15) for s, z in zip(rig.shaft.sections, edges))
    body = rig.shaft.sections[3]
    assert (body.outer_diameter, body.inner_diameter) == (0.06, 0.04)
    assert body.area == pytest.approx(math.pi * (0.06 ** 2 - 0.04 ** 2) / 4, rel=1e-15)
    assert body.second_moment == pytest.approx(math.pi * (0.06 ** 4 - 0.04 ** 4) / 64, rel=1e-15)
    assert rig.disk("coupling_hub").offset == 0.005
    with pytest.raises(AttributeError):
        rig.shaft.diameter   # not one solid section: there is no single diameter


def test_a_section_may_have_its_own_material():
    raw = raw_rig("stepped")
    raw["shaft"]["section"][3]["rho"] = 2700.0
    raw["shaft"]["section"][3]["E"] = 7.0e10
    rig = rig_from_dict(raw, "alu.toml")
    body, journal = rig.shaft.sections[3], rig.shaft.sections[0]
    assert (body.material.E, body.material.nu, body.material.rho) == (7.0e10, 0.3, 2700.0)
    assert journal.material == rig.material
    assert rig.shaft_mass == pytest.approx(sum(s.material.rho * s.area * s.length for s in rig.shaft.sections))


@pytest.mark.parametrize("change, words", [
    (lambda s: s["section"][1].update(inner_diameter=0.04), ("[[shaft.section]] 2", "inner_diameter")),
    (lambda s: s["section"][0].update(length=0.0), ("[[shaft.section]] 1", "length", "positive")),
    (lambda s: s["section"][2].update(colour="red"), ("[[shaft.section]] 3", "unknown", "colour")),
    (lambda s: s["section"][2].pop("outer_diameter"), ("[[shaft.section]] 3", "outer_diameter")),
    (lambda s: s["section"][4].update(nu=0.7), ("[[shaft.section]] 5", "nu")),
    (lambda s: s.update(length=0.72), ("[shaft]", "both")),
    (lambda s: s.update(max_element_length=0.0), ("[shaft]", "max_element_length")),
    (lambda s: s.update(section=[]), ("[[shaft.section]]", "non-empty")),
    (lambda s: s.update(diametre=0.03), ("[shaft]", "unknown", "diametre")),
])
def test_bad_shaft_sections_name_file_and_key(change, words):
    raw = raw_rig("stepped")
    change(raw["shaft"])
    with pytest.raises(RigError) as err:
        rig_from_dict(raw, "my_rig.toml")
    assert all(w in str(err.value) for w in ("my_rig.toml", *words)), str(err.value)


@pytest.mark.parametrize("change, words", [
    (lambda d: d.update(mass=-1.0), ("flywheel", "mass")),
    (lambda d: d.update(offset="far"), ("flywheel", "offset")),
    (lambda d: d.update(radius=0.1), ("flywheel", "unknown", "radius")),
])
def test_bad_disks_name_file_and_key(change, words):
    raw = raw_rig("stepped")
    change(raw["disk"][0])
    with pytest.raises(RigError) as err:
        rig_from_dict(raw, "my_rig.toml")
    assert all(w in str(err.value) for w in ("my_rig.toml", *words)), str(err.value)


def test_section_keys_are_not_scalar_parameters():
    rig = load_rig("stepped")
    assert "shaft.section" not in rig.parameter_keys() and "shaft.damping_beta" in rig.parameter_keys()
    with pytest.raises(RigError):
        rig.parameter("shaft.section")
    assert rig.with_parameters({"material.E": 2.0e11}).shaft.sections[3].material.E == 2.0e11


# ----- (2) mesh and section properties -------------------------------------------------

def test_mesh_has_a_node_at_every_section_edge_and_station_and_short_elements():
    rig = load_rig("stepped")
    fe = fe_of_rig(rig)
    for z in (*rig.shaft.edges, *rig_stations(rig), *(d.z for d in rig.disks)):
        fe.node_index(z)   # raises if there is no node within 1e-9 m
    assert np.diff(fe.node_z).max() <= rig.shaft.max_element_length + 1e-12
    assert np.all(np.diff(fe.node_z) > 0)


def test_mass_and_spin_inertia_sum_per_section():
    rig = load_rig("stepped")
    fe = fe_of_rig(rig)
    sections = rig.shaft.sections
    shaft_mass = sum(7850 * math.pi / 4 * (s.outer_diameter ** 2 - s.inner_diameter ** 2) * s.length for s in sections)
    shaft_polar = sum(m * (s.outer_diameter ** 2 + s.inner_diameter ** 2) / 8 for s, m in
                      zip(sections, (7850 * math.pi / 4 * (s.outer_diameter ** 2 - s.inner_diameter ** 2) * s.length
                                     for s in sections)))
    assert fe.mass == pytest.approx(shaft_mass + sum(d.mass for d in rig.disks), rel=1e-14)
    assert fe.polar_inertia == pytest.approx(shaft_polar + sum(d.Ip for d in rig.disks), rel=1e-14)
    # the consistent weight carries the whole mass: sum of translation loads = m g
    assert fe.planar_gravity_per_g[0::2].sum() == pytest.approx(fe.mass, rel=1e-13)


def test_rigid_rotor_of_the_fe_model_is_the_rigs_rigid_body():
    """T^T M T of the FE rigid-body motions about the centre of mass equals the rig's
    rigid-body mass properties (severity.rotor_mass_properties: sections as tubes, disks
    at their centres of mass with the parallel-axis theorem), offsets included."""
    rig = load_rig("stepped")
    props = rotor_mass_properties(rig)
    fe = fe_of_rig(rig)
    basis = fe.rigid_body_basis(props.z_cm)
    rigid = basis.T @ fe.M @ basis
    assert np.allclose(np.diag(rigid), [props.mass, props.mass, props.Id_cm, props.Id_cm], rtol=1e-12)
    assert np.abs(rigid - np.diag(np.diag(rigid))).max() < 1e-12 * props.mass
    assert fe.polar_inertia == pytest.approx(props.Ip, rel=1e-12)
    # AMB lift: the weight's moment, with the offset hub at z + e
    lift = rig.amb_lift()
    a, b = rig.ambs
    g = rig.gravity
    assert lift["A"] + lift["B"] == pytest.approx(props.mass * g, rel=1e-13)
    assert lift["B"] * (b.z - a.z) == pytest.approx(props.mass * g * (props.z_cm - a.z), rel=1e-12)


def test_disk_offset_is_a_rigid_lever():
    """A disk whose centre of mass sits e past its node: the FE rigid body about end A
    has static moment m (z + e) and inertia Id + m (z + e)^2 from it, and its weight's
    moment about end A is m g (z + e)."""
    m, ip, id_, z, e = 2.0, 0.01, 0.006, 0.5, 0.03
    shaft = [SectionSpec(0.5, 0.03, 0.0, **STEEL)]
    bare = build_rotor_fe_sections(shaft, 0.0, [], [], 0.05)
    with_disk = build_rotor_fe_sections(shaft, 0.0, [DiskSpec(z, m, ip, id_, e)], [], 0.05)
    basis = bare.rigid_body_basis(0.0)
    added = basis.T @ (with_disk.M - bare.M) @ basis
    assert added[0, 0] == pytest.approx(m, rel=1e-14)
    assert added[0, 3] == pytest.approx(m * (z + e), rel=1e-14)
    assert added[3, 3] == pytest.approx(id_ + m * (z + e) ** 2, rel=1e-14)
    weight = basis.T @ (with_disk.gravity_force(9.81) - bare.gravity_force(9.81))
    assert weight[1] == pytest.approx(-m * 9.81, rel=1e-14)
    assert weight[2] == pytest.approx(m * 9.81 * (z + e), rel=1e-14)   # theta_x: moment of -y force at z+e
    assert with_disk.polar_inertia - bare.polar_inertia == pytest.approx(ip, rel=1e-12)


# ----- (3) analytic checks ---------------------------------------------------------------

def test_shear_coefficient_of_a_hollow_circle():
    for nu in (0.0, 0.3, 0.45):
        assert shear_coefficient_hollow_circle(nu, 0.0) == shear_coefficient_solid_circle(nu)
        # thin-walled tube (m -> 1): Cowper's 2(1+nu)/(4+3nu)
        assert shear_coefficient_hollow_circle(nu, 1.0 - 1e-9) == pytest.approx(2 * (1 + nu) / (4 + 3 * nu), rel=1e-8)
    values = [shear_coefficient_hollow_circle(0.3, m) for m in np.linspace(0, 0.99, 50)]
    assert np.all(np.diff(values) < 0)   # thinner wall, less effective shear area


def timoshenko_hollow_pinned(length, outer, inner, mode, E, nu, rho) -> float:
    """Lower-branch frequency (rad/s) of a simply supported Timoshenko tube, w = sin(k z):
    rho^2 I/(kappa G) w^4 - (rho A + rho I k^2 + E I rho k^2/(kappa G)) w^2 + E I k^4 = 0,
    with the tube's A, I and Cowper's kappa computed here."""
    area, inertia = math.pi * (outer ** 2 - inner ** 2) / 4, math.pi * (outer ** 4 - inner ** 4) / 64
    m2 = (inner / outer) ** 2
    kappa = 6 * (1 + nu) * (1 + m2) ** 2 / ((7 + 6 * nu) * (1 + m2) ** 2 + (20 + 12 * nu) * m2)
    shear = E / (2 * (1 + nu))
    k = mode * math.pi / length
    a = rho ** 2 * inertia / (kappa * shear)
    b = -(rho * area + rho * inertia * k ** 2 + E * inertia * rho * k ** 2 / (kappa * shear))
    c = E * inertia * k ** 4
    return math.sqrt((-b - math.sqrt(b * b - 4 * a * c)) / (2 * a))


def test_uniform_hollow_tube_pinned_matches_timoshenko_closed_form():
    """A stubby tube (L/do = 5, thin wall) where shear and rotary inertia matter (they lower
    mode 3 by ~30 % from Euler-Bernoulli).  Its elements are shear-dominated, where the
    error falls as O(h^2) (test_rotor_fe.py): 400 elements, observed error <= 1.3e-5 (mode 3),
    tolerance 1e-4; the solid circle's kappa here would be off by 3 % (mode 1) to 12 %."""
    length, outer, inner = 0.4, 0.08, 0.06
    fe = tube(length, outer, inner, 400)
    frequencies = planar_frequencies(fe, fixed=(0, 2 * (fe.n_nodes - 1)))
    for mode in (1, 2, 3):
        expected = timoshenko_hollow_pinned(length, outer, inner, mode, **STEEL)
        assert frequencies[mode - 1] == pytest.approx(expected, rel=1e-4)
    euler = (3 * math.pi / length) ** 2 * math.sqrt(2.1e11 * (outer ** 2 + inner ** 2) / 16 / 7850)
    assert frequencies[2] < 0.8 * euler


@pytest.mark.parametrize("support", ["pinned", "free"])
def test_slender_hollow_tube_tends_to_euler_bernoulli(support):
    """L/do = 1000 (L / radius of gyration = 3200): shear and rotary inertia change the
    first three modes by < 4e-5, so they are Euler-Bernoulli's: pinned w_n = (n pi / L)^2
    sqrt(E I / rho A), free-free beta_n L = 4.7300, 7.8532, 10.9956 (tolerance 1e-4).
    (At L/do = 200 mode 3 is 8e-4 below: a hollow tube's radius of gyration is large.)"""
    length, outer, inner = 20.0, 0.02, 0.015
    fe = tube(length, outer, inner, 200)
    ei_over_rho_a = 2.1e11 * (outer ** 2 + inner ** 2) / 16 / 7850   # I/A = (do^2 + di^2)/16
    if support == "pinned":
        frequencies = planar_frequencies(fe, fixed=(0, 2 * (fe.n_nodes - 1)))[:3]
        roots = [n * math.pi for n in (1, 2, 3)]
    else:
        frequencies = planar_frequencies(fe)[2:5]   # after the two rigid-body modes
        roots = [4.730040745, 7.853204624, 10.99560784]
    expected = [(r / length) ** 2 * math.sqrt(ei_over_rho_a) for r in roots]
    assert np.allclose(frequencies, expected, rtol=1e-4)


def test_two_equal_sections_are_the_uniform_shaft():
    """Splitting a tube into two equal sections only adds the edge node: the same as the
    uniform tube with a station there (same mesh), to round-off."""
    spec = SectionSpec(0.6, 0.05, 0.03, **STEEL)
    half = replace(spec, length=0.3)
    disks = [DiskSpec(0.45, 2.0, 0.01, 0.006, 0.01)]
    one = build_rotor_fe_sections([spec], 1e-5, disks, [0.1, 0.3, 0.5], 0.04)
    two = build_rotor_fe_sections([half, half], 1e-5, disks, [0.1, 0.5], 0.04)
    assert np.array_equal(one.node_z, two.node_z)
    for name in ("M", "K", "G", "C", "planar_gravity_per_g"):
        assert np.allclose(getattr(one, name), getattr(two, name), rtol=0, atol=1e-13 * np.abs(getattr(one, name)).max())
    assert two.mass == pytest.approx(one.mass, rel=1e-15)


# ----- (4) ROSS ---------------------------------------------------------------------------

def ross_cases():
    data = json.loads(ROSS_FILE.read_text())
    return data, data["cases"]


def distinct(values, count, rtol=1e-7):
    """The first ``count`` distinct values (x/y pairs of a non-spinning rotor counted once)."""
    out = []
    for v in sorted(values):
        if not out or v > out[-1] * (1 + rtol):
            out.append(v)
    return out[:count]


def test_ross_stepped_reference_was_built_on_our_mesh():
    data, _ = ross_cases()
    assert data["rig_file"] == "rotordrop/rigs/stepped.toml" and "ross_reference.py" in data["generated_by"]
    assert np.allclose(fe_of_rig(load_rig("stepped")).node_z, data["node_z"], atol=1e-12)


@pytest.mark.parametrize("key", list(ross_cases()[1]))
def test_stepped_hollow_rotor_frequencies_match_ross(key):
    """Free-free and levitated (AMB springs, per axis), still and at the drop's speed:
    the first 6 distinct whirl frequencies agree with ROSS to 0.1 % (the contract).  Same
    mesh, element theory and Cowper kappa of the hollow sections (ROSS's default), so they
    agree to solver round-off (observed 4e-10); the disk offset is dropped on both sides
    (ROSS's DiskElement has none)."""
    case = ross_cases()[1][key]
    rig = load_rig("stepped")
    fe = fe_of_rig(rig, damping_beta=case["damping_beta"], drop_offsets=True)
    supports = [fe.node_index(a.z) for a in rig.ambs] if case["support"] == "amb_supported" else []
    ours = whirl_frequencies(fe, case["speed"], supports, rig.amb_model.stiffness, 0.0, n=40)
    ours = distinct([f for f, _ in ours], N_COMPARED)
    ross = distinct([row[0] for row in case["frequencies"]], N_COMPARED)
    assert len(ross) == N_COMPARED
    assert np.allclose(ours, ross, rtol=1e-3, atol=0)
    assert np.allclose(ours, ross, rtol=1e-8, atol=0)   # same model: round-off only


def test_a_bare_shaft_is_a_rig_too():
    """No [[disk]]: the rotor is the shaft alone; unbalance and side load act mid-shaft."""
    raw = raw_rig("stepped")
    del raw["disk"]
    rig = rig_from_dict(raw, "bare.toml")
    assert rig.disks == () and rig.rotor_mass == rig.shaft_mass
    assert rig.load_station_z == pytest.approx(0.36)
    fe = fe_of_rig(rig)
    assert fe.mass == pytest.approx(rig.shaft_mass, rel=1e-14)
    lift = rig.amb_lift()
    assert lift["A"] + lift["B"] == pytest.approx(rig.shaft_mass * rig.gravity, rel=1e-13)
