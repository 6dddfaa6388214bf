"""Never silently wrong (issue 32 items 1 and 2).

1. Every table of every file rotordrop reads is strict: an unknown key is exit 2 with one
   line naming the file, the dotted key and the nearest known key, and nothing is written.
2. A drop out of its physical range (speed0 <= 0, t_fail outside (0, t_end), a sampling
   rate <= 0, a parameter out of range) is exit 2 with one line in simulate, predict,
   sweep and campaign *, a ValueError naming the argument in the Python API, and the
   Python FMUs refuse an out-of-range parameter at initialisation.

Every refusal here happens before a simulation starts, so no test runs a drop.
"""
from __future__ import annotations

import glob
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from rotordrop.cli import main
from rotordrop.files import check_keys

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "rotordrop" / "data"
IMPORT = ROOT / "tests" / "data" / "import"
CAMPAIGN = DATA / "independent" / "campaign"
REFERENCE_RIG = (ROOT / "rotordrop" / "rigs" / "reference.toml").read_text()


def refused(capsys, argv, *fragments) -> str:
    """Run the command line; it must exit 2 with one line holding every fragment."""
    status = main([str(a) for a in argv])
    err = capsys.readouterr().err.strip()
    assert status == 2, err
    assert "\n" not in err and "Traceback" not in err, err
    for fragment in fragments:
        assert fragment in err, f"{fragment!r} not in {err!r}"
    return err


def copy_record(folder: Path, name: str = "D01", source: Path = DATA / "independent") -> Path:
    for suffix in (".toml", ".csv"):
        shutil.copy(source / f"{name}{suffix}", folder / f"{name}{suffix}")
    return folder / f"{name}.toml"


def edit(path: Path, old: str, new: str) -> Path:
    text = path.read_text()
    assert old in text, f"{old!r} not in {path}"
    path.write_text(text.replace(old, new, 1))
    return path


# ----- the helper ---------------------------------------------------------------------------
def test_check_keys_names_the_file_the_dotted_key_and_the_nearest_known_key():
    known = ("t", "x_A", "y_A", "x_B", "y_B", "speed")
    with pytest.raises(ValueError) as caught:
        check_keys({"x_A": "m", "x_a": "mm"}, known, "D01.toml", ValueError, "units.")
    assert str(caught.value) == "D01.toml: unknown key 'units.x_a' (did you mean 'x_A'?)"
    with pytest.raises(ValueError) as caught:   # nothing close: every known key is listed
        check_keys({"colour": 1}, known, "D01.toml", ValueError, "units.")
    assert str(caught.value) == "D01.toml: unknown key 'units.colour' (known: t, x_A, y_A, x_B, y_B, speed)"
    check_keys({"x_A": "m"}, known, "D01.toml", ValueError)   # known keys pass


# ----- 1. strict files, one per kind, at the command line -------------------------------------
def test_record_with_a_misspelt_units_key_is_refused_and_severity_writes_nothing(tmp_path, capsys):
    """The motivating bug: mm data with `x_a = "mm"` for `x_A` was read as metres."""
    record = copy_record(tmp_path)
    edit(record, 'x_A = "m"', 'x_a = "mm"')
    out = tmp_path / "severity.json"
    refused(capsys, ["severity", record, "--json", out], "D01.toml", "unknown key 'units.x_a'",
            "(did you mean 'x_A'?)")
    assert not out.exists()


@pytest.mark.parametrize("old, new, key, suggestion", [
    ("[scenario]\nspeed0", "[scenario]\nspeeed0 = 1.0\nspeed0", "scenario.speeed0", "speed0"),
    ("rate = 20000.0", "rate = 20000.0\nrte = 1.0", "sampling.rte", "rate"),
    ('rig = "reference"', 'rig = "reference"\nrgi = "reference"', "'rgi'", "rig"),
    ("[notes]", "[measurment]\nprobe_order = 1\n\n[notes]", "'measurment'", "measurement"),
    ("[notes]", "[measurement]\nprobe_ordr = 1\n\n[notes]", "measurement.probe_ordr", "probe_order"),
    ("[notes]", "[measurement]\ngains = { X_A = 1.01 }\n\n[notes]", "measurement.gains.X_A", "x_A"),
])
def test_every_table_of_a_record_is_strict(tmp_path, capsys, old, new, key, suggestion):
    record = edit(copy_record(tmp_path), old, new)
    out = tmp_path / "severity.json"
    refused(capsys, ["severity", record, "--json", out], "D01.toml", key, f"did you mean '{suggestion}'?")
    assert not out.exists()


def test_notes_stay_free_form(tmp_path):
    from rotordrop.records import read_record
    record = edit(copy_record(tmp_path), "[notes]", "[notes]\nanything = { goes = 1 }\noperator = 'A. N. Other'")
    assert read_record(record).notes["operator"] == "A. N. Other"


