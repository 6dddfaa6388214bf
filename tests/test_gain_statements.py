"""Honest statements about channel gains (issue 32): a gain the record does not constrain
is reported as "not constrained by this record", never as a number at a bound of the
plausible range, and is never taken into the chain.  A small linear world: the readings
of three channels move with their gain, the fourth channel's do not at all (a drop that
never moves along that probe)."""
from types import SimpleNamespace

import numpy as np
import pytest

from rotordrop.fitting.gains import constrained, fit_gains, gain_lines
from rotordrop.fitting.policy import DEFAULT_POLICY

GAIN_RANGE = DEFAULT_POLICY.gain_range

CHANNELS = ("x_A", "y_A", "x_B", "y_B")
N = 400


class LinearWorld:
    policy = DEFAULT_POLICY
    """Residuals = signal_c * (g_c - true_c) + noise; the signal of y_B is zero."""

    def __init__(self, true_gains: dict, seed: int = 0):
        rng = np.random.default_rng(seed)
        self.signal = {c: (0.0 if c == "y_B" else 1.0) * np.sin(np.linspace(0, 20, N) + k)
                       for k, c in enumerate(CHANNELS)}
        self.noise = 0.01 * rng.standard_normal((len(CHANNELS), N))
        self.true = true_gains
        self.record = SimpleNamespace(measurement={})
        self.rig = SimpleNamespace(measurement=SimpleNamespace(gains={}))
        self.floor = SimpleNamespace(variance=np.full(len(CHANNELS) * N, 0.01 ** 2),
                                     allowance=np.zeros(len(CHANNELS) * N),
                                     effective_count=lambda r: float(np.size(r)))

    def result_of(self, model):
        return object()

    def remeasured(self, model, gains):
        rows = [self.signal[c] * (gains[c] - self.true[c]) + self.noise[k] for k, c in enumerate(CHANNELS)]
        return np.concatenate(rows)

    def objective(self, residuals, weights):
        return residuals / np.sqrt(weights.variance)


def test_a_gain_is_constrained_only_when_its_interval_lies_inside_the_range():
    assert constrained(1.03, 0.01)
    assert not constrained(1.0 + GAIN_RANGE, 0.001)            # pushed onto a bound
    assert not constrained(1.0, GAIN_RANGE)                    # the range, not the record, bounds it
    assert not constrained(1.19, 0.02)                         # reaches the upper bound


def test_a_channel_the_record_does_not_see_is_not_constrained_and_never_printed_at_a_bound():
    world = LinearWorld({"x_A": 1.03, "y_A": 1.0, "x_B": 0.98, "y_B": 1.0})
    found = fit_gains(world, None, world.floor)
    assert found.unconstrained == ("y_B",)
    for c, truth in (("x_A", 1.03), ("y_A", 1.0), ("x_B", 0.98)):
        low, high = found.intervals[c]
        assert low <= truth <= high and high - low < 0.01
    assert set(found.significant()) == {"x_A", "x_B"}           # y_B never taken into the chain
    shown = found.as_dict()
    assert shown["values"]["y_B"] is None and shown["intervals"]["y_B"] is None
    assert shown["not_constrained"] == ["y_B"]
    line = gain_lines(shown, {c: 1.0 for c in CHANNELS})[0]
    assert "y_B not constrained by this record" in line
    assert f"{1.0 + GAIN_RANGE:.4f}" not in line and f"{1.0 - GAIN_RANGE:.4f}" not in line


def test_on_a_record_without_gains_every_channel_holds_one():
    world = LinearWorld({c: 1.0 for c in CHANNELS}, seed=3)
    found = fit_gains(world, None, world.floor)
    assert found.significant() == {}
    for c in ("x_A", "y_A", "x_B"):
        low, high = found.intervals[c]
        assert low <= 1.0 <= high
    assert found.values["x_A"] == pytest.approx(1.0, abs=1e-3)


def test_a_detection_limit_never_lies_below_a_fit_that_removed_part_of_the_excess():
    from rotordrop.fitting.limits import at_least_fitted
    unbalance = SimpleNamespace(name="unbalance", kind="effect", reduction=0.59,
                                parameters={"u": 3.2e-5, "phase": 0.4})
    nominal = SimpleNamespace(nominal=5e7)
    mount = SimpleNamespace(name="mount_stiffness", kind="parameter", reduction=0.1,
                            parameters={"mount_stiffness": 2.5e7}, candidate=SimpleNamespace(coordinates=[nominal]))
    useless = SimpleNamespace(name="side_load", kind="effect", reduction=0.0, parameters={"Fx": 50.0, "Fy": 0.0})
    limits = {"unbalance": {"u": 1.1e-5}, "mount_stiffness": {"mount_stiffness": 1.2},
              "side_load": {"Fx": 0.1, "Fy": 0.1}, "windage": {"b_w": 2e-5}}
    raised = at_least_fitted(limits, [unbalance, mount, useless])
    assert raised["unbalance"]["u"] == 3.2e-5                 # the fit's size, not the linear bound
    assert raised["mount_stiffness"]["mount_stiffness"] == 2.0  # a factor x/÷ 2
    assert raised["side_load"] == {"Fx": 0.1, "Fy": 0.1}      # a fit that removed nothing is no evidence
    assert raised["windage"] == {"b_w": 2e-5} and limits["unbalance"]["u"] == 1.1e-5   # the input untouched
