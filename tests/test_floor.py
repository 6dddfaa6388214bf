"""The floor of a correct model (rotordrop/floor.py): its parts add in variance, a residual
drawn from it is at 1 floor unit, the effective count follows the AR(1) formula, and the
model file's [allowance] reaches it."""
import math

import numpy as np
import pytest

from rotordrop.analysis.residuals import Block
from rotordrop.fitting.floor import Floor, allowance_variance, build_floor, information_criterion
from rotordrop.model_file import DEFAULT_ALLOWANCE, ModelError, model_from_dict, model_to_dict

BLOCKS = [Block("trajectory", 0, 400, 4, 1, 0.8), Block("windows", 400, 470, 7, 0, 1.5),
          Block("features", 470, 477, 1, 0, 6.0)]
N = 477


def test_allowance_is_per_block_in_scaled_units():
    variance = allowance_variance(BLOCKS, {"windows": 2e-3})
    assert variance[0] == pytest.approx((DEFAULT_ALLOWANCE["trajectory"] * 0.8) ** 2)
    assert variance[450] == pytest.approx((2e-3 * 1.5) ** 2)
    assert variance[-1] == pytest.approx((DEFAULT_ALLOWANCE["features"] * 6.0) ** 2)


def test_parts_add_in_variance_and_a_residual_drawn_from_the_floor_is_one_unit():
    rng = np.random.default_rng(3)
    noise = np.full(N, 1e-6)
    residuals = rng.normal(0.0, 1e-3, N)
    tight = residuals + rng.normal(0.0, 2e-3, N)       # numerical error, std 2e-3
    nudged = residuals + rng.normal(0.0, 3e-3, N)      # twin spread, std 3e-3 (variance 4.5e-6 / member)
    floor = build_floor(noise, residuals, tight, nudged, BLOCKS, {k: 0.0 for k in DEFAULT_ALLOWANCE})
    assert np.allclose(floor.variance, floor.noise + floor.numerical + floor.predictability + floor.allowance)
    trajectory = slice(0, 400)
    # the smoothed one-sample estimates converge to the true variances
    assert np.mean(floor.numerical[trajectory]) == pytest.approx(4e-6, rel=0.15)
    assert np.mean(floor.predictability[trajectory]) == pytest.approx(4.5e-6, rel=0.15)
    draws = rng.normal(0.0, np.sqrt(floor.variance))
    assert floor.whitened(draws) == pytest.approx(1.0, abs=0.1)
    assert floor.noise_stds(draws) > 3.0
    shares = floor.parts()
    assert sum(p["share"] for p in shares.values()) == pytest.approx(1.0)


def test_without_reruns_the_floor_is_noise_and_allowance():
    noise = np.full(N, 4e-6)
    floor = build_floor(noise, np.zeros(N), None, None, BLOCKS)
    assert not floor.numerical.any() and not floor.predictability.any()
    assert np.allclose(floor.variance, noise + allowance_variance(BLOCKS))


@pytest.mark.parametrize("rho", [0.0, 0.5, 0.9])
def test_effective_count_follows_the_ar1_formula(rho):
    rng = np.random.default_rng(11)
    n_time = 20000
    series = np.zeros((4, n_time))
    e = rng.normal(size=(4, n_time))
    for t in range(1, n_time):
        series[:, t] = rho * series[:, t - 1] + math.sqrt(1 - rho ** 2) * e[:, t]
    blocks = [Block("trajectory", 0, 4 * n_time, 4, 1, 1.0)]
    floor = Floor(np.ones(4 * n_time), np.zeros(4 * n_time), np.zeros(4 * n_time), np.zeros(4 * n_time), blocks)
    expected = 4 * n_time * (1 - rho) / (1 + rho)
    assert floor.effective_count(series.ravel()) == pytest.approx(expected, rel=0.08)


def test_a_coherent_floor_counts_its_stretches_not_its_residuals():
    """A floor made of the allowance alone (a model-form discrepancy that moves a whole
    stretch of the drop alike) counts one piece of evidence per coherent stretch: 4
    trajectory rows + 7 window statistics x 3 thirds + 7 features."""
    rng = np.random.default_rng(5)
    zero = np.zeros(N)
    floor = Floor(np.full(N, 1e-30), zero, zero, allowance_variance(BLOCKS), BLOCKS)
    assert floor.effective_count(rng.normal(0.0, np.sqrt(floor.variance))) == pytest.approx(4 + 21 + 7, rel=0.01)
    half = Floor(allowance_variance(BLOCKS), zero, zero, allowance_variance(BLOCKS), BLOCKS)
    # half noise, half allowance: per block 1 / (0.5^2 / n_b + 0.5^2 / u_b)
    expected = sum(1.0 / (0.25 / n + 0.25 / u) for n, u in ((400, 4), (70, 21), (7, 7)))
    assert half.effective_count(rng.normal(0.0, np.sqrt(half.variance))) == pytest.approx(expected, rel=0.1)


def test_information_criterion_charges_parameters():
    assert information_criterion(100.0, 1.0, 2) - information_criterion(100.0, 1.0, 1) == pytest.approx(math.log(100))
    assert information_criterion(100.0, 2.0, 0) - information_criterion(100.0, 1.0, 0) == pytest.approx(300.0)


def test_structure_names_the_group_that_carries_the_excess():
    floor = Floor(np.ones(N), np.zeros(N), np.zeros(N), np.zeros(N), BLOCKS)
    residuals = np.ones(N) * 0.5
    residuals[100:200] = 5.0                          # one trajectory row far above the floor
    share = floor.structure(residuals, {"row 1": np.arange(100, 200), "rest": np.r_[0:100, 200:N]})
    assert share["row 1"] == pytest.approx(1.0)


def test_model_file_allowance_round_trips_and_bad_values_are_refused():
    raw = {"format": "rotordrop-model/1", "rig": "reference", "allowance": {"windows": 5e-3}}
    spec = model_from_dict(raw, "m.toml")
    assert spec.allowance == {"windows": 5e-3}
    assert model_to_dict(spec)["allowance"] == {"windows": 5e-3}
    with pytest.raises(ModelError, match=r"m.toml: unknown key 'allowance.wobble' \(known: trajectory, windows, features\)"):
        model_from_dict({**raw, "allowance": {"wobble": 1.0}}, "m.toml")
    with pytest.raises(ModelError, match=r"m.toml: \[allowance\].windows must be >= 0"):
        model_from_dict({**raw, "allowance": {"windows": -1.0}}, "m.toml")
