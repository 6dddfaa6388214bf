"""Records that our simulator did not make (issue 14): drops written by an independent
implementation of physics.md (rotordrop/data/independent/, truth in answers.json).

The friction record D01 is diagnosed in full by the demo's test (tests/test_demo.py); here
the null record, and the floor that a correct model reaches on independent data."""
import json
from dataclasses import replace

import pytest

from rotordrop.analysis.compare import default_model
from rotordrop.demo import demo_record_path
from rotordrop.fitting.diagnose import diagnose
from rotordrop.fitting.evaluator import EVALUATION_MAX_STEP, Evaluator
from rotordrop.records import read_record

DATA = demo_record_path().parent
ALL_ANSWERS = json.loads((DATA / "answers.json").read_text())["records"]
# the catalog's records: D13 and D14 are out of the catalog (their truth is a law no effect has)
ANSWERS = {name: answer for name, answer in ALL_ANSWERS.items() if not answer.get("out_of_catalog")}


def true_model(name):
    record = read_record(DATA / f"{name}.toml")
    model = default_model(record)
    for effect, values in ANSWERS[name]["effects"].items():
        model = model.with_effect(effect, values)
    overrides = {k: v["value"] for k, v in ANSWERS[name]["mis_set_parameters"].items()}
    # the trigger's latency: the AMBs failed this long after the record's t_fail
    latency = ANSWERS[name].get("measurement_chain", {}).get("latency", 0.0)
    model = replace(model, t_fail_offset=latency)
    return record, model.with_parameters(overrides) if overrides else model


def test_the_fourteen_records_and_their_truth_are_shipped():
    assert sorted(ANSWERS) == [f"D{i:02d}" for i in range(1, 13)]
    assert sorted(ALL_ANSWERS) == [f"D{i:02d}" for i in range(1, 15)]
    for name, answer in ALL_ANSWERS.items():
        record = read_record(DATA / f"{name}.toml")
        latency = answer.get("measurement_chain", {}).get("latency", 0.0)
        assert record.rig == "reference" and record.t_end == pytest.approx(answer["scenario"]["t_end"], abs=1e-3)
        assert record.t_fail + latency == pytest.approx(answer["scenario"]["t_fail"])   # the physical instant
        assert record.rate == pytest.approx(answer.get("rate") or 20000.0)
    for name in ("D13", "D14"):
        assert ALL_ANSWERS[name]["expected_verdict"]["unexplained"] is True


@pytest.mark.parametrize("folder, names", [("campaign", ["C01", "C02", "C03", "C04"]),
                                           ("campaign_slip", ["C05", "C06", "C07"]),
                                           ("history", [f"W{i:02d}" for i in range(1, 7)])])
def test_the_campaigns_and_the_history_are_shipped_with_their_truth(folder, names):
    answers = json.loads((DATA / folder / "answers.json").read_text())["records"]
    assert sorted(answers) == names
    for name in names:
        record = read_record(DATA / folder / f"{name}.toml")
        assert record.rig == "reference" and "independent" in record.notes["source"]
        assert record.speed0 == pytest.approx(answers[name]["scenario"]["speed0"])


@pytest.mark.slow
def test_null_record_is_explained_by_the_baseline_and_nothing_is_claimed():
    record = read_record(DATA / "D04.toml")
    # no detection limits (limits=False): they never change the verdict or the remaining
    # residual asserted here (tests/test_pair_search.py asserts them)
    d = diagnose(record, limits=False)
    assert ANSWERS["D04"]["expected_verdict"] == {"missing_effects": [], "recalibrate": [], "unexplained": False}
    assert d.missing_effects == [] and d.recalibrate == [] and not d.unexplained
    # a second implementation of the same physics: within its floor, above the noise alone
    assert d.remaining["floor_units"] <= 1.0 < d.remaining["noise_stds"]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["D03", "D07"])
def test_the_true_model_of_an_independent_record_is_within_the_floor(name):
    """The floor's default allowance is met by a second implementation: the true model of a
    whirling drop (unbalance) and of a two-effect drop is at ~1 floor unit, where noise
    alone puts it at 10-24 noise stds at the diagnosis's step bound (measured 23.8, 9.9;
    at the drop's finer bound 8.1 and 4.9: closer to the independent simulator)."""
    record, model = true_model(name)
    evaluator = Evaluator(record, max_step=EVALUATION_MAX_STEP)   # as a diagnosis evaluates
    floor = evaluator.floor_of(model)
    residuals = evaluator.evaluate(model).residuals
    assert floor.whitened(residuals) <= 1.5
    assert floor.noise_stds(residuals) > 5.0
