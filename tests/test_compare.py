"""compare(): a record against the model that made it gives ~0 (noise floor with noise), a
changed contact stiffness or friction shows up where it acts, features on hand-made
orbits, the residual vector's contract and the ``compare`` command.

The co-simulations are short (0.15 s) and made once per session (`drops`); the phase and
report tests reuse them."""
from __future__ import annotations

import functools
import json
import math

from dataclasses import replace

import numpy as np
import pytest

from rotordrop import cli
from rotordrop.analysis.compare import Comparison, compare
from rotordrop.analysis.features import drop_features, full_spectrum, whirl_from_spectrum
from rotordrop.analysis.residuals import CompareError, window_bounds
from rotordrop.analysis.comparator import residual_vector
from rotordrop.model_file import ModelSpec
from rotordrop.rig_measurement import DEFAULT_ZERO_TOLERANCE
from rotordrop.records import DropRecord, write_record
from rotordrop.rig import load_rig
from rotordrop.chain.instruments import Instruments, TrueMotion, measure

RIG = load_rig("reference")
C = RIG.backup_bearing_model.clearance
G = 9.81
RATE = 20000.0
T_FAIL = 0.05
T_END = 0.15
HIT = 1.01 * C    # synthetic impacts reverse slightly beyond the clearance circle


@functools.cache
def drops() -> dict[str, DropRecord]:
    """Noise-free co-simulated drops of 0.15 s: baseline, contact stiffness x3, friction
    mu = 0.2, and the baseline with the rig's measurement noise added (seed 7)."""
    from rotordrop.simulation import scenario_for, simulate_record
    models = {"baseline": ModelSpec(),
              "stiff": ModelSpec().with_parameters({"contact_stiffness": 6e7}),
              "friction": ModelSpec().with_effect("contact_friction", {"mu": 0.2})}
    # the records state their probes' unit gains and their zeros (they were made through none): what
    # this file tests is the metric, phase by phase, not the chain every comparison otherwise profiles
    # (the zeros' share: test_a_wrong_contact_takes_a_small_zero_by_default)
    known = {"gain_tolerance": 0.0, "zero_tolerance": 0.0, "drift_tolerance": 0.0}
    out = {name: replace(simulate_record(m, scenario_for(m, t_end=T_END), name=name), measurement=dict(known))
           for name, m in models.items()}
    out["baseline_noisy"] = replace(with_noise(out["baseline"], seed=7), measurement=dict(known))
    return out


def with_noise(record: DropRecord, seed: int) -> DropRecord:
    """The rig's virtual instrumentation applied to a noise-free record."""
    m = RIG.measurement
    motion = TrueMotion(record.t, {p: record.plane_xy(p) for p in "AB"}, record.speed, np.zeros_like(record.t))
    instruments = Instruments("reference", record.speed0, record.t_fail, record.rate, m.position_noise,
                              m.speed_noise)
    return measure(motion, instruments, seed=seed, name=record.name + "_noisy")


@functools.cache
def comparisons() -> dict[str, Comparison]:
    d = drops()
    return {"self": compare(d["baseline"], simulated=d["baseline"]),
            "noisy": compare(d["baseline_noisy"], simulated=d["baseline"]),
            "stiff": compare(d["stiff"], simulated=d["baseline"]),
            "friction": compare(d["friction"], simulated=d["baseline"])}


def synthetic(t, planes, t_fail=0.0, speed=1000.0, name="synthetic") -> DropRecord:
    return DropRecord(name=name, t=t, x={p: planes[p][0] for p in "AB"}, y={p: planes[p][1] for p in "AB"},
                      speed=np.full(t.size, speed), rig="reference", speed0=speed, t_fail=t_fail, rate=RATE)


def whirl_record(frequency_hz: float, duration=0.4, radius=1.01 * C) -> DropRecord:
    t = np.arange(int(duration * RATE)) / RATE
    x, y = radius * np.cos(2 * np.pi * frequency_hz * t), radius * np.sin(2 * np.pi * frequency_hz * t)
    return synthetic(t, {"A": (x, y), "B": (x.copy(), y.copy())})


def bounce_trajectory(t_fail=0.02, rebounds=(0.035, 0.02, 0.012, 0.006, 0.0008), t_end=0.2):
    """Vertical drop (m): at rest at 0 until t_fail, free fall through the clearance circle
    to y = -HIT (the contact deflects by 1 % of the clearance), instantaneous reversals
    leaving at the given rebound speeds (m/s), then rest there.  Returns t, x, y and the
    (time, inbound velocity) of each reversal."""
    t = np.arange(int(t_end * RATE)) / RATE
    y = np.zeros_like(t)
    t0, y0, v0 = t_fail, 0.0, 0.0
    events = []
    for v_out in list(rebounds) + [0.0]:
        # time to reach -HIT from (y0, v0) under -G: y0 + v0 s - G s^2 / 2 = -HIT
        s = (v0 + math.sqrt(v0 ** 2 + 2 * G * (y0 + HIT))) / G
        seg = (t >= t0) & (t < t0 + s)
        y[seg] = y0 + v0 * (t[seg] - t0) - 0.5 * G * (t[seg] - t0) ** 2
        events.append((t0 + s, v0 - G * s))
        t0, y0, v0 = t0 + s, -HIT, v_out
    y[t >= t0] = -HIT
    return t, np.zeros_like(t), y, events


