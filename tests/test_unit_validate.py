"""campaign/validate.py, directly: the leave-one-out validation (V&V 20) on a campaign
whose model-form error is known.

The refits and the predictions are stood in for (no co-simulation): each drop's
prediction has known parts (u_val from its numerical, input and data parts, u_pred), and
its comparison error is E = delta + eps + pi, with delta ~ N(0, s_form^2) the model's form
error at that drop, eps ~ N(0, u_val^2) and pi ~ N(0, u_pred^2).  Then:

- the campaign's model-form allowance recovers s_form (within its sampling error), and is
  ~0 where the model has no form error;
- each held-out drop's s_form is the *other* drops' (a drop never widens its own band);
- the bands holding the model-form part cover D at their nominal 95 %, where bands
  without it (u_val and u_pred only) would not;
- the validation holds out every drop in turn, refitting on the others, and predicts
  each at its own fitted offset."""
import math
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np
import pytest

from rotordrop.confidence import INTERVAL_Z
from rotordrop.campaign import validate
from rotordrop.campaign.campaign_file import Campaign
from rotordrop.model_file import ModelSpec
from rotordrop.prediction.bands import Band
from rotordrop.prediction.calibration_file import CalibrationFile
from tests.helpers.linear_world import DropStub

INDICATORS = ("D_val_a.A", "impulse_max")
PARTS = {"numerical": 0.3, "input": 0.6, "data": 0.8}       # u_val = sqrt(0.09 + 0.36 + 0.64) = 1.044
U_VAL = math.sqrt(sum(v ** 2 for v in PARTS.values()))
U_PRED = 0.5


Record = DropStub


@dataclass
class World:
    """What the validation sees of each drop: its refit's and its prediction's stand-ins,
    and a log of the calls."""
    errors: dict                                  # record -> {indicator: E}
    calls: list = field(default_factory=list)

    def evaluators_for(self, campaign, workers=None, progress=None, fmu_paths=None):
        return [SimpleNamespace(simulations=2, record=r.name) for r in campaign.records]

    def calibrate_campaign(self, campaign, effects=(), parameters=(), start=None, evaluators=None, options=None):
        self.calls.append(("calibrate", campaign.names, tuple(e.record for e in evaluators)))
        return SimpleNamespace(model=ModelSpec(name="refit"), candidate=SimpleNamespace(drops=campaign.names),
                               values=start, intervals={}, calibration_file=lambda: "refit calibration")

    def predict(self, model, calibration, scenario, record=None, workers=None, progress=False, options=None):
        self.calls.append(("predict", record.name, scenario.t_fail, model.t_fail_offset, calibration))
        bands = {name: Band(40.0, predictability=U_PRED, comparable=40.0, measured=40.0 - error, **PARTS)
                 for name, error in self.errors[record.name].items()}
        return SimpleNamespace(bands=bands, simulations=14)


def known_campaign(drops: int, s_form: float, seed: int = 0):
    rng = np.random.default_rng(seed)
    records = [Record(f"D{k:03d}", 500.0 + k) for k in range(drops)]
    sigma = math.sqrt(s_form ** 2 + U_VAL ** 2 + U_PRED ** 2)
    errors = {r.name: {name: float(rng.normal(0.0, sigma)) for name in INDICATORS} for r in records}
    calibration = CalibrationFile([{"kind": "effect", "name": "contact_friction"}], [1.0], [[1e-4]],
                                  {"contact_friction": {"mu": 0.1}}, {},
                                  [{"record": r.name, "t_fail_offset": 1e-4 * (k % 3)} for k, r in enumerate(records)])
    return Campaign("known", records, ModelSpec()), calibration, World(errors)


def run(monkeypatch, campaign, calibration, world):
    for name in ("evaluators_for", "calibrate_campaign", "predict"):
        monkeypatch.setattr(validate, name, getattr(world, name))
    return validate.validate_campaign(campaign, calibration)


