"""Severity indicators on co-simulated drops: with the reference rig's measurement noise
they estimate the path of the true motion to within 3 % (issue: compare).  The frictionless
"baseline" drop is the hard one: its rotor rattles on the contact at 300-700 Hz with
0.3-0.7 um, below the 1 um noise, ~4 % of the path that the spectral recovery must find."""
import numpy as np
import pytest

from rotordrop.analysis.severity import severity_indicators
from rotordrop.model_file import ModelSpec
from rotordrop.rig import Scenario
from rotordrop.simulation import result_to_record, simulate

CASES = {"friction": ModelSpec().with_effect("contact_friction", {"mu": 0.15}),
         "unbalance": ModelSpec().with_effect("unbalance", {"u": 3e-5, "phase": 0.0}),
         "baseline": ModelSpec()}
_RUNS = {}


@pytest.fixture
def simulated(case, fmu_paths):
    if case not in _RUNS:   # one co-simulation per case for the whole module
        _RUNS[case] = simulate(CASES[case], Scenario(1047.2, 0.05, 0.2), fmu_paths=fmu_paths)
    return _RUNS[case]


@pytest.mark.parametrize("case", ["friction", "unbalance", "baseline"])
def test_noisy_records_give_the_noise_free_path_within_3_percent(simulated, reference_rig):
    clean = severity_indicators(result_to_record(simulated), reference_rig, denoise=False)
    for seed in (1, 2, 3):
        noisy_record = result_to_record(simulated, noise=True, seed=seed)
        noisy = severity_indicators(noisy_record, reference_rig)
        raw = severity_indicators(noisy_record, reference_rig, denoise=False)
        for plane in "AB":
            true_path = clean["planes"][plane]["D_val_a"]
            assert noisy["planes"][plane]["D_val_a"] == pytest.approx(true_path, rel=0.03), (seed, plane)
            # and the noise really would have inflated a naive sum
            assert raw["planes"][plane]["D_val_a"] > 1.05 * true_path


@pytest.mark.parametrize("case", ["friction", "baseline"])
def test_windows_cover_the_delevitation_and_add_up(simulated, reference_rig):
    result = severity_indicators(result_to_record(simulated), reference_rig, denoise=False)
    for plane in "AB":
        windows = result["planes"][plane]["windows"]
        assert windows[0]["t0"] == pytest.approx(0.05)
        assert len(windows) == 30                                  # 0.15 s in 5 ms windows
        total = sum(w["D_val"] for w in windows)
        assert total == pytest.approx(result["planes"][plane]["D_val_a"], rel=1e-12)
        assert result["planes"][plane]["V_val_a"] == pytest.approx(total / 0.15, rel=1e-9)
        # before contact the rotor only falls: the first window's path is the fall so far
        x, y = simulated.positions[plane]
        first = (simulated.t > 0.05) & (simulated.t <= 0.055)
        fall = np.sum(np.hypot(np.diff(x[first]), np.diff(y[first]))) / 0.25e-3
        assert windows[0]["D_val"] == pytest.approx(fall, rel=0.05)


@pytest.mark.parametrize("case", ["baseline"])
@pytest.mark.parametrize("sigma", [0.3e-6, 3e-6])
def test_other_noise_levels_are_measured_from_the_record_not_assumed(simulated, reference_rig, sigma):
    """Nothing in the estimator is tuned to the rig's 1 um: a rig three times noisier (or
    three times quieter) gets the frictionless drop's path within 3 % too."""
    clean = severity_indicators(result_to_record(simulated), reference_rig, denoise=False)
    for seed in (0, 1):
        noisy_record = result_to_record(simulated, noise=True, seed=seed, position_noise=sigma)
        noisy = severity_indicators(noisy_record, reference_rig)
        for plane in "AB":
            assert noisy["method"]["noise_sigma"][f"x_{plane}"] == pytest.approx(sigma, rel=0.1)
            assert noisy["planes"][plane]["D_val_a"] == pytest.approx(clean["planes"][plane]["D_val_a"], rel=0.03)
