"""The channel gains profiled out of the metric (issue 28, item 2; ``fitting.chain_profile``):
the residuals' Jacobian in the gains measured once per floor by re-measuring, and every
residual vector judged under that floor taken as the best gains leave it, under the data
sheet's prior and a noise scale estimated from what they leave.

- linear world: a known gain recovered inside its 95 % interval at the nominal rate over
  many draws; a channel the residuals do not see is "not constrained" (never a value the
  prior alone gives); with no gain, a gain is claimed at about the 5 % rate; a wrong
  model's misfit cannot push a gain out of its prior (while counted as floor-level noise
  it would); a stacked campaign profile is its drops' profiles side by side;
- co-simulated: a drop of the baseline model read through gains 4 % off is explained by
  the baseline under its floor once the gains are profiled, and not when the record
  states them known; a gain the record states is not fitted.
"""
from dataclasses import replace

import numpy as np
import pytest

from rotordrop.chain.instruments import result_to_record
from rotordrop.chain.model import MeasurementChain
from rotordrop.chain.zeros import ZeroPriors
from rotordrop.confidence import INTERVAL_Z
from rotordrop.fitting.evaluator import Evaluator
from rotordrop.fitting.chain_profile import ChainProfile, stacked_profile
from rotordrop.model_file import ModelSpec
from rotordrop.rig_measurement import DEFAULT_GAIN_TOLERANCE
from rotordrop.simulation import scenario_for, simulate
from rotordrop.workers.pool import InlineExecutor

N, CHANNELS = 600, ("x_A", "y_A", "x_B", "y_B")
SD = DEFAULT_GAIN_TOLERANCE / INTERVAL_Z


def profile(seed: int = 0, seen=(0, 1, 2, 3), count=lambda z: z.size) -> ChainProfile:
    """A linear world's profile: per seen channel a smooth signature over the residuals
    (what a 1 % gain moves, ~2 floor units each), unit floor variance."""
    rng = np.random.default_rng(1000 + seed)
    t = np.linspace(0.0, 1.0, N)
    jacobian = np.zeros((N, 4))
    for k in seen:
        jacobian[:, k] = 200.0 * np.sin(2 * np.pi * (k + 1) * t + rng.uniform(0, 2 * np.pi))
    return ChainProfile(CHANNELS, jacobian, np.ones(N), np.full(4, SD), count)


def residuals_of(p: ChainProfile, gains: dict, seed: int, mismatch=None) -> np.ndarray:
    """Residuals at unit gains of a record read through ``gains``: r(g) = r(1) + J (g - 1)
    vanishes but for the noise at the true gains."""
    rng = np.random.default_rng(seed)
    dg = np.array([gains.get(c, 1.0) - 1.0 for c in CHANNELS])
    r = -p.jacobian @ dg + rng.normal(0.0, 1.0, N)
    return r + (mismatch if mismatch is not None else 0.0)


def test_a_gain_is_recovered_inside_its_interval_at_the_nominal_rate():
    gains = {"y_A": 1.04, "x_B": 0.97}
    hits = total = 0
    for seed in range(80):
        p = profile(seed)
        report = p.report(residuals_of(p, gains, seed))
        for c in CHANNELS:
            lo, hi = report["intervals"][c]
            hits += lo <= gains.get(c, 1.0) <= hi
            total += 1
        assert {"y_A", "x_B"} <= set(report["significant"])
    assert 0.9 <= hits / total <= 1.0, hits / total


def test_a_channel_the_residuals_do_not_see_is_not_constrained():
    p = profile(0, seen=(1, 2, 3))
    report = p.report(residuals_of(p, {"x_A": 1.04}, 0))
    assert "x_A" in report["not_constrained"] and report["values"]["x_A"] is None
    assert report["intervals"]["x_A"] is None and "x_A" not in report["significant"]


def test_without_a_gain_one_is_claimed_at_about_the_test_level():
    claimed = 0
    for seed in range(80):
        p = profile(seed)
        claimed += len(p.report(residuals_of(p, {}, seed))["significant"])
    assert claimed / (80 * 4) <= 0.1, claimed       # 5 % nominal


def test_a_wrong_models_misfit_is_held_back_by_the_prior():
    """A model that misses physics leaves a smooth misfit of tens of floor units that the
    x_A gain's signature could absorb most of: counted as floor-level noise the gain goes
    far out of its prior (the fall's regression read D07's missing side load as an x gain
    of 1.24); counted as the correlated misfit it is, the prior holds it."""
    p = profile(3, count=lambda z: z.size / 50.0)     # a coherent misfit: n / n_eff ~ 50, as on D07
    # 0.16 of x_A's signature (a gain of 0.84 would take it) beside what no gain explains
    mismatch = 0.16 * p.jacobian[:, 0] + 15.0 * np.sin(np.linspace(0, 7, N))
    r = residuals_of(p, {}, 3, mismatch)
    naive = replace(p, count=None)
    assert abs(naive.step(r)[0]) > 3 * DEFAULT_GAIN_TOLERANCE
    assert abs(p.step(r)[0]) < DEFAULT_GAIN_TOLERANCE
    # and once the model is right the same profile reads the gain
    right = residuals_of(p, {"x_A": 1.03}, 3)
    assert p.step(right)[0] == pytest.approx(0.03, abs=0.005)


