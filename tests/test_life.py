"""A backup bearing's life (issue 31, docs/life.md): histories of drops whose bearing wears.

Fast, no co-simulation:
- the trend arithmetic: a weighted line's slope interval covers the truth at its nominal
  rate; a broken line is found where one slope does not fit; the joint trend of one
  parameter is the weighted line; a crossing is read off a band;
- linear worlds (the residual linear in friction, tests/helpers/linear_world.py), tracked
  drop by drop through the campaign calibration: a known drift recovered, its slope's
  interval covering the truth over seeds; no drift, nothing flagged at 1 %;
- the history file: ordered by index or date, a history without an order refused (exit 2,
  naming the file), two bearing pairs refused.

Slow: one co-simulated short history (three 0.1 s drops, friction rising), tracked and
forecast (tests marked slow)."""
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from rotordrop.confidence import INTERVAL_Z
from rotordrop.analysis.residuals import Block
from rotordrop.errors import InputError
from rotordrop.fitting.floor import Floor
from rotordrop.life import track as track_module
from rotordrop.life.forecast import crossing, grid_of, parse_limit, refinement
from rotordrop.life.model_form import form_line, form_std
from rotordrop.life.history_file import Drop, History, HistoryError, read_history
from rotordrop.life.trend import ALPHA, change_point, joint_trend, weighted_line
from rotordrop.model_file import ModelSpec

from tests.helpers.linear_world import LinearEvaluator

ROOT = Path(__file__).resolve().parents[1]
HISTORY = ROOT / "examples" / "life" / "history.toml"
N = 300
SIGMA = 0.01
SCALES = {"mu": 0.1, "offset": 5e-4}


# ----- the trend arithmetic ------------------------------------------------------------
def test_weighted_line_slope_interval_covers_the_truth_at_95_percent():
    rng = np.random.default_rng(0)
    n = np.arange(1, 7, dtype=float)
    sigma = np.array([0.002, 0.003, 0.002, 0.004, 0.002, 0.003])
    hits, flagged = 0, 0
    trials = 2000
    for _ in range(trials):
        y = 0.08 + 0.02 * n + rng.normal(0.0, sigma)
        line = weighted_line(n, y, sigma)
        lo, hi = line.slope_interval
        hits += lo <= 0.02 <= hi
        flagged += not line.fits
    assert abs(hits / trials - 0.95) < 0.015         # binomial sd 0.005
    assert flagged / trials < 0.02                    # one slope fits a line: ~1 % false flags


def test_change_point_found_where_one_slope_does_not_fit():
    n = np.arange(1, 9, dtype=float)
    sigma = np.full(n.size, 0.001)
    y = 0.1 + 0.01 * n + 0.03 * np.maximum(0.0, n - 4)
    line = weighted_line(n, y, sigma)
    assert not line.fits
    found = change_point(n, y, sigma)
    assert found["after_drop"] == 4.0
    assert found["slope_after"] == pytest.approx(0.04, abs=1e-9)
    assert found["p_value"] < ALPHA


def test_joint_trend_of_one_parameter_is_the_weighted_line():
    rng = np.random.default_rng(1)
    n = np.arange(1, 7, dtype=float)
    sigma = rng.uniform(0.5, 2.0, n.size)
    y = 3.0 - 0.5 * n + rng.normal(0.0, sigma)
    line = weighted_line(n, y, sigma)
    joint = joint_trend(["p"], [True], n, y[:, None], (sigma ** 2)[:, None, None])
    value, covariance = joint.at(9.0)
    expected, std = line.at(9.0)
    assert value[0] == pytest.approx(expected)
    assert np.sqrt(covariance[0, 0]) == pytest.approx(std)
    assert joint.chi2 == pytest.approx(line.chi2)


