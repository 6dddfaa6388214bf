"""The native (C) rotor held to the Python one (fmus/rotor/model.py, the source of truth):

* step by step through ctypes, flexible and rigid, with unbalance, side load, windage,
  the drive letting go inside a step, and non-default damping, gravity, support and
  speed: on the same RK4 substep the states agree to round-off;
* its substep is the Python one's, from the fastest eigenvalue (C estimates its modulus by
  Gelfand's formula): never longer, and shorter by less than 1e-3;
* the whole drop system, all native against all Python: the same drop, to round-off;
* its reduction is fixed per build: another mesh, cutoff or station is refused, naming
  the parameter; a stepped, hollow rig's reduction is as exact as the reference one's;
* its FMU state saves and restores bit for bit.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from fmus.native.build import compile_test_library
from fmus.native.rotor_tables import RotorBuild
from fmus.rotor.model import RotorModel, RotorParameters
from rotordrop.analysis.severity import severity_indicators
from rotordrop.model_file import ModelSpec
from rotordrop.rig import Scenario, load_rig
from rotordrop.simulation import result_to_record, simulate
from rotordrop.simulation.assembly import component_parameters
from tests.native_bindings import NativeRotor, rotor_library
from tests.native_fixtures import LoggedFmu, require_gcc

ROUND_OFF = 1e-12   # relative to the largest value of a quantity
# every effect and every tunable parameter away from its default; the drive lets go at 3 ms
LOADED = dict(unbalance=2e-5, unbalance_phase=0.7, side_load_x=5.0, side_load_y=-3.0, windage=1e-4,
              damping_beta=2e-5, gravity=9.7, support_stiffness=4e5, speed0=900.0, t_fail=0.003)


def reduction_of(rig_name: str) -> tuple[RotorBuild, RotorParameters]:
    """The native build of a rig's rotor and the Python parameters of the same rotor."""
    rig = load_rig(rig_name)
    rotor = component_parameters(rig, ModelSpec(rig=rig_name), Scenario.of_rig(rig))["rotor"]
    geometry = rig.rotor_geometry()
    params = RotorParameters(sections=geometry.sections, disks=geometry.disks, load_z=rotor["load_z"],
                             max_element_length=rotor["max_element_length"],
                             bearing_z=(rotor["bearing_A.z"], rotor["bearing_B.z"]),
                             amb_z=(rotor["amb_A.z"], rotor["amb_B.z"]),
                             sensor_z=(rotor["sensor_A.z"], rotor["sensor_B.z"]))
    return RotorBuild.of(geometry, rotor), params


@pytest.fixture(scope="module", params=["reference", "stepped"])
def rig_library(request, tmp_path_factory):
    require_gcc()
    build, params = reduction_of(request.param)
    n_max = max(RotorModel(replace(params, flexible=f)).n_coordinates for f in (False, True))
    path = compile_test_library("rotor", tmp_path_factory.mktemp(f"rotor_{request.param}"), build)
    return rotor_library(path, n_max), params


def motion_array(model: RotorModel, t: float) -> np.ndarray:
    return np.array([[getattr(m, k) for k in ("x", "y", "vx", "vy", "ax", "ay")] for m in model.station_motion(t)])


@pytest.mark.parametrize("flexible", [True, False], ids=["flexible", "rigid"])
def test_the_c_rotor_steps_the_python_rotor_to_round_off(flexible, rig_library):
    lib, base = rig_library
    params = replace(base, flexible=flexible, **LOADED)
    python, native = RotorModel(params), NativeRotor(lib, params)
    n = python.n_coordinates
    python._substep = native.rotor.substep   # the same substeps: what remains is round-off
    assert native.state(n) == pytest.approx(python.state, rel=ROUND_OFF, abs=ROUND_OFF * np.abs(python.state).max())
    rng = np.random.default_rng(7)
    t = 0.0
    for _ in range(300):   # up to 15 substeps a step: the Python model's RK4 branch
        h = rng.uniform(0.05, 15.0) * native.rotor.substep
        forces, torques = rng.normal(0.0, 50.0, 8), rng.normal(0.0, 0.1, 2)
        python.station_forces[:], python.station_torques[:] = forces, torques
        python.step(t, h)
        native.step(t, h, forces, torques)
        t += h
    assert t > params.t_fail   # the spin-down and the split step were exercised
    lateral = np.abs(python.state[:2 * n]).max()
    assert np.abs(native.state(n)[:2 * n] - python.state[:2 * n]).max() <= ROUND_OFF * lateral
    assert native.state(n)[2 * n:] == pytest.approx(python.state[2 * n:], rel=ROUND_OFF)
    expected = motion_array(python, t)
    assert np.all(np.abs(native.station_motion(t) - expected) <= ROUND_OFF * np.abs(expected).max(axis=0))
    sensors = np.concatenate([python.sensor_positions(), python.sensor_velocities()])
    assert native.sensors() == pytest.approx(sensors, rel=ROUND_OFF, abs=ROUND_OFF * np.abs(sensors).max())
    # the Python energy sums q^T K q over the full FE coordinates, where the rigid-body
    # part of q cancels only to the round-off of |K| |q|^2: 1e-6 is that scale
    assert native.energy() == pytest.approx(python.energy(), rel=1e-6)


