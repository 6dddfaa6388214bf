"""The native FMUs as FMI 3.0 co-simulation FMUs (``build_native_fmus(..., fmi_version=3)``,
``rotordrop build-fmus --native --fmi 3``) against their FMI 2.0 twins: fmpy validates
them; their model description is the twin's port table; run alone through fmpy's FMI 3.0
API on the replays of tests/test_native_fmus.py and tests/test_native_rotor.py, every
output matches the twin's at every step; state save/restore and serialisation; and the
bearing's early return at a contact onset."""
from __future__ import annotations

import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from fmus.native.ports import ONSET_INDICATORS
from tests.native_fixtures import LoggedFmu
from tests.test_native_fmus import (AMB_OUTPUTS, BEARING_OUTPUTS, NEGATIVE, compile_from_sources, drive,
                                    journal_sequence, refusal)
from tests.test_native_rotor import ROTOR_INPUTS, ROTOR_OUTPUTS

KINDS = ("rotor", "backup_bearing", "amb")


class Fmu3:
    """One FMU instance through fmpy's FMI 3.0 API, keeping every message it logs."""

    def __init__(self, path, name="instance", parameters=None, early_return=False, event_mode=False,
                 answer_early_return=None):
        self.messages: list[str] = []
        self.description = read_model_description(str(path))
        self.folder = extract(str(path))
        self.refs = {v.name: v.valueReference for v in self.description.modelVariables}
        self.fmu = FMU3Slave(guid=self.description.guid, unzipDirectory=self.folder,
                             modelIdentifier=self.description.coSimulation.modelIdentifier, instanceName=name)
        self.asked: list[float] = []   # the instants the FMU asked to return early at
        callback = None
        if answer_early_return is not None:
            def intermediate_update(env, time, set_requested, get_allowed, finished, can_return, requested, when):
                self.asked.append(time)
                requested[0] = answer_early_return
            callback = intermediate_update
        self.fmu.instantiate(loggingOn=True, eventModeUsed=event_mode, earlyReturnAllowed=early_return,
                             logMessage=self._log, intermediateUpdate=callback)
        self.fmu.enterInitializationMode(startTime=0.0)
        if parameters:
            self.set(parameters)
        self.fmu.exitInitializationMode()
        self.discrete = None   # what fmi3UpdateDiscreteStates returned last (event mode)
        if event_mode:
            self.discrete = self.fmu.updateDiscreteStates()
            self.fmu.enterStepMode()
        self.t = 0.0
        self.returns: list[tuple] = []   # (event handling needed, early return, last successful time) per step

    def _log(self, environment, status, category, message):
        self.messages.append(message.decode())

    def set(self, values: dict):
        self.fmu.setFloat64([self.refs[k] for k in values], [float(v) for v in values.values()])

    def get(self, names) -> list[float]:
        return self.fmu.getFloat64([self.refs[n] for n in names])

    def step(self, h):
        event, _, early, last = self.fmu.doStep(self.t, h)
        self.returns.append((event, early, last))
        self.t = last if early else self.t + h

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def replay(fmu, steps, inputs: dict, outputs) -> np.ndarray:
    rows = []
    try:
        for k, h in enumerate(steps):
            fmu.set({port: values[k] for port, values in inputs.items()})
            fmu.step(h)
            rows.append(fmu.get(outputs))
    finally:
        fmu.close()
    return np.array(rows)


def assert_twins(fmi3, fmi2, outputs):
    """Every output at every step the twin's, to the bit: one C core behind both faces."""
    for k, name in enumerate(outputs):
        assert np.array_equal(fmi3[:, k], fmi2[:, k]), name


# ----- the FMUs -------------------------------------------------------------------------------

@pytest.mark.parametrize("kind", KINDS)
def test_fmpy_validates_every_fmi3_fmu(kind, fmi3_fmus):
    assert read_model_description(str(fmi3_fmus[kind])).fmiVersion == "3.0"
    assert validate_fmu(str(fmi3_fmus[kind])) == []


