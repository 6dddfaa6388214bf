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

import numpy as np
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


class CombWorld(KnownWorld):
    """The known world with friction 0.1 and a side load Fy = 12 N, plus what a drop's
    residuals show along a pair's scale: a term periodic in how far both sizes are off
    together (a whirl's phase by the record's end), teeth PERIOD apart, and a slope
    along it, so that the tooth next to the truth is a local minimum short of the floor."""
    PERIOD, COMB, SLOPE = 0.2, 0.6, 3.0

    def residuals(self, model):
        values = self.parameters_of(model)
        along = (values["mu"] / 0.1 - 1.0) + (values["Fy"] / 12.0 - 1.0)
        x = np.linspace(0.0, 2 * np.pi, len(self.noise_draw), endpoint=False)
        comb = self.COMB * 0.08 * np.cos(13 * x) * (1.0 - np.cos(2 * np.pi * along / self.PERIOD))
        return super().residuals(model) + comb + self.SLOPE * 0.08 * np.sin(17 * x) * along


def stuck_pair(world, mu, fy):
    """The friction + side load pair fitted in ``world`` from (mu, Fy), as a Ranked near
    miss under the world's floor: (the joint candidate, the pair, the two singles)."""
    from rotordrop.fitting.calibrate import fit_candidate, joint_candidate
    from rotordrop.fitting.ranking import Ranked
    base = ModelSpec()
    parts = [effect_candidate(base, "contact_friction"), effect_candidate(base, "side_load")]
    joint = joint_candidate(base, parts, with_offset=True)
    z_stuck = joint.to_z({"contact_friction": {"mu": mu}, "side_load": {"Fx": 0.0, "Fy": fy}}, 0.0)
    stuck = fit_candidate(joint, world, z_stuck, max_nfev=20, weights=world.floor)
    whitened = world.whitened(stuck.model)
    assert DEFAULT_POLICY.explained < whitened and not DEFAULT_POLICY.is_far(whitened)
    pair = Ranked(joint, stuck.z, stuck.error, stuck.model, True, whitened=whitened)
    pair.floor = world.floor
    singles = [Ranked(c, c.off_z(), 1.0, c.model(c.off_z()), True, whitened=50.0) for c in parts]
    return joint, pair, singles


def restarted_to_the_truth(world, pair, singles):
    """``along_its_scale`` on ``pair``: it reaches the floor at the world's truth."""
    from rotordrop.fitting.pairs import along_its_scale
    with ThreadPoolExecutor(1) as threads:
        restarted = along_its_scale(ModelSpec(), (singles, pair), world,
                                    Search(Considered(tuple(EFFECTS), ()), threads, quiet))
    assert restarted is not None and restarted.whitened <= DEFAULT_POLICY.explained
    assert restarted.parameters["contact_friction"]["mu"] == pytest.approx(0.1, rel=0.02)
    assert restarted.parameters["side_load"]["Fy"] == pytest.approx(12.0, rel=0.05)   # as the search test above


def test_a_near_miss_pair_in_a_comb_is_restarted_along_its_scale_to_the_truth():
    """fitting.pairs.along_its_scale: a pair stuck in the tooth next to the truth (10 %
    short on both sizes, a local minimum of the least squares between the floor and
    far_from_floor) is scored at the policy's multiples of its size and refitted from the
    best: it reaches the floor at the truth; the plain fit from the same point does not."""
    world = CombWorld({"mu": 0.1, "Fy": 12.0})
    joint, pair, singles = stuck_pair(world, 0.09, 10.8)
    assert joint.values(pair.z)["contact_friction"]["mu"] < 0.097          # it stays in its tooth
    restarted_to_the_truth(world, pair, singles)


def test_a_pair_at_its_least_squares_answer_is_not_restarted(weak_pair):
    """No multiple of the size beats a pair at the truth of a linear world: None."""
    from rotordrop.fitting.pairs import along_its_scale
    world, ranked, pair = weak_pair
    with ThreadPoolExecutor(1) as threads:
        assert along_its_scale(ModelSpec(), pair, world, Search(Considered(tuple(EFFECTS), ()), threads, quiet)) is None


class FrictionCombWorld(CombWorld):
    """CombWorld with its teeth along the friction alone (the whirl's phase set by mu, the
    side load only shifting the rotor): scaling both sizes moves the side load off a value
    the record pins (PIN: its own signature's strength), so only the friction's own scale
    leaves the tooth."""
    PIN = 40.0

    def residuals(self, model):
        values = self.parameters_of(model)
        along = values["mu"] / 0.1 - 1.0
        x = np.linspace(0.0, 2 * np.pi, len(self.noise_draw), endpoint=False)
        comb = self.COMB * 0.08 * np.cos(13 * x) * (1.0 - np.cos(2 * np.pi * along / self.PERIOD))
        pinned = self.PIN * 0.08 * np.cos(7 * x) * (values["Fy"] / 12.0 - 1.0)
        return KnownWorld.residuals(self, model) + comb + self.SLOPE * 0.08 * np.sin(17 * x) * along + pinned


def test_a_near_miss_whose_teeth_run_along_one_part_is_restarted_along_that_parts_scale():
    """fitting.pairs.along_its_scale: where every multiple of both sizes scores worse than
    the stuck pair (the side load pinned, the comb along the friction alone: C03 read
    through fitted zeros), each part's size is scaled alone, and the fit from the best
    reaches the truth."""
    from rotordrop.fitting.pairs import _scaled_starts
    world = FrictionCombWorld({"mu": 0.1, "Fy": 12.0})
    joint, pair, singles = stuck_pair(world, 0.08, 12.0)
    assert joint.values(pair.z)["contact_friction"]["mu"] < 0.087          # it stays in its tooth
    groups = dict(_scaled_starts(pair, DEFAULT_POLICY.near_miss_scales))
    assert list(groups) == ["its size", "contact_friction's size", "side_load's size"]
    assert min(world.whitened(joint.model(z)) for z in groups["its size"]) > pair.whitened   # the old restart fails
    for z in groups["contact_friction's size"]:      # the other part and the failure instant kept
        assert np.allclose(z[1:], pair.z[1:])
    restarted_to_the_truth(world, pair, singles)
