"""Never silently wrong (issue 32 item 2): physical ranges.

A drop out of its physical range (speed0 <= 0, t_fail outside (0, t_end), a sampling rate
<= 0, a parameter out of range) is exit 2 with one line in simulate, predict, sweep and
campaign *, a ValueError naming the argument in the Python API, and the Python FMUs refuse
an out-of-range parameter at initialisation.  Every refusal happens before a simulation
starts (tests/test_strict_inputs.py has the strict keys)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from tests.helpers.strict_files import (CALIBRATION, CAMPAIGN, baseline_model, campaign_file, copy_record,
                                        refused, rig_file, set_line)


# ----- 2. physical ranges at the command line ---------------------------------------------------
@pytest.mark.parametrize("options, fragment", [
    (["--speed0", "-5"], "speed0 = -5.0"),
    (["--speed0", "0"], "speed0 = 0.0"),
    (["--t-fail", "0"], "t_fail = 0.0"),
    (["--t-fail", "0.5"], "t_end = 0.45"),
    (["--t-end", "0.01"], "t_end = 0.01"),
    (["--rate", "0"], "--rate"),
    (["--rate", "-20000"], "--rate"),
    (["--effect", "contact_friction:mu=-0.1"], "outside"),
])
def test_simulate_refuses_a_drop_out_of_range(tmp_path, capsys, options, fragment):
    out = tmp_path / "drop.toml"
    refused(capsys, ["simulate", *options, "--out", out], fragment)
    assert not out.exists() and not (tmp_path / "drop.csv").exists()


@pytest.mark.parametrize("change, fragment", [
    (("inner_mass = 0.12", "inner_mass = -0.12"), "[backup_bearing_model].inner_mass must be positive"),
    (("contact_stiffness = 2.0e7", "contact_stiffness = 0.0"), "contact_stiffness must be positive"),
    (("contact_damping = 1500.0", "contact_damping = -1.0"), "contact_damping must be non-negative"),
    (("speed0 = 1047.2", "speed0 = -1047.2"), "[scenario].speed0"),
    (("t_fail = 0.05 ", "t_fail = 0.0 "), "[scenario].t_fail"),
    (("rate = 20000.0", "rate = 0.0"), "[measurement].rate must be positive"),
    (("position_noise = 1.0e-6", "position_noise = -1.0e-6"), "position_noise must be non-negative"),
    (("gravity = 9.81", "gravity = -9.81"), "gravity"),
])
def test_a_rig_out_of_range_is_refused(tmp_path, capsys, change, fragment):
    rig = rig_file(tmp_path, *change)
    out = tmp_path / "drop.toml"
    refused(capsys, ["simulate", "--rig", rig, "--out", out], "my_rig.toml", fragment)
    assert not out.exists()


@pytest.mark.parametrize("options, fragment", [
    (["--speed0", "-5"], "speed0 = -5.0"),
    (["--speed0", "0"], "speed0 = 0.0"),
    (["--speed0", "900", "--t-fail", "0"], "t_fail = 0.0"),
    (["--speed0", "900", "--t-fail", "-0.01"], "t_fail = -0.01"),
    (["--speed0", "900", "--t-end", "0.04"], "t_end = 0.04"),
    (["--speed0", "900", "--speeds", "0,800"], "--speeds"),
    (["--speed0", "900", "--set", "rig.contact_stiffness=-2e7"], "contact_stiffness = -20000000.0: must be positive"),
    (["--speed0", "900", "--set", "rig.inner_mass=0"], "inner_mass = 0.0: must be positive"),
    (["--speed0", "900", "--set", "rig.clearance=-1e-4"], "clearance"),
    (["--speed0", "900", "--set", "contact_friction.mu=-0.1"], "outside"),
    (["--speed0", "900", "--set", "contact_friction.mu=0.9"], "outside"),
])
def test_predict_refuses_a_drop_out_of_range(tmp_path, capsys, options, fragment):
    model = baseline_model(tmp_path)
    out = tmp_path / "prediction.json"
    refused(capsys, ["predict", model, *options, "--json", out], fragment)
    assert not out.exists()


@pytest.mark.parametrize("text, fragment", [
    ("[grid]\nspeed0 = [800.0, -5.0]\n", "speed0 = -5.0"),
    ("[grid]\nspeed0 = [0.0]\n", "speed0 = 0.0"),
    ("t_fail = 0.0\n[grid]\nspeed0 = [800.0]\n", "t_fail = 0.0"),
    ("t_end = 0.02\n[grid]\nspeed0 = [800.0]\n", "t_end = 0.02"),
    ("[grid]\ncontact_stiffness = [-1.0e7]\n", "contact_stiffness = -10000000.0: must be positive"),
    ('[grid]\n"contact_friction.mu" = [-0.1]\n', "outside"),
])
def test_sweep_refuses_a_run_out_of_range_before_any_run(tmp_path, capsys, text, fragment):
    path = tmp_path / "sweep.toml"
    path.write_text(f'format = "rotordrop-sweep/1"\n{text}')
    store = tmp_path / "store"
    refused(capsys, ["sweep", path, "--store", store], "sweep.toml", fragment)
    assert not store.exists()


@pytest.mark.parametrize("start, line, fragment", [
    ("speed0 = ", "speed0 = -5.0", "speed0 = -5.0"),
    ("t_fail = ", "t_fail = 0.0", "t_fail = 0.0"),
    ("t_fail = ", "t_fail = 9.0", "t_end = "),
    ("rate = ", "rate = 0.0", "'sampling.rate' must be positive"),
])
@pytest.mark.parametrize("action", ["diagnose", "calibrate", "validate"])
def test_campaign_refuses_a_drop_out_of_range(tmp_path, capsys, action, start, line, fragment):
    campaign = campaign_file(tmp_path)
    set_line(tmp_path / "C02.toml", start, line)
    model = baseline_model(tmp_path)
    (tmp_path / "fitted.calibration.json").write_text(json.dumps(CALIBRATION))
    before = sorted(p.name for p in tmp_path.iterdir())
    out = tmp_path / "out.json"
    argv = {"diagnose": ["campaign", "diagnose", campaign, "--json", out],
            "calibrate": ["campaign", "calibrate", model, campaign, "--effect", "contact_friction",
                          "--out", tmp_path / "new.toml", "--json", out],
            "validate": ["campaign", "validate", model, campaign, "--json", out]}[action]
    refused(capsys, argv, "C02.toml", fragment)
    assert sorted(p.name for p in tmp_path.iterdir()) == before   # nothing written, nothing changed


def test_campaign_of_records_given_one_by_one_refuses_a_drop_out_of_range(tmp_path, capsys):
    record = copy_record(tmp_path, "C01", CAMPAIGN)
    set_line(record, "speed0 = ", "speed0 = 0.0")
    out = tmp_path / "out.json"
    refused(capsys, ["campaign", "diagnose", record, "--json", out], "C01.toml", "speed0 = 0.0")
    assert not out.exists()


@pytest.mark.parametrize("command", ["compare", "diagnose", "compare with --report"])
def test_a_record_no_drop_can_be_made_of_is_refused_naming_its_file(tmp_path, capsys, command):
    """compare and diagnose refuse a record whose speed0 or t_fail no drop has, naming the
    record's file (not only "scenario"), before simulating."""
    record = copy_record(tmp_path, "D01")
    set_line(record, "speed0 = ", "speed0 = -5.0")
    out = tmp_path / "out.json"
    argv = {"compare": ["compare", record, "--json", out], "diagnose": ["diagnose", record, "--json", out],
            "compare with --report": ["compare", record, "--json", out, "--report", tmp_path / "r"]}
    refused(capsys, argv[command], "D01.toml", "speed0 = -5.0")
    assert not out.exists() and not (tmp_path / "r").exists()


