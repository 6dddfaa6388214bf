"""The probes' zeros and drifts (issue 28): put into a record by the chain, profiled out of
every comparison (the drift on the levitated samples, the zero on the fall) under the data
sheet's priors.

- linear world: levitated samples and a fall of known zero, drift and noise; the fit
  recovers both inside their 95 % intervals at the nominal rate over many draws; a
  static shift of the levitated rotor alone is not a zero; a wrong model's smooth
  mismatch over the fall is held back by the prior;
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
from rotordrop.chain.zeros import ZeroPriors, ZeroRows, fit_zeros, levitated_window
from rotordrop.analysis.comparator import Comparator
from rotordrop.confidence import INTERVAL_Z
from rotordrop.model_file import ModelSpec
from rotordrop.planes import POSITION_COLUMNS
from rotordrop.records import DropRecord
from rotordrop.chain.model import MeasurementChain
from rotordrop.rig_measurement import DEFAULT_ZERO_TOLERANCE, TYPICAL_DRIFT_TOLERANCE
from rotordrop.simulation import scenario_for, simulate
from rotordrop.chain.instruments import result_to_record

PRIORS = ZeroPriors(DEFAULT_ZERO_TOLERANCE, TYPICAL_DRIFT_TOLERANCE)
STATED = {"zero_tolerance": DEFAULT_ZERO_TOLERANCE, "drift_tolerance": TYPICAL_DRIFT_TOLERANCE}   # a rig's data sheet
RATE, T_FAIL, NOISE = 20000.0, 0.05, 1e-6


def levitated(values: dict, t) -> DropRecord:
    x = {p: values[f"x_{p}"] for p in "AB"}
    y = {p: values[f"y_{p}"] for p in "AB"}
    return DropRecord(name="levitated", t=t, x=x, y=y, speed=np.full(t.size, 1000.0), rig="reference",
                      speed0=1000.0, t_fail=T_FAIL, rate=RATE)


FALL = 0.03     # s after T_FAIL: the fall's samples (the metric's early span)


def world(seed: int, zeros: dict, drifts: dict, shift: dict | None = None, mismatch=None):
    """A linear world over the levitated samples and the fall: the model's motion (a slow
    sine), the record's the same plus zeros, drifts and white noise; ``shift``: a static
    shift of the levitated samples only (a force the model lacks); ``mismatch(t)``: what a
    wrong model misses over the fall."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, T_FAIL + FALL, 1.0 / RATE)
    truth = {c: 1e-6 * np.sin(2 * np.pi * 17.0 * t + k) for k, c in enumerate(POSITION_COLUMNS)}
    falling = t >= T_FAIL
    measured = {c: truth[c] + zeros.get(c, 0.0) + drifts.get(c, 0.0) * t + rng.normal(0.0, NOISE, t.size)
                + np.where(falling, 0.0, (shift or {}).get(c, 0.0))
                + (np.where(falling, mismatch(t - T_FAIL), 0.0) if mismatch else 0.0)
                for c in POSITION_COLUMNS}
    return levitated(measured, t), levitated(truth, t)


def rows_of(record, settled=0.005, t_stop=T_FAIL - 2.5e-3) -> ZeroRows:
    keep = levitated_window(record, settled, t_stop)
    return ZeroRows(keep, record.t >= T_FAIL, np.zeros((int(keep.sum()), 0)))


def test_zeros_and_drifts_are_recovered_inside_their_intervals_at_the_nominal_rate():
    zeros, drifts = {"x_A": 12e-6, "y_B": -7e-6}, {"y_A": 3e-6, "x_B": -2e-6}
    hits, total = 0, 0
    for seed in range(40):
        measured, model = world(seed, zeros, drifts)
        fit, _ = fit_zeros(measured, model, rows_of(measured), PRIORS)
        report = fit.as_dict()["channels"]
        for c in POSITION_COLUMNS:
            lo, hi = report[c]["zero_interval"]
            hits += lo <= zeros.get(c, 0.0) <= hi
            lo, hi = report[c]["drift_interval"]
            hits += lo <= drifts.get(c, 0.0) <= hi
            total += 2
        assert fit.zeros["x_A"] == pytest.approx(12e-6, abs=0.5e-6)
    assert 0.90 <= hits / total <= 1.0


