"""The measurement chain (chain/model.py, docs/records.md): the rig's keys and the
record's override, each filter against its analytic response, the virtual
instrumentation through the chain, mains hum (detection, fit, profile), the probe
bandwidth and white-noise level from the noise, and any DAQ rate.

The co-simulations are short (t_fail 0.05 s, t_end 0.1 s) and made once (`drops`)."""
from __future__ import annotations

import copy
import functools
import math
from dataclasses import replace

import numpy as np
import pytest

from rotordrop.analysis.comparator import Comparator
from rotordrop.chain.estimate import effective_chain
from rotordrop.chain.filters import apply_gains, impulse_response, lowpass, tachometer_speed
from rotordrop.chain import hum as hum_module
from rotordrop.chain.hum import detect_hum, fit_hum, fit_hum_lines
from rotordrop.chain.instruments import Instruments, TrueMotion, measure, result_to_record
from rotordrop.chain.model import MeasurementChain, record_chain, rig_chain
from rotordrop.chain.resolved import resolve
from rotordrop.chain.spectrum import estimate_probe_bandwidth, first_order_noise_response, white_noise_sigma
from rotordrop.files import read_toml
from rotordrop.model_file import ModelSpec
from rotordrop.records import DropRecord, RecordError, read_record, write_record
from rotordrop.rig import RigError, load_rig, rig_from_dict
from rotordrop.simulation import scenario_for, simulate

RIG = load_rig("reference")
NOISE = RIG.measurement.position_noise


# ----- the chain's description ------------------------------------------------------------------------------------------
def rig_with_measurement(**keys):
    raw = copy.deepcopy(read_toml(RIG.source, RigError, "rig"))
    raw["measurement"].update(keys)
    return rig_from_dict(raw, "chain.toml")


def test_the_shipped_rigs_keep_the_identity_chain():
    for name in ("reference", "stepped"):
        assert rig_chain(load_rig(name)).is_identity


def test_the_rig_describes_its_chain_and_a_record_overrides_it(tmp_path):
    rig = rig_with_measurement(probe_bandwidth=4000.0, probe_order=2, speed_sensor="tachometer",
                               gains={"x_A": 1.05})
    chain = rig_chain(rig)
    assert (chain.probe_bandwidth, chain.probe_order, chain.speed_sensor) == (4000.0, 2, "tachometer")
    assert chain.gains == {"x_A": 1.05, "y_A": 1.0, "x_B": 1.0, "y_B": 1.0}
    t = np.arange(100) / 20000.0
    record = DropRecord("r", t, {"A": 0 * t, "B": 0 * t}, {"A": 0 * t, "B": 0 * t}, 0 * t + 100.0, "reference",
                        100.0, 0.002, 20000.0, measurement={"probe_bandwidth": 0.0, "gains": {"y_B": 0.9}})
    back = read_record(write_record(record, tmp_path / "r.toml"))
    assert back.measurement == {"probe_bandwidth": 0.0, "gains": {"y_B": 0.9}}
    merged = record_chain(back, rig)
    assert merged.probe_bandwidth is None and merged.probe_order == 2 and merged.speed_sensor == "tachometer"
    assert merged.gains == {"x_A": 1.05, "y_A": 1.0, "x_B": 1.0, "y_B": 0.9}


@pytest.mark.parametrize("key, value, says", [
    ("probe_bandwidth", -5.0, r"\[measurement\]\.probe_bandwidth"), ("probe_order", 3, r"\[measurement\]\.probe_order"),
    ("speed_sensor", "encoder", r"\[measurement\]\.speed_sensor"),
    ("gains", {"z_A": 1.0}, r"unknown key 'measurement\.gains\.z_A' \(did you mean '[xy]_A'\?\)"),
    ("gains", {"x_A": 0.0}, r"\[measurement\]\.gains\.x_A"),
    ("zero_tolerance", -1e-6, r"\[measurement\]\.zero_tolerance must be a number >= 0"),
    ("drift_tolerance", "wide", r"\[measurement\]\.drift_tolerance must be a number >= 0")])
def test_bad_chain_values_name_the_file_and_the_key(tmp_path, key, value, says):
    with pytest.raises(RigError, match=rf"chain\.toml: {says}"):
        rig_with_measurement(**{key: value})
    t = np.arange(10) / 1000.0
    good = DropRecord("r", t, {"A": 0 * t, "B": 0 * t}, {"A": 0 * t, "B": 0 * t}, 0 * t, "reference", 0.0, 0.005,
                      1000.0)
    path = write_record(good, tmp_path / "r.toml")
    text = path.read_text() + f"\n[measurement]\n{key} = {_toml(value)}\n"
    path.write_text(text)
    with pytest.raises(RecordError, match=rf"r\.toml: {says}"):
        read_record(path)


def _toml(value):
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {v}" for k, v in value.items()) + " }"
    return f'"{value}"' if isinstance(value, str) else repr(value)