# ----- features on hand-made trajectories -----------------------------------------------
@pytest.mark.parametrize("frequency", [40.0, -65.0])
def test_whirl_direction_and_frequency_from_full_spectrum(frequency):
    record = whirl_record(frequency)
    features = drop_features(record, RIG)
    for plane in "AB":
        f = features.planes[plane]
        assert f.whirl_direction == ("forward" if frequency > 0 else "backward")
        assert f.whirl_frequency == pytest.approx(frequency, abs=1.0)   # resolution 2.5 Hz
        assert abs(f.whirl_directionality) > 0.95


def test_whirl_direction_is_relative_to_the_spin():
    """A counter-clockwise orbit is backward whirl when the rotor spins clockwise."""
    freq, amp = full_spectrum(*(lambda r: (r.t, r.x["A"], r.y["A"]))(whirl_record(40.0)))
    assert whirl_from_spectrum(freq, amp, spin_sign=-1.0)[0] == "backward"


def test_planar_rocking_has_no_whirl_direction():
    t = np.arange(8000) / RATE
    x = 0.4 * C * np.sin(2 * np.pi * 30 * t)
    y = -np.sqrt(C ** 2 - x ** 2) * 1.01
    features = drop_features(synthetic(t, {"A": (x, y), "B": (x, y)}), RIG)
    assert features.planes["A"].whirl_direction == "none"


def test_bounce_features_match_the_construction():
    t, x, y, events = bounce_trajectory()
    record = synthetic(t, {"A": (x, y), "B": (x.copy(), y.copy())}, t_fail=0.02)
    f = drop_features(record, RIG).planes["A"]
    t_fall = math.sqrt(2 * C / G)
    assert f.t_contact == pytest.approx(0.02 + t_fall, abs=1e-4)
    assert f.impact_velocity == pytest.approx(G * t_fall, rel=0.02)
    # the first rebound rises 0.035^2 / 2g from the reversal point, 0.01 C beyond the circle
    assert f.rebound_height == pytest.approx(0.035 ** 2 / (2 * G) - (HIT - C), rel=0.03)
    # 4 reversals with both speeds above 2 mm/s; the 0.8 mm/s rebound and the landing are not
    assert f.n_impacts == 4


def test_spin_down_rate_is_the_slope_after_t_fail():
    t = np.arange(6000) / RATE
    speed = np.where(t < 0.05, 1000.0, 1000.0 - 12.0 * (t - 0.05))
    x = np.zeros_like(t)
    record = DropRecord(name="s", t=t, x={"A": x, "B": x}, y={"A": x, "B": x}, speed=speed, rig="reference",
                        speed0=1000.0, t_fail=0.05, rate=RATE)
    assert drop_features(record, RIG).spin_down_rate == pytest.approx(-12.0, rel=1e-6)


# ----- the metric -----------------------------------------------------------------------
def test_a_record_against_its_own_model_is_exactly_zero():
    cmp = comparisons()["self"]
    assert cmp.error == 0.0
    assert all(w["error"] == 0.0 for w in cmp.windows)


def test_resimulating_the_same_model_gives_near_zero_error():
    """compare() runs the co-simulation itself (default baseline model): the record made by
    the same model earlier is reproduced."""
    cmp = compare(drops()["baseline"])
    assert cmp.error < 1e-3, cmp.block_errors


def test_noisy_record_against_its_model_is_at_the_noise_floor():
    """1 um position and 0.5 rad/s speed noise: the error stays below 0.01 (measured:
    ~0.005 on 0.45 s records, ~0.006 here), far under a physical change."""
    noisy = comparisons()["noisy"]
    assert noisy.error < 0.01, noisy.block_errors
    assert noisy.trajectory_errors["common"] < 0.004    # 1 um noise is 0.004 clearances raw
    for name in ("stiff", "friction"):
        assert comparisons()[name].error > 2.0 * noisy.error


def test_stiffer_contact_shows_in_impact_and_bouncing_not_before():
    cmp = comparisons()["stiff"]
    errors = cmp.phase_errors
    assert errors["levitated"] < 1e-6
    acting = max(errors["first_impact"], errors["bouncing"])
    assert acting > 0.005
    assert errors["free_fall"] < 0.1 * acting
    # same free fall, same first contact, different impact dynamics
    assert abs(cmp.parts.features["t_contact_A"]) < 1e-3
    before = [w for w in cmp.windows if w["t1"] <= cmp.features.planes["A"].t_contact]
    after = [w for w in cmp.windows if w["t0"] >= cmp.features.planes["A"].t_contact]
    assert max(w["error"] for w in before) < 0.05 * max(w["error"] for w in after)