def test_crossing_read_off_the_band_and_not_within_the_horizon():
    points = [{"drop": k, "indicators": {"D_val_a.A": {"value": 30.0 + 2 * (k - 6), "low": 28.0 + 1.5 * (k - 6),
                                                        "high": 32.0 + 2.5 * (k - 6)}}} for k in range(7, 17)]
    found = crossing(points, "D_val_a", 40.0, 6, 10)
    # centre 30 + 2 (k - 6) reaches 40 at k = 11; high at 9.2 -> 10; low at 14
    assert found["first_crossing"] == {"drop": 11, "interval": [10, 14]}
    never = crossing(points, "D_val_a", 100.0, 6, 10)
    assert never["answer"].startswith("not within 10 drops")
    assert grid_of([1, 2, 3], 20)[:8] == [1, 2, 3, 4, 5, 6, 7, 8]
    sparse = [p for p in points if p["drop"] in (7, 8, 14)]       # a bracket 8 .. 14 to fill in
    assert refinement(sparse, {"D_val_a": 40.0}, 6) == [9, 10, 11, 12, 13]
    assert crossing(sparse, "D_val_a", 40.0, 6, 10)["first_crossing"]["interval"] == [9, 14]
    with pytest.raises(InputError):
        parse_limit("V_val=3")


def test_model_form_part_holds_a_new_drops_comparison_error_at_least_95_percent():
    """E_i = a + b n_i + noise over five drops: the next drop's E within 1.96 u_form(6)."""
    rng = np.random.default_rng(3)
    n = np.arange(1, 6, dtype=float)
    held, trials = 0, 2000
    for _ in range(trials):
        a, b = rng.normal(0.0, 1.0, 2)
        e = a + b * n + rng.normal(0.0, 0.3, n.size)
        line = form_line([(k, v, 0.0) for k, v in zip(n, e)])
        held += abs(a + b * 6 + rng.normal(0.0, 0.3)) <= INTERVAL_Z * form_std(line, 6.0)
    assert held / trials >= 0.95
    exact = form_line([(k, -0.3 * k, 0.0) for k in n])
    assert form_std(exact, 6.0) == pytest.approx(1.8)          # a bias the forecast does not correct counts whole


# ----- linear worlds -------------------------------------------------------------------
@dataclass
class Record:
    name: str
    speed0: float = 1047.2
    t_fail: float = 0.05
    t_end: float = 0.45
    path: str | None = None


class WearWorld(LinearEvaluator):
    """One drop of a linear world: friction mu (the bearing) and the failure instant (the
    drop's condition), with independent noise."""
    scales = SCALES

    def __init__(self, record, mu: float, offset: float, seed: int):
        rng = np.random.default_rng(seed)
        x = np.linspace(0.0, 2 * np.pi, N, endpoint=False)
        self.record = record
        self.gradients = {"mu": 0.05 * np.sin(2 * x), "offset": 0.05 * np.sin(11 * x)}
        self.truth = {"mu": mu, "offset": offset}
        self.noise_draw = rng.normal(0.0, SIGMA, N)
        self.floor = Floor(np.full(N, SIGMA ** 2), np.zeros(N), np.zeros(N), np.zeros(N),
                           [Block("windows", 0, N, 4, 0, 1.0)])
        self.weights, self.simulations, self.progress = None, 0, None

    def parameters_of(self, model):
        return {"mu": model.effects.get("contact_friction", {}).get("mu", 0.0), "offset": model.t_fail_offset}


@dataclass
class Claimed:
    """What a diagnosis of the first drop says (a stand-in: the worlds have no co-simulation)."""
    final_model: ModelSpec
    missing_effects: tuple = ("contact_friction",)
    recalibrate: tuple = ()
    unexplained: bool = False
    final_whitened: float = 1.0


def linear_history(mus, seed):
    records = [Record(f"L{k + 1}") for k in range(len(mus))]
    worlds = [WearWorld(r, mu, 1e-4 * ((k % 3) - 1), seed * 100 + k) for k, (r, mu) in enumerate(zip(records, mus))]
    drops = [Drop(r, k + 1, k + 1) for k, r in enumerate(records)]
    return History("linear", drops, ModelSpec()), worlds