def test_the_drifts_covariance_is_the_gaussian_posterior_and_the_zeros_the_falls():
    """The drift: (D^T D / s^2 + P^-1)^-1 on the levitated window, D = [1, t], s the
    residual's std, P the drift's prior (its 95 % half-width / 1.96, squared; the level
    has none).  The zero: the fall's mean under its prior; for white noise its variance is
    near s^2 / n (batch means of 8: within a factor 2)."""
    measured, model = world(3, {"x_A": 5e-6}, {})
    rows = rows_of(measured, 0.005, 0.008)                   # 3 ms: the prior matters for the drift
    t = measured.t[rows.levitated]
    fit, _ = fit_zeros(measured, model, rows, PRIORS)
    design = np.column_stack([np.ones_like(t), t])
    difference = measured.x["A"][rows.levitated] - model.x["A"][rows.levitated]
    left = difference - design @ np.linalg.lstsq(design, difference, rcond=None)[0]
    s2 = float(left @ left) / (t.size - 2)
    prior = np.diag([0.0, (PRIORS.drift / INTERVAL_Z) ** -2])
    posterior = np.linalg.inv(design.T @ design / s2 + prior)
    assert fit.covariance["x_A"][1, 1] == pytest.approx(posterior[1, 1], rel=1e-6)
    assert np.sqrt(posterior[1, 1]) < PRIORS.drift / INTERVAL_Z          # the data narrowed the prior ...
    assert np.sqrt(posterior[1, 1]) > 0.2 * PRIORS.drift / INTERVAL_Z    # ... but over 3 ms not by much
    t_fall = measured.t[rows.fall]
    white = NOISE ** 2 / t_fall.size + np.mean(t_fall) ** 2 * posterior[1, 1]   # the fall's mean and the drift's
    assert 0.5 * white < fit.covariance["x_A"][0, 0] < 2.0 * white


HUM_HZ = 50.0




def hum_lines(t):
    return np.column_stack([np.cos(2 * np.pi * HUM_HZ * t), np.sin(2 * np.pi * HUM_HZ * t)])


def test_the_hum_fitted_before_the_failure_carries_its_error_into_the_zeros():
    """A 50 Hz line fitted on 7 ms of levitated samples (a third of a period) is
    extrapolated over the fall, where its error does not average out: the zeros'
    intervals carry it and hold the truth at the nominal rate (the drift known here, so
    that the hum's share shows).  The intervals the same world gives without the hum (the
    fall's batch means alone) would not."""
    priors = ZeroPriors(DEFAULT_ZERO_TOLERANCE, 1e-9)
    zeros = {"x_A": 9e-6, "y_A": -4e-6, "x_B": 0.0, "y_B": 14e-6}
    hits = narrow_hits = total = 0
    for seed in range(60):
        phase = np.random.default_rng(1000 + seed).uniform(0.0, 2 * np.pi, 4)
        plain, model = world(seed, zeros, {})
        hum = {c: 2e-6 * np.cos(2 * np.pi * HUM_HZ * plain.t + phase[k]) for k, c in enumerate(POSITION_COLUMNS)}
        measured = replace(plain, x={p: plain.x[p] + hum[f"x_{p}"] for p in "AB"},
                           y={p: plain.y[p] + hum[f"y_{p}"] for p in "AB"})
        keep = levitated_window(measured, 0.0405, T_FAIL - 2.5e-3)
        rows = ZeroRows(keep, measured.t >= T_FAIL, hum_lines(measured.t[keep]), hum_columns=2)
        fit, _ = fit_zeros(measured, model, rows, priors, hum_of=lambda t, c: hum_lines(t) @ c)
        without, _ = fit_zeros(plain, model, replace(rows, nuisances=np.zeros((int(keep.sum()), 0)), hum_columns=0),
                               priors)
        for c in POSITION_COLUMNS:
            error = abs(fit.zeros[c] - zeros[c])
            hits += error <= INTERVAL_Z * np.sqrt(fit.covariance[c][0, 0])
            narrow_hits += error <= INTERVAL_Z * np.sqrt(without.covariance[c][0, 0])
            total += 1
    assert 0.90 <= hits / total <= 1.0
    assert narrow_hits / total < 0.75