def test_a_wrong_contact_takes_a_small_zero_by_default():
    """The stiff-contact record stating nothing of its probes (zeros within 20 um, a drift
    within 2 um over the record, gains within 5 %: the defaults, docs/rigs.md) against the
    baseline: the baseline's misfit after the impact is counted as one piece of evidence
    on each zero, so it takes a zero of a fifth of the prior's half-width at most
    (measured: 2.8 um in y), and the error still sits where the contact acts (the zero
    puts a little into the levitated phase: measured 0.0057 against 0.013 at the first
    impact).  The right model takes none."""
    right = compare(replace(drops()["baseline"], measurement={}), simulated=drops()["baseline"])
    assert max(abs(e["zero"]) for e in right.measurement_chain["zeros"]["channels"].values()) < 0.1e-6
    cmp = compare(replace(drops()["stiff"], measurement={}), simulated=drops()["baseline"])
    zeros = cmp.measurement_chain["zeros"]["channels"]
    assert max(abs(entry["zero"]) for entry in zeros.values()) < 0.2 * DEFAULT_ZERO_TOLERANCE
    acting = max(cmp.phase_errors["first_impact"], cmp.phase_errors["bouncing"])
    assert max(cmp.phase_errors, key=cmp.phase_errors.get) in ("first_impact", "bouncing")
    assert cmp.phase_errors["levitated"] < 0.5 * acting


def test_friction_shows_after_contact_and_in_the_spin_down():
    cmp = comparisons()["friction"]
    assert cmp.phase_errors["levitated"] < 1e-6 and cmp.phase_errors["free_fall"] < 1e-3
    assert max(v for k, v in cmp.phase_errors.items() if k not in ("levitated", "free_fall")) > 0.05
    assert cmp.features.spin_down_rate < -5.0            # friction brakes the measured rotor
    assert abs(cmp.model_features.spin_down_rate) < 1.0  # the frictionless model does not
    assert cmp.parts.features["spin_down_rate"] > 0.5
    assert cmp.error > comparisons()["stiff"].error


def test_residual_vector_rms_is_the_error_and_its_length_is_fixed():
    d = drops()
    vec_stiff = residual_vector(d["stiff"], d["baseline"])
    vec_friction = residual_vector(d["stiff"], d["friction"])
    assert vec_stiff.shape == vec_friction.shape
    assert np.all(np.isfinite(vec_stiff))
    assert math.sqrt(np.mean(vec_stiff ** 2)) == pytest.approx(comparisons()["stiff"].error, rel=1e-9)


def test_windows_cover_the_record_with_a_boundary_at_t_fail():
    t = np.arange(3001) / RATE
    bounds = window_bounds(t, 0.0512, 0.005)
    assert bounds[0][0] == 0 and bounds[-1][1] == t.size
    assert all(b == c for (_, b), (c, _) in zip(bounds, bounds[1:]))
    starts = {round(t[a], 6) for a, _ in bounds}
    assert 0.0512 in starts


def test_json_has_the_contract_keys():
    data = comparisons()["stiff"].to_json()
    for key in ("record", "metric", "error", "windows", "phases", "features", "indicators", "planes"):
        assert key in data
    for w in data["windows"]:
        assert set(w) >= {"t0", "t1", "phase", "error"}
        assert w["t1"] > w["t0"]
    json.dumps(data)   # plain JSON types only


def test_bad_window_is_an_input_error():
    d = drops()
    with pytest.raises(CompareError, match="window"):
        compare(d["baseline"], simulated=d["baseline"], window=0.0)


# ----- the command ----------------------------------------------------------------------
def test_compare_command_writes_json_and_report(tmp_path, capsys):
    path = write_record(drops()["stiff"], tmp_path / "stiff.toml")
    model = tmp_path / "model.toml"
    model.write_text('format = "rotordrop-model/1"\nrig = "reference"\n[parameters]\ncontact_stiffness = 6.0e7\n')
    out = tmp_path / "out.json"
    assert cli.main(["compare", str(path), "--model", str(model), "--json", str(out),
                     "--report", str(tmp_path / "rep")]) == 0
    data = json.loads(out.read_text())
    # the right model explains it: well inside its floor (what is left is the numerical
    # error of the evaluations' 0.1 ms step against the record's 25 us, docs/compare.md)
    assert data["record"] == "stiff" and data["whitened_error"] < 0.5 and data["error"] < 0.25 * data["floor_band"]
    page = (tmp_path / "rep" / "report.html").read_text()
    assert "Grey band: the floor" in page      # the right model: its floor drawn under its errors
    assert "error" in capsys.readouterr().out


def test_compare_command_bad_input_exits_2(tmp_path, capsys):
    assert cli.main(["compare", str(tmp_path / "missing.toml"), "--json", str(tmp_path / "o.json")]) == 2
    err = capsys.readouterr().err
    assert "missing.toml" in err and len(err.strip().splitlines()) == 1
    path = write_record(drops()["baseline"], tmp_path / "b.toml")
    assert cli.main(["compare", str(path), "--json", str(tmp_path / "nofolder" / "o.json")]) == 2
