"""The native FMUs (fmus/native) against the Python FMUs through fmpy: the same face
(model description), the same outputs at every step of an open-loop replay with the same
internal step counts, and the FMI behaviour (state save/restore, serialisation,
validation, clear errors)."""
from __future__ import annotations

import gc
import math
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from fmus.native.ports import ports_header, ports_table
from tests.native_fixtures import LoggedFmu
from tests.test_native_rotor import ROTOR_OUTPUTS

BEARING_OUTPUTS = ["force.x", "force.y", "torque", "force_now.x", "force_now.y", "normal_force", "gap", "min_gap",
                   "predicted.journal.x", "predicted.journal.y", "mount_force.x", "mount_force.y", "race.x",
                   "race.y", "race.spin", "mount.x", "mount.y", "energy"]
AMB_OUTPUTS = ["force.x", "force.y", "force_now.x", "force_now.y", "predicted.rotor.x", "predicted.rotor.y",
               "next_event_time"]
CLEARANCE = 250e-6


# ----- the face ------------------------------------------------------------------------------

def variable_face(variable) -> tuple:
    return (variable.name, variable.valueReference, variable.causality, variable.variability, variable.initial,
            variable.description, variable.unit, variable.start, variable.type)


@pytest.mark.parametrize("kind", ["rotor", "backup_bearing", "amb"])
def test_the_native_face_is_the_python_face(kind, native_fmus, fmu_paths):
    python, native = read_model_description(str(fmu_paths[kind])), read_model_description(str(native_fmus[kind]))
    assert [variable_face(v) for v in native.modelVariables] == [variable_face(v) for v in python.modelVariables]
    structure = lambda md: [(u.variable.name, [d.name for d in u.dependencies]) for u in md.outputs]  # noqa: E731
    assert structure(native) == structure(python)
    assert [(u.variable.name, [d.name for d in u.dependencies]) for u in native.initialUnknowns] == \
           [(u.variable.name, [d.name for d in u.dependencies]) for u in python.initialUnknowns]
    units = lambda md: {u.name: str(u.baseUnit) for u in md.unitDefinitions}  # noqa: E731
    assert units(native) == units(python)
    assert (native.modelName, native.description, native.coSimulation.modelIdentifier) == \
           (python.modelName, python.description, python.coSimulation.modelIdentifier)
    # the replays below compare every output: a port added to the Python face and not
    # computed by the C would show there
    replayed = {"backup_bearing": BEARING_OUTPUTS, "amb": AMB_OUTPUTS, "rotor": ROTOR_OUTPUTS}[kind]
    assert sorted(replayed) == sorted(v.name for v in python.modelVariables if v.causality == "output")
    cs = native.coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate and cs.canHandleVariableCommunicationStepSize
    assert not cs.needsExecutionTool and native.guid != python.guid


@pytest.mark.parametrize("kind", ["rotor", "backup_bearing", "amb"])
def test_the_fmu_carries_its_sources_and_the_generated_port_header(kind, native_fmus):
    description = read_model_description(str(native_fmus[kind]))
    with zipfile.ZipFile(native_fmus[kind]) as fmu:
        names = set(fmu.namelist())
        listed = description.buildConfigurations[0].sourceFileSets[0].sourceFiles
        assert listed and all(f"sources/{name}" in names for name in listed)
        # the packed header is what the generator makes from the port table, GUID included
        assert fmu.read("sources/model_ports.h").decode() == ports_header(kind, description.guid)
        assert fmu.read("sources/model_ports.c").decode() == ports_table(kind)
        assert f"binaries/linux64/rotordrop_{kind}.so" in names


@pytest.mark.parametrize("kind", ["rotor", "backup_bearing", "amb"])
def test_fmpy_validates_the_native_fmus(kind, native_fmus):
    assert validate_fmu(str(native_fmus[kind])) == []


# ----- open-loop replay -----------------------------------------------------------------------