def test_the_gains_uncertainty_widens_the_zeros_fitted_through_them():
    """A probe reads gain x position + zero; the zero fitted on the fall through an
    estimated gain (drawn about the true 1.03 with the estimate's std, 1 %) is off by the
    gain's error times the fall's mean position (tens of um in y): the interval widened
    by it holds the truth at the nominal rate, the unwidened one does not."""
    from rotordrop.chain.zeros import widened_for_gains
    hits = narrow_hits = total = 0
    for seed in range(40):
        rng = np.random.default_rng(2000 + seed)
        measured, model = world(seed, {"y_A": 6e-6}, {})
        # the journal falls onto a 250 um clearance and stays there (the fall's mean: about -220 um)
        drop_y = -np.minimum(0.5 * 9.81 * np.clip(model.t - T_FAIL, 0.0, None) ** 2, 250e-6)
        truth_y = model.y["A"] + drop_y
        model = replace(model, y={"A": truth_y, "B": model.y["B"]})
        measured = replace(measured, y={"A": measured.y["A"] + drop_y + 0.03 * truth_y, "B": measured.y["B"]})
        gain = 1.03 + 0.01 * rng.standard_normal()
        read = replace(model, y={"A": gain * model.y["A"], "B": model.y["B"]})
        rows = rows_of(measured)
        fit, _ = fit_zeros(measured, read, rows, PRIORS)
        narrow = abs(fit.zeros["y_A"] - 6e-6) <= INTERVAL_Z * np.sqrt(fit.covariance["y_A"][0, 0])
        widened_for_gains(fit, measured.t[rows.fall], read, {"y_A": gain}, {"y_A": 0.01})
        hits += abs(fit.zeros["y_A"] - 6e-6) <= INTERVAL_Z * np.sqrt(fit.covariance["y_A"][0, 0])
        narrow_hits += narrow
        total += 1
    assert 0.90 <= hits / total <= 1.0
    assert narrow_hits / total < 0.6


def correlated(rng, n: int, rho: float, sd: float) -> np.ndarray:
    """AR(1) noise of lag-1 correlation ``rho`` and std ``sd``."""
    from scipy.signal import lfilter
    return lfilter([1.0], [1.0, -rho], rng.normal(0.0, sd * np.sqrt(1.0 - rho ** 2), n))


def test_correlated_levitated_samples_widen_the_drifts_as_few_independent_ones():
    """What the levitated fit's columns do not model (a weak hum line, the AMB's own
    motion, the probe's filter) is correlated from sample to sample: counted as white
    noise, the drifts' intervals are too narrow; counted by its long-run variance (batch
    means) they hold the truth at the nominal rate."""
    import rotordrop.chain.zeros as zeros_module
    drifts = {"x_A": 8e-6, "y_A": -3e-6, "x_B": 0.0, "y_B": 5e-6}
    priors = ZeroPriors(DEFAULT_ZERO_TOLERANCE, 20e-6)
    counted = {True: 0, False: 0}
    total = 0
    white = zeros_module.correlation_inflation
    for seed in range(40):
        rng = np.random.default_rng(3000 + seed)
        measured, model = world(seed, {}, drifts)
        extra = {c: correlated(rng, measured.t.size, 0.9, 1e-6) for c in POSITION_COLUMNS}
        measured = replace(measured, x={p: measured.x[p] + extra[f"x_{p}"] for p in "AB"},
                           y={p: measured.y[p] + extra[f"y_{p}"] for p in "AB"})
        for inflated in (True, False):
            zeros_module.correlation_inflation = white if inflated else (lambda left: 1.0)
            try:
                fit, _ = fit_zeros(measured, model, rows_of(measured), priors)
            finally:
                zeros_module.correlation_inflation = white
            for c in POSITION_COLUMNS:
                counted[inflated] += abs(fit.drifts[c] - drifts[c]) <= INTERVAL_Z * np.sqrt(fit.covariance[c][1, 1])
        total += len(POSITION_COLUMNS)
    assert 0.90 <= counted[True] / total <= 1.0
    assert counted[False] / total < 0.75


