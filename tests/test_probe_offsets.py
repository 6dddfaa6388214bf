"""The probes' zeros and drifts (issue 28): put into a record by the chain, profiled out of
every comparison on the levitated samples under the data sheet's priors.

- linear world: a levitated window of known zero, drift and noise; the fit recovers both
  inside their 95 % intervals at the nominal rate over many draws, and with no data the
  prior holds them at zero with the prior's width;
- the chain: a simulation measured through zeros and drifts reads exactly gain x position
  + zero + drift x t;
- co-simulated: a record of the baseline model through unknown zeros and a drift is
  explained by the baseline (whitened error ~1) once they are profiled out, and far from
  it when they are not; a correct model's comparison is not made worse by the profiling.
"""
from dataclasses import replace

import numpy as np
import pytest

from rotordrop.analysis.compare import compare
from rotordrop.chain.offsets import OffsetPriors, fit_offsets, levitated_window
from rotordrop.analysis.comparator import Comparator
from rotordrop.confidence import INTERVAL_Z
from rotordrop.model_file import ModelSpec
from rotordrop.planes import POSITION_COLUMNS
from rotordrop.records import DropRecord
from rotordrop.chain.model import MeasurementChain
from rotordrop.rig import DEFAULT_DRIFT_TOLERANCE, DEFAULT_ZERO_TOLERANCE, load_rig
from rotordrop.simulation import scenario_for, simulate
from rotordrop.chain.instruments import result_to_record

PRIORS = OffsetPriors(DEFAULT_ZERO_TOLERANCE, DEFAULT_DRIFT_TOLERANCE)
RATE, T_FAIL, NOISE = 20000.0, 0.05, 1e-6


def levitated(values: dict, t) -> DropRecord:
    x = {p: values[f"x_{p}"] for p in "AB"}
    y = {p: values[f"y_{p}"] for p in "AB"}
    return DropRecord(name="levitated", t=t, x=x, y=y, speed=np.full(t.size, 1000.0), rig="reference",
                      speed0=1000.0, t_fail=T_FAIL, rate=RATE)


def world(seed: int, zeros: dict, drifts: dict):
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 0.06, 1.0 / RATE)
    truth = {c: 1e-6 * np.sin(2 * np.pi * 17.0 * t + k) for k, c in enumerate(POSITION_COLUMNS)}
    measured = {c: truth[c] + zeros.get(c, 0.0) + drifts.get(c, 0.0) * t + rng.normal(0.0, NOISE, t.size)
                for c in POSITION_COLUMNS}
    return levitated(measured, t), levitated(truth, t)


def test_zeros_and_drifts_are_recovered_inside_their_intervals_at_the_nominal_rate():
    zeros, drifts = {"x_A": 12e-6, "y_B": -7e-6}, {"y_A": 3e-6, "x_B": -2e-6}
    hits, total = 0, 0
    for seed in range(40):
        measured, model = world(seed, zeros, drifts)
        keep = levitated_window(measured, 0.005, T_FAIL - 2.5e-3)
        fit, _ = fit_offsets(measured, model, keep, np.zeros((int(keep.sum()), 0)), PRIORS)
        report = fit.as_dict()["channels"]
        for c in POSITION_COLUMNS:
            lo, hi = report[c]["zero_interval"]
            hits += lo <= zeros.get(c, 0.0) <= hi
            lo, hi = report[c]["drift_interval"]
            hits += lo <= drifts.get(c, 0.0) <= hi
            total += 2
        assert fit.zeros["x_A"] == pytest.approx(12e-6, abs=0.5e-6)
    assert 0.90 <= hits / total <= 1.0