# ----- the filters against their analytic responses ---------------------------------------------------------------------
def test_the_first_order_low_pass_is_exact_on_a_ramp():
    rate, bandwidth = 20000.0, 1500.0
    tau = 1.0 / (2.0 * math.pi * bandwidth)
    t = np.arange(0.0, 0.01, 1.0 / rate)
    response = lowpass(t, rate, bandwidth, 1)
    assert np.max(np.abs(response - (t - tau * (1.0 - np.exp(-t / tau))))) < 1e-12


@pytest.mark.parametrize("frequency", [50.0, 400.0, 1500.0, 4000.0, 9000.0])
def test_the_second_order_low_pass_has_the_butterworth_response(frequency):
    """Steady state of a sampled sine: the continuous H(j w) seen through the first-order
    hold, i.e. sum_k H(j (w + k w_s)) sinc^2((f + k f_s) / f_s) (the hold's triangle
    spectrum and the aliases), and H(j w) itself where f << f_s."""
    rate, bandwidth = 20000.0, 1500.0
    wc = 2.0 * math.pi * bandwidth

    def butterworth(f):
        s = 2j * math.pi * f
        return wc * wc / (s * s + math.sqrt(2.0) * wc * s + wc * wc)

    t = np.arange(0.0, 0.2, 1.0 / rate)
    out = lowpass(np.sin(2.0 * math.pi * frequency * t), rate, bandwidth, 2)
    tail = t > 0.1
    basis = np.column_stack([np.sin(2 * math.pi * frequency * t[tail]), np.cos(2 * math.pi * frequency * t[tail])])
    sin_part, cos_part = np.linalg.lstsq(basis, out[tail], rcond=None)[0]
    gain = complex(sin_part, cos_part)
    aliases = frequency + rate * np.arange(-20000, 20001)
    sampled = np.sum(butterworth(aliases) * np.sinc(aliases / rate) ** 2)
    assert abs(abs(gain) - abs(sampled)) < 1e-9 and abs(np.angle(gain) - np.angle(sampled)) < 1e-9
    hold = np.sinc(frequency / rate) ** 2
    assert abs(abs(gain) - abs(butterworth(frequency))) <= 2 * (1 - hold) + 1e-9
    assert abs(np.angle(gain) - np.angle(butterworth(frequency))) <= 2 * (1 - hold) * math.pi + 1e-9


def test_held_white_noise_through_the_first_order_low_pass_is_the_sampled_continuous_process():
    """Its response to one sample is 0, (1 - a) a^(k-1) with a = exp(-w dt): the
    autocorrelation of continuous white noise through 1/(1 + s/w), sampled."""
    rate, bandwidth = 20000.0, 3000.0
    closed = first_order_noise_response(rate, bandwidth)
    numeric = impulse_response(rate, bandwidth, 1, hold="step")
    n = min(closed.size, numeric.size)
    assert np.max(np.abs(closed[:n] - numeric[:n])) < 1e-14
    a = math.exp(-2 * math.pi * bandwidth / rate)
    assert closed[2] / closed[1] == pytest.approx(a, rel=1e-12)


def _pulse_times(w0, decel, phase, t_end):
    """Exact times where w0 t - decel t^2 / 2 + phase = 2 pi k."""
    k = np.arange(math.ceil(phase / (2 * math.pi)), 10000)
    angle = 2 * math.pi * k - phase
    if decel == 0:
        times = angle / w0
    else:
        disc = w0 * w0 - 2 * decel * angle
        times = (w0 - np.sqrt(np.clip(disc, 0, None))) / decel
        times = times[disc > 0]
    return times[(times >= 0) & (times <= t_end)]


@pytest.mark.parametrize("decel", [0.0, 400.0])
def test_the_tachometer_holds_two_pi_over_the_last_revolution(decel):
    rate, w0, phase, t_end = 20000.0, 1000.0, 0.7, 0.3
    t = np.arange(0.0, t_end, 1.0 / rate)
    speed = tachometer_speed(t, w0 * t - 0.5 * decel * t * t + phase)
    pulses = _pulse_times(w0, decel, phase, t[-1])
    periods = np.diff(pulses)
    expected = np.empty_like(t)
    for j, (start, stop) in enumerate(zip(pulses[1:], np.r_[pulses[2:], np.inf])):
        expected[(t >= start) & (t < stop)] = 2 * math.pi / periods[j]
    expected[t < pulses[1]] = 2 * math.pi / periods[0]
    assert np.max(np.abs(speed - expected) / expected) < 1e-7
    if decel == 0:
        assert np.allclose(speed, w0, rtol=1e-9)


