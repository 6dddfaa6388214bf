"""The channel gains profiled out of every comparison (issue 28, item 2): on the fall, per
channel, record - simulation regressed on [1, the simulation] under the data sheet's
priors (``chain.zeros.fit_fall``), the sample variance from batch means.

- linear world: a fall of known gain, zero and noise; the gain is recovered inside its
  95 % interval at the nominal rate over many draws; a channel the fall hardly moves is
  "not constrained" (never a value the prior alone gives); with no gain, a gain is
  claimed (interval excluding 1) at about the 5 % rate; a wrong model's smooth mismatch
  cannot push a gain out of its prior; a held gain is taken as given;
- co-simulated: a drop of the baseline model read through gains 4 % off is explained by
  the baseline once the gains are profiled (its error near that of the true chain) and not
  when the gains are taken as 1; a gain the record states is not fitted.
"""
import numpy as np
import pytest

from rotordrop.analysis.comparator import Comparator
from rotordrop.chain.instruments import result_to_record
from rotordrop.chain.model import MeasurementChain
from rotordrop.chain.zeros import ZeroFit, ZeroPriors, ZeroRows, fit_fall
from rotordrop.confidence import INTERVAL_Z
from rotordrop.model_file import ModelSpec
from rotordrop.planes import POSITION_COLUMNS
from rotordrop.records import DropRecord
from rotordrop.rig_measurement import DEFAULT_GAIN_TOLERANCE, TYPICAL_ZERO_TOLERANCE
from rotordrop.simulation import scenario_for, simulate

RATE, T_FAIL, FALL, NOISE, CLEARANCE = 20000.0, 0.05, 0.03, 1e-6, 250e-6
PRIORS = ZeroPriors(TYPICAL_ZERO_TOLERANCE, 0.0, DEFAULT_GAIN_TOLERANCE)


def record_of(values: dict, t) -> DropRecord:
    return DropRecord(name="w", t=t, x={p: values[f"x_{p}"] for p in "AB"}, y={p: values[f"y_{p}"] for p in "AB"},
                      speed=np.full(t.size, 1000.0), rig="reference", speed0=1000.0, t_fail=T_FAIL, rate=RATE)