def test_the_covariance_is_the_gaussian_posterior_with_the_data_sheets_prior():
    """(D^T D / s^2 + P^-1)^-1, D = [1, t] on the window, s the residual's std, P the
    prior's (its 95 % half-widths / 1.96, squared)."""
    measured, model = world(3, {"x_A": 5e-6}, {})
    keep = levitated_window(measured, 0.005, 0.008)            # 3 ms: the prior matters for the drift
    t = measured.t[keep]
    fit, _ = fit_offsets(measured, model, keep, np.zeros((t.size, 0)), PRIORS)
    design = np.column_stack([np.ones_like(t), t])
    difference = measured.x["A"][keep] - model.x["A"][keep]
    left = difference - design @ np.linalg.lstsq(design, difference, rcond=None)[0]
    s2 = float(left @ left) / (t.size - 2)
    prior = np.diag([(PRIORS.zero / INTERVAL_Z) ** 2, (PRIORS.drift / INTERVAL_Z) ** 2])
    posterior = np.linalg.inv(design.T @ design / s2 + np.linalg.inv(prior))
    assert fit.covariance["x_A"] == pytest.approx(posterior, rel=1e-6)
    assert np.sqrt(posterior[1, 1]) < PRIORS.drift / INTERVAL_Z          # the data narrowed the prior ...
    assert np.sqrt(posterior[1, 1]) > 0.2 * PRIORS.drift / INTERVAL_Z    # ... but over 3 ms not by much


def test_the_chain_adds_zero_and_drift_to_every_reading():
    model = ModelSpec()
    result = simulate(model, scenario_for(model, 1047.2, 0.05, 0.08))
    plain = result_to_record(result)
    chain = MeasurementChain(zeros={"x_A": 1e-5, "y_B": -2e-5}, drifts={"y_A": 4e-6})
    offset = result_to_record(result, chain=chain)
    assert np.allclose(offset.x["A"] - plain.x["A"], 1e-5, rtol=0, atol=1e-18)
    assert np.allclose(offset.y["A"] - plain.y["A"], 4e-6 * plain.t, rtol=0, atol=1e-18)
    assert np.allclose(offset.y["B"] - plain.y["B"], -2e-5, rtol=0, atol=1e-18)
    assert np.array_equal(offset.x["B"], plain.x["B"])
    assert offset.measurement["zeros"] == {"x_A": 1e-5, "y_B": -2e-5}      # a simulation states its chain


@pytest.fixture(scope="module")
def drop():
    model = ModelSpec()
    return simulate(model, scenario_for(model, 1047.2, 0.05, 0.25))


def test_a_record_through_unknown_zeros_and_a_drift_is_explained_once_they_are_profiled(drop):
    chain = MeasurementChain(zeros={"y_A": 15e-6, "x_B": -12e-6}, drifts={"y_B": 4e-6})
    record = replace(result_to_record(drop, noise=True, seed=4, chain=chain), measurement={})   # the rig's secret
    profiled = compare(record, ModelSpec())
    fitted = profiled.measurement_chain["offsets"]["channels"]
    assert fitted["y_A"]["zero_interval"][0] <= 15e-6 <= fitted["y_A"]["zero_interval"][1]
    assert fitted["x_B"]["zero"] == pytest.approx(-12e-6, abs=1e-6)
    comparator = Comparator(record)
    simulated = result_to_record(drop)
    with_offsets = comparator.residuals(simulated)
    comparator._keep[:] = False                        # the same comparison with nothing profiled out
    without = comparator.residuals(simulated)
    assert np.sqrt(np.mean(with_offsets ** 2)) < 0.2 * np.sqrt(np.mean(without ** 2))


def test_profiling_does_not_make_a_correct_models_comparison_worse(drop):
    record = result_to_record(drop, noise=True, seed=5)
    comparator = Comparator(record)
    simulated = result_to_record(drop)
    with_offsets = comparator.residuals(simulated)
    comparator._keep[:] = False
    without = comparator.residuals(simulated)
    assert np.sqrt(np.mean(with_offsets ** 2)) <= 1.1 * np.sqrt(np.mean(without ** 2))
    report = comparator.offsets
    assert report is None or all(abs(report.zeros[c]) < 1e-6 for c in POSITION_COLUMNS)