def journal_sequence(n_steps: int = 1200):
    """Step sizes and journal inputs: a fall from rest through the clearance into a rub
    that whirls forward, with exact velocities and accelerations, on steps of 5-60 us."""
    rng = np.random.default_rng(2)
    steps = rng.uniform(5e-6, 6e-5, n_steps)
    t0 = np.concatenate([[0.0], np.cumsum(steps)[:-1]])
    radius = CLEARANCE * (0.2 + 0.85 * (1 - np.exp(-t0 / 0.008)))     # spirals out to 1.05 clearances
    d_radius = CLEARANCE * 0.85 * np.exp(-t0 / 0.008) / 0.008
    dd_radius = -d_radius / 0.008
    rate = 600.0
    angle = -math.pi / 2 + rate * t0
    c, s = np.cos(angle), np.sin(angle)
    inputs = {"journal.x": radius * c, "journal.y": radius * s,
              "journal.vx": d_radius * c - radius * rate * s, "journal.vy": d_radius * s + radius * rate * c,
              "journal.ax": dd_radius * c - 2 * d_radius * rate * s - radius * rate ** 2 * c,
              "journal.ay": dd_radius * s + 2 * d_radius * rate * c - radius * rate ** 2 * s,
              "journal.spin": np.full(n_steps, 900.0), "journal.effective_mass": np.full(n_steps, 2.2)}
    return steps, inputs


def replay(path, name, steps, inputs, outputs, parameters):
    fmu = LoggedFmu(path, name, parameters)
    try:
        rows = []
        for k, h in enumerate(steps):
            fmu.set({port: values[k] for port, values in inputs.items()})
            fmu.step(h)
            rows.append(fmu.get(outputs))
        python_stats = python_integration_stats(name)
    finally:
        fmu.close()
    return np.array(rows), python_stats, fmu.messages


def python_integration_stats(instance_name: str):
    """The internal step counts of a Python bearing FMU instance (it lives in this
    interpreter); None for a native one."""
    for obj in gc.get_objects():
        if type(obj).__name__ == "BackupBearingFmu" and getattr(obj, "instance_name", None) == instance_name:
            return obj.model.stats.steps, obj.model.stats.rejected
    return None


def native_integration_stats(messages: list[str]):
    line = [m for m in messages if m.startswith("integrator:")][-1]
    words = line.split()
    return int(words[1]), int(words[5])


@pytest.mark.parametrize("mu", [0.0, 0.15], ids=["no_friction", "friction"])
def test_open_loop_replay_of_the_bearing_matches_python_step_by_step(mu, native_fmus, fmu_paths):
    steps, inputs = journal_sequence()
    parameters = {"friction_coefficient": mu}
    python, python_stats, _ = replay(fmu_paths["backup_bearing"], f"py_bearing_{mu}", steps, inputs,
                                     BEARING_OUTPUTS, parameters)
    native, _, messages = replay(native_fmus["backup_bearing"], f"c_bearing_{mu}", steps, inputs,
                                 BEARING_OUTPUTS, parameters)
    assert np.max(python[:, BEARING_OUTPUTS.index("normal_force")]) > 100.0, "the replay must hold a rub"
    peaks = np.max(np.abs(python), axis=0)
    differences = np.max(np.abs(native - python), axis=0)
    worst = {name: float(differences[k] / peaks[k]) if differences[k] else 0.0   # a zero peak (torque
             for k, name in enumerate(BEARING_OUTPUTS)}                            # without friction): exact
    assert max(worst.values()) < 1e-9, worst
    assert python_stats is not None and native_integration_stats(messages) == python_stats


@pytest.mark.parametrize("decay, k_neg, residual", [(0.0, 0.0, (0.0, 0.0)), (2e-3, 5e4, (0.0, 0.0)), (0.0, 0.0, (0.4, 0.6))],
                         ids=["baseline", "decay_negative_stiffness", "residual_form"])