def test_a_unit_for_a_column_the_data_lacks_is_refused(tmp_path, capsys):
    record = copy_record(tmp_path)
    csv = tmp_path / "D01.csv"
    lines = csv.read_text().splitlines()
    csv.write_text("\n".join(",".join(line.split(",")[:6]) for line in lines) + "\n")   # no force columns
    edit(record, 'speed = "rad/s"', 'speed = "rad/s"\nFx_A = "N"')
    out = tmp_path / "severity.json"
    refused(capsys, ["severity", record, "--json", out], "D01.toml", "'units.Fx_A'", "does not have")
    assert not out.exists()


def rig_file(folder: Path, old: str = "", new: str = "") -> Path:
    path = folder / "my_rig.toml"
    path.write_text(REFERENCE_RIG.replace(old, new, 1) if old else REFERENCE_RIG)
    return path


@pytest.mark.parametrize("old, new, key, suggestion", [
    ("contact_stiffness = 2.0e7", "contact_stifness = 2.0e7", "backup_bearing_model.contact_stifness",
     "contact_stiffness"),
    ("gravity = 9.81", "gravty = 9.81", "'gravty'", "gravity"),
    ("t_end = 0.45", "t_end = 0.45\nt_ned = 0.5", "scenario.t_ned", "t_end"),
    ("force_noise = 2.0", "force_noise = 2.0\nforce_nose = 2.0", "measurement.force_nose", "force_noise"),
    ("damping = 600.0", "damping = 600.0\ndampng = 1.0", "amb_model.dampng", "damping"),
    ('name = "A"\nz = 0.040\n[[backup', 'name = "A"\nzz = 0.040\nz = 0.04\n[[backup', "backup_bearing.zz", "z"),
    ("Id = 0.0061426", "Id = 0.0061426\nIdd = 1.0", "disk.Idd", "Id"),
])
def test_every_table_of_a_rig_is_strict(tmp_path, capsys, old, new, key, suggestion):
    rig = rig_file(tmp_path, old, new)
    out = tmp_path / "drop.toml"
    refused(capsys, ["simulate", "--rig", rig, "--out", out], "my_rig.toml", f"unknown key '{key.strip(chr(39))}'",
            f"did you mean '{suggestion}'?")
    assert not out.exists() and not (tmp_path / "drop.csv").exists()


def test_rig_check_refuses_a_misspelt_key(tmp_path, capsys):
    rig = rig_file(tmp_path, "inner_mass = 0.12", "iner_mass = 0.12")
    out = tmp_path / "rig.json"
    refused(capsys, ["rig", "check", rig, "--json", out], "my_rig.toml", "backup_bearing_model.iner_mass",
            "did you mean 'inner_mass'?")
    assert not out.exists()


@pytest.mark.parametrize("text, key, suggestion", [
    ('rotr = "rigid"', "'rotr'", "rotor"),
    ('[allowanse]\nwindows = 1e-3', "'allowanse'", "allowance"),
    ('[allowance]\nwindow = 1e-3', "'allowance.window'", "windows"),
    ('[effects.contact_fiction]\nmu = 0.1', "unknown effect 'contact_fiction'", "contact_friction"),
    ('[effects.contact_friction]\nmu_ = 0.1', "no parameter 'mu_'", "mu"),
    ('[parameters]\ncontact_stifness = 1e7', "unknown rig parameter 'contact_stifness'", "contact_stiffness"),
])
def test_a_model_file_is_strict(tmp_path, capsys, text, key, suggestion):
    model = tmp_path / "model.toml"
    model.write_text(f'format = "rotordrop-model/1"\n{text}\n')
    out = tmp_path / "drop.toml"
    refused(capsys, ["simulate", "--model", model, "--out", out], "model.toml", key, f"did you mean '{suggestion}'?")
    assert not out.exists()


def campaign_file(folder: Path, extra: str = "", records=("C01.toml", "C02.toml")) -> Path:
    for name in records:
        copy_record(folder, Path(name).stem, CAMPAIGN)
    path = folder / "campaign.toml"
    path.write_text('format = "rotordrop-campaign/1"\n'
                    f"records = [{', '.join(repr(r) for r in records)}]\n{extra}")
    return path


@pytest.mark.parametrize("extra, key, suggestion", [
    ('[shared]\nefects = ["contact_friction"]\n', "shared.efects", "effects"),
    ('nmae = "spin-down"\n', "nmae", "name"),
])
def test_a_campaign_file_is_strict(tmp_path, capsys, extra, key, suggestion):
    path = campaign_file(tmp_path, extra)
    out = tmp_path / "diagnosis.json"
    refused(capsys, ["campaign", "diagnose", path, "--json", out], "campaign.toml", f"unknown key '{key}'",
            f"did you mean '{suggestion}'?")
    assert not out.exists()


def test_an_import_map_is_strict(tmp_path, capsys):
    shutil.copy(IMPORT / "bench_export.csv", tmp_path / "bench_export.csv")
    text = (IMPORT / "bench_export.map.toml").read_text()
    assert 'unit = "mm"' in text
    bad = tmp_path / "bench.map.toml"
    bad.write_text(text.replace('unit = "mm"', 'unti = "mm"', 1))
    out = tmp_path / "drop.toml"
    err = refused(capsys, ["import", tmp_path / "bench_export.csv", "--map", bad, "--out", out], "bench.map.toml",
                  ".unti'", "did you mean 'unit'?")
    assert "unknown key 'channels." in err
    assert not out.exists() and not (tmp_path / "drop.csv").exists()