def test_the_sampled_tachometer_counts_periods_in_whole_samples():
    """Pulses seen at the first sample at or after each crossing: the periods are whole
    numbers of samples, the exact pulse times rounded up to the sample grid."""
    rate, w0, phase = 20000.0, 1000.0, 0.7
    t = np.arange(0.0, 0.3, 1.0 / rate)
    speed = tachometer_speed(t, w0 * t + phase, sampled=True)
    exact = _pulse_times(w0, 0.0, phase, t[-1])
    seen = np.ceil(exact * rate - 1e-9)                 # sample index of each pulse
    periods = np.diff(seen)
    assert set(periods) == {125.0, 126.0}               # 2 pi / 1000 rad/s = 125.66 samples
    expected = np.empty_like(t)
    index = np.arange(t.size)
    for j in range(periods.size):
        expected[index >= seen[j + 1]] = 2 * math.pi * rate / periods[j]
    expected[index < seen[1]] = 2 * math.pi * rate / periods[0]
    assert np.allclose(speed, expected, rtol=1e-12)
    assert abs(np.mean(periods) - 2 * math.pi / w0 * rate) < 2.0 / periods.size
    record = noise_record(None, seed=6)
    record = replace(record, speed=tachometer_speed(record.t, 800.0 * record.t - 50.0 * record.t ** 2, sampled=True))
    assert effective_chain(record, RIG)[0].speed_sensor == "tachometer_sampled"


def test_the_virtual_instrumentation_applies_gains_noise_low_pass_and_tachometer():
    rate = 20000.0
    t = np.arange(0.0, 0.05, 1.0 / rate)
    motion = {"A": (1e-5 * np.sin(300 * t), 2e-5 * t), "B": (3e-6 * np.cos(200 * t), -1e-5 * t)}
    angle = 900.0 * t - 300.0 * t * t
    chain = MeasurementChain(2500.0, 1, "tachometer", {"x_A": 1.1, "y_B": 0.95})
    true = TrueMotion(t, motion, 900.0 - 600.0 * t, angle)
    record = measure(true, Instruments("reference", 900.0, 0.01, rate, chain=chain))
    gained_x, gained_y = apply_gains({p: xy[0] for p, xy in motion.items()}, {p: xy[1] for p, xy in motion.items()},
                                     chain.gains)
    assert np.array_equal(record.x["A"], lowpass(gained_x["A"], rate, 2500.0, 1))
    assert np.array_equal(record.y["B"], lowpass(1e-5 * -t * 0.95, rate, 2500.0, 1))
    assert np.array_equal(record.speed, tachometer_speed(t, angle))
    noisy = measure(true, Instruments("reference", 900.0, 0.01, rate, 1e-6, 0.5, chain=chain), seed=3)
    assert np.array_equal(noisy.speed, record.speed)        # a pulse timer: no amplitude noise
    assert 0 < np.std(noisy.x["B"] - record.x["B"]) < 1e-6  # the noise, low-passed


# ----- the colour of the noise ------------------------------------------------------------------------------------------
def noise_record(bandwidth: float | None, seed: int, rate: float = 20000.0, t_fail: float = 0.2,
                 order: int = 1) -> DropRecord:
    """A levitating rotor (at rest) with white position noise of the rig's std through a
    low-pass of ``bandwidth``: what the virtual instrumentation makes of it."""
    t = np.arange(0.0, t_fail + 0.01, 1.0 / rate)
    rest = {"A": (0 * t, 0 * t), "B": (0 * t, 0 * t)}
    chain = MeasurementChain(bandwidth, order)
    return measure(TrueMotion(t, rest, 0 * t + 800.0, 800.0 * t),
                   Instruments("reference", 800.0, t_fail, rate, NOISE, 0.5, chain=chain), seed=seed)


@pytest.mark.parametrize("bandwidth", [1000.0, 3000.0, 5000.0])
def test_the_probe_bandwidth_is_measured_from_the_noise(bandwidth):
    record = noise_record(bandwidth, seed=int(bandwidth))
    found, detail = estimate_probe_bandwidth(record)
    assert found == pytest.approx(bandwidth, rel=0.15), detail
    chain = MeasurementChain(bandwidth)
    assert white_noise_sigma(record, chain) == pytest.approx(NOISE, rel=0.05)
    assert white_noise_sigma(record, None) < 0.9 * NOISE     # uncorrected, the filter hides noise
    # the record's chain leaves the levitation's settling out of the noise (a rotor at rest here: the same estimate)
    assert effective_chain(record, RIG)[0].probe_bandwidth == pytest.approx(found, rel=0.05)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_white_noise_shows_no_probe_bandwidth(seed):
    record = noise_record(None, seed=seed)
    found, detail = estimate_probe_bandwidth(record)
    assert found is None and detail["white_noise_misfit_se"] < 5.0
    chain, notes = effective_chain(record, RIG)
    assert chain.is_identity and notes == {}


def test_a_held_speed_channel_reads_as_a_tachometer():
    record = noise_record(None, seed=4)
    held = replace(record, speed=tachometer_speed(record.t, 800.0 * record.t - 100 * record.t ** 2))
    chain, notes = effective_chain(held, RIG)
    assert chain.speed_sensor == "tachometer" and "speed_sensor" in notes
    assert effective_chain(record, RIG)[0].speed_sensor == "continuous"