@pytest.mark.parametrize("speed0", [0.0, 1047.2, 3000.0])
@pytest.mark.parametrize("beta", [0.0, 1e-5, 1e-4])
def test_the_substep_comes_from_the_fastest_eigenvalue(speed0, beta, rig_library):
    lib, base = rig_library
    for flexible in (True, False):
        params = replace(base, flexible=flexible, speed0=speed0, damping_beta=beta)
        python, native = RotorModel(params), NativeRotor(lib, params)
        # Python: margin / max |eigenvalue| (numpy's eigenvalues); C: margin / ||A^k||^(1/k),
        # never below the eigenvalue's modulus and converging to it
        assert native.rotor.substep <= python._substep * (1 + 1e-12)
        assert native.rotor.substep >= python._substep * (1 - 1e-3)


STATIONS = ("bearing_A", "bearing_B", "amb_A", "amb_B")
ROTOR_OUTPUTS = [*(f"{s}.{k}" for s in STATIONS for k in ("x", "y", "vx", "vy", "ax", "ay")),
                 "bearing_A.effective_mass", "bearing_B.effective_mass",
                 *(f"sensor_{p}.{k}" for p in "AB" for k in ("x", "y", "vx", "vy")),
                 "spin", "spin_angle", "lateral_kinetic_energy", "energy"]
ROTOR_INPUTS = [*(f"{s}.force_{a}" for s in STATIONS for a in "xy"), "bearing_A.torque", "bearing_B.torque"]


def replay_rotor(path, name: str, steps, inputs, parameters) -> np.ndarray:
    fmu = LoggedFmu(path, name, parameters, logging=False)
    rows = [fmu.get(ROTOR_OUTPUTS)]
    try:
        for h, row in zip(steps, inputs):
            fmu.set(dict(zip(ROTOR_INPUTS, row)))
            fmu.step(h)
            rows.append(fmu.get(ROTOR_OUTPUTS))
    finally:
        fmu.close()
    return np.array(rows)


def test_open_loop_replay_of_the_rotor_fmu_matches_python_port_by_port(native_fmus, fmu_paths):
    # steps shorter than the substep (1.65e-5 s on this rig, C and Python): one RK4 step
    # each, the same arithmetic; the drive lets go at 1 ms, inside a step
    rng = np.random.default_rng(3)
    steps = rng.uniform(2e-6, 1.2e-5, 400)
    inputs = np.column_stack([rng.normal(0.0, 40.0, (400, 8)), rng.normal(0.0, 0.05, (400, 2))])
    parameters = {"unbalance": 1e-5, "unbalance_phase": 0.3, "side_load_x": 4.0, "windage": 1e-4,
                  "t_fail": 1.00005e-3}
    python = replay_rotor(fmu_paths["rotor"], "py_rotor", steps, inputs, parameters)
    native = replay_rotor(native_fmus["rotor"], "c_rotor", steps, inputs, parameters)
    scale = np.abs(python).max(axis=0)
    for k, port in enumerate(ROTOR_OUTPUTS):
        tolerance = 1e-6 if port == "energy" else ROUND_OFF   # energy: see the step test above
        assert np.all(np.abs(native[:, k] - python[:, k]) <= tolerance * scale[k]), port
    assert python[-1, ROTOR_OUTPUTS.index("spin")] < 1047.2 - 1e-3   # it spun down after t_fail