def test_a_static_shift_before_the_failure_is_not_taken_for_a_zero():
    """A force the model lacks shifts the levitated rotor (24 um on D07) as a zero would;
    the fall tells them apart: the zero found is the true one (0), not the shift."""
    measured, model = world(5, {}, {}, shift={"x_A": 24e-6, "x_B": 24e-6})
    fit, _ = fit_zeros(measured, model, rows_of(measured), PRIORS)
    for c in ("x_A", "x_B"):
        lo, hi = fit.as_dict()["channels"][c]["zero_interval"]
        assert lo <= 0.0 <= hi and abs(fit.zeros[c]) < 1e-6


def test_a_wrong_models_smooth_mismatch_does_not_outweigh_the_prior():
    """What a wrong model leaves of the fall is smooth: its hundreds of samples are a few
    independent pieces, so the prior holds the zero back (a ramp to 160 um, mean 80 um:
    the zero stays under half of it, where its samples alone would take all of it)."""
    measured, model = world(6, {}, {}, mismatch=lambda t: 160e-6 * t / FALL)
    fit, _ = fit_zeros(measured, model, rows_of(measured), PRIORS)
    assert 0.0 < fit.zeros["y_A"] < 40e-6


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
    record = replace(result_to_record(drop, noise=True, seed=4, chain=chain), measurement=dict(STATED))   # the zeros: the rig's secret
    profiled = compare(record, ModelSpec())
    fitted = profiled.measurement_chain["zeros"]["channels"]
    assert fitted["y_A"]["zero_interval"][0] <= 15e-6 <= fitted["y_A"]["zero_interval"][1]
    assert fitted["x_B"]["zero"] == pytest.approx(-12e-6, abs=1e-6)
    comparator = Comparator(record)
    simulated = result_to_record(drop)
    with_zeros = comparator.residuals(simulated)
    comparator._rows.levitated[:] = False               # the same comparison with nothing profiled out
    without = comparator.residuals(simulated)
    assert np.sqrt(np.mean(with_zeros ** 2)) < 0.2 * np.sqrt(np.mean(without ** 2))


def test_profiling_does_not_make_a_correct_models_comparison_worse(drop):
    record = replace(result_to_record(drop, noise=True, seed=5), measurement=dict(STATED))
    comparator = Comparator(record)
    simulated = result_to_record(drop)
    with_zeros = comparator.residuals(simulated)
    comparator._rows.levitated[:] = False
    without = comparator.residuals(simulated)
    assert np.sqrt(np.mean(with_zeros ** 2)) <= 1.1 * np.sqrt(np.mean(without ** 2))
    report = comparator.zeros
    assert report is None or all(abs(report.zeros[c]) < 1e-6 for c in POSITION_COLUMNS)


def test_zeros_and_drifts_are_profiled_by_default_under_the_data_sheets_widths(drop):
    """A rig that states nothing has its zeros and drifts fitted under the defaults
    (docs/rigs.md, "Priors": 20 um, 2 um over the record); a record stating 0 has them
    known, and the comparison is then the one without offsets."""
    from rotordrop.rig_measurement import DEFAULT_DRIFT_OVER_RECORD
    record = result_to_record(drop, noise=True, seed=7)
    comparator = Comparator(record)
    simulated = result_to_record(drop)
    profiled = comparator.residuals(simulated)
    span = record.t[-1] - record.t[0]
    assert comparator.priors.zero == DEFAULT_ZERO_TOLERANCE
    assert comparator.priors.drift == pytest.approx(DEFAULT_DRIFT_OVER_RECORD / span)
    assert comparator.zeros is not None and comparator.chain_report(simulated)["zeros"] is not None
    known = Comparator(replace(record, measurement={"zero_tolerance": 0.0, "drift_tolerance": 0.0}))
    assert not np.array_equal(profiled, known.residuals(simulated)) and known.zeros is None
    assert known.chain_report(simulated)["zeros"] is None