# ----- mains hum --------------------------------------------------------------------------------------------------------
T_FAIL, T_END = 0.05, 0.1


@functools.cache
def drops() -> dict:
    """A noise-free baseline drop and one with friction, at 5, 20 and 50 kHz."""
    from rotordrop.simulation import scenario_for, simulate_record
    base = ModelSpec()
    scenario = scenario_for(base, t_fail=T_FAIL, t_end=T_END)
    out = {f"baseline_{int(rate)}": simulate_record(base, scenario, rate=rate, name=f"b{int(rate)}")
           for rate in (5000.0, 20000.0, 50000.0)}
    friction = base.with_effect("contact_friction", {"mu": 0.2})
    out.update({f"friction_{int(rate)}": simulate_record(friction, scenario, rate=rate, name=f"f{int(rate)}")
                for rate in (5000.0, 20000.0, 50000.0)})
    return out


def noisy(record: DropRecord, seed: int, hum: dict | None = None) -> DropRecord:
    """``record`` with the rig's position noise and ``hum`` (channel -> signal) added."""
    rng = np.random.default_rng(seed)
    hum = hum or {}
    x = {p: v + rng.normal(0, NOISE, v.size) + hum.get(f"x_{p}", 0.0) for p, v in record.x.items()}
    y = {p: v + rng.normal(0, NOISE, v.size) + hum.get(f"y_{p}", 0.0) for p, v in record.y.items()}
    return replace(record, x=x, y=y, speed=record.speed + rng.normal(0, 0.5, record.speed.size), name="noisy")


HUM_AMPLITUDE = {"x_A": 1.5e-6, "y_A": 1.0e-6, "x_B": 1.2e-6, "y_B": 0.8e-6}   # m, 60 Hz line
HUM_PHASE = {"x_A": 0.3, "y_A": -1.2, "x_B": 2.0, "y_B": 2.9}                 # rad


def hum_signals(t):
    """60 Hz with a third of it at 180 Hz, A cos(2 pi f t - phase)."""
    return {c: HUM_AMPLITUDE[c] * (np.cos(2 * math.pi * 60 * t - HUM_PHASE[c])
                                   + np.cos(2 * math.pi * 180 * t - 2 * HUM_PHASE[c]) / 3.0) for c in HUM_AMPLITUDE}


@pytest.mark.parametrize("model", ["baseline", "friction"])
def test_the_hum_fit_recovers_the_lines_within_three_standard_errors(model):
    """Against the right model and against a wrong one (friction): the fit stops at
    t_fail, where the wrong physics has not acted yet."""
    clean = drops()["baseline_20000"]
    record = noisy(clean, seed=11, hum=hum_signals(clean.t))
    lines = detect_hum(record, MeasurementChain(), RIG)
    assert lines is not None and lines.f0 == 60.0 and lines.statistic > lines.threshold
    assert lines.harmonics == (1, 3)          # the lines the record has, no second harmonic
    report = fit_hum_lines(record, drops()[f"{model}_20000"], lines, T_FAIL).as_dict()
    for c in HUM_AMPLITUDE:
        fundamental, third = report["channels"][c]
        assert (fundamental["hz"], third["hz"]) == (60.0, 180.0)
        for line, amplitude, phase in ((fundamental, HUM_AMPLITUDE[c], HUM_PHASE[c]),
                                       (third, HUM_AMPLITUDE[c] / 3, 2 * HUM_PHASE[c])):
            assert abs(line["amplitude"] - amplitude) < 3 * line["amplitude_se"], (c, line)
            wrapped = (line["phase"] - phase + math.pi) % (2 * math.pi) - math.pi
            assert abs(wrapped) < 3 * line["phase_se"], (c, line)
    signals = fit_hum(record, clean, lines, T_FAIL)
    assert np.std(signals["x_A"] - hum_signals(clean.t)["x_A"]) < 0.3 * HUM_AMPLITUDE["x_A"]


def rectifier_hum(t, f0, seed):
    """Hum as a rectifier load makes it: a line at every multiple of f0 up to the 10th,
    with random amplitudes (0.3-1.5 um, one in three harmonics absent) and phases, the
    same content on every channel up to a per-channel scale."""
    rng = np.random.default_rng(seed)
    amplitudes = {k: (0.0 if rng.random() < 1 / 3 else rng.uniform(0.3e-6, 1.5e-6)) for k in range(1, 11)}
    phases = {k: rng.uniform(-math.pi, math.pi) for k in amplitudes}
    scales = dict(zip(HUM_AMPLITUDE, (1.0, 0.8, 1.2, 0.9)))
    signals = {c: scale * sum(a * np.cos(2 * math.pi * k * f0 * t - phases[k]) for k, a in amplitudes.items())
               for c, scale in scales.items()}
    return signals, tuple(k for k, a in amplitudes.items() if a > 0)


