"""Closed loop: the drop system with native bearings and AMBs and the Python rotor
against the all-Python system, on the default drop and a friction drop.  D_val,a and the
peak mount forces agree within 0.1 %.  And the mixed system as a user gets it:
``rotordrop build-fmus --native`` (now with the native rotor too) then ``rotordrop
simulate --system DIR/drop.ssp``.  The native rotor is held to the Python one in
tests/test_native_rotor.py."""
from __future__ import annotations

import numpy as np
import pytest

from rotordrop.analysis.severity import severity_indicators
from rotordrop.model_file import ModelSpec
from rotordrop.simulation import result_to_record, simulate

TOLERANCE = 1e-3   # 0.1 %
CASES = {"default": ModelSpec(), "friction": ModelSpec().with_effect("contact_friction", {"mu": 0.15})}


def summary(result, rig) -> dict:
    severity = severity_indicators(result_to_record(result), rig, denoise=False)
    out = {f"D_val_a {p}": severity["planes"][p]["D_val_a"] for p in "AB"}
    for plane, (fx, fy) in result.mount_forces.items():
        out[f"peak mount force {plane}"] = float(np.max(np.hypot(fx, fy)))
    return out


@pytest.fixture(scope="module")
def mixed_fmus(fmu_paths, native_fmus):
    return {**native_fmus, "rotor": fmu_paths["rotor"]}   # the Python rotor: bearings and AMBs alone compared


@pytest.fixture(scope="module")
def native_default(mixed_fmus):
    return simulate(CASES["default"], fmu_paths=mixed_fmus)


@pytest.mark.parametrize("case", list(CASES))
def test_native_bearings_and_ambs_give_the_python_drop(case, mixed_fmus, fmu_paths, native_default, reference_rig):
    model = CASES[case]
    python = simulate(model, fmu_paths=fmu_paths)
    native = native_default if case == "default" else simulate(model, fmu_paths=mixed_fmus)
    expected, got = summary(python, reference_rig), summary(native, reference_rig)
    assert got["peak mount force A"] > 100.0   # the drop has its impacts
    for key, value in expected.items():
        assert got[key] == pytest.approx(value, rel=TOLERANCE), (key, got, expected)


def test_build_fmus_native_writes_the_native_system_and_simulate_runs_it(tmp_path, native_fmus, reference_rig):
    from fmpy import read_model_description

    from rotordrop.cli import main
    from rotordrop.records import read_record
    out = tmp_path / "build"
    assert main(["build-fmus", "--native", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["amb.fmu", "backup_bearing.fmu", "drop.ssp", "rotor.fmu"]
    for kind in ("rotor", "backup_bearing", "amb"):
        assert read_model_description(str(out / f"{kind}.fmu")).generationTool.startswith("rotordrop fmus/native")
    record_path = tmp_path / "native.toml"
    assert main(["simulate", "--system", str(out / "drop.ssp"), "--out", str(record_path)]) == 0
    # the SSP holds the default drop: the same drop as the all-native FMUs give it
    severity = severity_indicators(read_record(record_path), reference_rig, denoise=False)
    expected = summary(simulate(CASES["default"], fmu_paths=native_fmus), reference_rig)
    for plane in "AB":
        assert severity["planes"][plane]["D_val_a"] == pytest.approx(expected[f"D_val_a {plane}"], rel=1e-6)


@pytest.mark.parametrize("system", ["mixed", "all-native"])
def test_libcosim_runs_the_native_ssp_and_matches_our_jacobi_master(system, mixed_fmus, native_fmus, tmp_path):
    # as tests/test_other_tools.py does for the Python FMUs: the same file, the same FMUs,
    # the same exchange; bit-identical step for step.  All-native: a C++ host running
    # three compiled FMUs, no Python FMU in the loop
    from orchestrator.ssp import read_ssp, write_ssp
    from rotordrop.rig import Scenario
    from rotordrop.simulation.assembly import drop_system
    from tests.test_other_tools import COMPARED, STEP, run_libcosim, run_ours
    scenario = Scenario(1047.2, 0.005, 0.015)
    steps = round(scenario.t_end / STEP)
    fmus = mixed_fmus if system == "mixed" else native_fmus
    ssp = write_ssp(drop_system(ModelSpec(), fmus, scenario), tmp_path / f"{system}.ssp", step_size=STEP)
    cosim = run_libcosim(ssp, steps, tmp_path)
    times, ours = run_ours(read_ssp(ssp, extract_dir=tmp_path / "ours"), scenario.t_end, COMPARED)
    assert np.max(ours[("bearing_A", "force.y")]) > 100.0, "the scenario must contain an impact"
    differing = [key for key, values in ours.items()
                 if not np.array_equal(np.array(cosim["series"][f"{key[0]}|{key[1]}"]["value"]), values)]
    assert not differing, differing
