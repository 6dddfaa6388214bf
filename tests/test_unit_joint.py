"""campaign/joint.py, directly: the stacked candidate and evaluator are the drops'
single-record problems side by side, nothing more.

- ``CampaignCandidate``: z holds the shared physics once and each drop's nuisances (its
  failure-instant offset, its own phase of a rotating load); z round-trips, each drop's
  model is the shared one at its own offset and phase, the bounds cover every coordinate;
- ``StackedEvaluator``: the stacked residuals, objective and score reproduce the per-drop
  ones (the score's square is the per-drop sums of squares over the total count); a drop
  that fails makes the stack fail;
- ``stacked_floor``: the floors side by side, each block at its place, the evidence
  (``effective_count``) the sum of the drops'."""
import math

import numpy as np
import pytest

from rotordrop.campaign.joint import CampaignCandidate, StackedEvaluator, offset_name, stacked_floor
from rotordrop.fitting.calibrate import effect_candidate, joint_candidate
from rotordrop.fitting.coordinates import OFFSET_STEP
from rotordrop.fitting.evaluator import Evaluation
from rotordrop.model_file import ModelSpec

from tests.helpers.known_world import N, KnownWorld

DROPS = ("C01", "C02", "C03")


def physics(base=ModelSpec()):
    return joint_candidate(base, [effect_candidate(base, "unbalance"), effect_candidate(base, "contact_friction")])


def test_z_holds_the_shared_physics_once_and_each_drops_nuisances():
    candidate = CampaignCandidate(physics(), DROPS)
    assert candidate.angles == [("unbalance", "phase")]
    # 3 physical (u as x/y of a polar pair, mu), 3 offsets, 2 phase shifts (the first drop's is the reference)
    assert candidate.physical_size == 3 and candidate.size == 3 + 3 + 2
    lo, hi = candidate.bounds()
    assert len(lo) == len(hi) == candidate.size and np.all(lo < hi)
    values = {"unbalance": {"u": 3e-5, "phase": 0.4}, "contact_friction": {"mu": 0.12}}
    offsets = [0.0, 2.5e-4, -1e-4]
    shifts = [None, [0.7], [-2.0]]
    z = candidate.to_z(values, offsets, shifts)
    assert candidate.offsets(z) == pytest.approx(offsets)
    assert candidate.phase_shifts(z, 0) == [0.0]
    assert candidate.phase_shifts(z, 1) == pytest.approx([0.7]) and candidate.phase_shifts(z, 2) == pytest.approx([-2.0])
    back = candidate.values(z)
    assert back["contact_friction"]["mu"] == pytest.approx(0.12)
    assert back["unbalance"]["u"] == pytest.approx(3e-5) and back["unbalance"]["phase"] == pytest.approx(0.4)
    assert candidate.drop_z(z, 1)[0] == pytest.approx(2.5e-4 / OFFSET_STEP)
    names = [name for name, _ in candidate.groups()]
    assert names[-5:] == [offset_name("C01"), offset_name("C02"), "unbalance[C02]", offset_name("C03"),
                          "unbalance[C03]"]


def test_each_drops_model_is_the_shared_one_at_its_offset_and_phase():
    candidate = CampaignCandidate(physics(), DROPS)
    values = {"unbalance": {"u": 3e-5, "phase": 3.0}, "contact_friction": {"mu": 0.12}}
    z = candidate.to_z(values, [1e-4, 0.0, -2e-4], [None, [0.5], [-1.0]])
    models = candidate.model(z)
    shared = candidate.shared_model(z)
    assert shared.t_fail_offset == 0.0 and len(models) == 3
    for model, offset, shift in zip(models, [1e-4, 0.0, -2e-4], [0.0, 0.5, -1.0]):
        assert model.t_fail_offset == pytest.approx(offset)
        assert model.effects["contact_friction"] == shared.effects["contact_friction"]
        assert model.effects["unbalance"]["u"] == pytest.approx(3e-5)
        expected = math.remainder(3.0 + shift, 2 * math.pi)            # 3.5 rad wraps to 3.5 - 2 pi
        assert model.effects["unbalance"]["phase"] == pytest.approx(expected)
        assert -math.pi <= model.effects["unbalance"]["phase"] <= math.pi


def test_a_campaign_of_one_has_no_phase_shift():
    candidate = CampaignCandidate(physics(), ("C01",))
    assert candidate.size == 3 + 1 and candidate.phase_shifts(candidate.off_z(), 0) == [0.0]
    assert candidate.off_z()[-1] == 0.0 and candidate.offsets(candidate.off_z()) == [0.0]


def worlds():
    """Three drops of known worlds, each with its own truth, noise draw and floor."""
    truths = ({"mu": 0.1}, {"mu": 0.1, "Fy": 5.0}, {"mu": 0.08})
    return [KnownWorld(truth, seed=seed) for seed, truth in zip((1, 2, 3), truths)]


def test_the_stacked_evaluation_is_the_drops_side_by_side():
    drops = worlds()
    stacked = StackedEvaluator(drops)
    models = (ModelSpec().with_effect("contact_friction", {"mu": 0.09}), ModelSpec(),
              ModelSpec().with_effect("side_load", {"Fx": 0.0, "Fy": 2.0}))
    evaluation = stacked.evaluate(models)
    singles = [d.evaluate(m) for d, m in zip(drops, models)]
    assert np.array_equal(evaluation.residuals, np.concatenate([e.residuals for e in singles]))
    assert evaluation.model == models and evaluation.failed is None
    weights = stacked_floor([d.floor for d in drops])
    objective = stacked.objective(evaluation, weights)
    assert np.allclose(objective, np.concatenate([d.objective(e, d.floor) for d, e in zip(drops, singles)]))
    # the score's square: the drops' whitened sums of squares over the total count
    sums = [float(np.sum(d.objective(e, d.floor) ** 2)) for d, e in zip(drops, singles)]
    assert stacked.score(evaluation, weights) ** 2 == pytest.approx(sum(sums) / (3 * N), rel=1e-12)
    assert evaluation.error ** 2 == pytest.approx(sum(float(np.sum(e.residuals ** 2)) for e in singles) / (3 * N))
    assert stacked.simulations == sum(d.simulations for d in drops)


def test_a_failed_drop_fails_the_stack():
    drops = worlds()
    stacked = StackedEvaluator(drops)
    evaluation = stacked.evaluate((ModelSpec(),) * 3)
    evaluation.parts[1] = Evaluation(ModelSpec(), evaluation.parts[1].residuals, 1.0, failed="diverged")
    assert evaluation.failed == "1: diverged"
    assert stacked.score(evaluation) == float("inf")


def test_the_stacked_floor_adds_the_drops_evidence():
    drops = worlds()
    floors = [d.floor for d in drops]
    floors[1] = type(floors[1])(floors[1].noise * 4, floors[1].numerical, floors[1].predictability,
                                floors[1].allowance + 1e-4, floors[1].blocks)     # a drop measured differently
    stacked = stacked_floor(floors)
    assert np.array_equal(stacked.variance, np.concatenate([f.variance for f in floors]))
    assert [(b.start, b.stop) for b in stacked.blocks] == [(0, N), (N, 2 * N), (2 * N, 3 * N)]
    residuals = [d.residuals(ModelSpec()) for d in drops]
    assert stacked.effective_count(np.concatenate(residuals)) == \
        pytest.approx(sum(f.effective_count(r) for f, r in zip(floors, residuals)), rel=1e-12)
    assert stacked.members == floors and len(stacked.parts_per_drop()) == 3
