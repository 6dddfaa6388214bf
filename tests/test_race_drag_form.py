"""The inner-race drag form (fmus/backup_bearing/forms.py, docs/forms.md): the race's drag
torque gains 0.005 N m tanh(w_b / 0.1 rad/s) (c1 v + c2 v^2), v = |w_b| / 1000 rad/s.  The
torque is the stated one (against this test's own formula) with its exact slope in the
step Jacobian, zero coefficients give the plain drop bit for bit, and a full co-simulated
drop made with c1 = 4 is matched best at the truth among its neighbours (the signature
exists, through the speed channel).  The tier does not fit it (``Form.limits_only``: its
local fits stall with intervals excluding the truth, docs/forms.md): on a full drop made
with a stronger viscous race drag from a plugin of this test's own, the tier proposes
nothing there and reports its detection limit by a scan, which holds the truth."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from fmus.backup_bearing.model import WB, BackupBearing, ContactState, JournalPrediction
from fmus.backup_bearing.parameters import BackupBearingParameters
from rotordrop.effects import CATALOG, Effect, EffectParameter, register_effect
from rotordrop.fitting.assessment import new_evaluator
from rotordrop.fitting.calibrate import effect_candidate, fit_candidate, timed
from rotordrop.fitting.forms.text import form_lines
from rotordrop.fitting.forms.tier import propose_form
from rotordrop.fitting.ranking import Ranked, own_floor
from rotordrop.fitting.forms.catalog import FORM_BY_NAME, FORMS, registered
from rotordrop.model_file import ModelSpec
from rotordrop.rig import Scenario
from rotordrop.simulation import simulate, simulate_record
from rotordrop.workers.pool import shutdown_pools

FORM = FORM_BY_NAME["race_drag_vs_spin"]
NO_CONTACT = ContactState(gap=1e-5, normal_force=0.0, force_x=0.0, force_y=0.0, torque=0.0, slip=0.0)


def own_drag(p, spin: float, c1: float, c2: float) -> float:
    """This test's reading of the law: Coulomb and viscous drag plus the form's, N m."""
    sign = math.tanh(spin / 0.1)
    v = abs(spin) / 1000.0
    return p.inner_race_drag_torque * sign + p.inner_race_viscous_drag * spin + 0.005 * sign * (c1 * v + c2 * v * v)


@pytest.mark.parametrize("c1, c2", [(0.8, -0.3), (4.0, 0.0), (0.0, 2.0)])
def test_the_race_drag_is_the_stated_law_with_its_slope(c1, c2):
    params = BackupBearingParameters(inner_race_drag_torque=0.005, inner_race_viscous_drag=2e-6,
                                     race_drag_c1=c1, race_drag_c2=c2)
    bearing = BackupBearing(params)
    for spin in (-900.0, -3.0, -0.05, 0.0, 0.02, 1.0, 250.0, 1030.0):
        y = np.zeros(16)
        y[:9] = bearing.state
        y[WB] = spin
        rate = bearing.race_derivatives(y[:9], NO_CONTACT)[WB]
        assert -rate * params.inner_race_inertia == pytest.approx(own_drag(params, spin, c1, c2), rel=1e-12, abs=1e-18)
        if spin != 0.0:            # the slope the stiff integrator uses, against a central difference
            h = 1e-6 * max(abs(spin), 1.0)
            slope = -(own_drag(params, spin + h, c1, c2) - own_drag(params, spin - h, c1, c2)) / (2 * h)
            analytic = bearing._step_jacobian(y, _resting_prediction(y))[WB, WB] * params.inner_race_inertia
            assert analytic == pytest.approx(slope, rel=1e-5)


def _resting_prediction(y):
    return JournalPrediction(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, spin=0.0, effective_mass=0.0)


def test_the_tier_reports_the_race_drag_by_its_limit_and_never_fits_it():
    assert FORM in FORMS and FORM.limits_only and FORM.built_in == "race_drag"


FULL_DROP = Scenario(speed0=1047.2, t_fail=0.01, t_end=0.45)
FRICTION = ModelSpec().with_effect("contact_friction", {"mu": 0.1})


@pytest.fixture(scope="module")
def drag_world(private_fmu_cache):
    with registered([FORM]):
        truth = FRICTION.with_effect(FORM.effect_name(1), {"c1": 4.0})
        record = simulate_record(truth, FULL_DROP, noise=True, seed=3201, name="race_drag")
        yield truth, record
    shutdown_pools()


def test_zero_coefficients_give_the_plain_drop_bit_for_bit(drag_world):
    short = Scenario(speed0=1047.2, t_fail=0.01, t_end=0.06)
    plain = simulate(FRICTION, short)
    off = simulate(FRICTION.with_effect(FORM.effect_name(2), {"c1": 0.0, "c2": 0.0}), short)
    for plane in ("A", "B"):
        np.testing.assert_array_equal(np.asarray(off.positions[plane]), np.asarray(plain.positions[plane]))
    np.testing.assert_array_equal(off.speed, plain.speed)


def test_a_full_drop_is_matched_best_at_its_true_race_drag(drag_world):
    _, record = drag_world
    evaluator = new_evaluator(record, workers=2)
    with registered([FORM]):
        errors = {c1: evaluator.evaluate(FRICTION.with_effect(FORM.effect_name(1), {"c1": c1}) if c1 else FRICTION).error
                  for c1 in (0.0, 2.0, 4.0, 6.0)}
    assert min(errors, key=errors.get) == 4.0, errors
    assert errors[0.0] > 2.0 * errors[4.0]             # the drag is seen, through the speed and the orbit


EXTRA_DRAG = 2e-5       # N m s: the world's extra viscous race drag, the form's c1 = 4 at full spin


def _own_drag_ports(values):
    """The test world's law: the race's viscous drag b_ir raised by ``extra`` (N m s), on the
    bearings' own parameter (not the form's)."""
    return {r: {"inner_race_viscous_drag": 2e-6 + values["extra"]} for r in ("bearing_A", "bearing_B")}


@pytest.fixture(scope="module")
def own_drag_tier(private_fmu_cache):
    """A full drop of this test's own world, diagnosed by a constant mu (fitted), then the
    tier on it with the race drag."""
    register_effect(Effect("test_viscous_race_drag", "a stronger viscous race drag (the test's own world)",
                           (EffectParameter("extra", "N.m.s", 0.0, 1e-3, 0.0, 1e-5),), _own_drag_ports))
    truth = FRICTION.with_effect("test_viscous_race_drag", {"extra": EXTRA_DRAG})
    record = simulate_record(truth, FULL_DROP, noise=True, seed=3202, name="own_race_drag")
    CATALOG.pop("test_viscous_race_drag")       # the tier must not know the world's law
    evaluator = new_evaluator(record, workers=2)
    plain = ModelSpec()
    candidate = timed(effect_candidate(plain, "contact_friction"))
    fit = fit_candidate(candidate, evaluator, candidate.to_z({"mu": 0.1}), max_nfev=6)
    floor, whitened = own_floor(evaluator, fit.model)
    best = Ranked(candidate, fit.z, fit.error, fit.model, True, whitened=whitened)
    best.floor = floor
    diagnosis = SimpleNamespace(ranking=[best], final_model=plain, final_error=fit.error)
    yield propose_form(diagnosis, evaluator, forms=(FORM,))
    shutdown_pools()


def test_the_tier_never_fits_the_race_drag_and_its_limit_holds_the_truth(own_drag_tier):
    report = own_drag_tier
    assert report["proposed"] is None and report["tried"] == []
    bounds = report["detection_limits"][FORM.effect_name(2)]
    # the world's extra drag in the form's basis: 0.005 N m c1 v = EXTRA_DRAG w_b, v = w_b / 1000 rad/s
    assert bounds["c1"] >= EXTRA_DRAG * 1000.0 / 0.005
    assert set(bounds) == {"c1", "c2"}
    # a drag five times the catalog's is no worse than none to this record: not constrained
    assert report["not_constrained"] == [FORM.effect_name(2)]
    lines = form_lines(report)
    assert any(FORM.effect_name(2) in line and "not constrained by this record" in line for line in lines)