def test_import_refuses_a_negative_speed0_and_writes_nothing(tmp_path, capsys):
    from tests.helpers.strict_files import ROOT
    data = ROOT / "examples" / "import" / "probe_export.txt"        # the shipped DAQ example
    column_map = data.with_name("probe_export.map.toml")
    out = tmp_path / "drop.toml"
    refused(capsys, ["import", data, "--map", column_map, "--speed0", "-5", "--out", out], data.name,
            "speed0 = -5 rad/s")
    assert not out.exists() and not out.with_suffix(".csv").exists()


# ----- 2. physical ranges in the Python API ----------------------------------------------------
@pytest.mark.parametrize("args, name", [
    ((-5.0, 0.05, 0.45), "speed0"), ((0.0, 0.05, 0.45), "speed0"), ((math.nan, 0.05, 0.45), "speed0"),
    ((1047.2, 0.0, 0.45), "t_fail"), ((1047.2, -0.01, 0.45), "t_fail"),
    ((1047.2, 0.05, 0.05), "t_end"), ((1047.2, 0.05, 0.01), "t_end"), ((1047.2, 0.05, math.inf), "t_end"),
])
def test_a_scenario_out_of_range_is_a_value_error_naming_the_argument(args, name):
    from rotordrop.rig import Scenario
    with pytest.raises(ValueError, match=rf"scenario: {name} = "):
        Scenario(*args)