@pytest.mark.parametrize("f0, seed", [(50.0, 1), (60.0, 2), (50.0, 3), (60.0, 4)])
def test_every_harmonic_the_record_carries_is_found_up_to_the_tenth(f0, seed):
    """Issue 28: hum at any multiple of the mains frequency, not the first three only;
    each line of at least 0.3 um (a tenth of the noise's 1 um std per sample, over 37 ms
    of levitation) is found, and no line the record does not carry."""
    clean = drops()["baseline_20000"]
    signals, present = rectifier_hum(clean.t, f0, seed)
    lines = detect_hum(noisy(clean, seed=40 + seed, hum=signals), MeasurementChain(), RIG)
    assert lines is not None and lines.f0 == f0
    assert lines.harmonics == present


def test_the_harmonics_tried_are_limited_by_the_rate_and_the_window():
    from rotordrop.chain.hum import candidate_harmonics
    assert candidate_harmonics(50.0, 20000.0, 10 ** 6, 8)[-1] == 160     # 0.4 x the rate
    assert candidate_harmonics(60.0, 5000.0, 10 ** 6, 8)[-1] == 33
    assert candidate_harmonics(50.0, 20000.0, 740, 8)[-1] == 88         # a quarter of the samples
    assert candidate_harmonics(50.0, 20000.0, 20, 8) == ()


@pytest.mark.parametrize("seed", [21, 22, 23, 24, 25, 26])
def test_no_hum_is_found_on_a_hum_free_noisy_record(seed):
    assert detect_hum(noisy(drops()["baseline_20000"], seed), MeasurementChain(), RIG) is None


def test_a_noise_free_simulation_shows_no_hum_no_bandwidth_and_no_tachometer():
    """Its sub-nanometre numerical ripple is no white noise: neither test applies."""
    clean = drops()["baseline_20000"]
    assert detect_hum(clean, MeasurementChain(), RIG) is None
    chain, notes = effective_chain(clean, RIG)
    assert chain.is_identity and notes == {}


def test_a_perfect_model_is_as_close_to_a_hummed_record_as_to_a_hum_free_one():
    """The blocks that see the positions sample by sample (trajectory) and window by
    window: with the hum profiled out they are as small as without hum, with it left in
    much larger.  (The feature block is the same in all three: noise-driven.)"""
    clean = drops()["baseline_20000"]
    hum_free, hummed = noisy(clean, seed=31), noisy(clean, seed=31, hum=hum_signals(clean.t))
    free = Comparator(resolve(hum_free, RIG, MeasurementChain())).parts(clean).block_mean_squares()
    comparator = Comparator(resolve(hummed, RIG, MeasurementChain()))
    profiled = comparator.parts(clean).block_mean_squares()
    assert comparator.hum is not None and comparator.hum_lines.f0 == 60.0
    comparator.hum_lines = None                       # the same comparison with the hum left in
    left_in = comparator.parts(clean).block_mean_squares()
    for block in ("trajectory", "windows"):
        assert math.sqrt(profiled[block]) < 1.15 * math.sqrt(free[block]), block
        assert math.sqrt(left_in[block]) > 1.5 * math.sqrt(free[block]), block


# ----- any DAQ ----------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("rate", [5000, 50000])
def test_a_model_matches_its_own_simulation_at_any_rate(rate):
    """At 5 and 50 kHz the comparison of a model with its own noisy simulation stays at
    the noise level (two noise draws agree) and far below a changed model's, in the
    blocks that follow the positions (the feature block jumps with the noise draw: a
    rebound seen or not)."""
    d = drops()
    clean, other = d[f"baseline_{rate}"], d[f"friction_{rate}"]
    assert clean.rate == rate and clean.t_fail == T_FAIL and clean.n_samples == round(T_END * rate) + 1
    for block in ("trajectory", "windows"):
        draws = []
        for seed in (41, 42):
            comparator = Comparator(resolve(noisy(clean, seed), RIG, MeasurementChain()))
            draws.append((comparator.parts(clean).block_mean_squares()[block],
                          comparator.parts(other).block_mean_squares()[block]))
        (self_a, other_a), (self_b, other_b) = draws
        assert math.sqrt(self_a) == pytest.approx(math.sqrt(self_b), rel=0.3), block
        assert max(self_a, self_b) < 0.01 * min(other_a, other_b), block


def test_a_simulated_record_keeps_its_chain(tmp_path):
    clean = drops()["baseline_20000"]
    assert clean.measurement == {}                       # the rig's chain: nothing to override
    from rotordrop.simulation import scenario_for, simulate
    result = simulate(ModelSpec(), scenario_for(ModelSpec(), t_fail=0.01, t_end=0.02))
    from rotordrop.simulation import result_to_record
    chain = MeasurementChain(3000.0, 2, "tachometer")
    record = result_to_record(result, chain=chain)
    back = read_record(write_record(record, tmp_path / "c.toml"))
    assert record_chain(back, RIG) == chain
    assert np.allclose(back.x["A"], lowpass(result.positions["A"][0], back.rate, 3000.0, 2), rtol=0, atol=1e-15)