@pytest.mark.parametrize("kind", KINDS)
def test_the_fmi3_description_is_the_fmi2_port_table(kind, fmi3_fmus, native_fmus):
    fmi3, fmi2 = (read_model_description(str(p[kind])) for p in (fmi3_fmus, native_fmus))
    face = lambda v: (v.name, v.valueReference, v.causality, v.variability, v.description, v.unit,  # noqa: E731
                      None if v.start is None else float(v.start))
    ports = [v for v in fmi3.modelVariables if v.causality != "independent"]
    assert [face(v) for v in ports] == [face(v) for v in fmi2.modelVariables]
    assert all(v.type == "Float64" for v in ports)
    (time,) = [v for v in fmi3.modelVariables if v.causality == "independent"]
    assert time.name == "time" and time.valueReference == len(ports)
    structure = lambda md: [(u.variable.name, [d.name for d in u.dependencies]) for u in md.outputs]  # noqa: E731
    assert structure(fmi3) == structure(fmi2)
    assert {u.name: str(u.baseUnit) for u in fmi3.unitDefinitions} == {u.name: str(u.baseUnit)
                                                                      for u in fmi2.unitDefinitions}
    cs = fmi3.coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate and cs.canHandleVariableCommunicationStepSize   # fmpy's names
    events = kind in ("backup_bearing", "amb")   # the bearing's contact onsets, the AMB's time event (t_fail)
    assert cs.hasEventMode == events
    assert (cs.mightReturnEarlyFromDoStep, cs.canReturnEarlyAfterIntermediateUpdate) == (events, events)
    assert fmi3.guid != fmi2.guid   # another build: each binary refuses the other's description
    with zipfile.ZipFile(fmi3_fmus[kind]) as fmu:
        names = set(fmu.namelist())
    assert f"binaries/x86_64-linux/rotordrop_{kind}.so" in names and "sources/buildDescription.xml" in names
    listed = fmi3.buildConfigurations[0].sourceFileSets[0].sourceFiles
    assert "fmi3_face.c" in listed and all(f"sources/{name}" in names for name in listed)


# ----- replays: the FMI 3.0 FMU against its FMI 2.0 twin ---------------------------------------

def fmi2_replay(path, name, steps, inputs, outputs, parameters):
    return replay(LoggedFmu(path, name, parameters, logging=False), steps, inputs, outputs)


@pytest.mark.parametrize("mu", [0.0, 0.15], ids=["no_friction", "friction"])
@pytest.mark.parametrize("early_return", [False, True], ids=["plain", "early_return_declined"])
def test_the_fmi3_bearing_replays_its_fmi2_twin(mu, early_return, fmi3_fmus, native_fmus):
    # early_return_declined: allowed at instantiation, but the host's intermediate-update
    # callback declines at each onset, so every step ends where it was asked to
    steps, inputs = journal_sequence()
    parameters = {"friction_coefficient": mu}
    fmi2 = fmi2_replay(native_fmus["backup_bearing"], "fmi2", steps, inputs, BEARING_OUTPUTS, parameters)
    fmu = Fmu3(fmi3_fmus["backup_bearing"], "fmi3", parameters, early_return=early_return,
               answer_early_return=False if early_return else None)
    fmi3 = replay(fmu, steps, inputs, BEARING_OUTPUTS)
    assert np.max(fmi2[:, BEARING_OUTPUTS.index("normal_force")]) > 100.0, "the replay must hold a rub"
    assert_twins(fmi3, fmi2, BEARING_OUTPUTS)
    assert bool(fmu.asked) == early_return   # the onset was offered, and declined
    assert not any(early for _, early, _ in fmu.returns)


