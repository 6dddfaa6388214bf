"""Never silently wrong (issue 32 item 1): strict files.

Every table of every file rotordrop reads is strict: an unknown key is exit 2 with one
line naming the file, the dotted key and the nearest known key, and nothing is written.
Every refusal happens before anything is simulated (tests/test_strict_ranges.py has the
physical ranges)."""
from __future__ import annotations

import glob
import json
import shutil
from pathlib import Path

import pytest

from rotordrop.files import check_keys
from tests.helpers.strict_files import (CALIBRATION, CAMPAIGN, DATA, IMPORT, baseline_model, campaign_file,
                                        copy_record, edit, refused, rig_file)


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


def test_a_unit_for_a_column_that_is_no_record_column_is_refused(tmp_path, capsys):
    """The reader reads only the record's columns: a unit for anything else is a mistake,
    even for a column the CSV has (it is ignored, so its unit could only mislead)."""
    record = copy_record(tmp_path)
    edit(record, 'speed = "rad/s"', 'speed = "rad/s"\ntemperature = "degC"')
    refused(capsys, ["severity", record, "--json", tmp_path / "s.json"], "D01.toml", "unknown key 'units.temperature'")


def test_the_writer_refuses_metadata_it_could_not_read_back(tmp_path):
    """A drop-record/1 file is strict, so the writer refuses a record whose ``extra``
    holds anything: free metadata goes into notes."""
    from rotordrop.records import RecordError, read_record, write_record
    record = read_record(copy_record(tmp_path))
    assert record.extra == {}
    record.extra = {"model": {"effects": ["contact_friction"]}}
    with pytest.raises(RecordError, match="'model'.*notes"):
        write_record(record, tmp_path / "drop2.toml")
    assert not (tmp_path / "drop2.toml").exists() and not (tmp_path / "drop2.csv").exists()


def test_a_unit_for_a_column_the_data_lacks_is_refused(tmp_path, capsys):
    record = copy_record(tmp_path)
    csv = tmp_path / "D01.csv"
    lines = csv.read_text().splitlines()
    csv.write_text("\n".join(",".join(line.split(",")[:6]) for line in lines) + "\n")   # no force columns
    edit(record, 'speed = "rad/s"', 'speed = "rad/s"\nFx_A = "N"')
    out = tmp_path / "severity.json"
    refused(capsys, ["severity", record, "--json", out], "D01.toml", "'units.Fx_A'", "does not have")
    assert not out.exists()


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
    assert len(records) == 28     # hidden_drop, D01-D14, C01-C04, C05-C07, W01-W06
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
