"""A claimed parameter traded off against the probe gains (issue 28, item 3;
``fitting.gains.gain_trade_offs``): in a linear world of known correlation the
widening is the Gaussian marginal's and names the gain that carries it; on a co-simulated
drop a softer mount, which lets the journal sink further into the bearing when it rests,
is traded off against the y probes (a y probe reading a few per cent high, or zeroed a few
um low, shows the same), not the x ones."""
from concurrent.futures import Future
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from rotordrop.fitting.calibrate import parameter_candidate
from rotordrop.fitting.policy import DEFAULT_POLICY
from rotordrop.fitting.evaluator import EVALUATION_MAX_STEP, Evaluator
from rotordrop.fitting.gains import TRADED_OFF, gain_trade_offs
from rotordrop.model_file import ModelSpec
from rotordrop.simulation import scenario_for, simulate_record

T_END = 0.15


@pytest.fixture(scope="module")
def soft_mount():
    model = ModelSpec().with_parameters({"mount_stiffness": 2e7})
    record = simulate_record(model, scenario_for(model, t_end=T_END), noise=True, seed=12, name="soft-mount")
    return record, model


def mount_trade_offs(record) -> dict:
    evaluator = Evaluator(record, workers=1, max_step=EVALUATION_MAX_STEP)
    candidate = parameter_candidate(evaluator.case.bind(ModelSpec()), "mount_stiffness")
    z = candidate.to_z({"mount_stiffness": 2e7})
    floor = evaluator.use_floor_of(candidate.model(z))
    return gain_trade_offs(candidate, z, evaluator, floor)


def test_a_soft_mount_is_traded_off_against_the_y_gains(soft_mount):
    record, _ = soft_mount
    # the record states its zeros known: the gains are then the chain's only share of the sinking
    found = mount_trade_offs(replace(record, measurement={"zero_tolerance": 0.0, "drift_tolerance": 0.0}))
    mount = found["mount_stiffness"]["mount_stiffness"]
    assert mount["widening"] >= TRADED_OFF
    # the y probes (their gains, and their zeros, which a journal sinking further imitates), not the x ones
    assert {"y_A", "y_B"} <= set(mount["channels"]) and all(c.endswith(("y_A", "y_B")) for c in mount["channels"])
    assert mount["identifiable"]                                 # the fall and the rest still tell it


def test_with_the_zeros_profiled_the_gains_add_little_to_a_soft_mount(soft_mount):
    """Stating nothing (the zeros profiled, the default): the zeros, profiled inside every
    comparison, take the sinking's static share, and what the gains add to the mount's
    interval stays under TRADED_OFF (measured: 1.30 with the zeros known)."""
    record, _ = soft_mount
    assert "mount_stiffness" not in mount_trade_offs(record)


class LinearWorld:
    """Whitened residuals = a (z - 1) + sum_c b_c (g_c - 1): one parameter z (fitted at 1)
    and four gains; y_A's column leans on the parameter's by ``lean`` (a correlation), the
    others are orthogonal to it.  Known answer: the parameter's standard error with the
    gains free over its standard error with them fixed is 1 / sqrt(1 - lean^2)."""
    policy = DEFAULT_POLICY

    def __init__(self, lean: float, n: int = 600):
        t = np.linspace(0.0, 1.0, n)
        basis = np.linalg.qr(np.column_stack([np.sin(7 * t), np.cos(5 * t), np.sin(13 * t), t, t ** 2]))[0]
        self.a = 3.0 * basis[:, 0]
        self.b = {"y_A": lean * basis[:, 0] + np.sqrt(1 - lean ** 2) * basis[:, 1], "x_A": basis[:, 2],
                  "x_B": basis[:, 3], "y_B": basis[:, 4]}
        self.record = SimpleNamespace(measurement={})
        self.rig = SimpleNamespace(measurement=SimpleNamespace(gains={}))
        self.chain = SimpleNamespace(gains={})
        self.floor = SimpleNamespace(variance=np.ones(n))

    def residual(self, z, gains):
        return self.a * (z - 1.0) + sum(self.b[c] * (g - 1.0) for c, g in gains.items())

    def submit(self, z):
        future = Future()
        future.set_result(self.residual(float(np.asarray(z)[0]), {}))
        return future

    def evaluate(self, z):
        return self.submit(z).result()

    def objective(self, residuals, weights):
        return residuals / np.sqrt(weights.variance)

    def result_of(self, model):
        return object()

    def remeasured(self, z, gains):
        return self.residual(float(np.asarray(z)[0]), gains)


class OneParameter:
    size = 1
    coordinates = [SimpleNamespace(size=1, names=("k",), values=lambda z: {"k": float(z[0])})]

    def model(self, z):
        return np.asarray(z, float)

    def bounds(self):
        return np.array([-10.0]), np.array([10.0])

    def off_z(self):
        return np.array([0.0])

    def groups(self):
        return [("linear", self.coordinates)]


@pytest.mark.parametrize("lean", [0.3, 0.6, 0.9])
def test_the_widening_is_the_gaussian_marginals_and_names_the_gain_that_carries_it(lean):
    world = LinearWorld(lean)
    found = gain_trade_offs(OneParameter(), np.array([1.0]), world, world.floor)
    expected = 1.0 / np.sqrt(1.0 - lean ** 2)
    if expected < TRADED_OFF:
        assert found == {}
        return
    k = found["linear"]["k"]
    assert k["widening"] == pytest.approx(expected, rel=1e-3)
    assert k["channels"] == ["y_A"]
    # z = 1 against "no effect" at 0, its standard error 1/3 fixed (|a| = 3), times the widening free
    assert k["identifiable"] == (1.0 > DEFAULT_POLICY.interval_z * expected / 3.0)


