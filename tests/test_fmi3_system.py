"""The orchestrator hosting FMI 3.0 FMUs, alone or mixed with FMI 2.0 ones: the default
drop with all three native FMUs as FMI 3.0 is the FMI 2.0 drop (to round-off without
early return; within the master's accuracy with it, and then with no rollback to an
onset); the fixed-step masters step both versions to the bit; the compiled master loop
runs them (tests/test_compiled_master_fmi3.py holds it to the Python master's bits);
``build-fmus --native --fmi 3`` writes an SSP that ``simulate --system`` runs."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from orchestrator.run import run_system
from rotordrop.analysis.severity import severity_indicators
from rotordrop.model_file import ModelSpec
from rotordrop.simulation import result_to_record, simulate
from rotordrop.simulation.assembly import drop_system

ROUND_OFF = 1e-9        # relative: one C core behind both faces
MASTER_ACCURACY = 1e-3  # relative: two ways of landing on onsets, each within the master's error
ONSET_TOLERANCE = 2e-8  # m, the adaptive master's onset_tolerance


def d_val(result, rig) -> dict[str, float]:
    planes = severity_indicators(result_to_record(result), rig, denoise=False)["planes"]
    return {plane: planes[plane]["D_val_a"] for plane in "AB"}


@pytest.fixture(scope="module")
def fmi2_drop(native_fmus):
    return simulate(ModelSpec(), fmu_paths=native_fmus)


def test_the_all_fmi3_drop_without_early_return_is_the_fmi2_drop(fmi3_fmus, fmi2_drop, reference_rig):
    # through the compiled loop, both: the same steps and every recorded value to the bit
    # (one C core behind both faces; the AMBs, stepped onto t_fail by the master, never
    # return early, and the bearings, early return declined, never do)
    fmi3 = simulate(ModelSpec(), fmu_paths=fmi3_fmus, early_return=False)
    assert fmi3.statistics["master_loop"] == fmi2_drop.statistics["master_loop"] == "compiled"
    expected, got = d_val(fmi2_drop, reference_rig), d_val(fmi3, reference_rig)
    for plane in "AB":
        assert got[plane] == pytest.approx(expected[plane], rel=ROUND_OFF)
        assert all(np.array_equal(a, b) for a, b in zip(fmi3.positions[plane], fmi2_drop.positions[plane]))
    for count in ("accepted", "rejected", "rejected_at_onset", "fmu_steps"):
        assert fmi3.statistics[count] == fmi2_drop.statistics[count], count
    assert np.array_equal(fmi3.step_times, fmi2_drop.step_times)
    for key, values in fmi2_drop.step_values.items():
        assert np.array_equal(fmi3.step_values[key], values), key
    assert fmi2_drop.statistics["rejected_at_onset"] > 0   # the FMI 2.0 master lands on onsets by rollback


def landed_on_every_onset(result) -> int:
    """Assert that no accepted step stepped over a contact onset; the number of onsets."""
    count = 0
    for plane in "AB":
        gap = result.step_values[(f"bearing_{plane}", "gap")]
        onsets = np.flatnonzero((gap[:-1] > 0) & (gap[1:] <= 0))
        assert np.all(-gap[onsets + 1] <= ONSET_TOLERANCE + 1e-15)
        count += len(onsets)
    return count


def test_with_early_return_the_master_lands_on_onsets_without_a_rollback(fmi3_fmus, fmi2_drop, reference_rig):
    fmi3 = simulate(ModelSpec(), fmu_paths=fmi3_fmus)
    stats = fmi3.statistics
    assert stats["early_returns"] > 0 and stats["rejected_at_onset"] == 0
    assert stats["rejected"] < fmi2_drop.statistics["rejected"]
    assert landed_on_every_onset(fmi3) >= 10
    expected, got = d_val(fmi2_drop, reference_rig), d_val(fmi3, reference_rig)
    for plane in "AB":
        assert got[plane] == pytest.approx(expected[plane], rel=MASTER_ACCURACY)
        assert got[plane] != expected[plane]   # really another run: the steps differ


def test_a_mixed_system_fmi3_bearings_fmi2_rotor_and_ambs(fmi3_fmus, native_fmus, fmi2_drop, reference_rig):
    mixed = {**native_fmus, "backup_bearing": fmi3_fmus["backup_bearing"]}
    result = simulate(ModelSpec(), fmu_paths=mixed)
    assert result.statistics["early_returns"] > 0 and result.statistics["rejected_at_onset"] == 0
    assert result.statistics["master_loop"] == "compiled"   # any mix of versions
    landed_on_every_onset(result)
    expected, got = d_val(fmi2_drop, reference_rig), d_val(result, reference_rig)
    for plane in "AB":
        assert got[plane] == pytest.approx(expected[plane], rel=MASTER_ACCURACY)


PROBES = {"rotor": ["sensor_A.x", "sensor_A.y", "spin"], "bearing_A": ["force.y", "gap"], "amb_A": ["force.y"]}


@pytest.mark.parametrize("master", ["gauss-seidel", "jacobi"])
def test_the_fixed_step_masters_step_both_versions_to_the_bit(master, fmi3_fmus, native_fmus):
    # through the AMB failure (50 ms) into the first impacts
    runs = [run_system(replace(drop_system(ModelSpec(), paths), stop_time=0.062), PROBES, master=master,
                       compiled=False, step_size=2e-5) for paths in (native_fmus, fmi3_fmus)]
    fmi2, fmi3 = runs
    assert np.array_equal(fmi2.times, fmi3.times)
    assert np.min(fmi2.columns[("bearing_A", "gap")]) < 0.0   # contact reached
    for key, values in fmi2.columns.items():
        assert np.array_equal(values, fmi3.columns[key]), key
    assert fmi3.statistics["early_returns"] == 0


def test_compiled_true_runs_fmi3(fmi3_fmus):
    system = replace(drop_system(ModelSpec(), fmi3_fmus), stop_time=0.001)
    assert run_system(system, PROBES, compiled=True).statistics["master_loop"] == "compiled"


def test_build_fmus_fmi3_writes_an_ssp_that_simulate_runs(tmp_path, fmi2_drop, reference_rig):
    from fmpy import read_model_description

    from orchestrator.ssp import read_ssp
    from rotordrop.cli import main
    from rotordrop.records import read_record
    out = tmp_path / "build"
    assert main(["build-fmus", "--native", "--fmi", "3", "--out", str(out)]) == 0
    for kind in ("rotor", "backup_bearing", "amb"):
        assert read_model_description(str(out / f"{kind}.fmu")).fmiVersion == "3.0"
    system = read_ssp(out / "drop.ssp", tmp_path / "unpacked")
    assert {read_model_description(str(p)).fmiVersion for p in system.fmu_paths.values()} == {"3.0"}
    record = tmp_path / "fmi3.toml"
    assert main(["simulate", "--system", str(out / "drop.ssp"), "--out", str(record)]) == 0
    planes = severity_indicators(read_record(record), reference_rig, denoise=False)["planes"]
    expected = d_val(fmi2_drop, reference_rig)   # the SSP holds the default drop
    for plane in "AB":
        assert planes[plane]["D_val_a"] == pytest.approx(expected[plane], rel=MASTER_ACCURACY)


def test_build_fmus_fmi3_without_native_is_refused(tmp_path, capsys):
    from rotordrop.cli import main
    assert main(["build-fmus", "--fmi", "3", "--out", str(tmp_path / "x")]) == 2
    error = capsys.readouterr().err
    assert "--fmi 3" in error and "--native" in error and len(error.strip().splitlines()) == 1
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("answer, message", [
    ((True, False, False, False, False, 0.0), "did not end in 100 fmi3UpdateDiscreteStates calls"),
    ((False, True, False, False, False, 0.0), "the FMU asked to terminate the simulation at t = 0 s"),
])
def test_an_event_iteration_that_does_not_end_is_refused_naming_the_fmu(answer, message, fmi3_fmus, monkeypatch):
    # the host's event iteration (orchestrator/fmi3.py) is bounded, and a request to
    # terminate stops the run, each with the component and the instant named
    from orchestrator.fmi import FmuError
    from orchestrator.fmi3 import Fmi3Instance
    monkeypatch.setattr(Fmi3Instance, "update_discrete_states", lambda self: answer)
    system = replace(drop_system(ModelSpec(), fmi3_fmus), stop_time=0.001)
    with pytest.raises(FmuError, match=rf"^(bearing|amb)_[AB]: .*{message}"):
        run_system(system, PROBES, compiled=False)
