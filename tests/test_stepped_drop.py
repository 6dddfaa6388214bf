"""The stepped, hollow rig (rotordrop/rigs/stepped.toml) through the FMUs: the rotor FMU
carries the rig's geometry, the cache keys it by geometry, the assembly refuses a rotor
FMU of another rig, and a short drop obeys the physics of its FE model."""
from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fmus.rotor.fe import build_rotor_fe_sections
from rotordrop.model_file import ModelSpec
from rotordrop.rig import Scenario, load_rig
from rotordrop.simulation import simulate
from rotordrop.simulation.assembly import GeometryMismatch, drop_system, fmu_geometry
from rotordrop.simulation.fmu_cache import ensure_fmus

STEPPED = replace(ModelSpec(), rig="stepped")


@pytest.fixture(scope="module")
def stepped_fmus():
    return ensure_fmus(load_rig("stepped").rotor_geometry())


def test_the_rotor_fmu_carries_its_rigs_geometry_and_the_cache_keys_it(stepped_fmus, fmu_paths):
    rig = load_rig("stepped")
    assert fmu_geometry(stepped_fmus["rotor"]).to_json() == rig.rotor_geometry().to_json()
    assert stepped_fmus["rotor"] != fmu_paths["rotor"]
    # the bearing and AMB FMUs do not depend on the rig: the same files
    assert (stepped_fmus["backup_bearing"], stepped_fmus["amb"]) == (fmu_paths["backup_bearing"], fmu_paths["amb"])
    assert ensure_fmus(rig.rotor_geometry()) == stepped_fmus   # built once


def test_the_assembly_refuses_a_rotor_fmu_of_another_rig(stepped_fmus, fmu_paths):
    with pytest.raises(GeometryMismatch, match="stepped"):
        drop_system(STEPPED, fmu_paths)
    with pytest.raises(GeometryMismatch, match="reference"):
        drop_system(ModelSpec(), stepped_fmus)
    system = drop_system(STEPPED, stepped_fmus)
    assert system.annotations["rotor_geometry"] == load_rig("stepped").rotor_geometry().digest()
    assert not any(k.startswith("disk_") or k in ("length", "diameter")
                   for k in next(c for c in system.components if c.name == "rotor").parameters)


def static_sag(rig) -> dict[str, float]:
    """y (m) of each sensor plane at static equilibrium on the AMB springs with the AMB
    lift, from the full (unreduced) FE model."""
    geometry = rig.rotor_geometry()
    stations = [s.z for s in (*rig.ambs, *rig.backup_bearings, *rig.sensors)]
    fe = build_rotor_fe_sections(geometry.sections, 0.0, geometry.disks, stations, rig.shaft.max_element_length)
    stiffness, load = fe.K.copy(), fe.gravity_force(rig.gravity)
    lift = rig.amb_lift()
    for amb in rig.ambs:
        x, y, _, _ = fe.dofs(fe.node_index(amb.z))
        stiffness[x, x] += rig.amb_model.stiffness
        stiffness[y, y] += rig.amb_model.stiffness
        load[y] += lift[amb.name]
    q = np.linalg.solve(stiffness, load)
    return {s.name: q[fe.dofs(fe.node_index(s.z))[1]] for s in rig.sensors}


def test_a_short_drop_of_the_stepped_rotor(stepped_fmus):
    """Before t_fail the journals rest at the FE static equilibrium on the AMBs (the lift
    balances the weight, so the ~1 um is the hollow, stepped shaft's bending: a rigid
    rotor would give 0); observed 0.2 % off (the rotor FMU keeps modes below 10 kHz),
    tolerance 0.5 %.  The co-simulation then rings about it by up to 5 % (35 nm) in the
    first 10 ms, as on the reference rig (its 3.3 um sag by 1.5 %): tolerance 0.1 um.  After t_fail, before contact, the journals fall as g t^2 / 2 (the
    centre of mass does so exactly; the shaft's elastic recoil adds ~2 %), tolerance 5 %."""
    rig = load_rig("stepped")
    scenario = Scenario(rig.scenario.speed0, t_fail=0.01, t_end=0.016)
    result = simulate(STEPPED, scenario, fmu_paths=stepped_fmus)
    sag = static_sag(rig)
    levitated = result.t < scenario.t_fail - 2e-3
    for plane, expected in sag.items():
        y = result.positions[plane][1]
        assert abs(expected) > 0.5e-6
        assert y[0] == pytest.approx(expected, rel=5e-3)
        assert np.abs(y[levitated] - expected).max() < 0.1e-6
        fall = y[-1] - y[0]
        free_fall = -rig.gravity / 2 * (scenario.t_end - scenario.t_fail) ** 2
        assert fall == pytest.approx(free_fall, rel=0.05)
        assert -fall < rig.backup_bearing_model.clearance   # no contact yet: free flight


