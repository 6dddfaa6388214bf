"""Severity indicators: D_val/V_val on trajectories of known path length, the window rule,
the noise requirement (within 3 % of the noise-free value at 1 um / 20 kHz), rigid-body
kinetic energy, impacts and the force prediction, and the `severity` command."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rotordrop import cli
from rotordrop.analysis import denoise as denoise_module
from rotordrop.analysis.denoise import denoise_plane, recover_oscillations
from rotordrop.chain.spectrum import estimate_noise_sigma
from rotordrop.records import DropRecord, write_record
from rotordrop.rig import load_rig
from rotordrop.analysis.impacts import detect_impacts
from rotordrop.analysis.severity import (
    lateral_kinetic_energy, plane_mass_shares, rotor_mass_properties, severity_indicators, step_lengths)

RIG = load_rig("reference")
C = RIG.backup_bearing_model.clearance   # 0.25 mm
G = 9.81
RATE = 20000.0
NOISE = 1e-6                              # m, the reference rig's position noise


def record_from(t, planes, t_fail, forces=None, name="synthetic") -> DropRecord:
    return DropRecord(name=name, t=t, x={p: planes[p][0] for p in "AB"}, y={p: planes[p][1] for p in "AB"},
                      speed=np.full(t.size, 1000.0), rig="reference", speed0=1047.2, t_fail=t_fail,
                      rate=RATE, forces=forces or {})


def same_both_planes(t, x, y, t_fail, **kw):
    return record_from(t, {"A": (x, y), "B": (x.copy(), y.copy())}, t_fail, **kw)


# ----- synthetic drops ------------------------------------------------------------------------
def drop_trajectory(ending="whirl", hz=300.0, restitution=0.6, t_end=0.4, t_fail=0.02, drift=0.02):
    """Noise-free journal centre (m) of a drop: at rest until t_fail, free fall (parabola)
    onto the bottom of the clearance circle, bounces with instantaneous reversals (each
    rebound ``restitution`` times the impact speed), a slow 15 Hz horizontal sway, then:
    "whirl" - backward whirl along the clearance circle ramping to ``hz`` in 20 ms;
    "rocking" - rocking along the bottom of the circle at ``hz``, +-0.3 rad;
    "rest" - lying at the bottom (only the small sway goes on)."""
    t = np.arange(int(round(t_end * RATE)) + 1) / RATE
    y = np.zeros_like(t)
    start, speed, height = t_fail, 0.0, 0.0
    flights = []
    while True:
        t_hit = start + (speed + math.sqrt(speed ** 2 + 2 * G * (height + C))) / G
        flights.append((start, height, speed, t_hit))
        v_hit = math.sqrt(speed ** 2 + 2 * G * (height + C))
        if v_hit < 0.01 or len(flights) > 12:
            break
        start, speed, height = t_hit, restitution * v_hit, -C
    for start, height, speed, stop in flights:
        m = (t >= start) & (t < stop)
        s = t[m] - start
        y[m] = height + speed * s - 0.5 * G * s ** 2
    t_settle = flights[-1][3]
    y[t >= t_settle] = -C
    x = np.where(t >= t_fail, drift * C * np.sin(2 * np.pi * 15.0 * (t - t_fail)), 0.0)
    after = t >= t_settle
    s = t[after] - t_settle
    phi0 = -math.acos(np.clip(x[after][0] / C, -1, 1)) if after.any() else 0.0
    if ending == "whirl":
        rate_of_angle = 2 * np.pi * hz * np.minimum(s / 0.02, 1.0)
        phi = phi0 - np.concatenate([[0.0], np.cumsum(rate_of_angle[1:]) / RATE])
        x[after], y[after] = C * np.cos(phi), C * np.sin(phi)
    elif ending == "rocking":
        phi = phi0 + 0.3 * (1 - np.exp(-s / 0.01)) * np.sin(2 * np.pi * hz * s)
        x[after], y[after] = C * np.cos(phi), C * np.sin(phi)
    return t, x, y


def noisy(values, rng):
    return values + rng.normal(0.0, NOISE, values.size)


VARIANTS = [("whirl", 300.0, 0.6), ("whirl", 150.0, 0.5), ("whirl", 400.0, 0.7),
            ("rocking", 30.0, 0.4), ("rocking", 50.0, 0.7), ("rocking", 80.0, 0.6),
            ("rest", 0.0, 0.4), ("rest", 0.0, 0.6)]


def tilted_drop(ending, hz, e, t_fail=0.02):
    """Plane B moves like plane A but delayed and scaled, so the rotor tilts."""
    t, x, y = drop_trajectory(ending, hz, e, t_fail=t_fail)
    tb, xb, yb = drop_trajectory(ending, hz * 0.9, min(e + 0.1, 0.8), t_fail=t_fail + 0.001)
    return t, {"A": (x, y), "B": (xb, yb)}


@pytest.mark.parametrize("ending, hz, e", VARIANTS)
def test_noise_requirement_within_3_percent(ending, hz, e):
    t, planes = tilted_drop(ending, hz, e)
    t_fail = 0.02
    clean = severity_indicators(record_from(t, planes, t_fail), RIG, denoise=False)
    for seed in range(3):
        rng = np.random.default_rng(1000 + seed)
        noisy_planes = {p: (noisy(x, rng), noisy(y, rng)) for p, (x, y) in planes.items()}
        result = severity_indicators(record_from(t, noisy_planes, t_fail), RIG)
        for plane in "AB":
            truth = clean["planes"][plane]["D_val_a"]
            estimate = result["planes"][plane]["D_val_a"]
            assert estimate == pytest.approx(truth, rel=0.03), (ending, hz, e, seed, plane)
            assert result["planes"][plane]["V_val_a"] == pytest.approx(estimate / result["t_d"])


@pytest.mark.parametrize("ending, hz, e", [("rocking", 30.0, 0.4), ("rest", 0.0, 0.6)])
def test_raw_samples_would_fail_the_noise_requirement(ending, hz, e):
    """The test above has teeth: summing the noisy samples overestimates these drops by
    far more than 3 %."""
    t, x, y = drop_trajectory(ending, hz, e)
    rng = np.random.default_rng(7)
    raw = step_lengths(noisy(x, rng), noisy(y, rng)).sum()
    assert raw > 1.5 * step_lengths(x, y).sum()


def test_denoising_leaves_noise_free_data_almost_unchanged():
    t, x, y = drop_trajectory("whirl", 300.0, 0.6)
    est = denoise_plane(x, y, RATE)
    assert step_lengths(est.x, est.y).sum() == pytest.approx(step_lengths(x, y).sum(), rel=1e-3)
    # away from the instantaneous reversals the estimate is the data to a few nm
    assert np.median(np.abs(est.y - y)) < 5e-9 and np.mean(np.abs(est.y - y)) < 2e-8


@pytest.mark.parametrize("length", [7, 9001])
def test_the_local_quadratics_are_scipys_savgol_filter(length):
    # one FFT convolution and precomputed edge fits in place of savgol_filter(mode="interp")
    # per scale: the same estimates to round-off, interior and edges, at every scale that fits
    from scipy.signal import savgol_filter
    rng = np.random.default_rng(5)
    t = np.arange(length) / RATE
    x = 1e-4 * np.sin(40 * t) + 1e-6 * rng.normal(size=length) + np.where(t > 0.2, 5e-5, 0.0)
    windows = tuple(2 * h + 1 for h in denoise_module.HALF_WIDTHS if 2 * h + 1 <= length)
    ours = denoise_module.local_quadratic(np.stack([x, -2 * x]), windows)
    for k, window in enumerate(windows):
        expected = savgol_filter(x, window, denoise_module.POLY_ORDER, mode="interp")
        assert np.abs(ours[0, k] - expected).max() <= 1e-13 * np.abs(x).max(), window
        assert np.abs(ours[1, k] + 2 * expected).max() <= 2e-13 * np.abs(x).max(), window


def rattling_at_rest(amplitude=0.6e-6, hz=700.0, duration=0.2):
    """Journal on the bottom of the clearance circle rattling at ``hz`` with ``amplitude``
    (x) and half of it (y): each axis of a sinusoid travels 4*amplitude per period."""
    t = np.arange(int(duration * RATE)) / RATE
    return (amplitude * np.sin(2 * np.pi * hz * t),
            -C + 0.5 * amplitude * np.sin(2 * np.pi * hz * t + 1.0))


def test_rattling_below_the_noise_is_recovered_from_its_spectral_line(monkeypatch):
    x, y = rattling_at_rest()
    true_path = step_lengths(x, y).sum()
    noisy_planes = [(noisy(x, rng), noisy(y, rng)) for rng in map(np.random.default_rng, range(5))]
    for xn, yn in noisy_planes:
        est = denoise_plane(xn, yn, RATE)
        assert step_lengths(est.x, est.y).sum() == pytest.approx(true_path, rel=0.12)
    # the local fits alone flatten it: without the recovery most of the path is lost
    monkeypatch.setattr(denoise_module, "RECOVERY_THRESHOLD", np.inf)
    for xn, yn in noisy_planes:
        est = denoise_plane(xn, yn, RATE)
        assert step_lengths(est.x, est.y).sum() < 0.5 * true_path


def test_white_noise_has_no_line_to_recover():
    rng = np.random.default_rng(11)
    noise = rng.normal(0.0, NOISE, 40000)
    assert np.sqrt(np.mean(recover_oscillations(noise, NOISE, RATE) ** 2)) < 0.01 * NOISE
    # a line above the recovery band is left to the local fits (the band's documented cap)
    t = np.arange(noise.size) / RATE
    above_band = 2e-6 * np.sin(2 * np.pi * 1.5 * denoise_module.RECOVERY_BAND * t)
    assert np.abs(recover_oscillations(above_band + noise, NOISE, RATE)).max() < 0.05 * NOISE


@pytest.mark.parametrize("sigma", [0.5e-6, 1e-6, 3e-6])
def test_noise_sigma_is_estimated_from_the_data(sigma):
    t, x, y = drop_trajectory("rocking", 50.0, 0.6)
    rng = np.random.default_rng(3)
    assert estimate_noise_sigma(x + rng.normal(0, sigma, x.size)) == pytest.approx(sigma, rel=0.05)
    assert estimate_noise_sigma(y + rng.normal(0, sigma, y.size)) == pytest.approx(sigma, rel=0.05)


# ----- known path lengths and the window rule ----------------------------------------------------
def test_circle_of_known_radius_and_speed():
    radius, omega = 0.2e-3, 2 * np.pi * 200.0        # 200 Hz orbit, 0.25 m/s
    t = np.arange(8001) / RATE
    x, y = radius * np.cos(omega * t), radius * np.sin(omega * t)
    t_fail = 0.05
    for denoise in (False, True):
        result = severity_indicators(same_both_planes(t, x, y, t_fail), RIG, denoise=denoise)
        n_steps = np.count_nonzero(t > t_fail - 1e-12)    # steps whose end sample is in the span
        chord = 2 * radius * math.sin(omega / RATE / 2)
        expected = n_steps * chord / C
        assert expected == pytest.approx(radius * omega * (t[-1] - t_fail) / C, rel=1e-3)  # ~ arc
        plane = result["planes"]["A"]
        assert plane["D_val_a"] == pytest.approx(expected, rel=1e-9 if not denoise else 2e-3)
        assert result["t_d"] == pytest.approx(0.35)
        assert plane["V_val_a"] == pytest.approx(radius * omega / C, rel=2e-3)
        windows = plane["windows"]
        assert len(windows) == 70
        # 100 steps per window (the first starts with the step ending at t_fail); the last
        # window is closed at t_fail + t_d and also holds the record's final sample
        for k, w in enumerate(windows):
            steps = 101 if k == 69 else 100
            assert w["D_val"] == pytest.approx(steps * chord / C, rel=1e-9 if not denoise else 5e-3)
            assert w["V_val"] == pytest.approx(w["D_val"] / 0.005)


def test_straight_segments_give_exact_windows():
    t = np.arange(2001) / RATE                         # 0 .. 0.1 s
    t_fail = 0.02
    speed = 0.03                                       # m/s along a diagonal, then back
    s = speed * np.clip(t - t_fail, 0, None)
    s = np.where(t < 0.07, s, speed * 0.05 - speed * (t - 0.07))  # reversal at 0.07 s
    x, y = s * 0.6, s * 0.8
    result = severity_indicators(same_both_planes(t, x, y, t_fail), RIG, denoise=False)
    plane = result["planes"]["B"]
    assert len(plane["windows"]) == 16
    step = speed / RATE / C
    for k, w in enumerate(plane["windows"]):
        # the step ending at t_fail is zero (the rotor is still at rest); the last window
        # also holds the record's final sample
        steps = {0: 99, 15: 101}.get(k, 100)
        assert w["D_val"] == pytest.approx(steps * step, rel=1e-9)
        assert w["V_val"] == pytest.approx(steps * step / 0.005, rel=1e-9)
    assert plane["D_val_a"] == pytest.approx(speed * 0.08 / C, rel=1e-9)
    assert plane["V_val_a"] == pytest.approx(speed / C, rel=1e-9)


def test_a_step_counts_in_the_window_of_its_end_sample():
    t = np.arange(401) / RATE                          # 0 .. 20 ms, 100 samples per window
    t_fail = 0.005
    x = np.zeros_like(t)
    y = np.zeros_like(t)
    i_fail = 100                                       # t[100] = t_fail
    x[i_fail:] += 1e-5      # step ending at t_fail: first window (its start sample is before)
    x[i_fail + 100:] += 2e-5  # step ending exactly at the 2nd window's start -> window 1
    x[i_fail + 199:] += 4e-5  # step ending at the last sample of window 1 -> window 1
    x[400:] += 8e-5           # step ending at the record's last sample -> last window
    result = severity_indicators(same_both_planes(t, x, y, t_fail), RIG, denoise=False)
    d = [w["D_val"] * C for w in result["planes"]["A"]["windows"]]
    assert len(d) == 3
    assert d == pytest.approx([1e-5, 6e-5, 8e-5], abs=1e-18)
    assert result["planes"]["A"]["D_val_a"] == pytest.approx(sum(d) / C)
    assert [w["t0"] for w in result["planes"]["A"]["windows"]] == pytest.approx([0.005, 0.010, 0.015])


def test_windows_add_up_and_partial_last_window():
    t, x, y = drop_trajectory("whirl", 300.0, 0.6)
    result = severity_indicators(same_both_planes(t, x, y, 0.02), RIG, window=0.007, t_d=0.2)
    plane = result["planes"]["A"]
    assert len(plane["windows"]) == math.ceil(0.2 / 0.007)
    assert sum(w["D_val"] for w in plane["windows"]) == pytest.approx(plane["D_val_a"], rel=1e-12)
    last = plane["windows"][-1]
    assert last["t1"] == pytest.approx(0.22)
    assert last["V_val"] == pytest.approx(last["D_val"] / (0.22 - last["t0"]))
    assert plane["V_val_a"] == pytest.approx(plane["D_val_a"] / 0.2)


def test_contract_keys():
    t, x, y = drop_trajectory("rocking", 50.0, 0.6)
    result = severity_indicators(same_both_planes(t, x, y, 0.02), RIG)
    assert {"record", "window", "t_fail", "t_d", "planes"} <= result.keys()
    assert result["window"] == 0.005 and result["t_fail"] == 0.02
    for plane in "AB":
        assert {"D_val_a", "V_val_a", "windows"} <= result["planes"][plane].keys()
        assert {"t0", "D_val", "V_val"} <= result["planes"][plane]["windows"][0].keys()
    json.dumps(result)  # plain JSON types only


@pytest.mark.parametrize("kw", [{"window": 0.0}, {"window": -1.0}, {"t_d": 1.0}, {"t_d": -0.1}])
def test_bad_options_are_input_errors(kw):
    from rotordrop.errors import InputError
    t, x, y = drop_trajectory("rest", 0.0, 0.5)
    with pytest.raises(InputError):
        severity_indicators(same_both_planes(t, x, y, 0.02), RIG, **kw)


# ----- energy, impulses, forces ----------------------------------------------------------------
def test_mass_properties_by_slicing_the_rotor():
    props = rotor_mass_properties(RIG)
    assert props.mass == pytest.approx(RIG.rotor_mass)
    # independent check: the shaft as 20000 thin slices (point masses + slice inertia)
    n = 20000
    length, d = RIG.shaft.length, RIG.shaft.diameter
    z = (np.arange(n) + 0.5) * length / n
    dm = RIG.material.rho * math.pi * d ** 2 / 4 * length / n
    z_cm = (dm * z.sum() + sum(k.mass * k.z for k in RIG.disks)) / props.mass
    id_cm = (np.sum(dm * (z - z_cm) ** 2) + n * dm * d ** 2 / 16
             + sum(k.Id + k.mass * (k.z - z_cm) ** 2 for k in RIG.disks))
    assert props.z_cm == pytest.approx(z_cm, rel=1e-9)
    assert props.z_cm == pytest.approx(0.3)        # the reference rotor is symmetric
    assert props.Id_cm == pytest.approx(id_cm, rel=1e-6)
    shares = plane_mass_shares(RIG)
    assert shares["A"] + shares["B"] == pytest.approx(props.mass)
    assert shares["A"] == pytest.approx(props.mass / 2)


def test_kinetic_energy_of_known_rigid_motions():
    props = rotor_mass_properties(RIG)
    z_a, z_b = 0.04, 0.56
    v = np.array([0.1, 0.2])
    # translation: both planes move with the same velocity
    e = lateral_kinetic_energy({"A": (np.full(2, 0.03), np.full(2, -0.04)),
                                "B": (np.full(2, 0.03), np.full(2, -0.04))}, RIG)
    assert e == pytest.approx(0.5 * props.mass * 0.05 ** 2)
    # tilt about the centre of mass at rate w (rad/s) about x: v_y(z) = w (z - z_cm)
    w = v
    e = lateral_kinetic_energy({"A": (np.zeros(2), w * (z_a - props.z_cm)),
                                "B": (np.zeros(2), w * (z_b - props.z_cm))}, RIG)
    assert e == pytest.approx(0.5 * props.Id_cm * w ** 2)
    # translation and tilt add (no cross term about the centre of mass)
    e = lateral_kinetic_energy({"A": (np.full(2, 0.03), w * (z_a - props.z_cm)),
                                "B": (np.full(2, 0.03), w * (z_b - props.z_cm))}, RIG)
    assert e == pytest.approx(0.5 * props.mass * 0.03 ** 2 + 0.5 * props.Id_cm * w ** 2)


def test_kinetic_energy_in_the_json_matches_free_fall():
    t, x, y = drop_trajectory("rest", 0.0, 0.5, drift=0.0)
    result = severity_indicators(same_both_planes(t, x, y, 0.02), RIG, denoise=False)
    v_impact = math.sqrt(2 * G * C)
    expected = 0.5 * rotor_mass_properties(RIG).mass * v_impact ** 2
    # sampled 1 to 2 steps before an instantaneous reversal: up to 2*g*dt slower (~3 % in E)
    assert result["kinetic_energy"]["max"] == pytest.approx(expected, rel=0.04)
    assert result["kinetic_energy"]["max"] < expected
    assert result["kinetic_energy"]["t_max"] == pytest.approx(0.02 + math.sqrt(2 * C / G), abs=1e-4)


def test_impacts_of_a_bouncing_rotor():
    e = 0.6
    t, x, y = drop_trajectory("rest", 0.0, e, drift=0.0)
    impacts = detect_impacts(t, x, y, C, RATE, 0.02, 0.4)
    v_hits = [math.sqrt(2 * G * C)]
    while v_hits[-1] * e > 0.01:
        v_hits.append(v_hits[-1] * e)
    expected = [v for v in v_hits if v * e >= 2e-3 and v >= 2e-3]  # both speeds above 2 mm/s
    assert len(impacts) == len(expected)
    for event, v in zip(impacts, expected):
        # sampled velocities miss up to ~2*g*dt (1 mm/s) of an instantaneous reversal
        assert event["v_in"] == pytest.approx(v, abs=2 * G / RATE)
        assert -event["v_out"] == pytest.approx(e * v, abs=2 * G / RATE)
    result = severity_indicators(same_both_planes(t, x, y, 0.02), RIG, denoise=False)
    share = plane_mass_shares(RIG)["A"]
    first = [i for i in result["impacts"] if i["plane"] == "A"][0]
    assert first["impulse"] == pytest.approx(share * (1 + e) * v_hits[0], rel=0.05)


def test_no_false_impacts_in_a_noisy_whirl():
    t, planes = tilted_drop("whirl", 300.0, 0.6)
    rng = np.random.default_rng(11)
    noisy_planes = {p: (noisy(x, rng), noisy(y, rng)) for p, (x, y) in planes.items()}
    found = severity_indicators(record_from(t, noisy_planes, 0.02), RIG)["impacts"]
    for plane in "AB":
        x, y = planes[plane]
        true_times = [e["t"] for e in detect_impacts(t, x, y, C, RATE, 0.02, 0.4)]
        times = [e["t"] for e in found if e["plane"] == plane]
        assert len(times) >= 2                                   # the strong first bounces
        assert times[:2] == pytest.approx(true_times[:2], abs=5e-4)
        assert all(min(abs(s - u) for u in true_times) < 5e-4 for s in times)  # nothing invented


def test_force_prediction_recovers_a_square_root_law():
    """Mount force peaks built as F = sqrt(2 k E) per impact (linear contact spring): the
    fitted exponent is 1/2 and energy predicts the force perfectly."""
    e = 0.7
    t, x, y = drop_trajectory("rest", 0.0, e, drift=0.0)
    impacts = detect_impacts(t, x, y, C, RATE, 0.02, 0.4)
    share = plane_mass_shares(RIG)["A"]
    k = 2e7
    fy = np.zeros_like(t)
    for event in impacts:
        energy = 0.5 * share * event["v_in"] ** 2
        i = event["i"]
        fy[i - 3:i + 4] = np.sqrt(2 * k * energy) * np.hanning(7)  # a short pulse, peak at i
    forces = {"Fx_A": np.zeros_like(t), "Fy_A": fy}
    result = severity_indicators(same_both_planes(t, x, y, 0.02, forces=forces), RIG, denoise=False)
    fit = result["force_prediction"]["energy_power_law"]
    assert fit["n"] == len(impacts) >= 4
    assert fit["b"] == pytest.approx(0.5, abs=0.01)
    assert fit["a"] == pytest.approx(math.sqrt(2 * k), rel=0.05)
    assert fit["r2_log"] > 0.999
    assert result["force_prediction"]["pearson_velocity_force"] > 0.999


# ----- command line ----------------------------------------------------------------------------
def test_cli_writes_the_contract_json(tmp_path, capsys):
    t, planes = tilted_drop("whirl", 200.0, 0.6)
    rng = np.random.default_rng(5)
    record = record_from(t, {p: (noisy(x, rng), noisy(y, rng)) for p, (x, y) in planes.items()}, 0.02,
                         name="drop14")
    write_record(record, tmp_path / "drop14.toml")
    out = tmp_path / "sev.json"
    assert cli.main(["severity", str(tmp_path / "drop14.toml"), "--window", "0.01", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["record"] == "drop14" and data["window"] == 0.01 and data["t_d"] == pytest.approx(0.38)
    assert len(data["planes"]["A"]["windows"]) == 38
    assert "D_val" in capsys.readouterr().out
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_without_json_the_command_prints_the_indicators_with_their_units(tmp_path, capsys):
    """No --json: a table of the seed paper's indicators per plane, each with its unit,
    whose values are the JSON's (to the 6 digits printed); nothing is written."""
    from rotordrop.demo import demo_record_path
    record = demo_record_path()          # D01: an independent drop with mount forces
    before = set(tmp_path.iterdir())
    assert cli.main(["severity", str(record)]) == 0
    table = capsys.readouterr().out.splitlines()
    assert set(tmp_path.iterdir()) == before
    assert cli.main(["severity", str(record), "--json", str(tmp_path / "s.json")]) == 0
    capsys.readouterr()
    data = json.loads((tmp_path / "s.json").read_text())
    rows = {line[:32].strip(): line[32:].split() for line in table[2:-1]}
    assert table[1].split() == ["indicator", "plane", "A", "plane", "B", "unit"]
    impacts = {p: [i for i in data["impacts"] if i["plane"] == p] for p in "AB"}
    expected = {
        "D_val,a (path / clearance)": ([data["planes"][p]["D_val_a"] for p in "AB"], "1"),
        "V_val,a (D_val,a / t_d)": ([data["planes"][p]["V_val_a"] for p in "AB"], "1/s"),
        "V_val,k largest window": ([max(w["V_val"] for w in data["planes"][p]["windows"]) for p in "AB"], "1/s"),
        "impact velocity v_in, max": ([max(i["v_in"] for i in impacts[p]) for p in "AB"], "m/s"),
        "impulse, max": ([max(i["impulse"] for i in impacts[p]) for p in "AB"], "N s"),
        "mount force F_peak, max": ([max(i["F_peak"] for i in impacts[p]) for p in "AB"], "N"),
    }
    for name, (values, unit) in expected.items():
        assert [float(v) for v in rows[name][:2]] == pytest.approx(values, rel=1e-5), name
        assert " ".join(rows[name][2:]) == unit, name
    assert [int(v) for v in rows["impacts"][:2]] == [len(impacts["A"]), len(impacts["B"])]
    energy = rows["lateral kinetic energy, max"]
    assert float(energy[0]) == pytest.approx(data["kinetic_energy"]["max"], rel=1e-5) and energy[1] == "J"


def test_cli_bad_t_d_exits_2(tmp_path, capsys):
    t, x, y = drop_trajectory("rest", 0.0, 0.5)
    write_record(same_both_planes(t, x, y, 0.02), tmp_path / "r.toml")
    status = cli.main(["severity", str(tmp_path / "r.toml"), "--t-d", "5", "--json", str(tmp_path / "o.json")])
    assert status == 2
    assert "r.toml" in capsys.readouterr().err
    assert not (tmp_path / "o.json").exists()
