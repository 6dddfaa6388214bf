"""The forms tier's statistics in linear worlds (docs/forms.md): a record that sees the
friction law mu(F_n) at the loads it visited, through white noise of known size (one
floor unit), so that the truth, the floor and the false-alarm rate are known exactly.

A law in the basis is recovered (the fewest coefficients, its interval and its band
covering the truth); a law outside the basis is not proposed (its detection limit is
given); with no law, nothing is proposed at the 1 % level over many seeds."""
from concurrent.futures import Future
from types import SimpleNamespace

import numpy as np

from rotordrop.analysis.residuals import Block
from rotordrop.fitting.calibrate import effect_candidate, fit_candidate, parameter_candidate, timed
from rotordrop.fitting.evaluator import Evaluation
from rotordrop.fitting.floor import Floor
from rotordrop.fitting.ranking import Ranked
from rotordrop.fitting.forms.catalog import FORM_BY_NAME, FORMS
from rotordrop.fitting.forms.catalog import registered as registered_forms
from rotordrop.fitting.forms.tier import propose_form
from rotordrop.fitting.policy import DEFAULT_POLICY
from rotordrop.model_file import ModelSpec
from rotordrop.rig import load_rig

LOADS = np.linspace(5.0, 300.0, 60)     # N: the normal loads the drop visited
MU_PER_FLOOR_UNIT = 0.002               # the residual's noise, in friction-coefficient units
FRICTION = FORM_BY_NAME["friction_vs_load"]
# the reference rig read once and bound to the models, as a real evaluator binds its record's
# rig (chain.resolved.ResolvedRecord.bind): the law's rig constants are then read from it,
# not from the rig file on each of the ~250 evaluations of a seed (80 % of the test's time)
REFERENCE_RIG = load_rig("reference")


class LinearWorld:
    """An evaluator whose residual is (mu_model(F) - mu_true(F)) / 0.002 + unit noise at
    LOADS: the record's view of the friction law, with the evaluator's interface."""
    policy = DEFAULT_POLICY

    def __init__(self, true_mu, seed):
        self.true = true_mu(LOADS)
        self.noise_draw = np.random.default_rng(seed).normal(size=LOADS.size)
        n = LOADS.size
        self.floor = Floor(np.ones(n), np.zeros(n), np.zeros(n), np.zeros(n), [Block("features", 0, n, 1, 0, 1.0)])
        self.simulations, self.record, self.weights = 0, None, self.floor

    def evaluate(self, model, keep=False):
        self.simulations += 1
        residuals = (FRICTION.law(model, LOADS) - self.true) / MU_PER_FLOOR_UNIT + self.noise_draw
        return Evaluation(model, residuals, float(np.sqrt(np.mean(residuals ** 2))))

    def submit(self, model, keep=False):
        future = Future()
        future.set_result(self.evaluate(model))
        return future

    def objective(self, evaluation, weights=None):
        return evaluation.residuals / np.sqrt((weights or self.floor).variance)

    def score(self, evaluation, weights=None):
        return float(np.sqrt(np.mean(self.objective(evaluation, weights) ** 2)))

    def floor_of(self, model, allowance=None):
        return self.floor


def tier_on(true_mu, seed=0, ambiguous=None, forms=FORMS, rivals=None):
    """The catalog's best (a constant mu, fitted), then the forms tier on top of it
    (``ambiguous``: the diagnosis's undecided catalog explanations, the best's among them;
    ``rivals``: {name: whitened error as a multiple of the best's} of those ranked beside
    it, 1 by default: alike)."""
    world = LinearWorld(true_mu, seed)
    base_model = ModelSpec(loaded_rig=REFERENCE_RIG)
    candidate = timed(effect_candidate(base_model, "contact_friction"))
    fit = fit_candidate(candidate, world, candidate.to_z({"mu": 0.1}), max_nfev=20, weights=world.floor)
    best = Ranked(candidate, fit.z, fit.error, fit.model, True,
                  whitened=world.floor.whitened(world.evaluate(fit.model).residuals))
    best.floor = world.floor
    ranking = [best] + [_rival(base_model, name, (rivals or {}).get(name, 1.0) * best.whitened)
                        for name in (ambiguous or []) if name != "contact_friction"]
    diagnosis = SimpleNamespace(ranking=ranking, final_model=base_model, final_error=fit.error, ambiguous=ambiguous)
    return propose_form(diagnosis, world, forms=forms, visited=lambda *_: [0.0, float(LOADS.max()), float(np.sum(LOADS ** 2) / np.sum(LOADS))]), best