def test_a_structural_parameter_other_than_the_build_is_refused(native_fmus):
    with pytest.raises(Exception):
        LoggedFmu(native_fmus["rotor"], "moved", {"bearing_A.z": 0.05})
    fmu = LoggedFmu(native_fmus["rotor"], "kept", {"bearing_A.z": 0.04, "unbalance": 1e-5, "flexible": 0.0})
    try:
        fmu.step(1e-4)
        assert fmu.get(["spin"]) == pytest.approx([1047.2])
    finally:
        fmu.close()


def test_the_refusal_names_the_parameter_and_the_way_out(native_fmus):
    seen: list[str] = []

    class Recorded(LoggedFmu):   # keeps the messages of an instance that fails to initialise
        def instantiate(self):
            self.messages = seen
            super().instantiate()
    with pytest.raises(Exception):
        Recorded(native_fmus["rotor"], "moved", {"mode_cutoff": 5e3})
    assert any("mode_cutoff = 5000" in m and "build-fmus --native" in m for m in seen), seen


def test_get_and_set_state_rewinds_the_native_rotor_bit_identically(native_fmus):
    fmu = LoggedFmu(native_fmus["rotor"], "state", {"unbalance": 1e-5, "t_fail": 0.0})
    names = ["sensor_A.x", "sensor_B.y", "bearing_A.ay", "spin", "energy"]
    try:
        def drive(count):
            rows = []
            for k in range(count):
                fmu.set({"bearing_A.force_y": 30.0 * np.sin(k), "bearing_A.torque": -0.01})
                fmu.step(5e-5)
                rows.append(fmu.get(names))
            return np.array(rows)
        drive(40)
        t, state = fmu.t, fmu.fmu.getFMUstate()
        serialised = fmu.fmu.serializeFMUstate(state)
        first = drive(40)
        fmu.fmu.setFMUstate(state)
        fmu.fmu.freeFMUstate(state)
        fmu.t = t
        assert np.array_equal(drive(40), first)
        restored = fmu.fmu.deSerializeFMUstate(serialised)
        fmu.fmu.setFMUstate(restored)
        fmu.fmu.freeFMUstate(restored)
        fmu.t = t
        assert np.array_equal(drive(40), first)
        assert first[-1, 3] < 1047.2   # the torque spun it down
    finally:
        fmu.close()


def test_the_all_native_drop_is_the_python_drop(native_fmus, fmu_paths, reference_rig):
    """Both rotors step one linear system by RK4 on the same substep (from the fastest
    eigenvalue).  Measured: 3e-19 m apart 10 ms after t_fail, D_val,a 3e-8 apart over
    the record (round-off, amplified by the drop's sensitivity late in it)."""
    python, native = simulate(ModelSpec(), fmu_paths=fmu_paths), simulate(ModelSpec(), fmu_paths=native_fmus)
    early = python.t <= python.scenario.t_fail + 0.01
    gap = max(np.abs(native.positions[p][i][early] - python.positions[p][i][early]).max() for p in "AB" for i in (0, 1))
    assert gap < 1e-15
    for plane in "AB":
        d_native, d_python = (severity_indicators(result_to_record(r), reference_rig, denoise=False)
                              ["planes"][plane]["D_val_a"] for r in (native, python))
        assert d_native == pytest.approx(d_python, rel=1e-6)


def test_the_rate_pattern_covers_exactly_the_nonzeros_of_the_damping_and_gyroscopic_tables():
    """rotor_tables.patterns: the runs of rows of each column of D + Omega G hold every
    entry nonzero in either table and no other (the C derivative skips the rest): the
    rigid rotor's gyroscopic term couples each plane with the other only."""
    from fmus.native.rotor_tables import patterns, reduced_models
    for model in reduced_models(None):
        arrays = model.reduced_system()
        n, pattern = model.n_coordinates, patterns(arrays)
        covered = np.zeros((n, n), dtype=bool)
        for column in range(n):
            for run in range(pattern["rate_start"][column], pattern["rate_start"][column + 1]):
                first = pattern["rate_first"][run]
                rows = range(first, first + pattern["rate_length"][run])
                assert not covered[list(rows), column].any()
                covered[list(rows), column] = True
        expected = (np.asarray(arrays["damping_per_beta"]) != 0) | (np.asarray(arrays["gyroscopic_term"]) != 0)
        np.testing.assert_array_equal(covered, expected)
        if not model.params.flexible:
            assert covered.sum() == n * n // 2   # x, theta_y with y, theta_x: the same-plane blocks zero