@pytest.mark.parametrize("decay, k_neg", [(0.0, 0.0), (2e-3, 5e4)], ids=["baseline", "decay_negative_stiffness"])
def test_the_fmi3_amb_replays_its_fmi2_twin(decay, k_neg, fmi3_fmus, native_fmus):
    steps, journal = journal_sequence(400)
    inputs = {f"rotor.{axis}": journal[f"journal.{axis}"] for axis in ("x", "y", "vx", "vy", "ax", "ay")}
    parameters = {"t_fail": float(np.sum(steps[:150])), "decay_time": decay, "negative_stiffness": k_neg}
    fmi2 = fmi2_replay(native_fmus["amb"], "fmi2", steps, inputs, AMB_OUTPUTS, parameters)
    fmi3 = replay(Fmu3(fmi3_fmus["amb"], "fmi3", parameters), steps, inputs, AMB_OUTPUTS)
    assert_twins(fmi3, fmi2, AMB_OUTPUTS)
    assert fmi3[-1, AMB_OUTPUTS.index("next_event_time")] == 1e300   # t_fail passed, as for FMI 2.0 hosts


def test_the_fmi3_rotor_replays_its_fmi2_twin(fmi3_fmus, native_fmus):
    rng = np.random.default_rng(3)   # tests/test_native_rotor.py's open-loop replay
    steps = rng.uniform(2e-6, 1.2e-5, 400)
    forces = np.column_stack([rng.normal(0.0, 40.0, (400, 8)), rng.normal(0.0, 0.05, (400, 2))])
    inputs = {port: forces[:, k] for k, port in enumerate(ROTOR_INPUTS)}
    parameters = {"unbalance": 1e-5, "unbalance_phase": 0.3, "side_load_x": 4.0, "windage": 1e-4,
                  "t_fail": 1.00005e-3}
    fmi2 = fmi2_replay(native_fmus["rotor"], "fmi2", steps, inputs, ROTOR_OUTPUTS, parameters)
    fmi3 = replay(Fmu3(fmi3_fmus["rotor"], "fmi3", parameters), steps, inputs, ROTOR_OUTPUTS)
    assert fmi2[-1, ROTOR_OUTPUTS.index("spin")] < 1047.2 - 1e-3   # it spun down after t_fail
    assert_twins(fmi3, fmi2, ROTOR_OUTPUTS)


# ----- the AMB's failure instant: a time event -----------------------------------------------

def test_the_amb_announces_t_fail_as_a_time_event_and_a_host_steps_onto_it(fmi3_fmus, native_fmus):
    # a host in event mode, on a grid of 1 ms that t_fail is not on, clips its step to the
    # nextEventTime fmi3UpdateDiscreteStates gave and enters event mode there: it lands on
    # the failure with no rollback (no FMU state set back), and the values are the FMI 2.0
    # twin's, stepped the same way by its next_event_time output, to the bit
    t_fail, h, n_steps = 0.01234, 1e-3, 20
    steps, journal = journal_sequence(n_steps)
    inputs = {f"rotor.{axis}": journal[f"journal.{axis}"] for axis in ("x", "y", "vx", "vy", "ax", "ay")}
    fmu = Fmu3(fmi3_fmus["amb"], "time_event", {"t_fail": t_fail}, event_mode=True)
    fmi2 = LoggedFmu(native_fmus["amb"], "fmi2", {"t_fail": t_fail}, logging=False)
    announced = [fmu.discrete[4:]]   # (nextEventTimeDefined, nextEventTime) at each event mode
    fmi2.t, rows3, rows2, landed = 0.0, [], [], []
    try:
        for k in range(n_steps):
            defined, next_event = announced[-1]
            end = min(fmu.t + h, next_event) if defined else fmu.t + h
            for instance, rows in ((fmu, rows3), (fmi2, rows2)):
                instance.set({port: values[k] for port, values in inputs.items()})
                instance.step(end - instance.t)
                rows.append(instance.get(AMB_OUTPUTS))
            if defined and end == next_event:
                landed.append(fmu.t)
            if (defined and end == next_event) or k == 3:   # the time event, or an event mode on the grid
                fmu.fmu.enterEventMode()
                fmu.discrete = fmu.fmu.updateDiscreteStates()
                fmu.fmu.enterStepMode()
                announced.append(fmu.discrete[4:])
    finally:
        fmu.close()
        fmi2.close()
    assert announced[0] == (True, t_fail) and announced[1] == (True, t_fail)   # before: t_fail, exactly
    assert landed == [pytest.approx(t_fail, abs=1e-15)] and announced[2:] == [(False, 0.0)]   # after: none
    assert not any(early for _, early, _ in fmu.returns)   # no step ended otherwise than asked
    events = [k for k, (event, _, _) in enumerate(fmu.returns) if event]
    assert events == [12]   # the step ending on t_fail asks for event handling there (FMI 3.0), no other
    assert np.array_equal(np.array(rows3), np.array(rows2))   # the FMI 2.0 twin's values, to the bit
    next_event_output = np.array(rows3)[:, AMB_OUTPUTS.index("next_event_time")]
    assert np.all(next_event_output[:12] == t_fail) and np.all(next_event_output[12:] == 1e300)   # 13th step: on t_fail