def _rival(base_model, name, whitened) -> Ranked:
    """A ranked catalog explanation ``name`` (an effect or a rig parameter) at ``whitened``."""
    from rotordrop.effects import CATALOG
    candidate = timed(effect_candidate(base_model, name) if name in CATALOG else parameter_candidate(base_model, name))
    return Ranked(candidate, candidate.off_z(), 0.0, base_model, True, whitened=whitened)


def covers(proposed, true_mu) -> bool:
    curve = proposed["curve"]
    truth = true_mu(np.asarray(curve["x"]))
    return bool(np.all((np.asarray(curve["low"]) <= truth) & (truth <= np.asarray(curve["high"]))))


def test_a_friction_rising_with_load_is_proposed_at_its_port_with_one_coefficient_and_covered():
    def true_mu(load):
        return 0.10 * (1.0 + load / 300.0)
    report, best = tier_on(true_mu)
    assert best.whitened > 5.0                      # the catalog's constant mu does not explain it
    proposed = report["proposed"]
    assert proposed is not None and proposed["form"] == "friction_vs_load"
    assert list(proposed["coefficients"]) == ["c1"]  # parsimony: the fewest coefficients that reach the floor
    low, high = proposed["intervals"][proposed["effect"]]["c1"]
    assert low <= 0.10 / 3.0 <= high and low > 0.0
    assert covers(proposed, true_mu)
    assert proposed["whitened_after"] < 2.5 < proposed["whitened_before"]


def test_a_law_found_on_top_of_one_of_several_catalog_explanations_alike_is_not_proposed():
    """Where the diagnosis found another catalog explanation as good as its best that
    re-tunes the form's own port (D13: a mount and a contact stiffness, two springs in
    series with the contact's law), a form that passes on top of the best is conditional
    on that choice: it is reported as such, with what it found there, and no law is
    proposed (never a confident wrong law); it gets no detection limit, because it was
    seen (on a co-simulated contact stiffening, c2 = 1, the limit on top of the re-tuned
    contact said |c2| < 0.40: benchmarks/forms_matrix.py).  An alike explanation
    elsewhere (D14's bearing offset beside its friction) leaves the proposal standing, and
    so does one the diagnosis lists undecided but far worse than its best."""
    from dataclasses import replace as replaced
    from rotordrop.fitting.forms.text import form_lines
    rising = lambda f: 0.08 + 0.25 * (f / 300.0)   # noqa: E731
    alone, _ = tier_on(rising, seed=3)
    elsewhere, _ = tier_on(rising, seed=3, ambiguous=["contact_friction", "bb_offset"])
    assert alone["proposed"] and alone["proposed"]["form"] == "friction_vs_load"
    assert elsewhere["proposed"] and elsewhere["proposed"]["form"] == "friction_vs_load"
    # the friction law as if a spring were in series with it (a linear world's stand-in for D13's contact)
    in_series = tuple(replaced(f, in_series=("contact_stiffness",)) if f.name == "friction_vs_load" else f
                      for f in FORMS)
    undecided, _ = tier_on(rising, seed=3, ambiguous=["contact_friction", "contact_stiffness"], forms=in_series,
                           rivals={"contact_stiffness": 2.5})
    # listed by an undecided diagnosis but far worse than the best (a pair's partner that failed its
    # nested test): not alike, and the law stands
    assert undecided["proposed"] and undecided["proposed"]["form"] == "friction_vs_load"
    assert undecided["catalog_alike"] == []
    report, _ = tier_on(rising, seed=3, ambiguous=["contact_friction", "contact_stiffness"], forms=in_series)
    assert report["proposed"] is None
    conditional = report["conditional"]
    assert conditional["form"] == "friction_vs_load" and conditional["catalog_alike"] == ["contact_stiffness"]
    assert conditional["whitened_after"] < conditional["whitened_before"]
    assert not any(name.startswith("friction_vs_load") for name in report["detection_limits"])
    assert any(name.startswith("friction_vs_slip") for name in report["detection_limits"])
    line = form_lines(report)[0]
    assert "cannot tell" in line and "contact_stiffness" in line and "no law proposed" in line
    c1 = conditional["coefficients_there"]["c1"]
    assert f"c1 = {c1:.3g} there" in line
    from rotordrop.output.law_section import law_section
    html = law_section({"form": report})
    assert "cannot tell" in html and "friction_vs_load" in html and "<img" not in html