def test_the_noise_floor_re_measures_with_the_records_spectrum():
    """White noise of ``white_noise_sigma`` through the chain's low-pass (what
    ``fitting.noise`` adds to each re-measurement) has the record's difference variances."""
    from types import SimpleNamespace

    from rotordrop.fitting.noise import _remeasure_with_noise, record_noise
    from rotordrop.rig import Scenario
    chain = MeasurementChain(2000.0)
    record = noise_record(2000.0, seed=5)
    rest = {"A": (0 * record.t, 0 * record.t), "B": (0 * record.t, 0 * record.t)}
    result = SimpleNamespace(t=record.t, positions=rest, speed=record.speed, angle=800.0 * record.t,
                             model=ModelSpec(), scenario=Scenario(800.0, record.t_fail, record.t[-1]))
    position, speed = record_noise(record, chain)
    again = _remeasure_with_noise(result, position, speed, 9, chain)
    for m in (0, 1, 2, 4):
        ours = np.mean([np.var(np.diff(again.x[p], m)) for p in "AB"])
        theirs = np.mean([np.var(np.diff(record.x[p], m)) for p in "AB"])
        assert ours == pytest.approx(theirs, rel=0.1), m


def test_simulate_makes_a_record_through_a_chain(tmp_path, fmu_paths):
    from rotordrop.cli import main
    out = tmp_path / "chain.toml"
    # 0.1 s levitated: a 3 kHz probe on a 10 kHz DAQ is a weak colour (the settled 35 ms of a 0.05 s
    # record show it at 4.6 standard errors, under the 5 the estimate asks for)
    assert main(["simulate", "--t-fail", "0.1", "--t-end", "0.11", "--noise", "--seed", "3",
                 "--probe-bandwidth", "3000", "--tachometer", "--rate", "10000", "--out", str(out)]) == 0
    record = read_record(out)
    assert record.rate == 10000.0 and record.measurement == {"probe_bandwidth": 3000.0,
                                                             "speed_sensor": "tachometer"}
    assert record_chain(record, RIG) == MeasurementChain(3000.0, 1, "tachometer")
    unknown = replace(record, measurement={})
    chain, notes = effective_chain(unknown, RIG)
    assert chain.probe_bandwidth == pytest.approx(3000.0, rel=0.2) and chain.speed_sensor == "tachometer"
    assert set(notes) == {"probe_bandwidth", "speed_sensor"}
    assert main(["simulate", "--probe-bandwidth", "-1", "--out", str(tmp_path / "bad.toml")]) == 2


def test_the_independent_records_chains_are_recognised():
    """The independent simulator's D01-D12 (rotordrop/data/independent, truth in
    answers.json): hum found where it put hum, at its frequency; a probe bandwidth and a
    sampled tachometer only where it put them; nothing on the others."""
    import json

    from rotordrop.demo import demo_record_path
    folder = demo_record_path().parent
    answers = json.loads((folder / "answers.json").read_text())["records"]
    for name, answer in sorted(answers.items()):
        if answer.get("out_of_catalog"):
            continue   # D13, D14: no chain, physics out of the catalog; D01-D12 are the chain's set
        truth = answer.get("measurement_chain", {})
        record = read_record(folder / f"{name}.toml")
        chain, notes = effective_chain(record, RIG)
        lines = detect_hum(record, chain, RIG)
        assert (lines.f0 if lines else None) == (truth.get("hum_hz") if truth.get("hum") else None), name
        assert (chain.probe_bandwidth is not None) == ("lowpass_hz" in truth), name
        assert chain.speed_sensor == ("tachometer_sampled" if truth.get("tacho") else "continuous"), name


# ----- channel gains, measured by re-measuring ----------------------------------------------------------------------------
GAIN = {"y_A": 1.03}   # a 3 % gain on one channel, which the record does not state


@functools.lru_cache(maxsize=None)
def gain_records(profiled: bool = False) -> dict:
    """A noisy baseline drop read through GAIN and its gain-free twin (same noise), neither
    stating a chain; unless ``profiled``, each states a gain tolerance of 0, so that the
    re-measuring fit (``gains.fit_gains``) is what is tested (the profiled gains:
    tests/test_profiled_gains.py)."""
    from rotordrop.simulation import scenario_for, simulate_record
    model = ModelSpec()
    out = {}
    for name, gains in (("gained", GAIN), ("plain", {})):
        record = simulate_record(model, scenario_for(model, t_end=0.08), noise=True, seed=5, name=name,
                                 chain=MeasurementChain(gains=gains))
        out[name] = replace(record, measurement={} if profiled else {"gain_tolerance": 0.0})
    return out


