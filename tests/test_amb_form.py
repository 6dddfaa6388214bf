"""The AMB's residual form (fmus/amb/model.py, docs/forms.md "AMB after failure"): after the
failure a share w(tau) = (1 - tau)^2 (c1 + c2 tau) of the AMB's own law is left, tau the
time since failure over 20 ms.  The law is the stated one (against this test's own
formula), zero coefficients give the plain drop bit for bit, and a co-simulated short drop
with known coefficients has them recovered inside their 95 % intervals, its draft runs
through ``model calibrate`` and ``compare``, and the whole tier proposes it on a drop whose
catalog diagnosis is left unexplained."""
from __future__ import annotations

import json

from dataclasses import replace

import numpy as np
import pytest

from fmus.amb.model import Amb, AmbParameters
from rotordrop.fitting.assessment import new_evaluator
from rotordrop.fitting.calibrate import effect_candidate, fit_candidate
from rotordrop.fitting.diagnose import diagnose
from rotordrop.cli import main
from rotordrop.effects import CATALOG
from rotordrop.fitting.forms.catalog import FORM_BY_NAME, registered
from rotordrop.fitting.forms.draft import write_draft
from rotordrop.fitting.forms.law import law_curve
from rotordrop.fitting.uncertainty import parameter_uncertainty
from rotordrop.model_file import ModelSpec
from rotordrop.records.writer import write_record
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
        # the record states its probes' gains as the unit gains it was made through: the residual force
        # acts over the fall, where the gains are profiled, and on a 40 ms drop nothing later pins them
        # (a y gain then takes a share of the slower fall; docs/forms.md, "Which ports")
        record = replace(record, measurement={**(record.measurement or {}), "gain_tolerance": 0.0})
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


@pytest.fixture(scope="module")
def recovered(residual_world):
    """The form fitted from zero to the world's drop, with its 95 % intervals."""
    _, record = residual_world
    evaluator = new_evaluator(record, workers=2)
    candidate = effect_candidate(ModelSpec(), FORM.effect_name(2))
    fit = fit_candidate(candidate, evaluator, max_nfev=8)
    floor = evaluator.floor_of(fit.model)
    intervals, covariance = parameter_uncertainty(candidate, fit.z, evaluator, floor)
    return fit, candidate, intervals, covariance, floor.whitened(evaluator.evaluate(fit.model).residuals)


def test_a_drop_with_known_residual_coefficients_recovers_them_within_their_intervals(recovered):
    fit, _, intervals, _, whitened = recovered
    own = intervals[FORM.effect_name(2)]
    for name, value in TRUTH.items():
        low, high = own[name]
        assert low <= value <= high, (name, own, fit.model.effects)
        assert low > 0.0                                       # the coefficient is claimed: its interval excludes zero
    assert whitened < 2.5                                      # the fit reaches the floor


def test_the_drafted_amb_plugin_runs_through_model_calibrate_and_compare(residual_world, recovered, tmp_path):
    _, record = residual_world
    fit, candidate, intervals, covariance, _ = recovered
    x = np.linspace(0.0, 0.02, 25)
    report = {"form": FORM.name, "effect": FORM.effect_name(2), "port": FORM.port, "variable": FORM.variable,
              "law_quantity": FORM.law_quantity, "basis": FORM.basis, "catalog_law": FORM.catalog_law,
              "coefficients": fit.model.effects[FORM.effect_name(2)], "intervals": intervals,
              "visited_range": [0.0, 0.02], "curve": law_curve(FORM, candidate, fit.z, covariance, x),
              "model_effects": fit.model.effects, "model_parameters": {}}
    law_file, plugin, model_file, picture = write_draft(report, ModelSpec(), record.name, tmp_path / "draft")
    assert "def share" in law_file.read_text() and "residual_" in plugin.read_text() and picture.stat().st_size > 0
    record_path = write_record(record, tmp_path / "amb_residual.toml")
    out, result = tmp_path / "calibrated.toml", tmp_path / "compare.json"
    before = set(CATALOG)
    try:
        assert main(["model", "calibrate", str(model_file), str(record_path), "--plugin", str(plugin),
                     "--effect", plugin.stem, "--max-evaluations", "4", "--out", str(out)]) == 0
        assert main(["compare", str(record_path), "--model", str(out), "--plugin", str(plugin),
                     "--json", str(result)]) == 0
        assert json.loads(result.read_text())["whitened_error"] <= 2.5   # the law added and calibrated: at the floor
        assert CATALOG[plugin.stem].fmu_parameters({"c1": 0.4, "c2": 0.6}) == \
            {role: {"residual_c1": 0.4, "residual_c2": 0.6} for role in ("amb_A", "amb_B")}
    finally:
        for name in set(CATALOG) - before:
            CATALOG.pop(name)


