"""Campaigns (issue 23): one model fitted to many drops, each with its own failure-instant
offset, on worlds whose residual is linear in the parameters (the answer known, no
co-simulation), and the refusal of bad campaign files.

- the joint fit finds the shared truth, and its 95 % intervals cover it at their nominal
  rate over seeds;
- a campaign pins a parameter down better than any of its drops alone;
- the consistency check flags friction that changes with speed, and not one that does not.
"""
import shutil
from pathlib import Path

import numpy as np
import pytest

from rotordrop.analysis.residuals import Block
from rotordrop.campaign.calibrate import calibrate_campaign, drop_by_drop, drop_fit
from rotordrop.campaign.campaign_file import Campaign, CampaignError, campaign_from_paths, read_campaign
from rotordrop.campaign.consistency import ALPHA, consistency, coordinate_names
from rotordrop.fitting.floor import Floor
from rotordrop.cli import main
from rotordrop.model_file import ModelSpec

from tests.helpers.linear_world import DropStub, LinearEvaluator

N = 400
SIGMA = 0.01
SCALES = {"mu": 0.1, "Fx": 20.0, "Fy": 20.0, "offset": 5e-4, "ua": 2e-5, "ub": 2e-5}


Record = DropStub


def parameters_of(model: ModelSpec) -> dict:
    effects = model.effects
    u, phase = effects.get("unbalance", {}).get("u", 0.0), effects.get("unbalance", {}).get("phase", 0.0)
    return {"mu": effects.get("contact_friction", {}).get("mu", 0.0), "ua": u * np.cos(phase), "ub": u * np.sin(phase),
            "Fx": effects.get("side_load", {}).get("Fx", 0.0), "Fy": effects.get("side_load", {}).get("Fy", 0.0),
            "offset": model.t_fail_offset}


class DropWorld(LinearEvaluator):
    """One drop of a linear world: the residual is linear in each parameter's value.  The
    side load's signature leans on friction's by an angle that turns with the drop's
    speed, so one drop alone confuses them and drops at several speeds tell them apart."""
    scales = SCALES

    def __init__(self, record: Record, truth: dict, seed: int):
        rng = np.random.default_rng(seed)
        x = np.linspace(0.0, 2 * np.pi, N, endpoint=False)
        lean = 0.3 + record.speed0 / 1000.0
        self.record = record
        self.gradients = {"mu": 0.05 * np.sin(2 * x),
                          "Fx": 0.05 * np.sin(5 * x),
                          "Fy": 0.05 * (np.cos(lean) * np.sin(2 * x) + np.sin(lean) * np.cos(7 * x)),
                          "offset": 0.05 * np.sin(11 * x),
                          "ua": 0.05 * np.sin(13 * x), "ub": 0.05 * np.cos(13 * x)}
        self.truth = {k: truth.get(k, 0.0) for k in SCALES}
        if "u" in truth:    # the machine's unbalance, seen at this drop's own phase
            self.truth.update(ua=truth["u"] * np.cos(truth["phase"]), ub=truth["u"] * np.sin(truth["phase"]))
        self.noise_draw = rng.normal(0.0, SIGMA, N)
        self.floor = Floor(np.full(N, SIGMA ** 2), np.zeros(N), np.zeros(N), np.zeros(N),
                           [Block("windows", 0, N, 4, 0, 1.0)])
        self.weights, self.simulations, self.progress = None, 0, None

    def parameters_of(self, model) -> dict:
        return parameters_of(model)


def campaign_world(truths: list[dict], speeds, seed=0):
    records = [Record(f"S{i}", s) for i, s in enumerate(speeds)]
    worlds = [DropWorld(r, t, seed * 100 + i) for i, (r, t) in enumerate(zip(records, truths))]
    return Campaign("linear", records, ModelSpec()), worlds


EFFECTS = ["contact_friction", "side_load"]
TRUTH = {"mu": 0.11, "Fx": 0.0, "Fy": -10.0}