def fitted_gains(record):
    from rotordrop.fitting.evaluator import Evaluator
    from rotordrop.fitting.gains import fit_gains
    evaluator = Evaluator(record, workers=1)
    floor = evaluator.use_floor_of(ModelSpec())
    simulations = evaluator.simulations
    found = fit_gains(evaluator, ModelSpec(), floor)
    assert evaluator.simulations == simulations              # re-measured, never co-simulated
    return found


def test_a_three_percent_gain_is_recovered_within_its_interval():
    found = fitted_gains(gain_records()["gained"])
    low, high = found.intervals["y_A"]
    # pinned by the clearance-limited fall; the probes' zeros, profiled on the same fall, widen it a little
    # (a y zero and a y gain both move where the fall ends: 0.0105 wide at 0.6.0)
    assert low <= GAIN["y_A"] <= high and high - low < 0.015
    assert set(found.significant()) == {"y_A"}
    assert found.whitened_after < 0.3 * found.whitened_before


def test_no_gain_is_found_on_a_record_without_one():
    found = fitted_gains(gain_records()["plain"])
    assert found.significant() == {}
    assert all(low <= 1.0 <= high for low, high in found.intervals.values())


def test_a_gain_the_record_gives_is_taken_and_not_fitted():
    record = replace(gain_records()["gained"], measurement={"gains": dict(GAIN), "gain_tolerance": 0.0})
    found = fitted_gains(record)
    assert found.given == GAIN and "y_A" not in found.intervals and found.values["y_A"] == GAIN["y_A"]
    assert found.significant() == {}            # the rest of the chain: unit gains, as the record was made


def test_a_gain_leaves_the_verdict_unchanged_and_is_reported_apart_from_physics():
    """The diagnosis of the gained drop, its gains profiled (the default): nothing missing,
    as on the plain one; the gain is in ``measurement_chain``, recovered within its
    interval, and said in the text."""
    from rotordrop.fitting.diagnose import diagnose, summary_lines
    diagnosis = diagnose(gain_records(profiled=True)["gained"], limits=False)
    assert diagnosis.missing_effects == [] and diagnosis.recalibrate == [] and not diagnosis.unexplained
    gains = diagnosis.to_json()["measurement_chain"]["gains"]
    low, high = gains["intervals"]["y_A"]
    assert gains["profiled"] and low <= GAIN["y_A"] <= high and "y_A" in gains["significant"]
    assert diagnosis.measurement_chain["chain"]["gains"]["y_A"] == 1.0    # profiled, never taken into the chain
    assert any("channel gains, profiled" in line and "y_A" in line for line in summary_lines(diagnosis))


def with_harmonics(record: DropRecord, f0: float, lines, seed: int) -> DropRecord:
    """``record`` with mains hum added to every position channel: per (k, amplitude m) of
    ``lines`` a line at k ``f0`` Hz, its phase drawn per channel (``seed``)."""
    rng = np.random.default_rng(seed)
    x, y = dict(record.x), dict(record.y)
    for table in (x, y):
        for plane in table:
            table[plane] = table[plane] + sum(a * np.cos(2 * math.pi * k * f0 * record.t + rng.uniform(0, 2 * math.pi))
                                              for k, a in lines)
    return replace(record, x=x, y=y)


@pytest.mark.parametrize("rate", [5000.0, 20000.0])
def test_hum_beyond_the_third_harmonic_is_found_and_is_not_read_as_a_probe_filter(rate):
    """A rectifier's odd harmonics (issue 28: 'harmonics beyond the 3rd'): 50 Hz with its
    5th, 7th and 9th, 1.2-2 um against 1 um of noise, on a 5 and a 20 kHz DAQ: every line is
    found, and the noise's colour test still sees white noise (no probe filter invented)."""
    model = ModelSpec()
    result = simulate(model, scenario_for(model, 1047.2, 0.05, 0.12), rate=rate)
    record = result_to_record(result, noise=True, seed=1)
    record = with_harmonics(record, 50.0, ((1, 2e-6), (5, 1.5e-6), (7, 1.5e-6), (9, 1.2e-6)), seed=1)
    chain, notes = effective_chain(record, RIG)
    found = detect_hum(record, chain, RIG)
    assert found is not None and found.f0 == 50.0 and found.harmonics == (1, 5, 7, 9)
    assert chain.probe_bandwidth is None and "probe_bandwidth" not in notes


