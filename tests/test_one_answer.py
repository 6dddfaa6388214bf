"""One answer per question (issue 32): `compare`, `diagnose` and `model calibrate` report
the error, the failure-instant offset and its interval of the same model on the same
record through one code path (rotordrop.fitting.assessment), so they agree to the digits
printed.  Run side by side on D01 (friction) and D09 (unbalance and 60 Hz hum, no
latency: the case where `compare` once said the AMBs failed 0.03 ms early)."""
import json
import re
import subprocess
import sys

import pytest

from rotordrop.demo import demo_record_path
from rotordrop.fitting.diagnose import diagnose
from rotordrop.model_file import read_model, write_model
from rotordrop.output.history import read_history
from rotordrop.records import read_record

DATA = demo_record_path().parent
CASES = [("D01", "contact_friction"), ("D09", "unbalance")]


def _cli(*args):
    done = subprocess.run([sys.executable, "-m", "rotordrop.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    return done.stdout


def _compared(record_path, model_path, out):
    stdout = _cli("compare", record_path, "--model", model_path, "--json", out)
    return json.loads(out.read_text()), stdout


def _same_offset(a: dict, b: dict):
    assert a["value"] == pytest.approx(b["value"], abs=1e-7)
    assert a["interval"] == pytest.approx(b["interval"], abs=1e-7)
    assert a["logged_is_off"] == b["logged_is_off"]


@pytest.mark.slow
@pytest.mark.parametrize("name, effect", CASES)
def test_compare_and_diagnose_give_one_answer_on_the_same_model(tmp_path, name, effect):
    record_path = DATA / f"{name}.toml"
    record = read_record(record_path)
    found = diagnose(record, effects=[effect, "side_load"], parameters=(), limits=False)
    assert found.missing_effects == [effect]
    model_path = tmp_path / "diagnosed.toml"
    write_model(found.final_model, model_path)
    compared, stdout = _compared(record_path, model_path, tmp_path / "compare.json")
    assert compared["error"] == pytest.approx(found.final_error, rel=1e-3)
    assert compared["whitened_error"] == pytest.approx(found.final_whitened, rel=1e-3)
    _same_offset(compared["t_fail_offset"], found.t_fail_offset)
    # the printed figure says what it is: its metric, unit and the whitened error defined
    assert f"error {found.final_error:.4g} (drop-residual/1, dimensionless)" in stdout
    assert "each residual over its floor" in stdout
    # D09 has no latency: neither command may say the logged t_fail is off
    assert not compared["t_fail_offset"]["logged_is_off"]


@pytest.mark.slow
@pytest.mark.parametrize("name, effect", CASES)
def test_model_calibrate_prints_what_compare_of_its_output_says(tmp_path, name, effect):
    record_path = DATA / f"{name}.toml"
    baseline = tmp_path / "baseline.toml"
    _cli("model", "add-effect", baseline, effect, "--rig", "reference")
    fitted = tmp_path / "fitted.toml"
    stdout = _cli("model", "calibrate", baseline, record_path, "--effect", effect, "--out", fitted)
    printed = float(re.search(r"fitted: error (\S+) ", stdout).group(1))
    compared, _ = _compared(record_path, fitted, tmp_path / "compare.json")
    assert float(f"{compared['error']:.4g}") == printed
    assert read_history(fitted)[-1]["error"] == pytest.approx(compared["error"], rel=1e-3)
    assert read_model(fitted).has_effect(effect)
