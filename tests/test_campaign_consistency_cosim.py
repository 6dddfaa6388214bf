"""The consistency check's per-drop fits on co-simulated drops (issue 30 item 5;
docs/campaigns.md, "The consistency check"): two short drops of one campaign whose
friction differs between them (0.09 at 700 rad/s, 0.15 at 1000 rad/s), so that the joint
fit's value is far from each drop's own.  Each drop's refit from the joint fit must be a
converged fit of that drop: its value inside its own 95 % interval, the interval no wider
than the drop's own diagnosis gives for the same parameter (and holding the drop's
truth), and the check flags the difference."""
import pytest

from rotordrop.campaign.calibrate import calibrate_campaign, drop_by_drop, drop_fit
from rotordrop.campaign.campaign_file import Campaign
from rotordrop.campaign.consistency import consistency, coordinate_names
from rotordrop.fitting.diagnose import diagnose
from rotordrop.model_file import ModelSpec
from rotordrop.simulation import scenario_for, simulate_record

MUS = {700.0: 0.09, 1000.0: 0.15}
T_END = 0.15
WIDER = 1.05      # the interval may exceed the diagnosis's by its profile's resolution, no more


@pytest.fixture(scope="module")
def campaign_fits(private_fmu_cache):
    records = []
    for k, (speed, mu) in enumerate(MUS.items()):
        truth = ModelSpec().with_effect("contact_friction", {"mu": mu})
        records.append(simulate_record(truth, scenario_for(truth, speed0=speed, t_end=T_END), noise=True,
                                       seed=60 + k, name=f"drop-{int(speed)}"))
    campaign = Campaign("two frictions", records, ModelSpec(), ["contact_friction"])
    alone = [diagnose(r, effects=["contact_friction"], parameters=(), limits=False, forms=False) for r in records]
    joint = calibrate_campaign(campaign, ["contact_friction"])
    fits = drop_by_drop(campaign, ["contact_friction"], start=joint.values)
    return records, alone, joint, fits


def test_each_drops_refit_is_converged_inside_its_interval_and_no_wider_than_its_own_diagnosis(campaign_fits):
    records, alone, joint, fits = campaign_fits
    for record, diagnosis, fit in zip(records, alone, fits):
        assert diagnosis.missing_effects == ["contact_friction"], diagnosis.missing_effects
        value = fit.values["contact_friction"]["mu"]
        low, high = fit.intervals["contact_friction"]["mu"]
        own_low, own_high = diagnosis.intervals["contact_friction"]["mu"]
        assert low < value < high, (record.name, value, low, high)
        # not at an edge: the value is a minimum of its own drop, inside the middle 80 % of its interval
        assert 0.1 < (value - low) / (high - low) < 0.9, (record.name, value, low, high)
        assert high - low <= WIDER * (own_high - own_low), (record.name, (low, high), (own_low, own_high))
        assert low <= MUS[record.speed0] <= high, (record.name, MUS[record.speed0], low, high)


def test_the_check_flags_the_friction_that_differs_between_the_drops(campaign_fits):
    _, _, joint, fits = campaign_fits
    check = consistency([drop_fit(f) for f in fits], coordinate_names(joint.candidate.physical), joint.z)[0]
    assert check["coordinate"] == "contact_friction.mu"
    assert check["flagged"] and check["p_value"] < 1e-6, check