def test_open_loop_replay_of_the_amb_matches_python_step_by_step(decay, k_neg, residual, native_fmus, fmu_paths):
    steps, journal = journal_sequence(400)
    inputs = {f"rotor.{axis}": journal[f"journal.{axis}"] for axis in ("x", "y", "vx", "vy", "ax", "ay")}
    # end a step exactly at t_fail, as the masters do when told by next_event_time
    t_fail = float(np.sum(steps[:150]))
    parameters = {"t_fail": t_fail, "decay_time": decay, "negative_stiffness": k_neg,
                  "residual_c1": residual[0], "residual_c2": residual[1]}
    python, _, _ = replay(fmu_paths["amb"], "py_amb", steps, inputs, AMB_OUTPUTS, parameters)
    native, _, _ = replay(native_fmus["amb"], "c_amb", steps, inputs, AMB_OUTPUTS, parameters)
    peaks = np.max(np.abs(python), axis=0)
    assert np.all(np.abs(native - python) <= 1e-9 * peaks), np.max(np.abs(native - python) / peaks, axis=0)
    assert python[0, AMB_OUTPUTS.index("next_event_time")] == pytest.approx(t_fail)
    assert python[-1, AMB_OUTPUTS.index("next_event_time")] == 1e300


# ----- FMI behaviour ---------------------------------------------------------------------------

def drive(fmu, steps, inputs, start, count, outputs=BEARING_OUTPUTS):
    rows = []
    for k in range(start, start + count):
        fmu.set({port: values[k] for port, values in inputs.items()})
        fmu.step(steps[k])
        rows.append(fmu.get(outputs))
    return np.array(rows)


@pytest.fixture
def bearing_in_a_rub(native_fmus):
    steps, inputs = journal_sequence()
    fmu = LoggedFmu(native_fmus["backup_bearing"], "state_test", {"friction_coefficient": 0.15})
    drive(fmu, steps, inputs, 0, 700)   # well into the rub
    yield fmu, steps, inputs
    fmu.close()


def test_get_and_set_state_rewinds_bit_identically(bearing_in_a_rub):
    fmu, steps, inputs = bearing_in_a_rub
    t = fmu.t
    state = fmu.fmu.getFMUstate()
    first = drive(fmu, steps, inputs, 700, 200)
    fmu.fmu.setFMUstate(state)
    fmu.t = t
    again = drive(fmu, steps, inputs, 700, 200)
    fmu.fmu.freeFMUstate(state)
    assert np.max(first[:, BEARING_OUTPUTS.index("normal_force")]) > 50.0   # in the rub
    assert np.array_equal(first, again)


def test_a_serialised_state_restores_in_a_fresh_instance(bearing_in_a_rub, native_fmus):
    fmu, steps, inputs = bearing_in_a_rub
    t = fmu.t
    state = fmu.fmu.getFMUstate()
    serialised = fmu.fmu.serializeFMUstate(state)
    fmu.fmu.freeFMUstate(state)
    expected = drive(fmu, steps, inputs, 700, 200)
    fresh = LoggedFmu(native_fmus["backup_bearing"], "fresh")   # default parameters: the state brings its own
    try:
        restored = fresh.fmu.deSerializeFMUstate(serialised)
        fresh.fmu.setFMUstate(restored)
        fresh.fmu.freeFMUstate(restored)
        fresh.t = t
        assert np.array_equal(drive(fresh, steps, inputs, 700, 200), expected)
    finally:
        fresh.close()


def test_a_damaged_or_foreign_serialised_state_is_refused(native_fmus, bearing_in_a_rub):
    fmu, _, _ = bearing_in_a_rub
    state = fmu.fmu.getFMUstate()
    serialised = bytearray(fmu.fmu.serializeFMUstate(state))
    fmu.fmu.freeFMUstate(state)
    amb = LoggedFmu(native_fmus["amb"], "amb")
    try:
        with pytest.raises(Exception):
            amb.fmu.deSerializeFMUstate(bytes(serialised))
        assert "state of another build" in amb.messages[-1]
    finally:
        amb.close()
    serialised[0:8] = b"XXXXXXXX"
    with pytest.raises(Exception):
        fmu.fmu.deSerializeFMUstate(bytes(serialised))
    assert "not a state serialised by rotordrop_backup_bearing" in fmu.messages[-1]


