"""Calibration, model files, plugins and the history file."""
import json
import subprocess
import sys
import textwrap
from types import SimpleNamespace

import numpy as np
import pytest

from rotordrop.confidence import INTERVAL_Z

from rotordrop.model_file import ModelSpec, read_model
from rotordrop.simulation import scenario_for, simulate_record

T_END = 0.15


def rotordrop_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "rotordrop.cli", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd)


@pytest.fixture(scope="module")
def friction_record_file(tmp_path_factory):
    from rotordrop.records import write_record
    model = ModelSpec().with_effect("contact_friction", {"mu": 0.2})
    record = simulate_record(model, scenario_for(model, t_end=T_END), noise=True, seed=21, name="friction-0.2")
    return write_record(record, tmp_path_factory.mktemp("records") / "friction-0.2.toml")


# ----- model files -----------------------------------------------------------------------
def test_add_effect_creates_the_model_from_the_baseline(tmp_path):
    path = tmp_path / "m.toml"
    out = rotordrop_cli("model", "add-effect", path, "contact_friction", "mu=0.12")
    assert out.returncode == 0, out.stderr
    model = read_model(path)
    assert model.effects == {"contact_friction": {"mu": 0.12}} and not model.rigid and model.rig == "reference"
    out = rotordrop_cli("model", "add-effect", path, "unbalance", "u=1e-5")
    assert out.returncode == 0, out.stderr
    assert read_model(path).effects["unbalance"] == {"u": 1e-5, "phase": 0.0}


@pytest.mark.parametrize("args,fragment", [
    (("no_such_effect",), "no_such_effect"),
    (("contact_friction", "mu=abc"), "mu"),
    (("contact_friction", "mu=5"), "mu"),
    (("contact_friction", "nu=0.1"), "nu"),
])
def test_add_effect_bad_input_is_one_line_exit_2(tmp_path, args, fragment):
    out = rotordrop_cli("model", "add-effect", tmp_path / "m.toml", *args)
    assert out.returncode == 2
    assert fragment in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_calibrate_bad_input_names_the_file(tmp_path):
    out = rotordrop_cli("model", "calibrate", tmp_path / "none.toml", tmp_path / "r.toml", "--effect",
                        "contact_friction", "--out", tmp_path / "f.toml")
    assert out.returncode == 2 and "none.toml" in out.stderr


# ----- plugins ---------------------------------------------------------------------------
PLUGIN = textwrap.dedent('''
    """Bearing B's mount is softer than A's (a cracked pedestal, loose bolts)."""
    from rotordrop.effects import Effect, EffectParameter, register_effect
    from rotordrop.rig import load_rig

    NOMINAL = load_rig("reference").parameter("mount_stiffness")

    def mount_b(values):
        return {"bearing_B": {"mount_stiffness": values["factor"] * NOMINAL}}

    register_effect(Effect(
        "mount_softening_B", "bearing B's mount stiffness is a factor of the rig's",
        (EffectParameter("factor", "1", 0.05, 1.0, 1.0, 0.5, scale="log"),), mount_b))
''')


@pytest.fixture
def plugin_file(tmp_path):
    from rotordrop import effects
    from rotordrop.workers import plugins as parallel
    path = tmp_path / "mount_plugin.py"
    path.write_text(PLUGIN)
    yield path
    effects.CATALOG.pop("mount_softening_B", None)       # keep the catalog as other tests expect it
    if str(path.resolve()) in parallel._PLUGINS:
        parallel._PLUGINS.remove(str(path.resolve()))


def test_plugin_effect_is_offered_to_diagnosis_and_runs_in_workers(plugin_file, tmp_path):
    from rotordrop.fitting.diagnose import candidates_for
    from rotordrop.fitting.evaluator import Evaluator
    from rotordrop.workers.plugins import load_plugin
    out = rotordrop_cli("model", "add-effect", tmp_path / "m.toml", "mount_softening_B", "factor=0.3",
                        "--plugin", plugin_file)
    assert out.returncode == 0, out.stderr
    load_plugin(plugin_file)
    assert "mount_softening_B" in [c.name for c in candidates_for(ModelSpec())]
    record = simulate_record(ModelSpec(), scenario_for(ModelSpec(), t_end=0.08), name="short")
    evaluator = Evaluator(record, workers=2)
    soft = evaluator.evaluate(ModelSpec().with_effect("mount_softening_B", {"factor": 0.1}))
    same = evaluator.evaluate(ModelSpec())
    assert soft.failed is None and same.error < 1e-6 < soft.error


