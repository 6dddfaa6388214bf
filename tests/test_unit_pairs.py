"""fitting/pairs.py, directly: the search for a two-part explanation on a world whose
answer is known (tests/helpers/known_world.py).

- two weak effects in the record (friction and windage, each removing about half the
  excess alone) among three candidates: the search returns that pair, fitted jointly to
  the truth, within the floor;
- with friction and a side load instead, it returns that pair, not one with windage;
- ``pool_pair`` fits two singles jointly to the least-squares answer, starting from their
  own fits (the partner scaled on top of the first);
- ``refit_singles`` gives each single of a pair at the better of its two fits: never worse
  than round one's.
The search's callback (the candidates to try on top of the first) is the contract
``Considered(effects, ())``: here every named effect the model lacks."""
from concurrent.futures import ThreadPoolExecutor

import pytest

from rotordrop.fitting.calibrate import effect_candidate
from rotordrop.fitting.pairs import best_pair, pool_pair, refit_singles
from rotordrop.fitting.ranking import round_of
from rotordrop.fitting.policy import DEFAULT_POLICY
from rotordrop.fitting.search import Considered, Search
from rotordrop.model_file import ModelSpec

from tests.helpers.known_world import EFFECTS, KnownWorld, model_with


def candidates_for(model, effects, parameters=()):
    return [effect_candidate(model, name) for name in effects if not model.has_effect(name)]


def quiet(line):
    pass


def search(world):
    """Round one, then the pair search, as a diagnosis runs them."""
    base = ModelSpec()
    with ThreadPoolExecutor(2) as threads:
        context = Search(Considered(tuple(EFFECTS), ()), threads, quiet)
        ranked = round_of(base, world, candidates_for(base, EFFECTS), 3, context, world.floor)
        pair = best_pair(base, ranked, world, context)
    return ranked, pair


@pytest.fixture(scope="module")
def weak_pair():
    world = KnownWorld({"mu": 0.1, "b_w": 2e-4})
    return world, *search(world)


def test_two_weak_effects_are_found_as_the_known_pair(weak_pair):
    world, ranked, pair = weak_pair
    assert min(r.whitened for r in ranked) > DEFAULT_POLICY.explained          # no single explains the record
    assert pair is not None
    (first, second), joint = pair
    assert {first.name, second.name} == {"contact_friction", "windage"}
    assert joint.whitened <= DEFAULT_POLICY.explained
    values = joint.parameters
    assert values["contact_friction"]["mu"] == pytest.approx(0.1, rel=0.03)
    assert values["windage"]["b_w"] == pytest.approx(2e-4, rel=0.03)
    # at the least-squares answer: what the noise alone leaves
    assert joint.whitened == pytest.approx(world.whitened(model_with({"mu": 0.1, "b_w": 2e-4})), rel=0.03)


def test_the_pair_search_names_the_partner_that_is_there():
    world = KnownWorld({"mu": 0.1, "Fy": 12.0}, seed=2)
    _, pair = search(world)
    (first, second), joint = pair
    assert {first.name, second.name} == {"contact_friction", "side_load"}
    assert joint.parameters["side_load"]["Fy"] == pytest.approx(12.0, rel=0.05)
    assert abs(joint.parameters["side_load"]["Fx"]) < 1.0


def test_a_pool_pair_fits_both_singles_jointly_to_the_truth(weak_pair):
    world, ranked, _ = weak_pair
    friction = next(r for r in ranked if r.name == "contact_friction")
    windage = next(r for r in ranked if r.name == "windage")
    with ThreadPoolExecutor(1) as threads:
        context = Search(Considered(tuple(EFFECTS), ()), threads, quiet)
        joint = pool_pair(ModelSpec(), (friction, windage), world, context)
    steps = context.steps
    assert joint.parameters["contact_friction"]["mu"] == pytest.approx(0.1, rel=0.03)
    assert joint.parameters["windage"]["b_w"] == pytest.approx(2e-4, rel=0.03)
    assert joint.whitened < min(friction.whitened, windage.whitened)
    assert steps and steps[-1]["joint"] == "contact_friction+windage"


def test_refit_singles_are_never_worse_than_round_ones(weak_pair):
    world, ranked, pair = weak_pair
    singles = refit_singles(pair, ranked, world, quiet)
    assert sorted(s.name for s in singles) == ["contact_friction", "windage"]
    for single in singles:
        first = next(r for r in ranked if r.name == single.name and r.kind != "joint")
        assert single.whitened <= first.whitened * (1 + 1e-9)
        assert single.whitened > DEFAULT_POLICY.explained          # alone, neither half explains the record