def test_the_rotor_without_event_mode_refuses_event_mode_used(fmi3_fmus):
    # FMI 3.0: eventModeUsed may only be true where hasEventMode is; else the FMU refuses
    fmu = Fmu3.__new__(Fmu3)
    with pytest.raises(Exception, match="Failed to instantiate"):
        Fmu3.__init__(fmu, fmi3_fmus["rotor"], "event_mode", event_mode=True)
    assert "has no event mode" in fmu.messages[-1]


def test_the_bearing_announces_no_time_event(fmi3_fmus):
    # its contact onsets are state events (early return), not scheduled instants; the
    # rotor, which splits its own step at t_fail, has no event mode at all (above)
    fmu = Fmu3(fmi3_fmus["backup_bearing"], "no_time_event", event_mode=True)
    try:
        assert not fmu.discrete[4]
    finally:
        fmu.close()


@pytest.mark.parametrize("kind, name, span", NEGATIVE)
def test_a_negative_parameter_is_refused_at_fmi3_initialisation_naming_it(kind, name, span, fmi3_fmus):
    messages = refusal(Fmu3, fmi3_fmus[kind], kind, name)
    assert messages[-1].endswith(f"initialisation failed: {name} = -1 is outside its physical range {span}")
    variables = {v.name: v for v in read_model_description(str(fmi3_fmus[kind])).modelVariables}
    assert float(variables[name].min) >= 0.0   # the range, as FMI 3.0's min


# ----- FMU state ------------------------------------------------------------------------------

def test_fmi3_state_rewinds_and_serialises_bit_identically(fmi3_fmus):
    steps, inputs = journal_sequence()
    fmu = Fmu3(fmi3_fmus["backup_bearing"], "state", {"friction_coefficient": 0.15})
    fresh = Fmu3(fmi3_fmus["backup_bearing"], "fresh")   # default parameters: the state brings its own
    amb = Fmu3(fmi3_fmus["amb"], "amb")
    try:
        drive(fmu, steps, inputs, 0, 700)   # well into the rub
        t = fmu.t
        state = fmu.fmu.getFMUState()
        serialised = fmu.fmu.serializeFMUState(state)
        first = drive(fmu, steps, inputs, 700, 200)
        fmu.fmu.setFMUState(state)
        fmu.t = t
        again = drive(fmu, steps, inputs, 700, 200)
        fmu.fmu.freeFMUState(state)
        restored = fresh.fmu.deserializeFMUState(serialised)
        fresh.fmu.setFMUState(restored)
        fresh.fmu.freeFMUState(restored)
        fresh.t = t
        elsewhere = drive(fresh, steps, inputs, 700, 200)
        assert np.max(first[:, BEARING_OUTPUTS.index("normal_force")]) > 50.0   # in the rub
        assert np.array_equal(first, again) and np.array_equal(first, elsewhere)
        with pytest.raises(Exception):
            amb.fmu.deserializeFMUState(serialised)
        assert "state of another build" in amb.messages[-1]
    finally:
        for instance in (fmu, fresh, amb):
            instance.close()