def test_plugin_that_fails_is_bad_input(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("raise RuntimeError('boom')\n")
    out = rotordrop_cli("model", "add-effect", tmp_path / "m.toml", "x", "--plugin", bad)
    assert out.returncode == 2 and "bad.py" in out.stderr and "boom" in out.stderr


# ----- residuals and the fit -------------------------------------------------------------
def test_cached_residual_function_equals_compare_residual_vector(friction_record_file):
    from rotordrop.analysis.comparator import residual_vector
    from rotordrop.chain.resolved import resolve
    from rotordrop.fitting.simulation_job import ResidualFunction
    from rotordrop.records import read_record
    record = read_record(friction_record_file)
    simulated = simulate_record(ModelSpec(), scenario_for(ModelSpec(), record.speed0, record.t_fail, record.t_end))
    assert np.allclose(ResidualFunction(resolve(record), 0.005)(simulated), residual_vector(record, simulated))


@pytest.mark.slow
def test_model_calibrate_cli_fits_mu_and_keeps_history(friction_record_file, tmp_path):
    start = tmp_path / "start.toml"
    assert rotordrop_cli("model", "add-effect", start, "contact_friction", "mu=0.1").returncode == 0
    fitted = tmp_path / "fitted.toml"
    out = rotordrop_cli("model", "calibrate", start, friction_record_file, "--effect", "contact_friction",
                        "--out", fitted)
    assert out.returncode == 0, out.stderr
    assert read_model(fitted).effects["contact_friction"]["mu"] == pytest.approx(0.2, rel=0.1)
    history = json.loads((tmp_path / "fitted.history.json").read_text())["entries"]
    assert [e["version"] for e in history] == [1, 2]
    assert history[1]["error"] < 0.3 * history[0]["error"]
    shown = rotordrop_cli("history", fitted, "--plot", tmp_path / "h.png")
    assert shown.returncode == 0 and (tmp_path / "h.png").stat().st_size > 1000
    assert "friction-0.2" in shown.stdout
    # what `rotordrop predict` propagates: the friction coordinate about the fitted value,
    # with the variance its 95 % interval stands for (the offset, a nuisance, left out)
    from rotordrop.prediction.calibration_file import read_calibration
    calibration = read_calibration(fitted)
    model = read_model(fitted)
    assert calibration.parts == [{"kind": "effect", "name": "contact_friction"}]
    assert calibration.z == pytest.approx(calibration.candidate(model).to_z(model.effects["contact_friction"]))
    low, high = calibration.intervals["contact_friction"]["mu"]
    z_ends = [calibration.candidate(model).to_z({"mu": v})[0] for v in (low, high)]
    assert INTERVAL_Z * np.sqrt(calibration.covariance[0, 0]) == pytest.approx(max(np.abs(np.array(z_ends) - calibration.z[0])),
                                                                          rel=1e-6)


# ----- history ---------------------------------------------------------------------------
def fake_comparison(error, record="r1"):
    return SimpleNamespace(record=SimpleNamespace(name=record), error=error, model=None,
                           phase_errors={"free_fall": error / 10, "bouncing": error})


def test_history_versions_follow_model_changes(tmp_path):
    from rotordrop.output.history import add_entry, history_path, read_history, table_lines
    path = tmp_path / "m.toml"
    base = ModelSpec()
    add_entry(path, fake_comparison(0.2), model=base)
    add_entry(path, fake_comparison(0.21, "r2"), model=base)
    add_entry(path, fake_comparison(0.01), model=base.with_effect("contact_friction", {"mu": 0.1}))
    entries = read_history(path)
    assert [e["version"] for e in entries] == [1, 1, 2]
    assert history_path(path).name == "m.history.json"
    lines = table_lines(entries)
    assert len(lines) == 4 and "bouncing" in lines[0]


def test_broken_history_file_is_bad_input(tmp_path):
    from rotordrop.output.history import HistoryError, read_history
    (tmp_path / "m.history.json").write_text("{not json")
    with pytest.raises(HistoryError, match="m.history.json"):
        read_history(tmp_path / "m.toml")
