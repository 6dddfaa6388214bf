"""fitting/ranking.py, directly: one round of a diagnosis on a world whose answer is known
(tests/helpers/known_world.py: the residual linear in each parameter over orthogonal
signatures, plus one noise draw).

- the round orders known candidates by what each can remove: with a large friction and a
  smaller side load in the record, friction first, the side load second, windage (absent)
  last, each at the whitened error least squares gives it;
- the winner is fitted to the truth; a candidate that is absent removes nothing;
- ``Ranked.removed`` is the share of the excess over the floor, as documented;
- ``polish`` never leaves the best candidate worse, and from a poor start reaches the
  least-squares answer; a measurement-only winner short of the floor is polished with the
  failure instant along (the base's instant was fitted without it), one within it not."""
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace

import numpy as np
import pytest

from rotordrop.fitting.calibrate import effect_candidate, timed
from rotordrop.fitting.policy import DEFAULT_POLICY
from rotordrop.fitting.ranking import Ranked, polish, round_of
from rotordrop.model_file import ModelSpec

from rotordrop.fitting.search import Considered, Search

from tests.helpers.known_world import EFFECTS, KnownWorld, model_with

TRUTH = {"mu": 0.1, "Fy": 8.0}       # friction: ~5.7 floor units; the side load: ~2.3


def ranked_round(world, top=3):
    base = ModelSpec()
    candidates = [effect_candidate(base, name) for name in EFFECTS]
    with ThreadPoolExecutor(2) as threads:
        return round_of(base, world, candidates, top, Search(Considered(tuple(EFFECTS), ()), threads), world.floor)


@pytest.fixture(scope="module")
def known_round():
    world = KnownWorld(TRUTH)
    return world, ranked_round(world)


def test_the_round_orders_known_candidates_by_what_they_remove(known_round):
    world, ranked = known_round
    assert [r.name for r in ranked] == ["contact_friction", "side_load", "windage"]
    assert [r.whitened for r in ranked] == sorted(r.whitened for r in ranked)
    # each at what least squares gives it: the other parameters' signatures stay in the residual
    alone = {"contact_friction": {"mu": 0.1}, "side_load": {"Fy": 8.0}, "windage": {}}
    for r in ranked:
        expected = world.whitened(model_with(alone[r.name]))
        assert r.whitened == pytest.approx(expected, rel=0.03), r.name


def test_the_winner_is_fitted_to_the_truth_and_an_absent_effect_removes_nothing(known_round):
    world, ranked = known_round
    best = ranked[0]
    assert best.fitted and best.parameters["mu"] == pytest.approx(0.1, rel=0.02)
    assert abs(best.model.t_fail_offset) < 1e-5          # the failure instant fitted along: truth 0
    baseline = world.whitened(ModelSpec())
    windage = ranked[-1]
    assert windage.whitened == pytest.approx(baseline, rel=0.01)
    assert windage.removed(baseline) < 0.01 < ranked[1].removed(baseline) < ranked[0].removed(baseline)


def test_removed_is_the_share_of_the_excess_over_the_floor():
    r = Ranked(timed(effect_candidate(ModelSpec(), "contact_friction")), np.zeros(2), 0.0, ModelSpec())
    for whitened, baseline, share in ((1.0, 3.0, 1.0), (5 ** 0.5, 3.0, 0.5), (3.0, 3.0, 0.0), (4.0, 3.0, 0.0),
                                      (0.5, 3.0, 1.0), (0.5, 0.9, 0.0)):
        r.whitened = whitened
        assert r.removed(baseline) == pytest.approx(share), (whitened, baseline)


def test_polish_reaches_the_least_squares_answer_and_never_worsens():
    world = KnownWorld({"mu": 0.1})
    candidate = timed(effect_candidate(ModelSpec(), "contact_friction"))
    start = candidate.timed_z([0.6], 0.0)                  # mu 0.06: 40 % short
    model = candidate.model(start)
    best = Ranked(candidate, start, 0.0, model, whitened=world.whitened(model))
    before = best.whitened
    polish(best, world, lambda line: None)
    assert best.whitened < before
    assert best.parameters["mu"] == pytest.approx(0.1, rel=0.02)
    assert best.whitened == pytest.approx(world.whitened(model_with({"mu": 0.1})), rel=0.02)
    again = best.whitened
    polish(best, world, lambda line: None)                 # at the answer: stays there
    assert best.whitened <= again * (1 + 1e-9)


class RunoutWorld(KnownWorld):
    """The known world with a measurement-only effect: the runout's r_A has a signature of
    its own (cos 13x), its phases none."""
    scales = {**KnownWorld.scales, "r_A": 1e-5}

    def __init__(self, truth):
        super().__init__(truth)
        x = np.linspace(0.0, 2 * np.pi, self.noise_draw.size, endpoint=False)
        self.gradients = {**self.gradients, "r_A": 0.08 * np.cos(13 * x)}
        self.truth = {**self.truth, "r_A": truth.get("r_A", 0.0)}

    def parameters_of(self, model):
        return {**super().parameters_of(model), "r_A": model.effects.get("sensor_runout", {}).get("r_A", 0.0)}


def runout_at(world, offset):
    """The runout (its r_A at the truth) ranked as round one leaves a measurement-only
    candidate: untimed, at the base's failure instant ``offset`` (s)."""
    base = replace(ModelSpec(), t_fail_offset=offset)
    candidate = effect_candidate(base, "sensor_runout")
    z = candidate.to_z({"r_A": 1e-5, "phase_A": 0.0, "r_B": 0.0, "phase_B": 0.0})
    model = candidate.model(z)
    return Ranked(candidate, z, 0.0, model, whitened=world.whitened(model), floor=world.floor)


def test_a_measurement_only_winner_short_of_the_floor_is_polished_with_the_failure_instant_along():
    # the base's instant 0.25 ms off (fitted without the runout it misread): ~2.9 floor units
    # that no runout can remove, the instant a co-simulation away (ranking._as_polished)
    world = RunoutWorld({"r_A": 1e-5})
    best = runout_at(world, 2.5e-4)
    assert not best.candidate.timed and best.whitened > DEFAULT_POLICY.explained
    polish(best, world, lambda line: None)
    assert best.candidate.timed
    assert abs(best.model.t_fail_offset) < 1e-5
    assert best.parameters["r_A"] == pytest.approx(1e-5, rel=0.02)
    assert best.whitened == pytest.approx(world.whitened(model_with({}).with_effect("sensor_runout", {"r_A": 1e-5})),
                                          rel=0.02)


def test_a_measurement_only_winner_within_the_floor_keeps_the_base_instant():
    world = RunoutWorld({"r_A": 1e-5})
    best = runout_at(world, 0.0)
    assert best.whitened <= DEFAULT_POLICY.explained
    polish(best, world, lambda line: None)
    assert not best.candidate.timed and best.model.t_fail_offset == 0.0
