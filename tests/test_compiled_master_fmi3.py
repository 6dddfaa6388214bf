"""The compiled master loop (orchestrator/native_master) hosting FMI 3.0 native FMUs,
alone and mixed with FMI 2.0 ones, against the Python masters, as tests/
test_compiled_master.py holds it for FMI 2.0: the same steps (accepted, rejected, at
onsets, early returns, FMU steps) at the same instants, and the same trajectories.  With
early return, the bearing ends its step at each contact onset inside the compiled loop
(the adaptive master's sweep) and nothing is rolled back to it; without, the loop lands on
onsets by rollback through the FMI 3.0 state functions."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from orchestrator.fmi import FmuError
from orchestrator.fmi3 import Fmi3Instance
from orchestrator.masters import base as masters_base
from orchestrator.run import run_system
from rotordrop.model_file import ModelSpec
from rotordrop.rig import Scenario
from rotordrop.simulation import simulate
from tests.helpers.point_mass_fmu import build_point_mass_fmu
from tests.test_compiled_master import DROP, PROBES, STEP_COUNTS, mass_on_bearings

COUNTS = (*STEP_COUNTS, "early_returns")


def same_run(compiled, python):
    """The two runs took the same steps and computed the same values, to the bit."""
    assert compiled.statistics["master_loop"] == "compiled" and python.statistics["master_loop"] == "python"
    assert {k: compiled.statistics[k] for k in COUNTS} == {k: python.statistics[k] for k in COUNTS}
    assert np.array_equal(compiled.step_times, python.step_times)
    for key, reference in python.step_values.items():
        assert np.array_equal(compiled.step_values[key], reference), key


def pair(model, scenario=DROP, **options):
    compiled, python = (simulate(model, scenario, compiled=flag, **options) for flag in (True, False))
    same_run(compiled, python)
    return compiled


def test_the_fmi3_drop_with_early_return_is_the_python_masters_to_the_bit(fmi3_fmus):
    compiled = pair(ModelSpec(), fmu_paths=fmi3_fmus)
    stats = compiled.statistics
    assert stats["early_returns"] > 0 and stats["rejected_at_onset"] == 0   # onsets landed on, no rollback
    before = compiled.step_times < DROP.t_fail + 1e-12
    assert abs(compiled.step_times[before][-1] - DROP.t_fail) <= 1e-15   # a step ends on the AMBs' time event
    assert np.min(compiled.step_values[("bearing_A", "gap")]) < 0   # the journal reaches the race


OFF_GRID = replace(DROP, t_fail=0.0050123, t_end=0.03)   # t_fail not on the drop's 25 us steps


def same_steps(run, reference):
    assert np.array_equal(run.step_times, reference.step_times)
    for key, values in reference.step_values.items():
        assert np.array_equal(run.step_values[key], values), key


def test_blind_to_next_event_time_the_fmi3_amb_s_time_event_ends_a_step_on_t_fail(fmi3_fmus, native_fmus,
                                                                                 monkeypatch):
    # the masters blind to the AMBs' next_event_time output, early return declined: the
    # FMI 3.0 AMBs' nextEventTime (event mode, fmi3UpdateDiscreteStates) still ends a step
    # on t_fail, in the compiled loop as in Python, and the run is the one the output
    # gives, to the bit.  FMI 2.0 AMBs have no other way to announce it: blind, the
    # master steps across t_fail
    seen = pair(ModelSpec(), OFF_GRID, fmu_paths=fmi3_fmus, early_return=False)
    monkeypatch.setattr(masters_base, "EVENT_TIME", "no_such_output")
    blind = pair(ModelSpec(), OFF_GRID, fmu_paths=fmi3_fmus, early_return=False)
    same_steps(blind, seen)
    assert np.min(np.abs(blind.step_times - OFF_GRID.t_fail)) <= 1e-15
    fmi2 = simulate(ModelSpec(), OFF_GRID, fmu_paths=native_fmus)
    assert np.min(np.abs(fmi2.step_times - OFF_GRID.t_fail)) > 1e-9


def test_blind_and_without_event_mode_the_fmi3_amb_returns_early_onto_t_fail(fmi3_fmus, monkeypatch):
    # neither the output nor event mode: a step that would pass t_fail is ended on it by
    # the AMB itself (early return, the adaptive master's sweep), in both loops, to the
    # same run as the output's
    seen = pair(ModelSpec(), OFF_GRID, fmu_paths=fmi3_fmus)
    instantiated = Fmi3Instance.__init__

    def without_event_mode(self, *args):
        instantiated(self, *args)
        self.uses_event_mode = False
    monkeypatch.setattr(Fmi3Instance, "__init__", without_event_mode)
    monkeypatch.setattr(masters_base, "EVENT_TIME", "no_such_output")
    blind = pair(ModelSpec(), OFF_GRID, fmu_paths=fmi3_fmus)
    same_steps(blind, seen)
    assert blind.statistics["early_returns"] > seen.statistics["early_returns"]   # the AMB's, at t_fail


def test_the_fmi3_drop_without_early_return_rolls_back_as_the_python_master(fmi3_fmus):
    compiled = pair(ModelSpec(), fmu_paths=fmi3_fmus, early_return=False)
    assert compiled.statistics["rejected_at_onset"] > 0 and compiled.statistics["early_returns"] == 0


def test_a_mixed_friction_drop_with_dense_output_is_the_python_masters(fmi3_fmus, native_fmus):
    # FMI 3.0 bearings (early return), FMI 2.0 rotor and AMBs, dense output of the rotor
    mixed = {**native_fmus, "backup_bearing": fmi3_fmus["backup_bearing"]}
    model = ModelSpec().with_effect("contact_friction", {"mu": 0.15})
    compiled = pair(model, fmu_paths=mixed, output_interval=1e-4)
    assert compiled.statistics["early_returns"] > 0
    for plane in "AB":
        assert len(compiled.positions[plane][1]) > len(compiled.step_times) / 10   # dense points recorded


@pytest.mark.parametrize("master, options", [("gauss-seidel", {"step_size": 2e-5}),
                                             ("jacobi", {"step_size": 1e-5, "output_interval": 3e-5})])
def test_the_fixed_step_masters_on_fmi3_are_the_python_masters(master, options, fmi3_fmus):
    short = Scenario(speed0=1047.2, t_fail=0.005, t_end=0.012)
    compiled = pair(ModelSpec(), short, fmu_paths=fmi3_fmus, master=master, **options)
    assert compiled.statistics["early_returns"] == 0   # these masters decline early return


@pytest.fixture(scope="module")
def mass_on_fmi3(fmi3_fmus, tmp_path_factory):
    """tests/test_compiled_master.py's point mass (an FMI 2.0 C FMU) on the FMI 3.0 bearing and AMB."""
    fmus = {"point_mass": build_point_mass_fmu(tmp_path_factory.mktemp("point_mass")),
            "backup_bearing": fmi3_fmus["backup_bearing"], "amb": fmi3_fmus["amb"]}
    return mass_on_bearings(fmus)