def test_the_profile_of_a_stack_is_its_drops_profiles_side_by_side():
    class Member:
        def __init__(self, p):
            self.profile, self.variance = p, p.variance

        def unprofiled_count(self, z):
            return float(z.size)

    a, b = profile(4), profile(5, seen=(1, 3))
    stacked = stacked_profile([Member(a), Member(b)])
    ra, rb = residuals_of(a, {"y_A": 1.02}, 4), residuals_of(b, {"y_B": 0.98}, 5)
    joint = stacked.profiled(np.concatenate([ra, rb]))
    assert np.allclose(joint, np.concatenate([a.profiled(ra), b.profiled(rb)]), atol=1e-9)
    assert len(stacked.channels) == 8 and stacked.channels[4] == "x_A[1]"


def test_stated_gains_are_not_fitted_and_tolerances_of_zero_profile_nothing():
    assert not ZeroPriors(0.0, 0.0, 0.0).profiled
    priors = ZeroPriors(0.0, 0.0, DEFAULT_GAIN_TOLERANCE, frozenset({"y_A"}))
    assert priors.gain_channels == ("x_A", "x_B", "y_B") and priors.fall_parameters == 3


T_FAIL, RATE = 0.05, 20000.0


def _drop_through(gains: dict, stated: dict | None = None):
    """A record of the baseline through ``gains`` (stating ``stated``) and its evaluator."""
    model = ModelSpec()
    result = simulate(model, scenario_for(model, 1047.2, T_FAIL, 0.12), rate=RATE)
    record = result_to_record(result, noise=True, seed=5, name=f"gained{sorted((stated or {}).items())}",
                              chain=MeasurementChain(gains=gains))
    record.measurement = dict(stated or {})
    return Evaluator(record, pool=InlineExecutor()), model


def test_a_drop_read_through_gains_is_explained_once_they_are_profiled():
    gains = {"y_A": 1.04, "y_B": 0.96}
    evaluator, model = _drop_through(gains)
    floor = evaluator.floor_of(model)
    assert floor.profile is not None and floor.profile.channels == CHANNELS
    residuals = evaluator.evaluate(model).residuals
    explained = floor.whitened(residuals)
    report = floor.profile.report(residuals)
    for c, g in gains.items():    # within twice its 95 % half-width (one draw: the rate test is above)
        lo, hi = report["intervals"][c]
        assert abs(report["values"][c] - g) <= hi - lo and not lo <= 1.0 <= hi, (c, report["intervals"][c])
    known, _ = _drop_through(gains, {"gain_tolerance": 0.0})
    blind_floor = known.floor_of(model)
    assert blind_floor.profile is None
    blind = blind_floor.whitened(known.evaluate(model).residuals)
    assert explained < 1.5 and blind > 3 * explained, (explained, blind)


def test_a_gain_the_record_states_is_not_fitted():
    evaluator, model = _drop_through({"y_A": 1.04}, {"gains": {"y_A": 1.04}})
    floor = evaluator.floor_of(model)
    assert floor.profile.channels == ("x_A", "x_B", "y_B")
    assert floor.whitened(evaluator.evaluate(model).residuals) < 1.5      # the chain reads y_A through 1.04


def test_a_gains_interval_widened_by_the_physics_is_decided_again():
    """``gains.widened_gains``: each interval widened about its value by its factor; a gain
    whose widened interval holds 1 is no longer significant, one whose half-width reaches
    the prior's is not constrained (no value), and a factor of 1 changes nothing."""
    from rotordrop.fitting.gains import widened_gains
    found = {"values": {"x_A": 1.02, "y_A": 1.04, "x_B": 1.01}, "profiled": True, "prior_95": 0.05,
             "intervals": {"x_A": [1.01, 1.03], "y_A": [1.035, 1.045], "x_B": [0.995, 1.025]},
             "not_constrained": [], "significant": {"x_A": 1.02, "y_A": 1.04}, "given": {}, "at_prior_edge": []}
    out = widened_gains(found, {"x_A": 3.0, "y_A": 1.0, "x_B": 4.0})
    assert out["intervals"]["x_A"] == pytest.approx([0.99, 1.05]) and "x_A" not in out["significant"]
    assert out["intervals"]["y_A"] == pytest.approx(found["intervals"]["y_A"]) and out["significant"]["y_A"] == 1.04
    assert out["values"]["x_B"] is None and "x_B" in out["not_constrained"]      # 0.06 >= 0.9 x 0.05
    assert found["intervals"]["x_A"] == [1.01, 1.03]                              # the input is left as it was
