"""The AMB's residual form (fmus/amb/model.py, docs/forms.md "AMB after failure"): after the
failure a share w(tau) = (1 - tau)^2 (c1 + c2 tau) of the AMB's own law is left, tau the
time since failure over 20 ms.  The law is the stated one (against this test's own
formula), zero coefficients give the plain drop bit for bit, and a co-simulated short drop
with known coefficients has them recovered inside their 95 % intervals."""
from __future__ import annotations

import numpy as np
import pytest

from fmus.amb.model import Amb, AmbParameters
from rotordrop.fitting.assessment import new_evaluator
from rotordrop.fitting.calibrate import effect_candidate, fit_candidate
from rotordrop.fitting.forms.catalog import FORM_BY_NAME, registered
from rotordrop.fitting.uncertainty import parameter_uncertainty
from rotordrop.model_file import ModelSpec
from rotordrop.rig import Scenario
from rotordrop.simulation import simulate, simulate_record
from rotordrop.workers.pool import shutdown_pools

FORM = FORM_BY_NAME["amb_residual_vs_time"]
SHORT_DROP = Scenario(speed0=1047.2, t_fail=0.01, t_end=0.05)
TRUTH = {"c1": 0.4, "c2": 0.6}


def own_share(since_failure: float, c1: float, c2: float) -> float:
    """This test's own reading of the law: a cubic fade over 20 ms, nothing after."""
    if since_failure >= 0.02:
        return 0.0
    s = since_failure / 0.02
    return c1 * (1 - s) ** 2 + c2 * s * (1 - s) ** 2


def test_the_residual_force_is_the_stated_share_of_the_amb_law():
    rng = np.random.default_rng(5)
    for decay in (0.0, 3e-3):
        plain = Amb(AmbParameters(decay_time=decay, negative_stiffness=1e4))
        formed = Amb(AmbParameters(decay_time=decay, negative_stiffness=1e4, residual_c1=0.3, residual_c2=-0.7))
        p = formed.params
        for _ in range(200):
            t = rng.uniform(0.0, 0.1)
            x, y, vx, vy = rng.normal(size=4) * [1e-4, 1e-4, 0.05, 0.05]
            own = np.array([p.lift_x - p.stiffness * x - p.damping * vx, p.lift_y - p.stiffness * y - p.damping * vy])
            expected = np.asarray(plain.force(t, x, y, vx, vy))
            if t >= p.t_fail:
                expected = expected + own_share(t - p.t_fail, 0.3, -0.7) * own
            np.testing.assert_allclose(formed.force(t, x, y, vx, vy), expected, rtol=1e-12, atol=1e-12)


def test_the_catalog_law_of_the_form_is_its_share_at_zero():
    x = np.linspace(0.0, 0.03, 31)
    with registered([FORM]):
        model = ModelSpec().with_effect(FORM.effect_name(2), TRUTH)
        law = FORM.law(model, x)
        assert np.all(FORM.catalog_value(model, x) == 0.0)
        decayed = model.with_effect("amb_decay", {"tau": 4e-3})
        np.testing.assert_allclose(FORM.catalog_value(decayed, x), np.exp(-x / 4e-3))
    np.testing.assert_allclose(law, [own_share(v, **TRUTH) for v in x], rtol=1e-12, atol=1e-15)


@pytest.fixture(scope="module")
def residual_world(private_fmu_cache):
    with registered([FORM]):
        truth = ModelSpec().with_effect(FORM.effect_name(2), TRUTH)
        record = simulate_record(truth, SHORT_DROP, noise=True, seed=3101, name="amb_residual")
        yield truth, record
    shutdown_pools()


def test_zero_coefficients_give_the_plain_drop_bit_for_bit(residual_world):
    plain = simulate(ModelSpec(), SHORT_DROP)
    off = simulate(ModelSpec().with_effect(FORM.effect_name(2), {"c1": 0.0, "c2": 0.0}), SHORT_DROP)
    on = simulate(residual_world[0], SHORT_DROP)
    for plane in ("A", "B"):
        np.testing.assert_array_equal(np.asarray(off.positions[plane]), np.asarray(plain.positions[plane]))
    np.testing.assert_array_equal(off.speed, plain.speed)
    moved = np.abs(np.asarray(on.positions["A"]) - np.asarray(plain.positions["A"]))
    assert moved.max() > 1e-6                                  # the form on moves the drop by micrometres


def test_a_drop_with_known_residual_coefficients_recovers_them_within_their_intervals(residual_world):
    _, record = residual_world
    evaluator = new_evaluator(record, workers=2)
    candidate = effect_candidate(ModelSpec(), FORM.effect_name(2))
    fit = fit_candidate(candidate, evaluator, max_nfev=8)
    floor = evaluator.floor_of(fit.model)
    intervals, _ = parameter_uncertainty(candidate, fit.z, evaluator, floor)
    own = intervals[FORM.effect_name(2)]
    for name, value in TRUTH.items():
        low, high = own[name]
        assert low <= value <= high, (name, own, fit.model.effects)
        assert low > 0.0                                       # the coefficient is claimed: its interval excludes zero
    assert floor.whitened(evaluator.evaluate(fit.model).residuals) < 2.5   # the fit reaches the floor
