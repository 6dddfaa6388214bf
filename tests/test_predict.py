"""Predictions with bands (docs/predictions.md): the input propagation against a
brute-force Monte Carlo of the same parameter distribution (an analytic nonlinear
function and the real model), a fixed parameter leaving the covariance, the parts adding
in quadrature, the data part's law, the command's contract, and the V_val-impact relation
recovering a known slope."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rotordrop import cli
from rotordrop.prediction import bands
from rotordrop.prediction.calibration_file import (CalibrationFile, candidate_of, model_form_std, write_calibration)
from rotordrop.prediction.plan import PredictionOptions, input_plan
from rotordrop.prediction.predict import predict, predict_many
from rotordrop.prediction.settings import parse_setting
from rotordrop.campaign.relation import indicator_relation
from rotordrop.model_file import ModelSpec, write_model
from rotordrop.rig import Scenario
from rotordrop.simulation import simulate_record

PARTS = [{"kind": "effect", "name": "contact_friction"}, {"kind": "effect", "name": "side_load"}]
VALUES = {"contact_friction": {"mu": 0.11}, "side_load": {"Fx": 0.0, "Fy": -10.0}}
SHORT = Scenario(1047.2, 0.05, 0.08)       # the fall and first impacts: 30 ms after failure


def fitted_model() -> ModelSpec:
    return ModelSpec(name="fitted").with_effect("contact_friction", VALUES["contact_friction"]) \
        .with_effect("side_load", VALUES["side_load"])


def calibration(stds=(0.2, 0.05, 0.25), correlation=0.5) -> CalibrationFile:
    """A calibration of mu and the side load: z std 0.2 is mu +- 0.02, 0.25 is Fy +- 5 N."""
    z = candidate_of(PARTS, fitted_model()).to_z(VALUES)
    corr = np.eye(3)
    corr[0, 2] = corr[2, 0] = correlation
    return CalibrationFile(PARTS, list(z), (corr * np.outer(stds, stds)).tolist(), VALUES)


# ----- the propagation on an analytic function ---------------------------------------------
def analytic(z):
    """Three nonlinear outputs of z (rows): a linearisation misses 6-14 % of their spread."""
    z = np.atleast_2d(z)
    return np.stack([np.exp(1.5 * z[:, 0]) + 3 * np.sin(4 * z[:, 2]),
                     (z[:, 1] + z[:, 0]) ** 2 + np.cos(3 * z[:, 2]),
                     np.exp(2 * z[:, 0]) + 30 * (z[:, 2] + 0.5) ** 2], axis=1)


Z0 = np.array([1.1, 0.0, -0.5])
STDS = np.array([0.08, 0.05, 0.1])
CORRELATION = np.array([[1, 0.2, 0.6], [0.2, 1, -0.3], [0.6, -0.3, 1]])


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_central_differences_agree_with_monte_carlo_within_its_sampling_error(seed):
    covariance = CORRELATION * np.outer(STDS, STDS)
    std, shift = bands.central_spread(analytic(Z0)[0], analytic(bands.central_points(Z0, covariance)))
    draws = analytic(bands.monte_carlo_points(Z0, covariance, 4000, seed))
    mc_std, mc_mean = bands.sample_spread(draws)
    assert np.all(np.abs(std - mc_std) <= 3 * bands.std_standard_error(draws))
    assert np.all(np.abs(analytic(Z0)[0] + shift - mc_mean) <= 3 * mc_std / math.sqrt(len(draws)))


def test_the_curvature_term_is_what_a_linearisation_misses():
    """Along a principal axis f = g u + h u^2 / 2 has var g^2 + h^2 / 2 exactly; the
    slope alone would give g^2."""
    covariance = np.diag([0.04, 0.09])
    f = lambda z: np.atleast_2d(z)[:, :1] * 2.0 + 5.0 * np.atleast_2d(z)[:, 1:] ** 2   # noqa: E731
    std, shift = bands.central_spread(f(np.zeros(2))[0], f(bands.central_points(np.zeros(2), covariance)))
    g, h = 2.0 * 0.2, 10.0 * 0.09
    assert std[0] == pytest.approx(math.sqrt(g ** 2 + h ** 2 / 2), rel=1e-12)
    assert shift[0] == pytest.approx(h / 2, rel=1e-12)


def test_a_kinked_indicator_is_flagged_and_a_smooth_one_is_not():
    covariance = np.diag([0.04, 0.09])
    points = bands.central_points(np.zeros(2), covariance)
    f = lambda z: np.stack([3 * z[:, 0] + 0.1 * z[:, 1] ** 2, np.abs(z[:, 0]) + 0.2 * z[:, 1]], axis=1)  # noqa: E731
    assert list(bands.curvature_dominated(f(np.zeros((1, 2)))[0], f(points))) == [False, True]


def test_the_band_adds_its_parts_in_quadrature():
    band = bands.Band(10.0, input=0.3, numerical=0.1, predictability=0.2, model_form=0.4, data=0.5,
                      comparable=10.2, measured=9.9)
    out = band.to_json("1")
    assert out["half_width"] == pytest.approx(1.96 * math.sqrt(0.09 + 0.01 + 0.04 + 0.16 + 0.25), rel=1e-4)
    assert out["u_val"] == pytest.approx(math.sqrt(0.01 + 0.09 + 0.25))
    assert (out["low"], out["high"]) == pytest.approx((10 - out["half_width"], 10 + out["half_width"]))
    assert out["E"] == pytest.approx(0.3)


# ----- --set: a fixed parameter leaves the covariance ----------------------------------------
def test_a_fixed_parameter_is_held_and_drops_out_of_the_covariance():
    cal = calibration()
    settings = {("side_load", "Fy"): -12.0}
    free = input_plan(fitted_model(), cal, PredictionOptions())
    held = input_plan(fitted_model(), cal, PredictionOptions(settings=settings))
    assert held.fixed == [2] and held.kept == [0, 1]
    assert np.allclose(held.covariance, np.asarray(cal.covariance_z)[:2, :2])
    models = [held.model_at(p, settings) for p in held.points]
    assert {m.effects["side_load"]["Fy"] for m in models} == {-12.0}
    assert len({(m.effects["contact_friction"]["mu"], m.effects["side_load"]["Fx"]) for m in models}) == len(models)
    assert len(free.points) == 6 and len(held.points) == 4


def test_without_calibration_the_input_part_is_zero_and_said(tmp_path):
    plan = input_plan(fitted_model(), None, PredictionOptions())
    assert plan.points.size == 0 and "input part is 0" in plan.notes[0]


@pytest.mark.parametrize("text", ["side_load.Fy", "side_load=3", "side_load.Fy=abc", ".Fy=1", "side_load.Fy=inf"])
def test_bad_settings_are_refused(text):
    with pytest.raises(Exception) as err:
        parse_setting(text)
    assert "--set" in str(err.value)


def test_model_form_entries():
    form = {"D_val_a": 0.5, "V_val.A.w03": {"relative": 0.1}}
    assert model_form_std(form, "D_val_a.A", 40.0) == 0.5
    assert model_form_std(form, "V_val.A.w03", 120.0) == pytest.approx(12.0)
    assert model_form_std(form, "impulse_max", 1.0) is None


# ----- the real model -------------------------------------------------------------------------
@pytest.fixture(scope="module")
def real_predictions(fmu_paths):
    """On a 30 ms drop: central differences (with a noisy record of the same model, for the
    data part) and a Monte Carlo of 48 draws of the same covariance, in one pool."""
    model, cal = fitted_model(), calibration()
    record = simulate_record(model, SHORT, noise=True, seed=11, name="twin")
    central = predict(model, cal, SHORT, record=record, options=PredictionOptions(members=3))
    carlo = predict_many(model, cal, [SHORT], options=PredictionOptions(method="monte_carlo", samples=48, members=2,
                                                                 seed=5))[0]
    return central, carlo


def test_the_real_models_propagation_agrees_with_monte_carlo(real_predictions):
    """On the smooth indicators (path lengths); a maximum over impacts is not smooth in the
    parameters, and the prediction says so."""
    central, carlo = real_predictions
    names = list(carlo.bands)
    for name in ("D_val_a.A", "D_val_a.B", "V_val.A.w02", "V_val.B.w04"):
        u_cd, u_mc = central.bands[name].input, carlo.bands[name].input
        assert u_cd > 10 * central.bands[name].numerical      # the covariance, not the solver, makes the spread
        se = bands.std_standard_error(carlo.input_values[:, [names.index(name)]])[0]
        assert abs(u_cd - u_mc) <= 3 * se, name
    rough = next(n for n in central.notes if "monte_carlo is the reference" in n)
    assert "kinetic_energy_max" in rough and "D_val_a.A" not in rough, rough


def test_the_parts_add_in_quadrature_on_a_real_prediction(real_predictions):
    out = real_predictions[0].to_json()
    for name, entry in out["indicators"].items():
        parts = entry["parts"]
        assert entry["half_width"] == pytest.approx(1.96 * math.sqrt(sum(v ** 2 for v in parts.values())), rel=1e-4)
        assert entry["u_val"] == pytest.approx(math.sqrt(parts["numerical"] ** 2 + parts["input"] ** 2
                                                         + parts["data"] ** 2))


def test_the_data_part_compares_like_with_like(real_predictions):
    """The record is the model's own drop with noise: E = S - D is noise only, within
    u_D sqrt(1 + 1/seeds) (the mean S of 5 draws against one draw D)."""
    out = real_predictions[0].to_json()["indicators"]
    for name in ("D_val_a.A", "D_val_a.B"):
        entry = out[name]
        assert entry["parts"]["data"] > 0
        assert abs(entry["E"]) <= 3.5 * entry["parts"]["data"] * math.sqrt(1.2), name


# ----- the command ------------------------------------------------------------------------------
def write_fitted(folder, with_calibration=True):
    path = write_model(fitted_model(), folder / "fitted.toml")
    if with_calibration:
        write_calibration(calibration(), path)
    return path


def test_the_command_writes_the_bands(tmp_path, fmu_paths, capsys):
    model = write_fitted(tmp_path)
    out = tmp_path / "prediction.json"
    code = cli.main(["predict", str(model), "--speed0", "1047.2", "--t-end", "0.07", "--set", "side_load.Fx=0",
                     "--speeds", "800,1047.2", "--json", str(out), "--report", str(tmp_path / "page")])
    assert code == 0, capsys.readouterr().err
    data = json.loads(out.read_text())
    assert data["format"] == "rotordrop-prediction/1"
    assert data["scenario"] == {"speed0": 1047.2, "t_fail": 0.05, "t_end": 0.07}
    entry = data["indicators"]["D_val_a.A"]
    assert set(entry) >= {"value", "unit", "low", "high", "half_width", "parts", "u_val"}
    assert set(entry["parts"]) == {"input", "numerical", "predictability", "model_form", "data"}
    assert {"impact_velocity_max", "impulse_max", "kinetic_energy_max"} <= set(data["indicators"])
    assert [c["scenario"]["speed0"] for c in data["curve"]] == [800.0, 1047.2]
    assert data["calibration"]["fixed"] == ["side_load.Fx=0"] and data["calibration"]["fixed_coordinates"] == [1]
    assert "relation" in data and "measured" in data
    dense = data["dense_curve"]              # the value alone between the predicted speeds, simulated
    assert dense["simulations"] == len(dense["speeds"]) == 16 and all(800.0 < v < 1047.2 for v in dense["speeds"])
    assert len(dense["indicators"]["D_val_a.A"]) == 16
    page = (tmp_path / "page" / "prediction.html").read_text()
    assert "<svg" in page and page.count("data:image/png;base64") >= 1   # the curves (SVG), D_val per window
    assert "input + numerical only" in page                 # this calibration has no model-form part
    assert all(f"<td>{name}</td>" in page for name in ("D_val_a.A", "V_val_a.B", "kinetic_energy_max"))


@pytest.mark.parametrize("case", ["missing model", "missing calibration", "unknown parameter", "no value",
                                  "unknown effect", "report is a file"])
def test_the_command_refuses_bad_input_with_status_2(tmp_path, capsys, case):
    model = write_fitted(tmp_path, with_calibration=False)
    argv = {"missing model": [str(tmp_path / "none.toml")],
            "missing calibration": [str(model), "--calibration", str(tmp_path / "gone.calibration.json")],
            "unknown parameter": [str(model), "--set", "side_load.Fz=1"],
            "no value": [str(model), "--set", "side_load.Fy"],
            "unknown effect": [str(model), "--set", "warp_drive.k=1"],
            "report is a file": [str(model), "--report", str(model)]}[case]
    code = cli.main(["predict", *argv, "--speed0", "1000", "--json", str(tmp_path / "out.json")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert {"missing model": "none.toml", "missing calibration": "gone.calibration.json",
            "unknown parameter": "Fz", "no value": "side_load.Fy", "unknown effect": "warp_drive",
            "report is a file": "fitted.toml"}[case] in err[0]
    assert not (tmp_path / "out.json").exists()


# ----- the relation -----------------------------------------------------------------------------
def synthetic_severity(rng, slope, intercept, noise, name):
    windows, impacts = [], []
    for k in range(20):
        t0 = 0.05 + 0.005 * k
        v_val = float(rng.uniform(40, 160))
        windows.append({"t0": t0, "t1": t0 + 0.005, "D_val": v_val * 0.005, "V_val": v_val})
        impulse = intercept + slope * v_val + float(rng.normal(0, noise))
        impacts.append({"plane": "A", "t": t0 + 0.001, "impulse": impulse, "v_in": 0.05,
                        "F_peak": 2000 * impulse})
    return {"record": name, "window": 0.005, "planes": {"A": {"D_val_a": 1.0, "V_val_a": 100.0, "windows": windows}},
            "impacts": impacts}


def test_the_relation_recovers_a_known_slope_within_its_interval():
    slope, inside, trials = 2e-3, 0, 400
    for seed in range(trials):
        rng = np.random.default_rng(seed)
        severities = [synthetic_severity(rng, slope, 0.01, 0.02, f"C0{i}") for i in range(1, 5)]
        fit = indicator_relation(severities)["per_window"]["impulse"]
        low, high = fit["slope_interval"]
        inside += low <= slope <= high
    assert 0.92 <= inside / trials <= 0.98
    force = indicator_relation(severities)["per_window"]["F_peak"]
    assert force["slope_interval"][0] <= 2000 * slope <= force["slope_interval"][1] and force["n"] == 80