def test_the_python_api_refuses_before_simulating():
    from rotordrop.model_file import ModelSpec
    from rotordrop.rig import Scenario
    from rotordrop.simulation import scenario_for
    with pytest.raises(ValueError, match="speed0 = -5.0"):
        scenario_for(ModelSpec(), speed0=-5.0)
    with pytest.raises(ValueError, match="t_fail = 0.0"):
        scenario_for(ModelSpec(), t_fail=0.0)
    with pytest.raises(ValueError, match="contact_stiffness = -1.0: must be positive"):
        ModelSpec().with_parameters({"contact_stiffness": -1.0})
    with pytest.raises(ValueError, match="backup_bearing_model.mount_mass = 0.0: must be positive"):
        ModelSpec(parameters={"backup_bearing_model.mount_mass": 0.0})
    with pytest.raises(ValueError, match="amb_stiffness = -3.0"):
        ModelSpec().with_parameters({"amb_stiffness": -3.0})
    with pytest.raises(ValueError, match="mu = -0.1 outside"):
        ModelSpec().with_effect("contact_friction", {"mu": -0.1})
    assert Scenario(1e-3, 1e-6, 2e-6).speed0 == 1e-3   # small but physical: accepted
    ModelSpec().with_parameters({"contact_damping": 0.0, "bearing_damping": 0.0})   # undamped is physical


def test_the_fmu_parameter_classes_refuse_out_of_range_values():
    from fmus.amb.model import AmbParameters
    from fmus.backup_bearing.parameters import BackupBearingParameters
    from fmus.rotor.parameters import RotorParameters
    for cls, values, fragment in ((BackupBearingParameters, {"inner_mass": -0.1}, "inner_mass = -0.1"),
                                  (BackupBearingParameters, {"friction_coefficient": 1.5}, "in [0, 1]"),
                                  (BackupBearingParameters, {"clearance": math.nan}, "clearance = nan"),
                                  (AmbParameters, {"stiffness": -3e5}, "stiffness = -300000.0"),
                                  (AmbParameters, {"decay_time": -1e-3}, "decay_time"),
                                  (RotorParameters, {"speed0": -5.0}, "speed0 = -5.0"),
                                  (RotorParameters, {"support_stiffness": 0.0}, "support_stiffness")):
        with pytest.raises(ValueError, match=fragment.replace("[", r"\[")):
            cls(**values)
    RotorParameters(speed0=0.0, t_fail=0.0)   # the rotor FMU alone takes a still rotor failing at once


# ----- 2. the Python FMUs refuse an out-of-range parameter at initialisation ----------------------
# pythonfmu 0.7.0 ignores what exit_initialization_mode returns, and a Python exception
# there corrupts the interpreter (fmus/fmi_face.py), so the refusal is an FMI error logged
# by fmi2ExitInitializationMode, outputs that read NaN and every step discarded: fmpy
# stops at the start time with the reason in its log.
@pytest.mark.parametrize("kind, parameter, value", [
    ("backup_bearing", "inner_mass", -0.12),
    ("backup_bearing", "contact_stiffness", -2e7),
    ("amb", "stiffness", -3e5),
    ("rotor", "support_stiffness", -3e5),
])
def test_a_python_fmu_refuses_a_negative_parameter_through_fmpy(fmu_paths, kind, parameter, value):
    import fmpy
    logged, calls = [], []

    def logger(environment, instance, status, category, message):
        logged.append((int(status), message.decode() if isinstance(message, bytes) else str(message)))
    result = fmpy.simulate_fmu(str(fmu_paths[kind]), start_values={parameter: value}, stop_time=1e-4,
                               step_size=1e-5, output_interval=1e-5, debug_logging=True, logger=logger,
                               fmi_call_logger=calls.append)
    errors = [message for status, message in logged if status == 3]   # fmi2Error
    assert any("initialisation failed" in m and f"{parameter} = {value!r}: must be positive" in m
               for m in errors), logged
    assert any(c.startswith("fmi2DoStep") and c.endswith("-> DISCARD") for c in calls), calls
    assert float(np.max(result["time"])) == 0.0                       # no step was taken
    outputs = [name for name in result.dtype.names if name != "time"]
    assert all(np.isnan(result[name]).all() for name in outputs)      # nothing it computes is read as data


def test_a_python_fmu_in_range_still_runs(fmu_paths):
    import fmpy
    result = fmpy.simulate_fmu(str(fmu_paths["amb"]), start_values={"stiffness": 2e5}, stop_time=1e-4,
                               step_size=1e-5, output_interval=1e-5, output=["force.y"])
    assert float(np.max(result["time"])) == pytest.approx(1e-4)
    assert np.isfinite(result["force.y"]).all()