def test_a_plain_fmi_host_builds_the_rotor_from_the_packed_geometry(stepped_fmus, fmu_paths):
    """fmpy loads the FMU as any host does (fmuResourceLocation): the rotor it builds is the
    stepped rig's, seen in its effective mass at bearing A (a function of the whole mass
    distribution), not the reference rig's."""
    from fmpy import simulate_fmu
    from fmus.rotor.model import RotorModel, RotorParameters
    rig = load_rig("stepped")
    geometry = rig.rotor_geometry()
    stations = {"bearing_A.z": 0.03, "bearing_B.z": 0.65, "amb_A.z": 0.11, "amb_B.z": 0.57,
                "sensor_A.z": 0.03, "sensor_B.z": 0.65, "load_z": 0.34, "max_element_length": 0.04}
    expected = RotorModel(RotorParameters(sections=geometry.sections, disks=geometry.disks, bearing_z=(0.03, 0.65),
                                          amb_z=(0.11, 0.57), sensor_z=(0.03, 0.65), load_z=0.34,
                                          max_element_length=0.04)).effective_mass[0]
    result = simulate_fmu(str(stepped_fmus["rotor"]), stop_time=1e-3, step_size=1e-4, start_values=stations,
                          output=["bearing_A.effective_mass"], validate=False)
    assert result["bearing_A.effective_mass"][-1] == pytest.approx(expected, rel=1e-12)
    # the same parameters on both rotors: stations on the reference rig's 0.6 m shaft too (with the
    # stepped rig's B-side stations the reference rotor refuses them and reads NaN, a dead FMU)
    common = {**stations, "bearing_B.z": 0.56, "amb_B.z": 0.48, "sensor_B.z": 0.56}
    stepped, reference = (simulate_fmu(str(path), stop_time=1e-3, step_size=1e-4, start_values=common,
                                       output=["bearing_A.effective_mass"], validate=False)["bearing_A.effective_mass"][-1]
                          for path in (stepped_fmus["rotor"], fmu_paths["rotor"]))
    assert math.isfinite(stepped) and math.isfinite(reference)
    assert abs(reference / stepped - 1) > 0.1   # same parameters, other rotor


def test_the_monolithic_reference_is_the_same_stepped_rotor(stepped_fmus):
    """The monolithic reference (physics classes, one stiff ODE) builds the rotor from the
    same geometry as the FMU: through the first impacts of a stepped-rig drop (the journals
    land at 12.1 ms) the two agree to 0.21 um (observed), tolerance 1 % of the clearance
    (2.5 um).  The drop ends at 18 ms, not 20 ms: integrated to 20 ms the reference's LSODA
    ground through ~1.3 million right-hand sides at the first impact (400 s at load 8; to
    18 ms: 11 000, 1.6 s), a step path of the integrator, not the physics.  The span still
    fails for the bug it is for: a reference built with the reference rig's rotor deviates
    from this drop by 36 um within 16 ms (observed, 0.8.0, 2026-12-24)."""
    from rotordrop.simulation.monolithic import simulate_monolithic
    rig = load_rig("stepped")
    scenario = Scenario(rig.scenario.speed0, t_fail=0.005, t_end=0.018)
    mono = simulate_monolithic(STEPPED, scenario)
    cosim = simulate(STEPPED, scenario, fmu_paths=stepped_fmus)
    clearance = rig.backup_bearing_model.clearance
    for plane in ("A", "B"):
        assert mono.positions[plane][1].min() < -clearance            # it landed
        for axis in (0, 1):
            assert np.abs(mono.positions[plane][axis] - cosim.positions[plane][axis]).max() < 0.01 * clearance


def test_build_fmus_for_a_rig_file_packs_its_geometry_and_the_ssp_records_it(tmp_path):
    """`rotordrop build-fmus --rig MY.toml`: the rotor FMU carries that rig's geometry, and
    the SSP holds that FMU, the rig's lifts and the geometry hash."""
    from orchestrator.ssp import read_ssp
    from rotordrop.cli import main
    mine = tmp_path / "my_rig.toml"
    mine.write_text(Path(load_rig("stepped").source).read_text().replace('name = "stepped"', 'name = "mine"')
                    .replace("outer_diameter = 0.060", "outer_diameter = 0.064"))
    rig = load_rig(mine)
    assert main(["build-fmus", "--rig", str(mine), "--out", str(tmp_path / "build")]) == 0
    assert fmu_geometry(tmp_path / "build" / "rotor.fmu").to_json() == rig.rotor_geometry().to_json()
    system = read_ssp(tmp_path / "build" / "drop.ssp", tmp_path / "unpacked")
    assert system.annotations["rotor_geometry"] == rig.rotor_geometry().digest()
    assert fmu_geometry(system.fmu_paths[system.component("rotor").fmu]).digest() == rig.rotor_geometry().digest()
    assert system.component("amb_B").parameters["lift_y"] == pytest.approx(rig.amb_lift()["B"], rel=1e-15)
    assert rig.rotor_geometry().digest() != load_rig("stepped").rotor_geometry().digest()
