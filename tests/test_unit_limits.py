"""fitting/limits.py, directly: detection limits on a world whose residual is linear in the
parameters (tests/helpers/known_world.py), where the 95 % bound has a closed form.

For a coordinate whose residual signature (whitened) is the column x, the base residual
r0 and the inflation s^2 = max(1, mean r0^2) n / n_eff, ordinary least squares gives the
estimate b = -x.r0 / x.x and its standard error sqrt(s^2 / x.x): the bound is
|b| + 1.96 se (in the parameter's units; a log parameter's is that far from its off value
towards its typical one, as the module states).  Then:

- the bound of a linear and of a log parameter equals that closed form;
- over noise draws the bound holds the truth at least at its nominal rate;
- ``at_least_fitted`` raises a bound to the size a fit that removed something reached, and
  leaves it where the fit removed nothing;
- ``limit_lines`` states each bound with its unit."""
import numpy as np
import pytest

from rotordrop.fitting.calibrate import effect_candidate
from rotordrop.fitting.limits import at_least_fitted, detection_limits, limit_lines
from rotordrop.fitting.ranking import Ranked
from rotordrop.confidence import INTERVAL_Z

from tests.helpers.known_world import KnownWorld, model_with

FRICTION = {"mu": 0.1}          # claimed: in the final model, at the truth


def closed_form(world, model, parameter: str) -> tuple[float, float]:
    """(b, se): the least-squares estimate of ``parameter`` (its units) from the residual
    of ``model`` and its standard error, under the inflated noise model."""
    sigma = np.sqrt(world.floor.variance)
    r0 = world.residuals(model) / sigma
    x = world.gradients[parameter] / world.scales[parameter] / sigma
    inflation = max(1.0, float(np.mean(r0 ** 2))) * r0.size / world.floor.effective_count(world.residuals(model))
    return float(-(x @ r0) / (x @ x)), float(np.sqrt(inflation / (x @ x)))


def limits_of(world, names):
    final = model_with(FRICTION)
    return final, detection_limits(final, [effect_candidate(final, n) for n in names], world, world.floor)


def test_a_linear_parameters_bound_is_the_closed_form():
    world = KnownWorld({**FRICTION, "Fy": 3.0}, seed=7)
    final, limits = limits_of(world, ["side_load"])
    for parameter in ("Fx", "Fy"):
        b, se = closed_form(world, final, parameter)
        assert limits["side_load"][parameter] == pytest.approx(abs(b) + INTERVAL_Z * se, rel=1e-6)
    assert limits["side_load"]["Fy"] >= 3.0


def test_a_log_parameters_bound_is_the_closed_form_between_off_and_typical():
    world = KnownWorld({**FRICTION, "b_w": 1e-5}, seed=8)
    final, limits = limits_of(world, ["windage"])
    b, se = closed_form(world, final, "b_w")
    coordinate = effect_candidate(final, "windage").coordinates[0]
    off = coordinate.values(coordinate.off_z())["b_w"]
    typical = coordinate.p.typical
    expected = off + (abs(b) + INTERVAL_Z * se) / typical * (typical - off)
    assert limits["windage"]["b_w"] == pytest.approx(expected, rel=1e-6)


def test_the_bound_holds_the_truth_at_least_at_its_nominal_rate():
    # 1.5 N: 0.4 floor units of signature, ~9 standard errors (0.17 N): the bound is near
    # the truth, so it misses it whenever the estimate falls 2 standard errors short
    truth = 1.5
    held = []
    for seed in range(60):
        world = KnownWorld({**FRICTION, "Fy": truth}, seed=100 + seed)
        _, limits = limits_of(world, ["side_load"])
        held.append(limits["side_load"]["Fy"] >= truth)
        assert limits["side_load"]["Fy"] < truth + 6 * 0.17          # a bound near the truth, not a wide one
    assert np.mean(held) >= 0.9                 # nominal 97.5 % one-sided; 60 draws: >= 0.9 fails at < 1e-3


def test_a_bound_is_raised_to_what_a_fit_that_removed_something_reached():
    final = model_with(FRICTION)
    candidate = effect_candidate(final, "side_load")
    fitted = Ranked(candidate, np.array(candidate.to_z({"Fx": 0.5, "Fy": -9.0})), 0.0, final, True)
    limits = {"side_load": {"Fx": 2.0, "Fy": 4.0}}
    fitted.reduction = 0.3
    assert at_least_fitted(limits, [fitted]) == {"side_load": {"Fx": 2.0, "Fy": pytest.approx(9.0)}}
    fitted.reduction = 0.0
    assert at_least_fitted(limits, [fitted]) == limits
    assert limits == {"side_load": {"Fx": 2.0, "Fy": 4.0}}        # the input is not changed


def test_the_lines_state_each_bound_with_its_unit():
    lines = limit_lines({"side_load": {"Fx": 1.25, "Fy": 3.5}, "windage": {"b_w": 2e-5}})
    assert lines[0].startswith("not claimed, 95 % detection limit: side_load:")
    assert "|Fx| < 1.25 N" in lines[0] and "|Fy| < 3.5 N" in lines[0]
    assert "|b_w| < 2e-05 N.m.s" in lines[1]