def world(seed: int, gains: dict, zeros: dict | None = None, mismatch=None):
    """The fall of a linear world: y falls onto the clearance (a parabola, then rests at
    -clearance), x stays within 0.3 um (a fall straight down); the record reads gain x motion + zero + white
    noise (+ ``mismatch(t)`` on y_A: what a wrong model misses)."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, T_FAIL + FALL, 1.0 / RATE)
    fall = np.clip((t - T_FAIL) / 0.007, 0.0, 1.0) ** 2
    truth = {c: (-CLEARANCE * fall if c[0] == "y" else 0.3e-6 * np.sin(2 * np.pi * 17.0 * t + k))
             for k, c in enumerate(POSITION_COLUMNS)}
    measured = {c: gains.get(c, 1.0) * truth[c] + (zeros or {}).get(c, 0.0) + rng.normal(0.0, NOISE, t.size)
                for c in POSITION_COLUMNS}
    if mismatch is not None:
        measured["y_A"] = measured["y_A"] + np.where(t >= T_FAIL, mismatch(t - T_FAIL), 0.0)
    return record_of(measured, t), record_of(truth, t)


def fitted(measured, model, priors=PRIORS, held=None) -> ZeroFit:
    rows = ZeroRows(measured.t < T_FAIL, measured.t >= T_FAIL, np.zeros((int(np.sum(measured.t < T_FAIL)), 0)))
    fit = ZeroFit(priors)
    fit_fall(fit, measured, model, rows, {}, {}, held)
    return fit


def test_a_gain_is_recovered_inside_its_interval_at_the_nominal_rate():
    gains = {"y_A": 1.04, "y_B": 0.97}
    hits = total = 0
    for seed in range(60):
        report = fitted(*world(seed, gains, {"y_A": 8e-6})).gains_dict()
        for c in ("y_A", "y_B"):
            lo, hi = report["intervals"][c]
            hits += lo <= gains[c] <= hi
            total += 1
        assert {"y_A", "y_B"} <= set(report["significant"])
    assert 0.88 <= hits / total <= 1.0, hits / total


def test_a_channel_the_fall_does_not_move_is_not_constrained():
    report = fitted(*world(0, {"x_A": 1.04})).gains_dict()
    assert "x_A" in report["not_constrained"] and report["values"]["x_A"] is None
    assert report["intervals"]["x_A"] is None and "x_A" not in report["significant"]


def test_without_a_gain_one_is_claimed_at_about_the_test_level():
    claimed = sum(len(fitted(*world(seed, {})).gains_dict()["significant"]) for seed in range(60))
    assert claimed / (60 * 2) <= 0.12, claimed    # two channels the fall constrains, 5 % nominal


def test_a_wrong_models_smooth_mismatch_is_held_back_by_the_prior():
    """A force the model lacks bends the fall by 10 um: the batch means count it as a few
    pieces, so the gain moves no further than the prior allows and its interval is wide."""
    fit = fitted(*world(1, {}, mismatch=lambda s: -10e-6 * np.sin(np.pi * s / FALL)))
    assert abs(fit.gains["y_A"] - 1.0) < DEFAULT_GAIN_TOLERANCE
    half = INTERVAL_Z * np.sqrt(fit.gain_variance["y_A"])
    assert half > 10 * INTERVAL_Z * np.sqrt(fitted(*world(1, {})).gain_variance["y_A"])


def test_a_held_gain_is_taken_as_given_and_the_zero_fitted_with_it():
    measured, model = world(2, {"y_A": 1.03}, {"y_A": 6e-6})
    fit = fitted(measured, model, held={"y_A": 1.03})
    assert fit.gains["y_A"] == 1.03 and fit.gain_variance["y_A"] == 0.0
    assert abs(fit.zeros["y_A"] - 6e-6) < 0.5e-6


def test_tolerances_of_zero_profile_nothing_and_stated_gains_are_not_fitted():
    assert not ZeroPriors(0.0, 0.0, 0.0).profiled
    priors = ZeroPriors(0.0, 0.0, DEFAULT_GAIN_TOLERANCE, frozenset({"y_A"}))
    assert priors.profiled and priors.gain_channels == ("x_A", "x_B", "y_B")
    fit = fitted(*world(3, {"y_A": 1.04}), priors=priors)
    assert set(fit.gains) == {"x_A", "x_B", "y_B"}
    assert fit.as_dict() is None       # zeros and drifts known: none reported


def _drop_through(gains: dict, stated: dict | None = None):
    """(a record of the baseline through ``gains``, stating ``stated``; the baseline's
    simulation as the comparison sees it, through unit gains; the same through ``gains``)."""
    model = ModelSpec()
    result = simulate(model, scenario_for(model, 1047.2, T_FAIL, 0.12), rate=RATE)
    record = result_to_record(result, noise=True, seed=5, name="gained", chain=MeasurementChain(gains=gains))
    record.measurement = dict(stated or {})
    return (record, result_to_record(result, noise=False, name="model"),
            result_to_record(result, noise=False, name="model", chain=MeasurementChain(gains=gains)))


def rms(values) -> float:
    return float(np.sqrt(np.mean(values ** 2)))


def test_a_drop_read_through_gains_is_explained_once_they_are_profiled():
    gains = {"y_A": 1.04, "y_B": 0.96}
    record, model, through_truth = _drop_through(gains)
    profiled = Comparator(record)
    error = rms(profiled.residuals(model))
    found = profiled.zeros.gains_dict()
    for c, g in gains.items():    # within twice its 95 % half-width (one draw: the rate test is above)
        lo, hi = found["intervals"][c]
        assert abs(found["values"][c] - g) <= hi - lo and not lo <= 1.0 <= hi, (c, found["intervals"][c])
    known = Comparator(_drop_through(gains, {"gain_tolerance": 0.0})[0])
    assert not known.priors.profiled
    blind = rms(known.residuals(model))
    right = rms(known.residuals(through_truth))
    assert error < 1.2 * right and blind > 3 * right, (error, right, blind)


def test_a_gain_the_record_states_is_not_fitted():
    record, _, through_truth = _drop_through({"y_A": 1.04}, {"gains": {"y_A": 1.04}})
    comparator = Comparator(record)
    comparator.residuals(through_truth)
    assert "y_A" not in comparator.zeros.gains and set(comparator.zeros.gains) == {"x_A", "x_B", "y_B"}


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