WORLD_DROP = Scenario(speed0=1047.2, t_fail=0.01, t_end=0.09)
WORLD_TRUTH = {"c1": 0.3, "c2": 0.6}       # a share lingering, then gone by 20 ms: no exponential fade


def test_the_tier_proposes_the_amb_residual_with_the_truth_in_its_intervals_and_band(private_fmu_cache):
    """End to end: the catalog (friction, amb_decay, contact stiffness) leaves the drop
    unexplained; the tier tries every form and proposes the AMB's residual."""
    with registered([FORM]):
        truth = ModelSpec().with_effect("contact_friction", {"mu": 0.1}).with_effect(FORM.effect_name(2), WORLD_TRUTH)
        record = simulate_record(truth, WORLD_DROP, noise=True, seed=3301, name="amb_world")
    try:
        diagnosis = diagnose(record, effects=["contact_friction", "amb_decay"], parameters=("contact_stiffness",))
    finally:
        shutdown_pools()
    assert diagnosis.unexplained
    proposed = diagnosis.form["proposed"]
    assert proposed is not None and proposed["form"] == FORM.name
    for name, value in WORLD_TRUTH.items():
        low, high = proposed["intervals"][proposed["effect"]][name]
        assert low <= value <= high
    curve = proposed["curve"]
    truth_curve = np.array([own_share(v, **WORLD_TRUTH) for v in curve["x"]])
    assert np.all((np.asarray(curve["low"]) <= truth_curve + 1e-12) & (truth_curve <= np.asarray(curve["high"]) + 1e-12))
    assert proposed["whitened_after"] <= 2.5 < proposed["whitened_before"]


def test_one_ambs_residual_form_holds_that_plane_alone(private_fmu_cache):
    """``amb_A_residual_vs_time`` sets AMB A's own parameters only, and in a co-simulated
    fall its lift holds plane A up while plane B falls as in the plain drop: the tilt the
    two planes' probes tell from both AMBs' share."""
    one = FORM_BY_NAME["amb_A_residual_vs_time"]
    with registered([one, FORM]):
        assert CATALOG[one.effect_name(1)].fmu_parameters({"c1": 0.3}) == {"amb_A": {"residual_c1": 0.3}}
        plain = simulate(ModelSpec(), SHORT_DROP)
        held = simulate(ModelSpec().with_effect(one.effect_name(1), {"c1": 0.5}), SHORT_DROP)
    falling = (plain.t > SHORT_DROP.t_fail) & (plain.t < SHORT_DROP.t_fail + 0.006)   # before the first impact
    lift_a = held.positions["A"][1][falling] - plain.positions["A"][1][falling]
    lift_b = held.positions["B"][1][falling] - plain.positions["B"][1][falling]
    assert lift_a[-1] > 1e-6                              # plane A held up by um
    assert abs(lift_b[-1]) < 0.5 * lift_a[-1]             # plane B much less: the rotor tilts


def test_one_ambs_residual_law_is_drafted_as_a_plugin_on_that_amb_alone(tmp_path):
    from rotordrop.workers.plugins import load_plugin
    one = FORM_BY_NAME["amb_B_residual_vs_time"]
    before = set(CATALOG)
    try:
        with registered([one]):
            candidate = effect_candidate(ModelSpec(), one.effect_name(2))
            z = candidate.to_z(TRUTH)
            x = np.linspace(0.0, 0.02, 9)
            report = {"form": one.name, "effect": one.effect_name(2), "port": one.port, "variable": one.variable,
                      "law_quantity": one.law_quantity, "basis": one.basis, "catalog_law": one.catalog_law,
                      "coefficients": TRUTH, "intervals": {}, "visited_range": [0.0, 0.02],
                      "curve": law_curve(one, candidate, z, 1e-6 * np.eye(z.size), x),
                      "model_effects": {one.effect_name(2): TRUTH}, "model_parameters": {}}
        law_file, plugin, _, _ = write_draft(report, ModelSpec(), "amb_world", tmp_path / "draft")
        assert plugin.name == f"drafted_{one.name}.py" and "def " in law_file.read_text()
        assert "AMB B" in plugin.read_text()
        load_plugin(plugin)
        assert CATALOG[plugin.stem].fmu_parameters(TRUTH) == {"amb_B": {"residual_c1": 0.4, "residual_c2": 0.6}}
    finally:
        for name in set(CATALOG) - before:
            CATALOG.pop(name)