def test_a_quadratic_law_needs_and_gets_its_second_coefficient():
    def true_mu(load):
        x = load / 100.0
        return 0.08 + 0.01 * x + 0.012 * x ** 2
    proposed = tier_on(true_mu)[0]["proposed"]
    assert proposed is not None and list(proposed["coefficients"]) == ["c1", "c2"]
    assert covers(proposed, true_mu)


def test_a_law_outside_the_basis_is_not_proposed_and_gets_a_detection_limit():
    def true_mu(load):
        return 0.10 + 0.02 * np.sin(2.0 * np.pi * load / 120.0)
    report = tier_on(true_mu)[0]
    assert report["proposed"] is None
    assert "friction_vs_load_2" in report["detection_limits"]
    assert not any(t.get("reaches_floor") for t in report["tried"])   # screened out, or fitted short of the floor


def test_with_no_law_nothing_is_proposed_at_the_one_percent_level_over_many_seeds():
    proposals = sum(tier_on(lambda load: np.full_like(load, 0.10), seed)[0]["proposed"] is not None
                    for seed in range(200))
    assert proposals <= 5          # binomial(200, 0.01): P(X >= 6) = 1.6 %


def test_a_form_that_takes_a_catalog_laws_place_at_its_port_is_fitted_without_it():
    """The AMB's residual form is the share of the AMB's force left after the failure;
    ``amb_decay``'s exponential is one shape of that share, so on an amb_decay base the
    form is fitted in its place (``Form.replaces``), while a friction form keeps the
    base it builds on.  (Fitted beside the decay, a 30 % residual stalled at 6.32 floor
    units on a co-simulated drop, 0.81 in its place: benchmarks/forms_matrix.py.)"""
    from rotordrop.fitting.forms.screening import parts_of as _parts
    model = ModelSpec(loaded_rig=REFERENCE_RIG)

    def base_of(effect, values):
        candidate = timed(effect_candidate(model, effect))
        return Ranked(candidate, candidate.to_z(values), 0.0, model, True, whitened=5.0)

    amb, friction = FORM_BY_NAME["amb_residual_vs_time"], FORM_BY_NAME["friction_vs_load"]
    decay = base_of("amb_decay", {"tau": 3e-3})
    with registered_forms():
        names = [p.name for p in _parts(amb, 1, decay)[0]]
        assert names == ["amb_residual_vs_time_1"]
        assert "amb_decay" in [p.name for p in _parts(friction, 1, decay)[0]]