def test_a_wrong_models_coherent_misfit_counts_as_one_piece_of_evidence_on_the_zero():
    """What a wrong model leaves of the fall says as little of the zero as of the physics:
    a smooth mismatch of 60 um over the fall moves the zero by less than half the prior's
    std (the batch means alone let it take most of the mismatch's mean), while a right
    model's zero is still the record's (inside its interval)."""
    from rotordrop.chain.zeros import _coherent_misfit, _posterior_mean
    rng = np.random.default_rng(5)
    n, prior_sd, noise = 600, DEFAULT_ZERO_TOLERANCE / INTERVAL_Z, NOISE ** 2
    ramp = 60e-6 * np.linspace(0.0, 1.0, n) ** 2 + rng.normal(0.0, NOISE, n)
    held, _ = _posterior_mean(ramp, prior_sd, 8, _coherent_misfit(ramp, 8, noise))
    free, _ = _posterior_mean(ramp, prior_sd, 8)
    assert abs(held) < 0.5 * prior_sd < abs(free)
    hits = 0
    for seed in range(40):
        right = 12e-6 + np.random.default_rng(seed).normal(0.0, NOISE, n)
        zero, variance = _posterior_mean(right, prior_sd, 8, _coherent_misfit(right, 8, noise))
        hits += abs(zero - 12e-6) <= INTERVAL_Z * np.sqrt(variance)
    assert hits >= 35


def test_a_gain_error_is_the_chains_not_a_models_misfit_on_the_zero():
    """A right model read through a probe 4 % off leaves 4 % of the fall's motion: counted
    as a coherent misfit it holds the zero near the prior's centre; with the gain's share
    fitted under its prior (``_less_gain``) what is left is the noise's, and the zero is
    the record's (its mean: the zero and the gain's share of the mean position)."""
    from rotordrop.chain.zeros import _coherent_misfit, _less_gain, _posterior_mean
    n, prior_sd, noise, gain_sd = 600, DEFAULT_ZERO_TOLERANCE / INTERVAL_Z, NOISE ** 2, 0.05 / INTERVAL_Z
    read = -125e-6 * np.linspace(0.0, 1.0, n) ** 2          # the simulated fall onto the bearing
    hits = 0
    for seed in range(40):
        fall = 0.04 * read + 12e-6 + np.random.default_rng(seed).normal(0.0, NOISE, n)
        as_misfit = _coherent_misfit(fall, 8, noise)
        coherent = _coherent_misfit(_less_gain(fall, read, gain_sd, noise), 8, noise)
        assert coherent < 0.05 * as_misfit
        zero, variance = _posterior_mean(fall, prior_sd, 8, coherent)
        hits += abs(zero - (12e-6 + 0.04 * read.mean())) <= INTERVAL_Z * np.sqrt(variance)
    assert hits >= 35
    assert np.array_equal(_less_gain(fall, read, 0.0, noise), fall)      # a known gain: nothing taken


@pytest.mark.slow
def test_a_record_whose_probes_sit_off_centre_is_diagnosed_right_stating_nothing():
    """A short friction drop of the project's simulator read through probes zeroed 12-16 um
    off the bearing centre, the record stating nothing of them: the diagnosis claims the
    friction alone, its interval holds the truth, and so do the zeros' intervals."""
    from rotordrop.fitting.diagnose import diagnose
    zeros = {"x_A": 15e-6, "y_A": -12e-6, "x_B": -14e-6, "y_B": 16e-6}
    model = ModelSpec().with_effect("contact_friction", {"mu": 0.15})
    result = simulate(model, scenario_for(model, 1047.2, 0.05, 0.15))
    record = result_to_record(result, noise=True, seed=3, name="off-centre", chain=MeasurementChain(zeros=zeros))
    record = replace(record, measurement={})           # the zeros: the rig's secret
    d = diagnose(record)
    assert d.missing_effects == ["contact_friction"] and d.recalibrate == [] and not d.unexplained
    lo, hi = d.intervals["contact_friction"]["mu"]
    assert lo <= 0.15 <= hi
    fitted = d.measurement_chain["zeros"]["channels"]
    for c, truth in zeros.items():
        assert fitted[c]["zero_interval"][0] <= truth <= fitted[c]["zero_interval"][1], (c, fitted[c])


def test_a_zero_the_record_cannot_narrow_is_reported_not_constrained():
    """A prior far narrower than what the fall can tell (0.1 um against samples of 1 um
    noise over a few batches) leaves the interval at the prior's: said, not printed."""
    from rotordrop.chain.report import zero_lines
    measured, model = world(8, {}, {})
    fit, _ = fit_zeros(measured, model, rows_of(measured), ZeroPriors(1e-9, TYPICAL_DRIFT_TOLERANCE))
    report = fit.as_dict()
    assert {f"zero {c}" for c in POSITION_COLUMNS} <= set(report["not_constrained"])
    assert "zero not constrained" in zero_lines(report)[0]
    wide, _ = fit_zeros(measured, model, rows_of(measured), PRIORS)
    assert not any(name.startswith("zero") for name in wide.as_dict()["not_constrained"])


