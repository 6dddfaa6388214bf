"""The three FMUs through fmpy, each driven alone as another tool would drive it."""
import math
import zipfile
from xml.etree import ElementTree

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from tests.fmu_driver import SingleFmu

CLEARANCE = 0.25e-3
KC, KB, KMT = 2.0e7, 1.5e8, 5.0e7
M_B, M_MT, G = 0.12, 1.5, 9.81
R_J, J_IR, T_D = 0.015, 2.0e-5, 0.005


@pytest.fixture
def bearing_fmu(fmu_paths):
    opened = []

    def make(**parameters):
        f = SingleFmu(fmu_paths["backup_bearing"], f"bearing{len(opened)}", parameters)
        opened.append(f)
        return f
    yield make
    for f in opened:
        f.close()


def race_rest_y():
    mount = -(M_B + M_MT) * G / KMT
    return mount - M_B * G / KB


# ----- model descriptions ----------------------------------------------------------------
@pytest.mark.parametrize("kind", ["rotor", "backup_bearing", "amb"])
def test_model_description_is_valid_and_complete(fmu_paths, kind):
    assert validate_fmu(str(fmu_paths[kind])) == []
    with zipfile.ZipFile(fmu_paths[kind]) as z:
        root = ElementTree.fromstring(z.read("modelDescription.xml"))
    assert root.get("fmiVersion") == "2.0" and root.get("generationTool").startswith("PythonFMU")
    cs = root.find("CoSimulation")
    assert cs.get("canGetAndSetFMUstate") == "true"
    assert cs.get("canHandleVariableCommunicationStepSize") == "true"
    units = {u.get("name") for u in root.find("UnitDefinitions")}
    for var in root.find("ModelVariables"):
        assert var.get("description"), var.get("name")
        real = var.find("Real")
        assert real.get("unit") in units, var.get("name")
    assert root.find("DefaultExperiment") is not None
    outputs = [v for v in root.find("ModelVariables") if v.get("causality") == "output"]
    assert len(root.find("ModelStructure/Outputs")) == len(outputs)


def test_parameters_start_at_the_reference_rig(fmu_paths, reference_rig):
    from fmpy import read_model_description
    starts = {v.name: float(v.start) for v in read_model_description(str(fmu_paths["backup_bearing"])).modelVariables
              if v.causality == "parameter"}
    for key, value in reference_rig.raw["backup_bearing_model"].items():
        assert starts[key] == value, key
    amb = {v.name: float(v.start) for v in read_model_description(str(fmu_paths["amb"])).modelVariables
           if v.causality == "parameter"}
    assert amb["stiffness"] == reference_rig.amb_model.stiffness
    assert amb["lift_y"] == pytest.approx(reference_rig.amb_lift()["A"], rel=1e-12)
    assert amb["t_fail"] == reference_rig.scenario.t_fail
    rotor = {v.name: float(v.start) for v in read_model_description(str(fmu_paths["rotor"])).modelVariables
             if v.causality == "parameter"}
    assert rotor["speed0"] == reference_rig.scenario.speed0
    assert rotor["damping_beta"] == reference_rig.shaft.damping_beta
    assert rotor["max_element_length"] == reference_rig.shaft.max_element_length
    # the geometry is no parameter: the default build carries the reference rig's in resources/
    from rotordrop.simulation.assembly import fmu_geometry
    assert not any(name.startswith("disk_") or name in ("length", "diameter", "E", "nu", "rho") for name in rotor)
    assert fmu_geometry(fmu_paths["rotor"]).to_json() == reference_rig.rotor_geometry().to_json()


# ----- backup bearing driven by a prescribed journal motion ------------------------------------
def test_bearing_has_no_force_inside_the_clearance(bearing_fmu):
    f = bearing_fmu()
    y0 = race_rest_y()
    for k in range(200):   # journal circling inside the clearance at 0.9 c
        a = 2 * math.pi * k / 50
        f.set({"journal.x": 0.9 * CLEARANCE * math.cos(a), "journal.y": y0 + 0.9 * CLEARANCE * math.sin(a),
               "journal.vx": -0.1 * math.sin(a), "journal.vy": 0.1 * math.cos(a), "journal.spin": 1000.0})
        f.step(2e-5)
        assert f.get("force.x", "force.y", "torque") == [0.0, 0.0, 0.0]
    assert f.get("mount_force.y") == pytest.approx(-(M_B + M_MT) * G, rel=1e-9)