def test_hum_tests_on_the_same_times_share_their_factors_and_each_answers_as_alone():
    """A floor's noise part tests one simulation re-measured with several noise seeds for
    hum (``fitting.noise``): the tests share their designs' QR factors (``chain.hum`` keeps
    them by the bytes of the times, the base and the lines), and each finds exactly what
    it finds alone, statistic and all: the lines laid on, 50 Hz with its 5th."""
    model = ModelSpec()
    result = simulate(model, scenario_for(model, 1047.2, 0.05, 0.12), rate=5000.0)
    records = [with_harmonics(result_to_record(result, noise=True, seed=seed), 50.0, ((1, 2e-6), (5, 1.5e-6)), seed)
               for seed in (1, 2, 3)]
    chains = [effective_chain(record, RIG)[0] for record in records]
    alone = []
    for record, chain in zip(records, chains):
        hum_module._KEPT_FACTORS.clear()
        alone.append(detect_hum(record, chain, RIG))
    hum_module._KEPT_FACTORS.clear()
    shared = [detect_hum(record, chain, RIG) for record, chain in zip(records, chains)]
    assert len(hum_module._KEPT_FACTORS) == 2          # one selection per family (50, 60 Hz) for all three
    assert shared == alone
    assert all(lines is not None and lines.f0 == 50.0 and lines.harmonics == (1, 5) for lines in shared)


def test_hum_lines_beyond_the_third_are_taken_out_of_the_noise_the_bandwidth_is_estimated_from():
    """60 Hz hum at its 3rd, 5th and 6th (1.0, 0.87, 0.63 um: a record of the chain matrix)
    on a 5 kHz DAQ without a probe filter: left in the levitated noise, the 300 and 360 Hz
    lines read as a 1180 Hz low-pass; the record resolved takes them out first, and no
    filter is invented (``chain.resolved.resolve``'s second pass)."""
    from rotordrop.chain.resolved import resolve
    from rotordrop.chain.spectrum import estimate_probe_bandwidth
    model = ModelSpec()
    result = simulate(model, scenario_for(model, 1047.2, 0.05, 0.12), rate=5000.0)
    record = result_to_record(result, noise=True, seed=201)
    record = with_harmonics(record, 60.0, ((3, 1.04e-6), (5, 0.87e-6), (6, 0.63e-6)), seed=1201)
    blind, _ = estimate_probe_bandwidth(record)
    case = resolve(record, RIG)
    assert blind is not None                                  # the lines alone fake a low-pass
    assert case.chain.probe_bandwidth is None and "probe_bandwidth" not in case.notes
    assert case.hum_lines is not None and {3, 5, 6} <= set(case.hum_lines.harmonics)


@pytest.mark.parametrize("order", [1, 2])
def test_a_probe_filters_order_and_cutoff_are_estimated_from_the_noise(order):
    """A 5 kHz probe of either order on a 50 kHz DAQ, stated nowhere: the noise before
    t_fail gives the order (the second only where no first-order cutoff explains it) and
    the cutoff within 15 %; the delay's uncertainty is that order's."""
    model = ModelSpec()
    result = simulate(model, scenario_for(model, 1047.2, 0.05, 0.08), rate=50000.0)
    record = replace(result_to_record(result, noise=True, seed=11, chain=MeasurementChain(5000.0, order)),
                     measurement={})
    case = resolve(record, RIG)
    assert case.chain.probe_order == order and case.chain.probe_bandwidth == pytest.approx(5000.0, rel=0.15)
    tau = (1.0 if order == 1 else math.sqrt(2.0)) / (2.0 * math.pi * case.chain.probe_bandwidth)
    assert case.delay_uncertainty["delay"] == pytest.approx(tau)


def test_hum_beyond_the_third_behind_an_unstated_probe_is_found_and_so_is_the_probe():
    """A 3.46 kHz second-order probe on a 50 kHz DAQ with 50 Hz hum at its 1st to 3rd and
    6th to 10th (a record of the chain matrix's, its hum 1.5 times as strong): the lines beyond the 3rd colour the noise so that no low-pass
    explains it, and through no filter the hum test misses them.  Resolved, the hum is
    looked for through the low-pass the noise comes nearest (``estimate.coloured_chain``),
    then the chain estimated again without the lines: both are found."""
    model = ModelSpec()
    result = simulate(model, scenario_for(model, 1047.2, 0.05, 0.06), rate=50000.0)
    record = replace(result_to_record(result, noise=True, seed=329, chain=MeasurementChain(3460.0, 2)),
                     measurement={})
    lines = ((1, 2.9e-6), (2, 1.9e-6), (3, 0.4e-6), (6, 0.95e-6), (7, 0.2e-6), (8, 0.8e-6), (9, 0.6e-6),
             (10, 0.5e-6))
    record = with_harmonics(record, 50.0, lines, seed=1329)
    first, _ = effective_chain(record, RIG)
    case = resolve(record, RIG)
    # the first pass alone: the lines left in the noise pull the cutoff off (or hide it and the hum)
    assert first.probe_bandwidth is None or abs(first.probe_bandwidth / 3460.0 - 1.0) > 0.1
    assert case.chain.probe_order == 2 and case.chain.probe_bandwidth == pytest.approx(3460.0, rel=0.15)
    assert case.hum_lines is not None and case.hum_lines.f0 == 50.0 and {1, 2, 6, 8} <= set(case.hum_lines.harmonics)