def test_a_matlab_mapping_is_strict(tmp_path, capsys):
    shutil.copy(IMPORT / "bbsim.mat", tmp_path / "bbsim.mat")
    edit(Path(shutil.copy(IMPORT / "bbsim.mapping.toml", tmp_path / "bbsim.mapping.toml")), "t_fail", "t_fial")
    out = tmp_path / "drop.toml"
    refused(capsys, ["import", tmp_path / "bbsim.mat", "--out", out], "bbsim.mapping.toml", "scenario.t_fial",
            "did you mean 't_fail'?")
    assert not out.exists()


def baseline_model(folder: Path) -> Path:
    from rotordrop.model_file import ModelSpec, write_model
    return write_model(ModelSpec(name="fitted"), folder / "fitted.toml")


CALIBRATION = {"format": "rotordrop-calibration/1", "parts": [{"kind": "effect", "name": "contact_friction"}],
               "z": [0.0], "covariance_z": [[0.01]], "values": {"contact_friction": {"mu": 0.1}},
               "drops": [{"record": "C01", "speed0": 800.0, "t_fail": 0.05, "t_fail_offset": 0.0}]}


@pytest.mark.parametrize("change, key, suggestion", [
    (lambda c: c.update(model_from={}), "'model_from'", "model_form"),
    (lambda c: c["parts"][0].update(rato=5.0), "'parts[0].rato'", "ratio"),
    (lambda c: c["drops"][0].update(t_fail_ofset=0.0), "'drops[0].t_fail_ofset'", "t_fail_offset"),
    (lambda c: c.update(model_form={"D_val_a": {"sdt": 0.1}}), "'model_form.D_val_a.sdt'", "std"),
])
def test_a_calibration_file_is_strict(tmp_path, capsys, change, key, suggestion):
    model = baseline_model(tmp_path)
    calibration = json.loads(json.dumps(CALIBRATION))
    change(calibration)
    (tmp_path / "fitted.calibration.json").write_text(json.dumps(calibration))
    out = tmp_path / "prediction.json"
    refused(capsys, ["predict", model, "--speed0", "900", "--json", out], "fitted.calibration.json",
            f"unknown key {key}", f"did you mean '{suggestion}'?")
    assert not out.exists()


def test_a_sweep_file_is_strict(tmp_path, capsys):
    path = tmp_path / "sweep.toml"
    path.write_text('format = "rotordrop-sweep/1"\nnosie = true\n[grid]\nspeed0 = [800.0]\n')
    store = tmp_path / "store"
    refused(capsys, ["sweep", path, "--store", store], "sweep.toml", "unknown key 'nosie'", "did you mean 'noise'?")
    assert not store.exists()


def test_every_shipped_file_reads(tmp_path):
    """The shipped records, rigs and import maps, and a model and a campaign file of the
    documented layout (docs/models.md, docs/campaigns.md), all read under the strict rules."""
    from rotordrop.campaign.campaign_file import read_campaign
    from rotordrop.model_file import model_from_dict
    from rotordrop.records import read_record
    from rotordrop.records.import_map import read_map
    from rotordrop.rig import known_rigs, load_rig
    records = sorted(glob.glob(str(DATA / "**" / "*.toml"), recursive=True))
    assert len(records) == 17
    for path in records:
        assert read_record(path).n_samples > 2, path
    assert {"reference", "stepped"} <= set(known_rigs())
    for name in known_rigs():
        load_rig(name)
    maps = sorted(IMPORT.glob("*.map.toml"))
    assert maps
    for path in maps:
        read_map(path)
    documented = {"format": "rotordrop-model/1", "name": "m", "rig": "reference", "rotor": "flexible",
                  "without": [], "effects": {"contact_friction": {"mu": 0.15}},
                  "parameters": {"contact_stiffness": 6.0e7}, "allowance": {"windows": 5e-3}}
    assert model_from_dict(documented, "m.toml").effects == {"contact_friction": {"mu": 0.15}}
    path = tmp_path / "campaign.toml"
    path.write_text('format = "rotordrop-campaign/1"\nname = "spin-down tests"\n'
                    f"records = [{', '.join(repr(str(CAMPAIGN / f'C0{k}.toml')) for k in range(1, 5))}]\n"
                    '[shared]\neffects = ["contact_friction", "side_load"]\nparameters = []\n')
    assert read_campaign(path).names == ("C01", "C02", "C03", "C04")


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


def set_line(path: Path, start: str, line: str) -> None:
    """Replace the line of ``path`` that starts with ``start`` by ``line``."""
    lines = path.read_text().splitlines()
    index = next(i for i, text in enumerate(lines) if text.startswith(start))
    path.write_text("\n".join(lines[:index] + [line] + lines[index + 1:]) + "\n")


@pytest.mark.parametrize("start, line, fragment", [
    ("speed0 = ", "speed0 = -5.0", "speed0 = -5.0"),
    ("t_fail = ", "t_fail = 0.0", "t_fail = 0.0"),
    ("t_fail = ", "t_fail = 9.0", "t_end = "),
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