def test_bearing_normal_force_law_on_penetration(bearing_fmu):
    f = bearing_fmu()
    delta0 = 10e-6
    f.set({"journal.y": race_rest_y() - CLEARANCE - delta0})
    assert f.get("normal_force") == pytest.approx(KC * delta0, rel=1e-9)   # feedthrough, race not yet moved
    for _ in range(200):
        f.step(1e-4)
    series = 1 / (1 / KC + 1 / KB + 1 / KMT)
    normal, gap, force_y, mount_y = f.get("normal_force", "gap", "force.y", "mount_force.y")
    assert normal == pytest.approx(KC * -gap, rel=1e-9)                 # F_n = k_c delta at rest
    assert force_y == pytest.approx(series * delta0, rel=1e-4)          # pushes the journal up
    assert mount_y == pytest.approx(-series * delta0 - (M_B + M_MT) * G, rel=1e-4)   # load cell = load


def test_bearing_friction_signs_and_inner_race_spin_up(bearing_fmu):
    mu, spin, delta0 = 0.2, 300.0, 5e-6
    f = bearing_fmu(friction_coefficient=mu)
    f.set({"journal.y": race_rest_y() - CLEARANCE - delta0, "journal.spin": spin})
    f.step(2e-6)
    normal = f.get("normal_force")
    force_x, torque, race_spin = f.get("force.x", "torque", "race.spin")
    assert force_x == pytest.approx(-mu * normal, rel=0.02)      # contact at the bottom: t = +x, F_t < 0
    assert torque == pytest.approx(-R_J * mu * normal, rel=0.02)  # brakes the rotor
    spin_up_rate = ((R_J + CLEARANCE) * mu * normal - T_D) / J_IR
    assert race_spin == pytest.approx(spin_up_rate * 2e-6, rel=0.05)
    for _ in range(500):   # the race spins up to rolling without slip
        f.step(1e-4)
    rolling = spin * R_J / (R_J + CLEARANCE)
    assert f.get("race.spin") == pytest.approx(rolling, rel=2e-3)
    assert abs(f.get("torque")) < 0.05 * R_J * mu * normal   # friction only balances the race's drag


def test_bearing_state_restore_continues_bit_identically(bearing_fmu):
    f = bearing_fmu(friction_coefficient=0.1)
    f.set({"journal.y": race_rest_y() - CLEARANCE + 1e-6, "journal.vy": -0.2, "journal.spin": 800.0,
           "journal.effective_mass": 0.4})
    for _ in range(5):
        f.step(2e-5)
    saved = f.fmu.getFMUState()
    first = []
    for _ in range(10):
        f.step(2e-5)
        first.append(f.get("force.x", "force.y", "torque", "race.spin", "mount.y"))
    f.fmu.setFMUState(saved)
    f.t -= 10 * 2e-5
    second = []
    for _ in range(10):
        f.step(2e-5)
        second.append(f.get("force.x", "force.y", "torque", "race.spin", "mount.y"))
    assert first == second                       # bit-identical, not approximately equal
    assert first[0] != first[-1]                 # and the state did evolve
    blob = f.fmu.serializeFMUState(saved)
    restored = f.fmu.deserializeFMUState(blob)
    f.fmu.setFMUState(restored)
    f.t -= 10 * 2e-5
    f.step(2e-5)
    assert f.get("force.x", "force.y", "torque", "race.spin", "mount.y") == first[0]