def test_bad_input_gets_a_clear_error(native_fmus):
    with pytest.raises(Exception):
        LoggedFmu(native_fmus["backup_bearing"], "massless", {"inner_mass": 0.0})
    fmu = LoggedFmu(native_fmus["backup_bearing"], "bad")
    try:
        with pytest.raises(Exception):
            fmu.step(0.0)
        assert "non-positive step size" in fmu.messages[-1]
        with pytest.raises(Exception):
            fmu.set({"gap": 1.0})
        assert "gap is an output" in fmu.messages[-1]
        with pytest.raises(Exception):
            fmu.set({"clearance": 1e-3})
        assert "parameter clearance is fixed" in fmu.messages[-1]
        with pytest.raises(Exception):
            fmu.fmu.getReal([999])
        assert "value reference 999 does not exist" in fmu.messages[-1]
    finally:
        fmu.close()


@pytest.mark.parametrize("kind, port", [("backup_bearing", "journal.vy"), ("amb", "rotor.x")])
def test_a_non_finite_input_fails_the_step_naming_the_input(kind, port, native_fmus):
    fmu = LoggedFmu(native_fmus[kind], "nan_input")
    try:
        fmu.set({port: float("nan")})
        with pytest.raises(Exception):
            fmu.step(1e-5)
        assert f"step from t = 0 s failed: input {port} = nan is not a finite number" in fmu.messages[-1]
        with pytest.raises(Exception):   # and the instance stays failed
            fmu.step(1e-5)
    finally:
        fmu.close()


def test_a_zero_mass_fails_initialisation_naming_the_parameter(native_fmus):
    messages = []
    fmu = LoggedFmu.__new__(LoggedFmu)
    try:
        LoggedFmu.__init__(fmu, native_fmus["backup_bearing"], "massless", {"inner_mass": 0.0})
    except Exception:
        messages = fmu.messages
    assert messages and "initialisation failed: inner_mass = 0 is outside its physical range (0, inf) kg" \
        in messages[-1]


# one parameter of each kind that the physics forbids negative, with its range's text
NEGATIVE = [("rotor", "speed0", "[0, inf) rad/s"), ("rotor", "windage", "[0, inf) N.m.s"),
            ("backup_bearing", "clearance", "(0, inf) m"), ("backup_bearing", "friction_coefficient", "[0, 1]"),
            ("amb", "stiffness", "(0, inf) N/m"), ("amb", "t_fail", "[0, inf] s")]


def refusal(fmu_class, path, kind, name) -> list[str]:
    """The messages of an instance of ``fmu_class`` given ``name`` = -1, whose
    initialisation must fail."""
    fmu = fmu_class.__new__(fmu_class)
    fmu.messages = []
    with pytest.raises(Exception):
        fmu_class.__init__(fmu, path, f"negative_{kind}", {name: -1.0})
    return fmu.messages


@pytest.mark.parametrize("kind, name, span", NEGATIVE)
def test_a_negative_parameter_is_refused_at_initialisation_naming_it(kind, name, span, native_fmus):
    messages = refusal(LoggedFmu, native_fmus[kind], kind, name)
    assert messages[-1].endswith(f"initialisation failed: {name} = -1 is outside its physical range {span}")
    assert len(messages[-1].splitlines()) == 1


@pytest.mark.parametrize("kind", ["rotor", "backup_bearing", "amb"])
def test_the_model_description_carries_the_ranges(kind, native_fmus):
    from fmus.parameter_ranges import parameter_ranges
    variables = {v.name: v for v in read_model_description(str(native_fmus[kind])).modelVariables}
    for name, span in parameter_ranges(kind).items():
        assert float(variables[name].min) == span.smallest() and span.holds(float(variables[name].start))
        assert (variables[name].max is None) == (span.high == float("inf"))