def test_the_zeros_are_in_the_text_and_the_report(drop):
    from rotordrop.chain.report import zero_lines
    from rotordrop.output.measurement_section import _zero_table
    chain = MeasurementChain(zeros={"y_A": 15e-6})
    record = replace(result_to_record(drop, noise=True, seed=9, chain=chain), measurement=dict(STATED))
    zeros = compare(record, ModelSpec()).measurement_chain["zeros"]
    line = zero_lines(zeros)[0]
    assert "y_A zero +15." in line or "y_A zero +14." in line
    assert "Probe zeros and drifts fitted" in _zero_table(zeros) and "taken as known" in _zero_table(None)


def test_the_noise_models_inflation_is_the_low_passed_noises_long_run_variance():
    """(sum h)^2 / sum h^2 of the probe's filter: white noise through it, its batch means
    over long records (independent of the drift code) tell the same."""
    from rotordrop.chain.filters import lowpass
    from rotordrop.chain.long_run import noise_inflation
    rng = np.random.default_rng(11)
    assert noise_inflation(RATE, None) == 1.0
    for bandwidth, order in ((2148.0, 2), (5000.0, 1)):
        noise = lowpass(rng.normal(size=400_000), RATE, bandwidth, order, hold="step")   # as the instruments do
        means = noise.reshape(-1, 400).mean(axis=1)
        measured = 400 * np.var(means) / np.var(noise)
        assert noise_inflation(RATE, bandwidth, order) == pytest.approx(measured, rel=0.1)


def test_a_low_passed_noise_holds_the_drifts_only_with_the_noise_models_inflation():
    """Through a second-order 2148 Hz probe, with the slow columns a levitated fit has (a
    few decaying free modes and hum lines beside [1, t]): the remainder's batch means read the noise as
    whiter than it is (the fit took its low frequencies), so the drifts' intervals held
    their truth too seldom; with the chain's noise model as their floor, at the nominal
    rate (flat prior: coverage, not shrinkage)."""
    from rotordrop.chain.filters import lowpass
    from rotordrop.chain.long_run import noise_inflation
    bandwidth, order = 2148.0, 2
    priors = ZeroPriors(DEFAULT_ZERO_TOLERANCE, 1.0)      # a drift prior far wider than the data
    held = {True: 0, False: 0}
    total = 0
    for seed in range(60):
        rng = np.random.default_rng(5000 + seed)
        measured, model = world(seed, {}, {})
        extra = {c: lowpass(rng.normal(0.0, 3e-6, measured.t.size), RATE, bandwidth, order, hold="step")
                 for c in POSITION_COLUMNS}
        measured = replace(measured, x={p: model.x[p] + extra[f"x_{p}"] for p in "AB"},
                           y={p: model.y[p] + extra[f"y_{p}"] for p in "AB"})
        rows = rows_of(measured)
        t = measured.t[rows.levitated]
        slow = np.column_stack([np.exp(-(t - t[0]) / tau) for tau in (0.002, 0.004, 0.008, 0.016)]   # free modes
                               + [f(2 * np.pi * k * 50.0 * t) for k in (1, 2, 3) for f in (np.cos, np.sin)])  # hum
        for floored in (True, False):
            floor = noise_inflation(RATE, bandwidth, order) if floored else 1.0
            fit, _ = fit_zeros(measured, model, replace(rows, nuisances=slow, noise_inflation=floor), priors)
            for c in POSITION_COLUMNS:
                held[floored] += abs(fit.drifts[c]) <= INTERVAL_Z * np.sqrt(fit.covariance[c][1, 1])
        total += len(POSITION_COLUMNS)
    assert 0.90 <= held[True] / total <= 1.0, held                 # issue 28's 90-100 % (92.9 % measured)
    assert held[False] / total <= held[True] / total - 0.05, held   # 84.2 % without the floor
