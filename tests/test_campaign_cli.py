"""A campaign end to end through the co-simulation (issue 23): two short drops of our own
simulator at two speeds, one machine with contact friction, written as drop records; the
command line calibrates friction on both at once and validates it drop by drop.

- the joint fit recovers the friction within its 95 % interval, and each drop's error
  falls below its floor band's scale;
- the calibration file holds what a prediction needs (parts, z, a positive covariance,
  the drops with their offsets), and the history holds each drop before and after;
- the leave-one-out validation predicts each drop from the other, with a V&V 20 row per
  indicator.
"""
import json
import subprocess
import sys

import numpy as np
import pytest

from rotordrop.prediction.calibration_file import read_calibration
from rotordrop.model_file import ModelSpec, read_model, write_model
from rotordrop.output.history import read_history
from rotordrop.records import write_record
from rotordrop.simulation import scenario_for, simulate_record

T_END = 0.15
MU = 0.12
SPEEDS = (700.0, 1000.0)


def rotordrop_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "rotordrop.cli", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd)


@pytest.fixture(scope="module")
def campaign_folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("campaign")
    model = ModelSpec().with_effect("contact_friction", {"mu": MU})
    for k, speed in enumerate(SPEEDS):
        record = simulate_record(model, scenario_for(model, speed0=speed, t_end=T_END), noise=True, seed=40 + k,
                                 name=f"drop-{int(speed)}")
        write_record(record, folder / f"drop-{int(speed)}.toml")
    write_model(ModelSpec(name="baseline"), folder / "baseline.toml")
    (folder / "campaign.toml").write_text('format = "rotordrop-campaign/1"\nname = "two speeds"\n'
                                          'records = ["drop-700.toml", "drop-1000.toml"]\n'
                                          '[shared]\neffects = ["contact_friction"]\n')
    return folder


@pytest.fixture(scope="module")
def calibrated(campaign_folder):
    out = rotordrop_cli("campaign", "calibrate", campaign_folder / "baseline.toml", campaign_folder / "campaign.toml",
                        "--out", campaign_folder / "fitted.toml", "--json", campaign_folder / "fit.json")
    assert out.returncode == 0, out.stderr
    return campaign_folder


def test_campaign_calibrate_recovers_the_shared_friction(calibrated):
    mu = read_model(calibrated / "fitted.toml").effects["contact_friction"]["mu"]
    fit = json.loads((calibrated / "fit.json").read_text())
    low, high = fit["intervals"]["contact_friction"]["mu"]
    assert low <= MU <= high and mu == pytest.approx(MU, rel=0.05) and high - low < 0.2 * MU
    assert [d["record"] for d in fit["drops"]] == ["drop-700", "drop-1000"]
    for drop in fit["drops"]:
        assert drop["whitened"] < 2.5 < drop["whitened_before"]          # explained only with friction
        low, high = drop["t_fail_offset_interval"]
        assert low - 2e-5 <= 0.0 <= high + 2e-5                           # our own records: no latency


def test_the_calibration_file_and_the_history_hold_each_drop(calibrated):
    calibration = read_calibration(calibrated / "fitted.toml")
    assert calibration.parts == [{"kind": "effect", "name": "contact_friction"}]
    assert len(calibration.z) == 1 and calibration.covariance.shape == (1, 1) and calibration.covariance[0, 0] > 0
    model = read_model(calibrated / "fitted.toml")
    z = calibration.candidate(model).to_z(model.effects["contact_friction"])
    assert z == pytest.approx(calibration.z)          # the covariance is about the fitted model's own z
    assert [d["record"] for d in calibration.drops] == ["drop-700", "drop-1000"]
    entries = read_history(calibrated / "fitted.toml")
    for record in ("drop-700", "drop-1000"):
        errors = [e["error"] for e in entries if e["record"] == record]
        assert len(errors) == 2 and errors[1] < 0.5 * errors[0]
    out = rotordrop_cli("history", calibrated / "fitted.toml", "--record", "drop-1000")
    assert out.returncode == 0 and out.stdout.count("drop-1000") == 2


def test_a_measurement_effect_is_not_shared_across_drops(campaign_folder):
    out = rotordrop_cli("campaign", "calibrate", campaign_folder / "baseline.toml", campaign_folder / "campaign.toml",
                        "--effect", "sensor_runout", "--out", campaign_folder / "runout.toml")
    assert out.returncode == 2 and "measurement effect" in out.stderr
    assert not (campaign_folder / "runout.toml").exists()


def test_campaign_validate_predicts_each_drop_from_the_other(calibrated):
    out = rotordrop_cli("campaign", "validate", calibrated / "fitted.toml", calibrated / "campaign.toml",
                        "--json", calibrated / "validation.json", "--report", calibrated / "validation")
    assert out.returncode == 0, out.stderr
    data = json.loads((calibrated / "validation.json").read_text())
    assert [d["record"] for d in data["drops"]] == ["drop-700", "drop-1000"]
    for drop in data["drops"]:
        assert drop["calibrated_on"] == [d for d in ("drop-700", "drop-1000") if d != drop["record"]]
        assert drop["parameters"]["contact_friction"]["mu"] == pytest.approx(MU, rel=0.05)
        for name in ("D_val_a.A", "D_val_a.B"):
            e = drop["indicators"][name]
            assert e["E"] == pytest.approx(e["S"] - e["D"])
            assert e["u_val"] == pytest.approx(np.sqrt(e["u_num"] ** 2 + e["u_input"] ** 2 + e["u_D"] ** 2))
            assert e["band"][0] < e["S"] < e["band"][1]
            # our own simulator predicting its own drops: the measured value is in the band
            assert e["D_in_band"], (drop["record"], name, e)
    assert 0.0 <= data["coverage"]["all"] <= 1.0 and data["coverage"]["D_val_a"] == 1.0
    calibration = read_calibration(calibrated / "fitted.toml")
    assert set(data["model_form"]) <= set(calibration.model_form) and "D_val_a.A" in calibration.model_form
    page = (calibrated / "validation" / "validation.html").read_text()
    assert "Coverage" in page and "drop-1000" in page and page.count("<img") >= 2
