"""The failure instant measured, not trusted (issue 20): the offset of the physical
failure from the logged t_fail is found on the fall (analysis.onset) and carried by every
evaluation as a coordinate (fitting.coordinates.OFFSET, calibrate.Candidate.timed)."""
from dataclasses import replace

import numpy as np
import pytest

from rotordrop.confidence import INTERVAL_Z

from rotordrop.chain.model import MAX_OFFSET
from rotordrop.analysis.onset import onset_shift, shifted
from rotordrop.fitting.calibrate import effect_candidate, joint_candidate, offset_candidate, timed
from rotordrop.fitting.failure_instant import offset_report
from rotordrop.model_file import ModelSpec
from rotordrop.simulation import result_to_record, scenario_for, simulate, simulate_record

T_FAIL, SPAN = 0.03, 0.012     # s: a short drop, the fall and the first impacts


def drop(model, noise=False, seed=None):
    scenario = scenario_for(model, t_fail=T_FAIL, t_end=T_FAIL + SPAN)
    if noise:
        return simulate_record(model, scenario, noise=True, seed=seed, name="offset")
    return result_to_record(simulate(model, scenario, max_step=1e-4), noise=False)


@pytest.fixture(scope="module")
def template():
    return drop(ModelSpec())


@pytest.mark.parametrize("offset", [-2e-3, -0.7e-3, 0.0, 0.6e-3, 2e-3])
def test_the_fall_onset_recovers_an_offset_from_minus_2_to_plus_2_ms(template, offset):
    record = drop(replace(ModelSpec(), t_fail_offset=offset), noise=True, seed=11)
    assert record.t_fail == pytest.approx(T_FAIL)            # the record logs the trigger, not the physics
    shift = onset_shift(record, template, noise_sigma=1e-6)
    assert shift.sigma < 1e-5                                 # 1 um of noise: microseconds, not a sample
    assert shift.value == pytest.approx(offset, abs=max(5 * shift.sigma, 5e-6))


def test_a_time_shift_of_a_levitating_rotor_is_a_later_failure(template):
    later = drop(replace(ModelSpec(), t_fail_offset=0.5e-3))
    moved = shifted(template, 0.5e-3)
    early = template.t < T_FAIL + 0.004                      # the fall, before the first impact
    for plane in "AB":
        assert np.max(np.abs(moved.y[plane][early] - later.y[plane][early])) < 2e-8   # m


def test_the_offset_is_the_last_coordinate_of_a_timed_candidate_and_never_a_parameter():
    friction = timed(effect_candidate(ModelSpec(), "contact_friction"))
    z = friction.to_z({"mu": 0.2}, 0.8e-3)
    model = friction.model(z)
    assert model.t_fail_offset == pytest.approx(0.8e-3) and model.effects["contact_friction"]["mu"] == pytest.approx(0.2)
    assert friction.values(z) == {"mu": pytest.approx(0.2)}
    lo, hi = friction.bounds()
    assert friction.values(lo)["mu"] == 0.0 and OFFSET_RANGE(friction, lo, hi) == pytest.approx(2 * MAX_OFFSET)
    joint = joint_candidate(ModelSpec(), [friction, timed(effect_candidate(ModelSpec(), "windage"))], with_offset=True)
    assert joint.size == 3 and all(not p.timed for p in joint.parts)
    assert offset_candidate(ModelSpec()).pinned([-10.0]) == ["t_fail_offset.t_fail_offset"]


def OFFSET_RANGE(candidate, lo, hi):
    return candidate.offset(hi) - candidate.offset(lo)


def test_the_report_says_when_the_logged_instant_is_off_by_more_than_its_interval():
    assert offset_report(8e-4, [7.8e-4, 8.2e-4], 0.05)["logged_is_off"]
    assert not offset_report(1e-6, [-2e-5, 2e-5], 0.05)["logged_is_off"]
    assert offset_report(8e-4, [7.8e-4, 8.2e-4], 0.05)["physical_t_fail"] == pytest.approx(0.0508)


# ----- an estimated probe filter's delay ------------------------------------------------------------------------------
def test_an_estimated_probe_filters_delay_widens_the_interval_and_a_given_one_does_not():
    """A first-order low-pass delays the fall by 1 / (2 pi f): an offset cannot be told from
    it, so where f is estimated the interval carries its uncertainty; the two realisations
    of its pole at the samples (the recursion and the same one sample later) bound the
    analog filter's delay and lie exactly one sample apart."""
    import math

    from rotordrop.chain.estimate import effective_chain, probe_delay_uncertainty
    from rotordrop.rig import load_rig
    from tests.test_measurement_chain import noise_record

    rig = load_rig("reference")
    record = noise_record(3000.0, seed=7)
    chain, notes = effective_chain(record, rig)
    delay = probe_delay_uncertainty(record, chain, notes)
    assert delay["delay"] == pytest.approx(1.0 / (2 * math.pi * chain.probe_bandwidth))
    below, above = delay["realisation"]
    assert below > 0 and above > 0 and (below + above) * record.rate == pytest.approx(1.0)
    # on the modelled noise the second estimator agrees with the first to a few of its errors
    assert abs(delay["lag_one_bandwidth_hz"] - chain.probe_bandwidth) < 0.15 * chain.probe_bandwidth
    report = offset_report(1e-5, [0.0, 2e-5], 0.2, delay)
    low, high = report["interval"]
    assert report["fit_interval"] == [0.0, 2e-5]
    assert low == pytest.approx(1e-5 - math.hypot(1e-5, INTERVAL_Z * delay["sigma"]) - below)
    assert high == pytest.approx(1e-5 + math.hypot(1e-5, INTERVAL_Z * delay["sigma"]) + above)
    given = replace(record, measurement={"probe_bandwidth": 3000.0})
    assert probe_delay_uncertainty(given, *effective_chain(given, rig)) is None
    assert offset_report(1e-5, [0.0, 2e-5], 0.2, None)["interval"] == [0.0, 2e-5]