def tracked(mus, seed, monkeypatch):
    monkeypatch.setattr(track_module, "indicator_table", lambda history, window: {})
    history, worlds = linear_history(mus, seed)
    diagnosed = []

    def diagnose(record, model, **options):
        diagnosed.append(record.name)
        return Claimed(ModelSpec().with_effect("contact_friction", {"mu": 0.1}))
    return track_module.track_history(history, diagnose=diagnose, evaluators=worlds), diagnosed


def test_linear_world_drift_recovered_with_coverage(monkeypatch):
    slope, hits, trials, held, drops = 0.02, 0, 40, 0, 0
    for seed in range(trials):
        mus = 0.08 + slope * np.arange(6)
        tracking, diagnosed = tracked(mus, seed, monkeypatch)
        assert diagnosed == ["L1"]          # the set explains every later drop: diagnosed once
        entry = tracking.drift[0]
        assert entry["parameter"] == "contact_friction.mu" and entry["drifting"]
        lo, hi = entry["trend"]["slope_interval"]
        hits += lo <= slope <= hi
        for drop, mu in zip(tracking.drops, mus):    # each drop's interval holds its own truth
            low, high = drop.intervals["contact_friction"]["mu"]
            held, drops = held + (low <= mu <= high), drops + 1
    assert hits >= 33                       # 95 % of 40: expected 38, P(<= 32) ~ 0.2 %
    assert held / drops > 0.9               # 95 % of 240: expected 228, sd 3.4


def test_linear_world_without_drift_flags_nothing_at_one_percent(monkeypatch):
    flagged, trials = 0, 60
    for seed in range(trials):
        tracking, _ = tracked(np.full(6, 0.12), 1000 + seed, monkeypatch)
        flagged += tracking.drifting == ["contact_friction.mu"]
        assert tracking.drops[0].names == ["contact_friction.mu"]
    assert flagged <= 3                     # 1 % of 60: expected 0.6, P(>= 4) ~ 0.3 %


# ----- the history file ----------------------------------------------------------------
def test_shipped_history_is_ordered_with_its_serial():
    history = read_history(HISTORY)
    assert history.numbers == [1, 2, 3, 4, 5, 6]
    assert history.bearing_pair == "BB-0042" and history.ordered_by == "index"
    assert [d.record.name for d in history.drops] == [f"W0{k}" for k in range(1, 7)]


