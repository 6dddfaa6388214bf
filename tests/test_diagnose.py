"""Diagnosis on hidden-effect records generated here with the virtual rig (reference-rig
noise, short records so that a diagnosis takes about a minute on two cores).

The slow tests each run one full diagnosis; records are made once per module."""
import json
import subprocess
import sys

import numpy as np
import pytest

from rotordrop.effects import CATALOG
from rotordrop.fitting.calibrate import effect_candidate, parameter_candidate
from rotordrop.model_file import ModelSpec
from rotordrop.simulation import scenario_for, simulate_record

T_END = 0.15          # s: 100 ms of drop after t_fail = 0.05 s


def hidden_record(name, effects=(), parameters=None, seed=3):
    model = ModelSpec()
    for effect, values in effects:
        model = model.with_effect(effect, values)
    if parameters:
        model = model.with_parameters(parameters)
    return simulate_record(model, scenario_for(model, t_end=T_END), noise=True, seed=seed, name=name)


@pytest.fixture(scope="module")
def friction_diagnosis():
    from rotordrop.fitting.diagnose import diagnose
    record = hidden_record("hidden-friction", [("contact_friction", {"mu": 0.15})])
    return diagnose(record)


# ----- fast ------------------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(n for n, e in CATALOG.items() if e.parameters))
def test_fit_coordinates_round_trip(name):
    candidate = effect_candidate(ModelSpec(), name)
    lo, hi = candidate.bounds()
    rng = np.random.default_rng(1)
    for _ in range(20):
        z = lo + (hi - lo) * rng.uniform(0.05, 0.95, lo.size)
        values = candidate.values(z)
        CATALOG[name].complete(values)        # every fitted value is within the catalog's bounds
        if not any(p.periodic for p in CATALOG[name].parameters):
            assert np.allclose(candidate.to_z(values), z, atol=1e-9)


def test_rig_parameter_coordinate_spans_x0_2_to_x5():
    candidate = parameter_candidate(ModelSpec(), "contact_stiffness")
    lo, hi = candidate.bounds()
    assert candidate.values(lo)["contact_stiffness"] == pytest.approx(0.2 * 2e7)
    assert candidate.values(hi)["contact_stiffness"] == pytest.approx(5 * 2e7)


def test_diagnose_cli_bad_record_is_exit_2(tmp_path):
    out = subprocess.run([sys.executable, "-m", "rotordrop.cli", "diagnose", str(tmp_path / "missing.toml"),
                          "--json", str(tmp_path / "d.json")], capture_output=True, text=True)
    assert out.returncode == 2
    assert "missing.toml" in out.stderr and "Traceback" not in out.stderr


# ----- slow: one diagnosis each ----------------------------------------------------------
@pytest.mark.slow
def test_hidden_friction_is_named_first_with_mu_within_30_percent(friction_diagnosis):
    d = friction_diagnosis
    top = d.ranking[0]
    assert (top.kind, top.name) == ("effect", "contact_friction")
    assert top.parameters["mu"] == pytest.approx(0.15, rel=0.3)
    assert top.reduction >= 0.7
    assert d.missing_effects == ["contact_friction"] and d.recalibrate == [] and not d.unexplained
    assert top.confidence > 0.5
    print(f"friction: {d.wall_time:.0f} s, {d.simulations} simulations, mu {top.parameters['mu']:.4f}")


@pytest.mark.slow
def test_diagnosis_json_follows_the_contract(friction_diagnosis, tmp_path):
    from rotordrop.commands.common import write_json
    data = json.loads(write_json(friction_diagnosis.to_json(), tmp_path / "d.json").read_text())
    assert {"record", "metric", "baseline_error", "ranking", "verdict"} <= set(data)
    assert set(data["verdict"]) >= {"missing_effects", "recalibrate", "unexplained"}
    for entry in data["ranking"]:
        assert entry["kind"] in ("effect", "parameter")
        assert {"name", "parameters", "error_after", "reduction", "confidence"} <= set(entry)
        assert 0.0 <= entry["confidence"] <= 1.0
        assert entry["reduction"] == pytest.approx(1 - entry["error_after"] / data["baseline_error"])
    names = [e["name"] for e in data["ranking"]]
    assert {"contact_stiffness", "clearance", "mount_stiffness", "inner_mass", "amb_stiffness",
            "contact_damping", "sensor_runout", "unbalance"} <= set(names)


@pytest.mark.slow
def test_nothing_hidden_means_nothing_missing():
    from rotordrop.fitting.diagnose import diagnose
    # no detection limits (limits=False): they never change the verdict asserted here, and the
    # friction diagnosis above and tests/test_pair_search.py compute them as a diagnosis does
    d = diagnose(hidden_record("nothing-hidden", seed=5), limits=False)
    assert d.missing_effects == [] and d.recalibrate == [] and not d.unexplained
    assert d.baseline_whitened <= 2.5 and all(r.confidence == 0.0 for r in d.ranking)


@pytest.mark.slow
def test_contact_stiffness_x3_is_recalibrate_not_an_effect():
    from rotordrop.fitting.diagnose import diagnose
    d = diagnose(hidden_record("stiff-contact", parameters={"contact_stiffness": 6e7}))
    assert d.recalibrate == ["contact_stiffness"]
    assert d.missing_effects == [] and not d.unexplained
    assert d.ranking[0].parameters["contact_stiffness"] == pytest.approx(6e7, rel=0.3)


@pytest.mark.slow
@pytest.mark.parametrize("hidden,values", [
    ("sensor_runout", {"r_A": 1e-5, "phase_A": 0.5, "r_B": 1.5e-5, "phase_B": -1.0}),
    ("unbalance", {"u": 2e-5, "phase": 1.0}),
])
def test_sensor_runout_and_unbalance_are_told_apart(hidden, values):
    """Both are once-per-revolution; runout moves only the readings (no contact change,
    identical in both planes' physics), unbalance moves the rotor."""
    from rotordrop.fitting.diagnose import diagnose
    d = diagnose(hidden_record(f"hidden-{hidden}", [(hidden, values)]),
                 effects=["sensor_runout", "unbalance"], parameters=())
    assert d.ranking[0].name == hidden
    assert d.missing_effects == [hidden]
    magnitude = "r_A" if hidden == "sensor_runout" else "u"
    assert d.ranking[0].parameters[magnitude] == pytest.approx(values[magnitude], rel=0.3)