def test_where_the_next_order_reaches_the_floor_too_the_record_tells_its_shape_or_nothing_is_proposed(monkeypatch):
    """Parsimony proposes the fewest coefficients that reach the floor; a gently curved law
    then reaches it with one coefficient, and that fit's band claims a straight line the
    record never showed (it misses the truth on nearly every seed).  The next order reaches
    the floor too, and what the record tells decides (forms.shape.told): the curved law
    proposed where its nested test against the line passes, its band holding the truth;
    no law where the second order's band excludes the line and no test claims the curve.
    Never the line with a band that misses the truth."""
    import rotordrop.fitting.forms.tier as tier
    from rotordrop.fitting.forms.text import form_lines
    from rotordrop.output.law_section import law_section
    curved = lambda f: 0.08 + 0.01 * (f / 100.0) + 0.002 * (f / 100.0) ** 2   # noqa: E731
    seeds = range(8)
    outcomes = []
    for seed in seeds:
        report, _ = tier_on(curved, seed=seed)
        proposed = report["proposed"]
        if proposed is None:
            untold = report["shape_untold"]
            assert untold["form"] == "friction_vs_load" and [o["order"] for o in untold["orders"]] == [1, 2]
            assert "cannot tell its shape" in untold["sentence"]
            assert not any(name.startswith("friction_vs_load") for name in report["detection_limits"])  # found
            assert any(name.startswith("friction_vs_slip") for name in report["detection_limits"])
            assert "cannot tell its shape" in form_lines(report)[0] and "no law proposed" in form_lines(report)[0]
            html = law_section({"form": report})
            assert "cannot tell its shape" in html and "<img" not in html
            outcomes.append("untold")
        else:
            assert proposed["effect"] == "friction_vs_load_2" and covers(proposed, curved), seed
            low, high = proposed["intervals"]["friction_vs_load_2"]["c2"]
            assert low <= 0.002 <= high and low > 0.0
            outcomes.append("curve")
    assert outcomes.count("curve") >= 5, outcomes
    monkeypatch.setattr(tier, "next_order", lambda *args, **kwargs: None)
    alone = [tier_on(curved, seed=seed)[0]["proposed"] for seed in seeds]
    assert all(p["effect"] == "friction_vs_load_1" for p in alone)
    assert sum(covers(p, curved) for p in alone) <= 1


def test_only_the_screened_forms_competitive_with_the_best_are_fitted_in_full():
    """The catalog's ``fit_top`` rule, for the forms: after screening, a form far behind the
    best (D14: friction vs slip at 4.19 floor units, friction vs load at 0.73, the base at
    4.91) cannot win a fit, nor reach the floor to rival it; one within reach is fitted."""
    from rotordrop.fitting.forms.tier import _to_fit
    base, evaluator = SimpleNamespace(whitened=4.91), SimpleNamespace(policy=DEFAULT_POLICY)
    load, slip = FORM_BY_NAME["friction_vs_load"], FORM_BY_NAME["friction_vs_slip"]
    assert [e[0] for e in _to_fit([(load, 0.73, None, None), (slip, 4.19, None, None)], base, evaluator)] == [load]
    assert [e[0] for e in _to_fit([(load, 0.73, None, None), (slip, 1.2, None, None)], base, evaluator)] == [load, slip]


def test_a_first_order_law_only_inside_the_margin_keeps_the_fresh_start(monkeypatch):
    """forms.tier._found_at_first_order: the fresh start is skipped only where the one-
    coefficient proposal leaves what a correct model leaves (the policy's correct_model,
    1 floor unit).  One inside explained but above it may stand in another valley of the
    same law (D14 read through fitted zeros: c1 0.015 for 0.033 at 2.43 floor units, the
    truth 0.75), so the tier still restarts; two coefficients never skip it."""
    import rotordrop.fitting.forms.tier as tier
    world = SimpleNamespace(policy=DEFAULT_POLICY)

    def proposal(whitened, coefficients=1):
        part = SimpleNamespace(coordinates=[object()] * coefficients)
        chosen = SimpleNamespace(whitened=whitened, candidate=SimpleNamespace(parts=[object(), part]))
        return {"chosen": chosen}

    for whitened, coefficients, found in ((0.8, 1, True), (DEFAULT_POLICY.correct_model, 1, True),
                                          (2.43, 1, False), (0.8, 2, False)):
        assert whitened <= DEFAULT_POLICY.explained
        monkeypatch.setattr(tier, "_select", lambda *args, p=proposal(whitened, coefficients): (p, []))
        assert tier._found_at_first_order([], None, world) is found, (whitened, coefficients)
    monkeypatch.setattr(tier, "_select", lambda *args: (None, []))
    assert tier._found_at_first_order([], None, world) is False