def _history_file(tmp_path, entries, extra=""):
    records = ROOT / "rotordrop" / "data" / "independent"
    lines = ['format = "rotordrop-history/1"', extra]
    for record, keys in entries:
        lines += ["[[drops]]", f'record = "{records / record}"'] + [f"{k} = {v}" for k, v in keys.items()]
    path = tmp_path / "h.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_history_without_an_order_is_refused_exit_2_naming_the_file(tmp_path):
    path = _history_file(tmp_path, [("campaign/C01.toml", {}), ("campaign/C02.toml", {})])
    out = subprocess.run([sys.executable, "-m", "rotordrop.cli", "life", "diagnose", str(path), "--json",
                          str(tmp_path / "out.json")], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 2
    assert str(path) in out.stderr and "neither a drop index nor a date" in out.stderr
    assert not (tmp_path / "out.json").exists()


def test_forecast_refuses_an_unknown_limit_and_a_diagnosis_of_other_drops(tmp_path):
    def forecast(*extra):
        return subprocess.run([sys.executable, "-m", "rotordrop.cli", "life", "forecast", str(HISTORY), "--json",
                               str(tmp_path / "f.json"), *extra], capture_output=True, text=True, cwd=ROOT)
    out = forecast("--limit", "V_val=3")
    assert out.returncode == 2 and "D_val_a, F_peak" in out.stderr
    other = tmp_path / "life.json"
    other.write_text('{"format": "rotordrop-life/1", "drops": [{"record": "C01"}]}')
    out = forecast("--limit", "D_val_a=45", "--diagnosis", str(other))
    assert out.returncode == 2 and str(other) in out.stderr and "not of" in out.stderr
    assert not (tmp_path / "f.json").exists()


def test_history_ordered_by_date_and_refusals(tmp_path):
    path = _history_file(tmp_path, [("campaign/C02.toml", {"date": "2026-03-05"}),
                                    ("campaign/C01.toml", {"date": "2026-03-01"})])
    history = read_history(path)
    assert [d.record.name for d in history.drops] == ["C01", "C02"] and history.numbers == [1, 2]
    same = _history_file(tmp_path, [("campaign/C01.toml", {"index": 1}), ("campaign/C02.toml", {"index": 1})])
    with pytest.raises(HistoryError, match="the same index"):
        read_history(same)
    two = _history_file(tmp_path, [("campaign/C01.toml", {"index": 1, "bearing_pair": '"A"'}),
                                   ("campaign/C02.toml", {"index": 2, "bearing_pair": '"B"'})])
    with pytest.raises(HistoryError, match="one bearing pair"):
        read_history(two)
    mixed = _history_file(tmp_path, [("campaign/C01.toml", {"index": 1}), ("campaign/C02.toml", {"date": "2026-03-01"})])
    with pytest.raises(HistoryError, match="same"):
        read_history(mixed)


# ----- one co-simulated short history --------------------------------------------------
SHORT_END = 0.15            # s: 100 ms of drop after t_fail = 0.05 s
WEAR = (0.10, 0.14, 0.18)   # friction mu per drop: +0.04 a drop
NEXT_MU = 0.22


def _worn(mu):
    return ModelSpec().with_effect("contact_friction", {"mu": mu})


@pytest.fixture(scope="module")
def short_history():
    from rotordrop.life.track import track_history
    from rotordrop.simulation import scenario_for, simulate_record
    drops = []
    for k, mu in enumerate(WEAR, 1):
        model = _worn(mu)
        record = simulate_record(model, scenario_for(model, t_end=SHORT_END), noise=True, seed=70 + k,
                                 name=f"S{k}")
        drops.append(Drop(record, k, k))
    history = History("short", drops, ModelSpec())
    candidates = {"effects": ["contact_friction", "side_load"], "parameters": ["clearance"]}
    return track_history(history, candidates=candidates)


@pytest.mark.slow
def test_short_cosimulated_history_names_the_drifting_friction(short_history):
    tracking = short_history
    assert tracking.effects == ["contact_friction"] and tracking.parameters == []
    assert tracking.drifting == ["contact_friction.mu"]
    entry = tracking.drift[0]
    lo, hi = entry["trend"]["slope_interval"]
    assert lo <= 0.04 <= hi
    for drop, mu in zip(tracking.drops, WEAR):
        low, high = drop.intervals["contact_friction"]["mu"]
        half = (high - low) / 2
        assert abs(drop.values[0] - mu) <= 2 * half          # within twice its 95 % half-width
        assert drop.diagnosis is None or drop.number == 1    # diagnosed once: the set explains the rest
        assert drop.speed0 == pytest.approx(1047.2, rel=0.01)


@pytest.mark.slow
def test_short_history_forecast_holds_the_next_drop(short_history):
    from rotordrop.analysis.severity import severity_indicators
    from rotordrop.prediction.indicators import indicator_values
    from rotordrop.life.forecast import Ask, forecast
    from rotordrop.simulation import scenario_for, simulate_record
    records = {d.number: d.record for d in short_history.history.drops}
    result = forecast(short_history.to_json(), ModelSpec(), {"D_val_a": 1e6}, Ask(horizon=1), records=records)
    point = next(p for p in result["points"] if p["drop"] == 4)
    assert point["parameters"]["contact_friction.mu"]["value"] == pytest.approx(NEXT_MU, abs=0.01)
    truth_model = _worn(NEXT_MU)
    truth = simulate_record(truth_model, scenario_for(truth_model, t_end=SHORT_END), noise=False, name="S4")
    values = indicator_values(severity_indicators(truth, truth_model.load_rig(), denoise=False))
    for name in ("D_val_a.A", "D_val_a.B", "F_peak.A", "F_peak.B"):
        band = point["indicators"][name]
        assert band["low"] <= values[name] <= band["high"], (name, values[name], band)
    assert result["limits"]["D_val_a"]["answer"].startswith("not within 1 drop ")