def test_bearing_variable_step_sizes_agree(bearing_fmu):
    """The FMU integrates its stiff states accurately whatever the communication step."""
    results = []
    for step, n in ((1e-4, 20), (1e-5, 200), (2.5e-4, 8)):
        f = bearing_fmu(friction_coefficient=0.1)
        f.set({"journal.y": race_rest_y() - CLEARANCE - 3e-6, "journal.spin": 800.0})
        for _ in range(n):
            f.step(step)
        results.append(f.get("mount.y", "race.spin", "normal_force"))
    for other in results[1:]:
        # the race/mount tolerance is 0.5 N of load-cell force per internal step; over a
        # violent transient the runs agree to within 2 N, the rig's force-sensor noise
        assert other[0] == pytest.approx(results[0][0], abs=2.0 / KMT)
        assert other[1] == pytest.approx(results[0][1], rel=2e-3)
        assert other[2] == pytest.approx(results[0][2], abs=2.0)   # k_c times the same race error


# ----- AMB -------------------------------------------------------------------------------
def test_amb_lift_force_law_and_failure(fmu_paths, reference_rig):
    lift = reference_rig.amb_lift()["A"]
    assert lift == pytest.approx(reference_rig.rotor_mass * reference_rig.gravity / 2, rel=1e-12)
    for parameters, after in (({}, lambda f0, t: 0.0),
                              ({"decay_time": 2e-3}, lambda f0, t: f0 * math.exp(-(t - 0.05) / 2e-3)),
                              ({"negative_stiffness": 1e4}, lambda f0, t: 1e4 * -2e-5)):
        f = SingleFmu(fmu_paths["amb"], "amb", parameters)
        try:
            u, v = -2e-5, 1e-3
            f.set({"rotor.y": u, "rotor.vy": v})
            assert f.get("force_now.y") == pytest.approx(lift - 3e5 * u - 600 * v, rel=1e-12)
            f.step(1e-3)
            # the output is the mean over the step along the predicted motion u0 + v s
            assert f.get("force.y") == pytest.approx(lift - 3e5 * (u + v * 1e-3 / 2) - 600 * v, rel=1e-12)
            f.set({"rotor.y": u, "rotor.vy": v})   # the host holds the rotor still again
            before = lift - 3e5 * u - 600 * v
            assert f.get("next_event_time") == pytest.approx(0.05)
            while f.t < 0.05 - 1e-12:
                f.step(1e-3)
            f.step(1e-3)
            expected = after(before, 0.051)
            assert f.get("force_now.y") == pytest.approx(expected, rel=1e-9, abs=1e-12)
        finally:
            f.close()


# ----- rotor -----------------------------------------------------------------------------
def test_rigid_rotor_falls_freely_without_forces(fmu_paths):
    f = SingleFmu(fmu_paths["rotor"], "rotor", {"t_fail": 0.0, "flexible": 0.0})
    try:
        y0 = [f.get(f"{s}.y") for s in ("bearing_A", "bearing_B", "amb_A")]
        for _ in range(20):
            f.step(5e-4)
        for station, start in zip(("bearing_A", "bearing_B", "amb_A"), y0):
            assert start - f.get(f"{station}.y") == pytest.approx(0.5 * G * 0.01 ** 2, rel=1e-9)
            assert f.get(f"{station}.ay") == pytest.approx(-G, rel=1e-9)
    finally:
        f.close()


def test_flexible_rotor_conserves_energy_in_free_flight(fmu_paths):
    """Released from its sagged equilibrium the shaft vibrates while it falls: with no
    shaft damping, kinetic + strain + gravitational energy stays constant."""
    f = SingleFmu(fmu_paths["rotor"], "rotor", {"t_fail": 0.0, "damping_beta": 0.0})
    try:
        e0 = f.get("energy")
        energies, kinetic = [], []
        for _ in range(200):
            f.step(5e-5)
            energies.append(f.get("energy"))
            kinetic.append(f.get("lateral_kinetic_energy"))
        swing = 0.5 * 8.656 * (G * 0.01) ** 2   # kinetic energy gained by falling for 10 ms
        assert max(kinetic) == pytest.approx(swing, rel=0.02)
        # RK4 is not symplectic: its top mode loses ~(omega h)^6/144 per substep
        assert max(abs(e - e0) for e in energies) < 1e-5 * swing
    finally:
        f.close()


