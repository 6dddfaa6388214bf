"""Physics checks of the rotor finite-element model (fmus/rotor/fe.py).

Each test compares with an independent result: closed-form beam theory, a unit-load
(virtual work) static calculation, rigid-body dynamics, or ROSS (tests/data/
ross_reference.json, made by benchmarks/ross_reference.py).  Tolerances are stated where
they are used, with why.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings, strategies as st

from fmus.rotor.fe import DiskSpec, RotorFE, ShaftMaterial, build_mesh, build_rotor_fe
from fmus.rotor.whirl import complex_whirl_eigenvalues, whirl_frequencies
from rotordrop.rig import load_rig

STEEL = dict(E=2.1e11, nu=0.3, rho=7850.0)
ROSS_FILE = Path(__file__).parent / "data" / "ross_reference.json"
SPEED0 = 1047.2  # rad/s, the reference drop's initial spin


# ----- helpers ----------------------------------------------------------------------

def uniform_beam(length, diameter, n_elements, **material) -> RotorFE:
    """Bare uniform steel shaft in n_elements equal elements, no damping."""
    props = {**STEEL, **material}
    return build_rotor_fe(length, diameter, ShaftMaterial(**props), damping_beta=0.0, disks=[], station_z=[],
                          max_element_length=length / n_elements)


def natural_frequencies(fe: RotorFE, fixed_dofs=()) -> np.ndarray:
    """Undamped natural frequencies (rad/s) at zero speed from the 4N matrices, with
    fixed_dofs removed; each appears twice (x-z and y-z planes)."""
    keep = [i for i in range(fe.n_dofs) if i not in set(fixed_dofs)]
    eigenvalues = scipy.linalg.eigh(fe.K[np.ix_(keep, keep)], fe.M[np.ix_(keep, keep)],
                                    eigvals_only=True)
    return np.sqrt(np.clip(eigenvalues, 0.0, None))


def pinned_ends(fe: RotorFE) -> list[int]:
    first, last = fe.dofs(0), fe.dofs(fe.n_nodes - 1)
    return [first[0], first[1], last[0], last[1]]


def section(diameter, E, nu, rho):
    """Area, second moment, shear modulus and shear coefficient of a solid circle
    (kappa = 6(1+nu)/(7+6nu), physics.md), computed here independently of fe.py."""
    area, inertia = math.pi * diameter ** 2 / 4, math.pi * diameter ** 4 / 64
    return area, inertia, E / (2 * (1 + nu)), 6 * (1 + nu) / (7 + 6 * nu)


def timoshenko_simply_supported(length, diameter, mode, E, nu, rho) -> float:
    """Lower-branch frequency (rad/s) of mode `mode` of a simply supported Timoshenko beam
    (shear + rotary inertia): w = sin(k z), k = mode pi / L in Timoshenko's equation
    rho^2 I/(kappa G) w^4 - (rho A + rho I k^2 + E I rho k^2/(kappa G)) w^2 + E I k^4 = 0."""
    area, inertia, shear_modulus, kappa = section(diameter, E, nu, rho)
    k = mode * math.pi / length
    a = rho ** 2 * inertia / (kappa * shear_modulus)
    b = -(rho * area + rho * inertia * k ** 2 + E * inertia * rho * k ** 2 / (kappa * shear_modulus))
    c = E * inertia * k ** 4
    return math.sqrt((-b - math.sqrt(b * b - 4 * a * c)) / (2 * a))


def reference_rotor(E_scale=1.0, damping_beta=None, max_element_length=0.05) -> RotorFE:
    """The reference rig's rotor; damping_beta None means the rig's value, s."""
    rig = load_rig("reference")
    disks = [DiskSpec(d.z, d.mass, d.Ip, d.Id) for d in rig.disks]
    stations = [s.z for s in (*rig.ambs, *rig.backup_bearings, *rig.sensors)]
    material = ShaftMaterial(rig.material.E * E_scale, rig.material.nu, rig.material.rho)
    return build_rotor_fe(rig.shaft.length, rig.shaft.diameter, material,
                          rig.shaft.damping_beta if damping_beta is None else damping_beta,
                          disks, stations,
                          max_element_length=max_element_length)


def amb_nodes(fe: RotorFE) -> list[int]:
    return [fe.node_index(a.z) for a in load_rig("reference").ambs]


def rigid_inertia_about_centre(rig):
    """Mass (kg), centre of mass (m), diametral inertia about it (kg m^2) and polar
    inertia (kg m^2) of the reference rotor as one rigid body, by hand."""
    length, diameter, rho = rig.shaft.length, rig.shaft.diameter, rig.material.rho
    shaft_mass = rho * math.pi * diameter ** 2 / 4 * length
    mass = shaft_mass + sum(d.mass for d in rig.disks)
    centre = (shaft_mass * length / 2 + sum(d.mass * d.z for d in rig.disks)) / mass
    # solid cylinder about a diameter through its centre: m (L^2/12 + r^2/4)
    shaft_id = shaft_mass * (length ** 2 / 12 + diameter ** 2 / 16)
    diametral = (shaft_id + shaft_mass * (length / 2 - centre) ** 2
                 + sum(d.Id + d.mass * (d.z - centre) ** 2 for d in rig.disks))
    polar = shaft_mass * diameter ** 2 / 8 + sum(d.Ip for d in rig.disks)
    return mass, centre, diametral, polar


# ----- mesh and API -----------------------------------------------------------------

def test_reference_mesh_has_station_nodes_and_short_elements():
    fe = reference_rotor()
    rig = load_rig("reference")
    for z in [0.0, rig.shaft.length, *(s.z for s in (*rig.disks, *rig.ambs, *rig.sensors))]:
        assert abs(fe.node_z[fe.node_index(z)] - z) <= 1e-9
    assert np.all(np.diff(fe.node_z) <= 0.05 + 1e-12)
    with pytest.raises(ValueError):
        fe.node_index(0.13)
    assert fe.dofs(2) == (8, 9, 10, 11)
    assert fe.mass == pytest.approx(rig.rotor_mass, rel=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), max_size=6), st.floats(0.01, 0.3))
def test_mesh_contains_every_station_and_respects_max_length(stations, max_length):
    nodes = build_mesh(1.0, stations, max_length)
    assert nodes[0] == 0.0 and nodes[-1] == 1.0
    assert np.all(np.diff(nodes) > 0) and np.all(np.diff(nodes) <= max_length * (1 + 1e-9))
    for z in stations:
        assert np.min(np.abs(nodes - z)) <= 1e-9


def test_station_off_the_shaft_is_rejected():
    with pytest.raises(ValueError):
        build_rotor_fe(0.6, 0.03, ShaftMaterial(**STEEL), damping_beta=0.0, disks=[], station_z=[0.7])


def test_matrices_are_symmetric_and_gyroscopic_is_skew():
    fe = reference_rotor()
    assert np.allclose(fe.M, fe.M.T, atol=1e-14 * np.abs(fe.M).max())
    assert np.allclose(fe.K, fe.K.T, atol=1e-12 * np.abs(fe.K).max())
    assert np.allclose(fe.G, -fe.G.T, atol=1e-14 * np.abs(fe.G).max())
    assert np.allclose(fe.C, load_rig("reference").shaft.damping_beta * fe.K)
    assert np.all(np.linalg.eigvalsh(fe.M) > 0)


def test_gravity_force_is_the_weight_along_minus_y():
    fe = reference_rotor()
    force = fe.gravity_force(9.81)
    x, y = force[0::4], force[1::4]
    assert np.allclose(x, 0.0) and np.allclose(force[3::4], 0.0)
    assert y.sum() == pytest.approx(-fe.mass * 9.81, rel=1e-12)


# ----- (1) uniform beams against closed forms -------------------------------------------

FREE_FREE_BETA_L = (4.730040745, 7.853204624, 10.99560784, 14.13716549)


def test_slender_free_free_beam_matches_euler_bernoulli():
    """L/d = 200: the Timoshenko (shear + rotary inertia) lowering of the Euler-Bernoulli
    frequencies is about (beta_n r)^2 (1 + E/(kappa G))/2 <= 6e-4 for the first four
    modes, so 1e-3 is the tolerance; the FE must also lie below Euler-Bernoulli."""
    length, diameter = 2.0, 0.01
    fe = uniform_beam(length, diameter, 40)
    area, inertia, _, _ = section(diameter, **STEEL)
    frequencies = natural_frequencies(fe)
    assert np.all(frequencies[:4] < 1e-3 * frequencies[4])  # 4 rigid-body modes
    flexible = frequencies[4::2][:4]
    scale = math.sqrt(STEEL["E"] * inertia / (STEEL["rho"] * area * length ** 4))
    euler_bernoulli = np.array(FREE_FREE_BETA_L) ** 2 * scale
    assert np.allclose(flexible, euler_bernoulli, rtol=1e-3)
    assert np.all(flexible < euler_bernoulli)


def test_slender_simply_supported_beam_matches_euler_bernoulli():
    length, diameter = 2.0, 0.01
    fe = uniform_beam(length, diameter, 40)
    area, inertia, _, _ = section(diameter, **STEEL)
    flexible = natural_frequencies(fe, pinned_ends(fe))[::2][:4]
    scale = math.sqrt(STEEL["E"] * inertia / (STEEL["rho"] * area))
    euler_bernoulli = np.array([(n * math.pi / length) ** 2 * scale for n in (1, 2, 3, 4)])
    assert np.allclose(flexible, euler_bernoulli, rtol=1e-3)  # same reason as free-free


def test_stubby_simply_supported_beam_matches_timoshenko_closed_form():
    """L/d = 5: shear and rotary inertia lower the modes by 5-50 % against
    Euler-Bernoulli; with 128 elements the FE is within 1e-4 of the exact Timoshenko value
    for the first three modes (O(h^2) discretisation error in this regime, observed 1.6e-6,
    2e-5, 8e-5; see the convergence test)."""
    length, diameter = 0.3, 0.06
    fe = uniform_beam(length, diameter, 128)
    flexible = natural_frequencies(fe, pinned_ends(fe))[::2][:3]
    exact = [timoshenko_simply_supported(length, diameter, n, **STEEL) for n in (1, 2, 3)]
    assert np.allclose(flexible, exact, rtol=1e-4)
    area, inertia, _, _ = section(diameter, **STEEL)
    euler_bernoulli = (math.pi / length) ** 2 * math.sqrt(STEEL["E"] * inertia / (STEEL["rho"] * area))
    assert flexible[0] < 0.96 * euler_bernoulli  # the test sees the Timoshenko effects


# ----- (2) mesh convergence ---------------------------------------------------------

def simply_supported_errors(length, diameter, meshes, modes=(1, 2)):
    exact = np.array([timoshenko_simply_supported(length, diameter, n, **STEEL) for n in modes])
    errors = []
    for n_elements in meshes:
        fe = uniform_beam(length, diameter, n_elements)
        computed = natural_frequencies(fe, pinned_ends(fe))[::2][:len(modes)]
        errors.append(np.abs(computed - exact) / exact)
    return np.array(errors)


def test_convergence_is_fourth_order_for_long_elements():
    """Elements long compared with the section (phi = 12 E I/(kappa G A h^2) << 1): the
    cubic interpolation gives frequency errors O(h^4); observed order 3.5-3.9 here."""
    errors = simply_supported_errors(1.0, 0.02, meshes=(4, 8))
    order = np.log2(errors[0] / errors[1])
    assert np.all(errors[1] < errors[0])
    assert np.all((order > 3.3) & (order < 4.5)), order


def test_convergence_is_second_order_for_shear_dominated_elements():
    """Elements shorter than the section radius (phi >> 1): the interdependent shape
    functions tie the quadratic part of the rotation to the (constant) shear strain, so the
    error falls only as O(h^2); observed order 2.0-2.15 for 16 -> 32 -> 64 elements."""
    errors = simply_supported_errors(0.3, 0.06, meshes=(16, 32, 64))
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all(np.diff(errors, axis=0) < 0)
    assert np.all((orders > 1.8) & (orders < 2.4)), orders


def test_reference_rotor_mesh_convergence():
    """The rig's 0.05 m mesh against a 0.005 m one: the first six free-free and AMB-
    supported whirl frequencies at 1047 rad/s agree to 5e-4 (observed <= 3.7e-4; mode 6 at
    8 krad/s), and the
    fine mesh (stiff, damped, free-free) shows no spurious near-zero roots."""
    for supports_on in (False, True):
        results = []
        for max_length in (0.05, 0.005):
            fe = reference_rotor(max_element_length=max_length)
            supports = amb_nodes(fe) if supports_on else []
            results.append(whirl_frequencies(fe, SPEED0, supports, 3e5, 600.0, n=6))
        coarse, fine = (np.array([f for f, _ in r]) for r in results)
        assert [d for _, d in results[0]] == [d for _, d in results[1]]
        assert np.allclose(coarse, fine, rtol=5e-4)
        assert fine[0] > 50.0


# ----- (3) static sag of the reference rotor ----------------------------------------------

def unit_load_sag(rig, z_points, include_shear=True) -> np.ndarray:
    """Downward deflection (m) at z_points of the reference rotor simply supported at the
    two AMB planes under gravity, by the unit-load method:
    v(z0) = int M m / (E I) dz + int V s / (kappa G A) dz  (Euler-Bernoulli + shear),
    M, V of the weight, m, s of a unit load at z0.  Integrated exactly: Gauss 3-point on
    each span between load points (integrands are polynomials of degree <= 3)."""
    length, g = rig.shaft.length, rig.gravity
    area, inertia, shear_modulus, kappa = section(rig.shaft.diameter, rig.material.E,
                                                  rig.material.nu, rig.material.rho)
    line_load = rig.material.rho * area * g
    supports = [a.z for a in rig.ambs]
    point_loads = [(d.z, d.mass * g) for d in rig.disks]

    def reactions(loads, distributed):
        """Support reactions (up) for downward point loads and a uniform load."""
        za, zb = supports
        total = sum(p for _, p in loads) + distributed * length
        moment_a = sum(p * (z - za) for z, p in loads) + distributed * length * (length / 2 - za)
        rb = moment_a / (zb - za)
        return [(za, -(total - rb)), (zb, -rb)]   # as downward loads

    def moment_and_shear(z, loads, distributed):
        """Sagging moment and shear at z from everything left of z."""
        left = [(zi, p) for zi, p in loads if zi < z]
        shear = -sum(p for _, p in left) - distributed * z
        moment = -sum(p * (z - zi) for zi, p in left) - distributed * z ** 2 / 2
        return moment, shear

    real_loads = point_loads + reactions(point_loads, line_load)
    nodes, weights = np.polynomial.legendre.leggauss(3)
    sag = []
    for z0 in z_points:
        unit_loads = [(z0, 1.0)] + reactions([(z0, 1.0)], 0.0)
        breaks = sorted({0.0, length, z0, *supports, *(z for z, _ in point_loads)})
        total = 0.0
        for a, b in zip(breaks[:-1], breaks[1:]):
            for xi, w in zip(nodes, weights):
                z = (a + b) / 2 + (b - a) / 2 * xi
                m_real, v_real = moment_and_shear(z, real_loads, line_load)
                m_unit, v_unit = moment_and_shear(z, unit_loads, 0.0)
                total += w * (b - a) / 2 * (m_real * m_unit / (rig.material.E * inertia)
                                            + include_shear * v_real * v_unit
                                            / (kappa * shear_modulus * area))
        sag.append(total)
    return np.array(sag)


def fe_sag_on_amb_pins(fe: RotorFE, g: float) -> np.ndarray:
    """Static y displacement (m) under gravity, pinned (x, y fixed) at the AMB nodes."""
    fixed = [dof for node in amb_nodes(fe) for dof in fe.dofs(node)[:2]]
    free = [i for i in range(fe.n_dofs) if i not in fixed]
    q = np.zeros(fe.n_dofs)
    q[free] = np.linalg.solve(fe.K[np.ix_(free, free)], fe.gravity_force(g)[free])
    return q


def test_static_sag_matches_unit_load_method():
    """The Timoshenko element with consistent loads is nodally exact in statics, so FE and
    the exact integral must agree to round-off: tolerance 1e-6 of the largest sag.  Shear
    alone changes the sag by ~1e-3, so this sees a wrong shear term."""
    rig = load_rig("reference")
    fe = reference_rotor()
    z_points = [0.0, 0.04, 0.21, 0.3, 0.39, 0.56, 0.6]
    q = fe_sag_on_amb_pins(fe, rig.gravity)
    fe_sag = -q[[fe.dofs(fe.node_index(z))[1] for z in z_points]]
    expected = unit_load_sag(rig, z_points)
    assert expected[3] > 0 and expected[0] < 0          # flywheel sags, overhang tips rise
    assert np.allclose(fe_sag, expected, atol=1e-6 * np.abs(expected).max(), rtol=0)
    # guard: the shear term alone is far above the tolerance, so the test sees it
    bending_only = unit_load_sag(rig, z_points, include_shear=False)
    assert np.abs(bending_only - expected).max() > 1e-4 * np.abs(expected).max()


def test_static_slope_sign_convention():
    """theta_x = -dy/dz: between the AMB pins the shaft sags, so at pin A (left of the
    flywheel) dy/dz < 0 and theta_x > 0; at pin B theta_x < 0."""
    rig = load_rig("reference")
    fe = reference_rotor()
    q = fe_sag_on_amb_pins(fe, rig.gravity)
    node_a, node_b = amb_nodes(fe)
    assert q[fe.dofs(node_a)[2]] > 0 > q[fe.dofs(node_b)[2]]
    # and the slope agrees with a difference of the neighbouring nodal sags
    ya = q[fe.dofs(node_a + 1)[1]]
    dz = fe.node_z[node_a + 1] - fe.node_z[node_a]
    assert q[fe.dofs(node_a)[2]] == pytest.approx(-ya / dz, rel=0.1)


# ----- (4) gyroscopic effects ---------------------------------------------------------

def split_by_direction(modes):
    forward = [f for f, d in modes if d == "forward"]
    backward = [f for f, d in modes if d == "backward"]
    return np.array(forward), np.array(backward)


def test_forward_whirl_stiffens_and_backward_softens_with_speed():
    fe = reference_rotor()
    supports = amb_nodes(fe)
    speeds = (0.0, 500.0, SPEED0, 2000.0)
    pairs = [split_by_direction(whirl_frequencies(fe, s, supports, 3e5, 0.0, n=12)) for s in speeds]
    forward = np.array([f[:3] for f, _ in pairs])
    backward = np.array([b[:3] for _, b in pairs])
    assert np.all(np.diff(forward, axis=0) >= -1e-9 * forward[:-1])
    assert np.all(np.diff(backward, axis=0) <= 1e-9 * backward[:-1])
    # the conical (tilting) pair, second, splits strongly: > 10 % at 1047 rad/s
    assert forward[2, 1] > 1.1 * forward[0, 1] and backward[2, 1] < 0.9 * backward[0, 1]


def test_gyroscopic_split_matches_rigid_rotor_on_isotropic_springs():
    """Shaft 1e4 times stiffer: the rotor on the two AMB springs (k each, at +-a from the
    centre of mass, symmetric) is a rigid body.  Cylindrical mode sqrt(2k/m), speed
    independent; conical modes Id w^2 -+ Ip Omega w - 2 k a^2 = 0.  Shaft flexibility
    (k/k_shaft ~ 1e-5) bounds the error: tolerance 1e-4."""
    rig = load_rig("reference")
    fe = reference_rotor(E_scale=1e4, damping_beta=0.0)
    k = rig.amb_model.stiffness
    mass, centre, diametral, polar = rigid_inertia_about_centre(rig)
    arm = rig.ambs[1].z - centre
    assert centre - rig.ambs[0].z == pytest.approx(arm)
    for speed in (0.0, SPEED0, 3000.0):
        modes = whirl_frequencies(fe, speed, amb_nodes(fe), k, 0.0, n=4)
        forward, backward = split_by_direction(modes)
        tilt_root = math.sqrt((polar * speed) ** 2 + 4 * diametral * 2 * k * arm ** 2)
        cylindrical = math.sqrt(2 * k / mass)
        expected_forward = sorted([cylindrical, (polar * speed + tilt_root) / (2 * diametral)])
        expected_backward = sorted([cylindrical, (-polar * speed + tilt_root) / (2 * diametral)])
        assert np.allclose(forward, expected_forward, rtol=1e-4)
        assert np.allclose(backward, expected_backward, rtol=1e-4)


def test_free_rotor_nutation_at_polar_over_diametral_inertia():
    """Free-free, nearly rigid: the only non-zero rigid-body root is forward nutation at
    Ip Omega / Id (rigid-body theory)."""
    rig = load_rig("reference")
    fe = reference_rotor(E_scale=1e4, damping_beta=0.0)
    _, _, diametral, polar = rigid_inertia_about_centre(rig)
    lowest = whirl_frequencies(fe, SPEED0, n=1)[0]
    assert lowest[1] == "forward"
    assert lowest[0] == pytest.approx(polar * SPEED0 / diametral, rel=1e-4)
    assert fe.polar_inertia == pytest.approx(polar, rel=1e-12)


def real_state_matrix(fe: RotorFE, speed, supports, k, c):
    stiffness, damping = fe.K.copy(), fe.C + speed * fe.G
    for node in supports:
        for dof in fe.dofs(node)[:2]:
            stiffness[dof, dof] += k
            damping[dof, dof] += c
    mass_inverse = np.linalg.inv(fe.M)
    size = fe.n_dofs
    return np.block([[np.zeros((size, size)), np.eye(size)],
                     [-mass_inverse @ stiffness, -mass_inverse @ damping]])


def test_4n_matrices_give_the_same_roots_as_the_complex_form():
    """The time-domain matrices (M, C + Omega G, K) and the complex whirl form must have the
    same roots: real-system roots = complex roots and their conjugates."""
    fe = reference_rotor()
    supports = amb_nodes(fe)
    real_roots = np.linalg.eigvals(real_state_matrix(fe, SPEED0, supports, 3e5, 600.0))
    complex_roots = complex_whirl_eigenvalues(fe, SPEED0, supports, 3e5, 600.0)
    lowest = complex_roots[np.argsort(np.abs(complex_roots))][:16]
    for root in lowest:
        assert np.min(np.abs(real_roots - root)) < 1e-6 * abs(root)
        assert np.min(np.abs(real_roots - np.conj(root))) < 1e-6 * abs(root)


def test_forward_mode_orbit_turns_with_the_spin():
    """From the 4N real system: in the highest conical root, x leads y by 90 degrees (the
    journal orbit turns from +x to +y, like the spin)."""
    fe = reference_rotor(damping_beta=0.0)
    supports = amb_nodes(fe)
    forward, backward = split_by_direction(whirl_frequencies(fe, SPEED0, supports, 3e5, 0.0))
    state = real_state_matrix(fe, SPEED0, supports, 3e5, 0.0)
    roots, vectors = np.linalg.eig(state)
    for frequency, sense in ((forward[1], +1), (backward[1], -1)):
        index = np.argmin(np.abs(roots - 1j * frequency))
        x_dof, y_dof = fe.dofs(supports[0])[:2]
        x, y = vectors[x_dof, index], vectors[y_dof, index]
        # x = X e^{i w t}: |X + iY| is the forward, |X - iY| the backward circle
        forward_part, backward_part = abs(x + 1j * y), abs(x - 1j * y)
        assert sense * (forward_part - backward_part) > 0.99 * max(forward_part, backward_part)


# ----- (5) reference rotor against ROSS ------------------------------------------------

def ross_cases():
    data = json.loads(ROSS_FILE.read_text())
    return data, list(data["cases"].values())


def test_ross_reference_was_built_on_the_same_mesh():
    data, _ = ross_cases()
    assert np.allclose(reference_rotor().node_z, data["node_z"], atol=1e-12)
    assert "ross_reference.py" in data["generated_by"]


@pytest.mark.parametrize("case", ross_cases()[1], ids=list(ross_cases()[0]["cases"]))
def test_reference_rotor_frequencies_match_ross(case):
    """Same mesh, same element theory (Timoshenko, kappa = 6(1+nu)/(7+6nu) = ROSS's Cowper
    value for a solid section, consistent mass, rotary inertia, gyroscopics), so the two
    agree to solver round-off: observed <= 6e-10, tolerance 1e-8.  (A 1 % error in e.g. a
    disk Id or the rotary inertia moves the modes by >1e-4.)  Whirl directions are
    compared when spinning and ROSS names one."""
    fe = reference_rotor(damping_beta=case["damping_beta"])
    supports = amb_nodes(fe) if case["support"] == "amb_supported" else []
    ross = case["frequencies"]
    ours = whirl_frequencies(fe, case["speed"], supports, 3e5, 0.0, n=len(ross))
    assert np.allclose([f for f, _ in ours], [row[0] for row in ross], rtol=1e-8, atol=0)
    if case["speed"] > 0:
        for (_, direction), row in zip(ours, ross):
            if row[2] in ("forward", "backward"):
                assert direction == row[2]


# ----- (6) rigid-body basis -----------------------------------------------------------

def test_rigid_body_basis_columns_follow_the_dof_convention():
    """Columns (x, y, theta_x, theta_y); a unit theta_x tilt about z_ref moves node y by
    -(z - z_ref) (theta_x = -dy/dz), a unit theta_y tilt moves x by +(z - z_ref)."""
    fe = reference_rotor()
    basis = fe.rigid_body_basis(0.2)
    offset = fe.node_z - 0.2
    expected = np.zeros((fe.n_dofs, 4))
    expected[0::4, 0] = 1.0
    expected[1::4, 1] = 1.0
    expected[1::4, 2], expected[2::4, 2] = -offset, 1.0
    expected[0::4, 3], expected[3::4, 3] = offset, 1.0
    assert np.allclose(basis, expected, atol=1e-15)


def test_rigid_body_basis_gives_the_rigid_rotor():
    rig = load_rig("reference")
    fe = reference_rotor()
    mass, centre, diametral, _ = rigid_inertia_about_centre(rig)
    basis = fe.rigid_body_basis(centre)
    rigid = basis.T @ fe.M @ basis
    assert np.allclose(np.diag(rigid), [mass, mass, diametral, diametral], rtol=1e-10)
    assert np.allclose(rigid - np.diag(np.diag(rigid)), 0.0, atol=1e-10 * mass)
    # about end A the translation-tilt coupling is the static moment m (z_c - 0)
    about_end = fe.rigid_body_basis(0.0).T @ fe.M @ fe.rigid_body_basis(0.0)
    assert about_end[0, 3] == pytest.approx(mass * centre, rel=1e-10)      # x with theta_y
    assert about_end[1, 2] == pytest.approx(-mass * centre, rel=1e-10)     # y with theta_x
    assert about_end[2, 2] == pytest.approx(diametral + mass * centre ** 2, rel=1e-10)


def test_rigid_body_modes_are_stress_free():
    fe = reference_rotor()
    basis = fe.rigid_body_basis(0.3)
    residual = np.abs(fe.K @ basis).max()
    assert residual < 1e-9 * np.abs(fe.K).max() * np.abs(basis).max()