@pytest.mark.parametrize("s_form", [2.0, 0.8])
def test_the_model_form_allowance_recovers_the_known_form_error(monkeypatch, s_form):
    drops = 600
    result = run(monkeypatch, *known_campaign(drops, s_form))
    total = s_form ** 2 + U_VAL ** 2 + U_PRED ** 2
    standard_error = total * math.sqrt(2.0 / drops)           # of the mean of E^2 - u_val^2 - u_pred^2
    for name in INDICATORS:
        assert abs(result.model_form[name] ** 2 - s_form ** 2) < 4 * standard_error, name


def test_no_form_error_gives_an_allowance_near_zero(monkeypatch):
    drops = 600
    result = run(monkeypatch, *known_campaign(drops, 0.0, seed=3))
    total = U_VAL ** 2 + U_PRED ** 2
    for name in INDICATORS:     # max(0, an estimate of 0): at most a few standard errors
        assert result.model_form[name] ** 2 < 4 * total * math.sqrt(2.0 / drops)


def test_the_bands_with_the_form_part_cover_at_their_nominal_rate(monkeypatch):
    drops = 600
    campaign, calibration, world = known_campaign(drops, 2.0, seed=5)
    result = run(monkeypatch, campaign, calibration, world)
    tolerance = 3 * math.sqrt(0.95 * 0.05 / (drops * len(INDICATORS)))
    assert abs(result.coverage["all"] - 0.95) < tolerance
    # without the model-form part the same errors would fall outside far more often
    without = np.mean([abs(e) <= INTERVAL_Z * math.hypot(U_VAL, U_PRED) for errors in world.errors.values()
                       for e in errors.values()])
    assert without < 0.95 - 3 * tolerance


def test_each_held_out_drop_takes_its_form_part_from_the_others_only(monkeypatch):
    campaign, calibration, world = known_campaign(5, 1.0, seed=2)
    world.errors["D002"]["D_val_a.A"] = 50.0                   # one drop far off: it must not widen its own band
    result = run(monkeypatch, campaign, calibration, world)
    excess = {r: e["D_val_a.A"] ** 2 - U_VAL ** 2 - U_PRED ** 2 for r, e in world.errors.items()}
    for row in result.rows:
        others = [v for r, v in excess.items() if r != row["record"]]
        entry = row["indicators"]["D_val_a.A"]
        assert entry["s_form_others"] == pytest.approx(math.sqrt(max(0.0, float(np.mean(others)))))
        half = INTERVAL_Z * math.sqrt(U_VAL ** 2 + U_PRED ** 2 + entry["s_form_others"] ** 2)
        assert entry["band"] == pytest.approx([40.0 - half, 40.0 + half])
        assert entry["D_in_band"] == (abs(entry["E"]) <= half)
    far = next(r for r in result.rows if r["record"] == "D002")["indicators"]["D_val_a.A"]
    assert not far["D_in_band"] and far["E"] == pytest.approx(50.0)


def test_every_drop_is_held_out_refitted_on_the_others_and_predicted_at_its_offset(monkeypatch):
    campaign, calibration, world = known_campaign(4, 1.0)
    result = run(monkeypatch, campaign, calibration, world)
    refits = [c for c in world.calls if c[0] == "calibrate"]
    predictions = [c for c in world.calls if c[0] == "predict"]
    names = campaign.names
    assert [c[1] for c in refits] == [tuple(n for n in names if n != held) for held in names]
    assert all(c[1] == c[2] for c in refits)                  # each refit on the others' own evaluators
    assert [c[1] for c in predictions] == list(names)
    for (_, name, t_fail, offset, calibration_used), drop in zip(predictions, calibration.drops):
        assert offset == pytest.approx(drop["t_fail_offset"]) and t_fail == pytest.approx(0.05 + offset)
        assert calibration_used == "refit calibration"       # the held-out refit's, not the campaign's
    assert result.simulations == 4 * 14 + 4 * 2
    assert len(result.rows) == 4 and set(result.coverage) == {"D_val_a", "impulse_max", "all"}
    assert validate.headline_rows(result)[0].startswith("  D000 D_val_a.A")


def test_one_drop_cannot_be_validated():
    campaign, calibration, _ = known_campaign(1, 0.0)
    with pytest.raises(ValueError, match="at least two drops"):
        validate.validate_campaign(campaign, calibration)