def test_rotor_on_amb_springs_rings_at_the_fe_natural_frequency(fmu_paths, reference_rig):
    """Close the AMB spring loop around the rotor FMU, kick it, and read its first
    natural frequency from the response: it must be the FE model's (ROSS-verified)."""
    from fmus.rotor.fe import DiskSpec, ShaftMaterial, build_rotor_fe
    from fmus.rotor.whirl import whirl_frequencies
    rig = reference_rig
    material = ShaftMaterial(rig.material.E, rig.material.nu, rig.material.rho)
    fe = build_rotor_fe(rig.shaft.length, rig.shaft.diameter, material, 0.0, [DiskSpec(d.z, d.mass, d.Ip, d.Id) for d in rig.disks],
                        [0.04, 0.12, 0.3, 0.48, 0.56])
    supports = [fe.node_index(0.12), fe.node_index(0.48)]
    modes = sorted({round(w, 6) for w, _ in whirl_frequencies(fe, 0.0, supports, 3e5)})
    expected = modes[:2]   # rad/s: the bounce and the tilt mode on the AMB springs
    f = SingleFmu(fmu_paths["rotor"], "rotor", {"speed0": 0.0, "damping_beta": 0.0, "t_fail": 10.0, "gravity": 0.0})
    try:
        h, n = 2e-4, 4000
        signal = []
        for k in range(n):
            forces = {}
            for amb in ("amb_A", "amb_B"):
                forces[f"{amb}.force_y"] = -3e5 * f.get(f"{amb}.y")
            forces["bearing_A.force_y"] = 10.0 if k == 0 else 0.0   # a kick at one end
            f.set(forces)
            f.step(h)
            signal.append(f.get("bearing_B.y"))
        spectrum = np.abs(np.fft.rfft(np.array(signal) * np.hanning(n)))
        freqs = 2 * np.pi * np.fft.rfftfreq(n, h)
        is_peak = (spectrum[1:-1] > spectrum[:-2]) & (spectrum[1:-1] > spectrum[2:])
        peaks = np.flatnonzero(is_peak) + 1
        two_largest = sorted(freqs[peaks[np.argsort(spectrum[peaks])[-2:]]])
        assert two_largest == pytest.approx(expected, abs=2 * np.pi / (n * h))   # within one FFT bin
    finally:
        f.close()


def test_five_instances_of_three_fmus_coexist(fmu_paths):
    instances = [SingleFmu(fmu_paths["rotor"], "rotor"),
                 SingleFmu(fmu_paths["backup_bearing"], "bearing_A", {"contact_stiffness": 2e7}),
                 SingleFmu(fmu_paths["backup_bearing"], "bearing_B", {"contact_stiffness": 6e7}),
                 SingleFmu(fmu_paths["amb"], "amb_A", {"stiffness": 3e5}),
                 SingleFmu(fmu_paths["amb"], "amb_B", {"stiffness": 1e5})]
    try:
        for bearing in instances[1:3]:
            bearing.set({"journal.y": race_rest_y() - CLEARANCE - 1e-6})
        for amb in instances[3:]:
            amb.set({"rotor.y": -1e-5})
        for f in instances:
            f.step(1e-5)
        assert instances[2].get("normal_force") > 2.5 * instances[1].get("normal_force")
        lift = instances[3].get("force.y") - instances[4].get("force.y")
        assert lift == pytest.approx((3e5 - 1e5) * 1e-5, rel=1e-9)
        assert instances[0].get("spin") == pytest.approx(1047.2)
    finally:
        for f in instances:
            f.close()


def test_ports_document_is_current():
    from pathlib import Path

    from fmus.describe import ports_markdown
    committed = (Path(__file__).resolve().parent.parent / "docs" / "ports.md").read_text()
    assert committed == ports_markdown(), "docs/ports.md is stale: run python -m fmus.describe > docs/ports.md"