def test_the_range_table_checks_a_value_as_the_fmus_do():
    from fmus.parameter_ranges import check_parameter
    check_parameter("amb", "t_fail", float("inf"))   # a failure that never comes
    check_parameter("amb", "lift_x", -5.0)           # no range: any number
    with pytest.raises(ValueError, match=r"^clearance = 0 m is outside its physical range \(0, inf\)$"):
        check_parameter("backup_bearing", "clearance", 0.0, "m")


def compile_from_sources(fmu_path, tmp_path):
    """The FMU at fmu_path without its binaries, compiled by ``fmpy compile`` from its
    sources/ (CMake with fmpy's FMI headers), as another platform's user does; skips
    without the fmpy command or cmake."""
    import shutil
    import subprocess
    import sys
    from pathlib import Path
    fmpy_command = Path(sys.executable).with_name("fmpy")
    if not fmpy_command.exists() or shutil.which("cmake", path=f"{fmpy_command.parent}:/usr/bin:/bin") is None:
        pytest.skip("no fmpy command or no cmake for fmpy compile")
    source_only = tmp_path / "source_only.fmu"
    with zipfile.ZipFile(fmu_path) as full, zipfile.ZipFile(source_only, "w") as out:
        for item in full.infolist():
            if not item.filename.startswith("binaries/"):
                out.writestr(item, full.read(item.filename))
    done = subprocess.run([str(fmpy_command), "compile", str(source_only)], capture_output=True, text=True,
                          timeout=300, cwd=tmp_path, env={"PATH": f"{fmpy_command.parent}:/usr/bin:/bin",
                                                          "HOME": str(tmp_path)})
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    return source_only


def test_fmpy_compile_builds_a_working_binary_from_the_sources(native_fmus, tmp_path):
    source_only = compile_from_sources(native_fmus["backup_bearing"], tmp_path)
    steps, inputs = journal_sequence()
    shipped, _, _ = replay(native_fmus["backup_bearing"], "shipped", steps, inputs, BEARING_OUTPUTS, {})
    compiled, _, _ = replay(source_only, "compiled", steps, inputs, BEARING_OUTPUTS, {})
    np.testing.assert_allclose(compiled, shipped, rtol=1e-12, atol=1e-18)


def test_without_a_cross_compiler_only_linux64_is_built_and_without_gcc_nothing(tmp_path, monkeypatch):
    import fmus.native.build as build
    from tests.native_fixtures import require_gcc
    require_gcc()
    which = build.shutil.which
    monkeypatch.setattr(build.shutil, "which", lambda name: None if name == build.WINDOWS_COMPILER else which(name))
    path = build.build_native_fmu("amb", tmp_path / "amb.fmu")
    with zipfile.ZipFile(path) as fmu:
        assert [n for n in fmu.namelist() if n.startswith("binaries/")] == ["binaries/linux64/rotordrop_amb.so"]
    monkeypatch.setattr(build.shutil, "which", lambda name: None)
    with pytest.raises(build.NativeBuildError, match=r"no C compiler \(gcc\) on PATH"):
        build.build_native_fmus(tmp_path / "none")
    assert not (tmp_path / "none" / "backup_bearing.fmu").exists()


def test_the_native_kinds_are_the_python_ones():
    """The FMU cache finds the built native FMUs by the Python FMUs' kinds, without
    importing the native builder (rotordrop.simulation.fmu_cache.ensure_native_fmus)."""
    from fmus.build import FMU_SOURCES
    from fmus.native.ports import NATIVE_KINDS
    assert set(NATIVE_KINDS) == set(FMU_SOURCES)


def test_pythonfmu_version_is_read_without_importing_it():
    import pythonfmu
    from fmus.build import pythonfmu_version
    assert pythonfmu_version() == pythonfmu.__version__