def test_a_mass_on_fmi3_bearings_runs_the_same_in_both_loops(mass_on_fmi3):
    compiled, python = (run_system(mass_on_fmi3, PROBES, "adaptive", compiled=flag, max_step=1e-4)
                        for flag in (True, False))
    assert compiled.statistics["master_loop"] == "compiled" and compiled.statistics["early_returns"] > 0
    assert {k: compiled.statistics[k] for k in COUNTS} == {k: python.statistics[k] for k in COUNTS}
    assert np.array_equal(compiled.times, python.times)
    for key, values in python.columns.items():
        assert np.array_equal(compiled.columns[key], values), key


def test_a_failing_fmi3_fmu_is_reported_in_the_python_masters_words(mass_on_fmi3):
    # a tolerance no step size can meet: the bearing's first step fails (fmi3Error)
    components = [replace(c, parameters={**c.parameters, "relative_tolerance": 1e-300}) if c.name == "bearing" else c
                  for c in mass_on_fmi3.components]
    system, messages = replace(mass_on_fmi3, components=components), []
    for flag in (True, False):
        with pytest.raises(FmuError) as caught:
            run_system(system, PROBES, "adaptive", compiled=flag, max_step=1e-4)
        messages.append(str(caught.value))
    assert messages[0] == messages[1]
    assert messages[0].startswith("bearing: fmi3DoStep failed at t = 0 s: fmi3DoStep failed with status 3")