def test_the_joint_fit_finds_the_shared_truth_and_each_drops_offset():
    offsets = [0.0, 3e-4, -2e-4]
    truths = [{**TRUTH, "offset": o} for o in offsets]
    campaign, worlds = campaign_world(truths, [500.0, 700.0, 900.0])
    fit = calibrate_campaign(campaign, EFFECTS, evaluators=worlds)
    assert fit.values["contact_friction"]["mu"] == pytest.approx(0.11, abs=0.01)
    assert fit.values["side_load"]["Fy"] == pytest.approx(-10.0, abs=1.5)
    assert [d["t_fail_offset"] for d in fit.drops] == pytest.approx(offsets, abs=5e-5)
    assert all(d["whitened"] < 1.2 and d["whitened_before"] > 2 for d in fit.drops)
    assert fit.model.t_fail_offset == 0.0       # the offsets belong to the drops, not the model
    mu = fit.intervals["contact_friction"]["mu"]
    assert mu[0] < 0.11 < mu[1]


def test_each_drop_sees_the_shared_unbalance_at_its_own_phase():
    phases = [2.5, -1.0, 0.3]
    campaign, worlds = campaign_world([{"mu": 0.11, "u": 2e-5, "phase": p} for p in phases], [500.0, 700.0, 900.0])
    fit = calibrate_campaign(campaign, ["unbalance", "contact_friction"], evaluators=worlds,
                             start={"unbalance": {"u": 1e-5, "phase": 0.0}})
    assert fit.values["unbalance"]["u"] == pytest.approx(2e-5, rel=0.05)
    assert [d["phases"]["unbalance.phase"] for d in fit.drops] == pytest.approx(phases, abs=0.05)
    assert fit.values["unbalance"]["phase"] == pytest.approx(phases[0], abs=0.05)   # the first drop's
    assert "unbalance[S1]" in str(fit.candidate.groups()) and fit.candidate.size == 3 + 3 + 2
    u = fit.intervals["unbalance"]["u"]
    assert u[0] < 2e-5 < u[1]


def test_the_joint_intervals_cover_the_truth_at_their_nominal_rate():
    covered, runs = {"mu": 0, "Fy": 0}, 120
    for seed in range(runs):
        campaign, worlds = campaign_world([TRUTH] * 3, [500.0, 700.0, 900.0], seed=seed + 1)
        fit = calibrate_campaign(campaign, EFFECTS, evaluators=worlds)
        covered["mu"] += fit.intervals["contact_friction"]["mu"][0] <= 0.11 <= fit.intervals["contact_friction"]["mu"][1]
        covered["Fy"] += fit.intervals["side_load"]["Fy"][0] <= -10.0 <= fit.intervals["side_load"]["Fy"][1]
    # 95 % nominal; the binomial's 2.5-sigma band at 120 runs is +- 5 %; the dispersion
    # factor max(1, W^2) only widens
    for name, count in covered.items():
        assert 0.89 <= count / runs <= 1.0, (name, count)


def test_a_campaign_pins_a_parameter_better_than_any_of_its_drops():
    campaign, worlds = campaign_world([TRUTH] * 3, [500.0, 700.0, 900.0], seed=7)
    joint = calibrate_campaign(campaign, EFFECTS, evaluators=worlds)
    singles = drop_by_drop(campaign, EFFECTS, evaluators=worlds)
    width = lambda fit: np.diff(fit.intervals["side_load"]["Fy"])[0]    # noqa: E731
    assert all(width(joint) < 0.8 * width(s) for s in singles)


def test_the_consistency_check_flags_friction_that_changes_with_speed():
    speeds = [500.0, 700.0, 900.0, 1047.0]
    changing = [{**TRUTH, "mu": 0.06 + 0.06 * s / 1000.0} for s in speeds]
    for truths, flagged in ((changing, True), ([TRUTH] * 4, False)):
        campaign, worlds = campaign_world(truths, speeds, seed=3)
        fits = drop_by_drop(campaign, EFFECTS, evaluators=worlds)
        names = coordinate_names(fits[0].candidate.physical)
        assert names == ["contact_friction.mu", "side_load.Fx", "side_load.Fy"]
        report = {c["coordinate"]: c for c in consistency([drop_fit(f) for f in fits], names)}
        mu = report["contact_friction.mu"]
        assert mu["flagged"] is flagged, mu
        assert (mu["p_value"] < ALPHA) is flagged
        if flagged:
            assert mu["trend_with_speed"]["significant"] and mu["trend_with_speed"]["slope_z_per_rad_s"] > 0
        assert not report["side_load.Fy"]["flagged"]


# ----- campaign files: what is refused, with exit 2 and the file named ----------------------