def test_the_fmi3_binary_refuses_the_fmi2_token(fmi3_fmus, native_fmus):
    path = fmi3_fmus["backup_bearing"]
    fmu = FMU3Slave(guid=read_model_description(str(native_fmus["backup_bearing"])).guid,
                    unzipDirectory=extract(str(path)), modelIdentifier="rotordrop_backup_bearing", instanceName="x")
    messages = []
    with pytest.raises(Exception, match="Failed to instantiate"):
        fmu.instantiate(logMessage=lambda env, status, category, message: messages.append(message.decode()))
    assert "does not match this binary" in messages[-1]


# ----- early return at a contact onset ---------------------------------------------------------

FALL_SPEED = 0.05   # m/s: the journal falls straight down from the centre, predicted exactly in a step
ONSET_TOLERANCE = ONSET_INDICATORS["backup_bearing"][2]   # m, how far past the onset a step may end


@pytest.mark.parametrize("event_mode", [False, True], ids=["step_mode", "event_mode"])
def test_the_bearing_returns_early_at_the_contact_onset(event_mode, fmi3_fmus):
    h, t_end = 1e-4, 6e-3   # the journal reaches the race after about 5 ms
    fmu = Fmu3(fmi3_fmus["backup_bearing"], "onset", early_return=True, event_mode=event_mode)
    onsets = []
    try:
        while fmu.t < t_end - 1e-12:
            start, end = fmu.t, (np.floor(fmu.t / h + 1e-6) + 1) * h   # on to the host's grid
            fmu.set({"journal.y": -FALL_SPEED * start, "journal.vy": -FALL_SPEED, "journal.spin": 500.0})
            gap_before = fmu.get(["gap"])[0]
            fmu.step(end - start)
            event, early, last = fmu.returns[-1]
            if not early:
                continue
            onsets.append(last)
            assert start < last < end and gap_before > 0.0
            assert event == event_mode   # with event mode, the host is told to handle it
            fmu.set({"journal.y": -FALL_SPEED * last})
            assert -ONSET_TOLERANCE <= fmu.get(["gap"])[0] <= -ONSET_TOLERANCE / 2   # just past the onset
            if event_mode:
                fmu.fmu.enterEventMode()
                fmu.fmu.updateDiscreteStates()
                fmu.fmu.enterStepMode()
        assert len(onsets) == 1 and fmu.get(["normal_force"])[0] > 0.0   # one onset, then in contact
        assert any("returned early at the onset" in m for m in fmu.messages)
    finally:
        fmu.close()


def test_without_early_return_allowed_the_step_crosses_the_onset(fmi3_fmus):
    h = 1e-4
    fmu = Fmu3(fmi3_fmus["backup_bearing"], "no_early")
    try:
        for k in range(60):
            fmu.set({"journal.y": -FALL_SPEED * k * h, "journal.vy": -FALL_SPEED, "journal.spin": 500.0})
            fmu.step(h)
            if fmu.get(["min_gap"])[0] < -ONSET_TOLERANCE:
                break
        assert not any(early for _, early, _ in fmu.returns) and fmu.get(["min_gap"])[0] < -ONSET_TOLERANCE
        assert fmu.t == pytest.approx((k + 1) * h)   # the step that crossed the onset ended where asked
    finally:
        fmu.close()


def test_fmpy_compile_builds_a_working_fmi3_binary_from_the_build_description(fmi3_fmus, tmp_path):
    # the sources as sources/buildDescription.xml lists them (FMI 3.0 has no <SourceFiles>)
    source_only = compile_from_sources(fmi3_fmus["backup_bearing"], tmp_path)
    steps, inputs = journal_sequence(400)
    shipped = replay(Fmu3(fmi3_fmus["backup_bearing"], "shipped"), steps, inputs, BEARING_OUTPUTS)
    compiled = replay(Fmu3(source_only, "compiled"), steps, inputs, BEARING_OUTPUTS)
    np.testing.assert_allclose(compiled, shipped, rtol=1e-12, atol=1e-18)