CAMPAIGN_DATA = Path(__file__).resolve().parent.parent / "rotordrop" / "data" / "independent" / "campaign"


@pytest.fixture
def drops(tmp_path):
    for name in ("C01", "C02"):
        for suffix in (".toml", ".csv"):
            shutil.copy(CAMPAIGN_DATA / f"{name}{suffix}", tmp_path / f"{name}{suffix}")
    return tmp_path


def write_campaign(folder: Path, records, extra: str = "") -> Path:
    path = folder / "campaign.toml"
    path.write_text('format = "rotordrop-campaign/1"\nname = "two speeds"\n'
                    f"records = [{', '.join(repr(r) for r in records)}]\n{extra}")
    return path


def test_a_campaign_file_lists_its_records_and_what_is_shared(drops):
    campaign = read_campaign(write_campaign(drops, ["C01.toml", "C02.toml"],
                                            '[shared]\neffects = ["contact_friction", "side_load"]\n'))
    assert campaign.names == ("C01", "C02") and campaign.name == "two speeds"
    assert [r.speed0 for r in campaign.records] == [500.0, 700.0]
    assert campaign.effects == ["contact_friction", "side_load"] and campaign.model.rig == "reference"
    assert campaign_from_paths([drops / "campaign.toml"]).names == ("C01", "C02")


@pytest.mark.parametrize("case, message", [
    ("missing", "record file not found"),
    ("same file", "given twice"),
    ("same samples", "the same samples as"),
    ("another rig", "not of the campaign model's rig"),
    ("unknown effect", "unknown effect"),
])
def test_bad_campaigns_are_refused_naming_the_file(drops, case, message, capsys):
    records = {"missing": ["C01.toml", "C09.toml"], "same file": ["C01.toml", "./C01.toml"],
               "same samples": ["C01.toml", "C01b.toml"], "another rig": ["C02.toml", "C01s.toml"],
               "unknown effect": ["C01.toml"]}[case]
    text = (drops / "C01.toml").read_text()
    (drops / "C01b.toml").write_text(text.replace("[notes]", "[notes]\nrenamed = true"))
    (drops / "C01s.toml").write_text(text.replace('rig = "reference"', 'rig = "stepped"'))
    extra = '[shared]\neffects = ["no_such_effect"]\n' if case == "unknown effect" else ""
    if case == "same samples":      # another name, the same samples
        shutil.copy(drops / "C01.csv", drops / "C01b.csv")
        (drops / "C01b.toml").write_text(text.replace('data = "C01.csv"', 'data = "C01b.csv"'))
    path = write_campaign(drops, records, extra)
    with pytest.raises(CampaignError, match=message):
        read_campaign(path)
    code = main(["campaign", "diagnose", str(path), "--json", str(drops / "d.json")])
    err = capsys.readouterr().err
    assert code == 2 and message in err and str(drops) in err and len(err.strip().splitlines()) == 1
    assert not (drops / "d.json").exists()


def test_campaign_calibrate_refuses_a_missing_model_and_writes_nothing(drops, capsys):
    out = drops / "fitted.toml"
    code = main(["campaign", "calibrate", str(drops / "none.toml"), str(drops / "C01.toml"), str(drops / "C02.toml"),
                 "--effect", "contact_friction", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "none.toml" in err and "not found" in err
    assert not out.exists() and not (drops / "fitted.calibration.json").exists()


def test_a_campaign_forms_second_start_is_the_best_of_another_tilt():
    """campaign.forms._other_valley: of the ranked starts, the best whose first coefficient
    differs from the best's (another tilt of the law, where a second fit may find the
    valley the first missed); none where every start shares it."""
    from rotordrop.campaign.forms import _other_valley
    from rotordrop.fitting.forms.catalog import FORM_BY_NAME
    form = FORM_BY_NAME["friction_vs_slip"]

    def start(mu, c1):
        return {"contact_friction": {"mu": mu}, "friction_vs_slip_1": {"c1": c1}}

    ranked = [start(0.068, 0.04), start(0.070, 0.04), start(0.044, 0.06), start(0.02, 0.08)]
    assert _other_valley(form, ranked) == start(0.044, 0.06)
    assert _other_valley(form, ranked[:2]) is None
    assert _other_valley(form, ranked[:1]) is None
