"""Pairs follow from a model of the problem (issue 20): the whole diagnosis (failure
instant, scan, fits, pairs, verdict, detection limits) run on a world whose answer is
known and whose residual is linear in the parameters, so it costs no co-simulation.

- two weak effects, each removing about half of the excess alone, are found as a pair
  (the old rule searched a second effect only on top of a first that removed 'a good
  part');
- a partner that only absorbs part of a discrepancy no candidate has is not claimed (the
  nested test under the misfit's dispersion, fitting.verdict);
- what is not claimed gets a detection limit that holds the truth;
- an effect beside a mis-set rig parameter (wear: friction and a grown clearance) is found
  as a pair when an effect imitates the parameter on top of the first (issue 31).
"""

import numpy as np
import pytest

from rotordrop.analysis.residuals import Block
from rotordrop.fitting.diagnose import diagnose
from rotordrop.fitting.policy import DEFAULT_POLICY
from rotordrop.fitting.floor import Floor
from rotordrop.fitting.verdict import partner_claimed
from rotordrop.model_file import ModelSpec

from tests.helpers.known_world import EFFECTS, Record, parameters_of
from tests.helpers.linear_world import LinearEvaluator

ROWS, WINDOWS = 7, 60
N = ROWS * WINDOWS
SIGMA = 0.01


class LinearWorld(LinearEvaluator):
    """An evaluator whose residual is linear in each parameter's value (scaled by a
    typical size), plus a fixed noise draw and an optional discrepancy no candidate has."""
    scales = {"mu": 0.1, "b_w": 2e-4, "Fx": 20.0, "Fy": 20.0, "offset": 5e-4}

    def __init__(self, truth: dict, discrepancy=None, seed=1, overlap=0.0):
        rng = np.random.default_rng(seed)
        x = np.linspace(0.0, 2 * np.pi, N, endpoint=False)    # orthogonal signatures, 4-6 floor units each
        self.gradients = {"mu": 0.08 * np.sin(2 * x), "b_w": 0.08 * np.cos(3 * x), "Fx": 0.08 * np.sin(5 * x),
                          "Fy": 0.08 * np.cos(7 * x), "offset": 0.08 * np.sin(11 * x)}
        self.truth = {k: truth.get(k, 0.0) for k in self.scales}
        self.noise_draw = rng.normal(0.0, SIGMA, N)
        self.discrepancy = np.zeros(N) if discrepancy is None else discrepancy(self, rng)
        # half noise, half allowance: the evidence counts coherent stretches (Floor.effective_count)
        self.floor = Floor(np.full(N, SIGMA ** 2), np.zeros(N), np.zeros(N), np.full(N, SIGMA ** 2),
                           [Block("windows", 0, N, ROWS, 0, 1.0)])
        self.weights, self.simulations, self.progress = None, 0, None

    def parameters_of(self, model) -> dict:
        return parameters_of(model)


def run(world):
    return diagnose(Record(), ModelSpec(), effects=EFFECTS, parameters=(), evaluator=world, forms=False)


def test_two_weak_effects_that_each_remove_half_are_found_as_a_pair():
    world = LinearWorld({"mu": 0.1, "b_w": 2e-4})
    d = run(world)
    singles = {r.name: r.whitened for r in d.ranking if r.kind == "effect"}
    # neither single explains, and the best removes well under the old 'good part' rule's share
    assert min(singles.values()) > DEFAULT_POLICY.explained and min(singles.values()) > 0.6 * d.baseline_whitened
    assert sorted(d.missing_effects) == ["contact_friction", "windage"] and not d.unexplained
    assert d.final_model.effects["contact_friction"]["mu"] == pytest.approx(0.1, rel=0.05)
    assert d.final_model.effects["windage"]["b_w"] == pytest.approx(2e-4, rel=0.05)
    assert all(p["partner_claimed"] for p in d.partners) and len(d.partners) == 2


def test_a_partner_that_only_absorbs_a_discrepancy_is_not_claimed():
    """Friction is there; a discrepancy no candidate has keeps it just above the floor
    alone, and windage (absent) can absorb a slice of it: the pair is within the floor and
    fits better, but the partner is not claimed."""
    def discrepancy(world, rng):
        u = rng.normal(0.0, 1.0, N)
        for g in world.gradients.values():                       # no candidate can reach it ...
            u -= g * (u @ g) / (g @ g)
        u *= 2.4 * SIGMA * np.sqrt(2.0) / np.sqrt(np.mean(u ** 2))
        g = world.gradients["b_w"]
        return u - 0.9 * SIGMA * np.sqrt(2.0) * g / np.sqrt(np.mean(g ** 2))   # ... but windage, a slice
    d = run(LinearWorld({"mu": 0.1}, discrepancy))
    friction = next(r for r in d.ranking if r.name == "contact_friction")
    assert friction.whitened > DEFAULT_POLICY.explained
    pair = [p for p in d.partners if p["single"] == "contact_friction"]
    joint = [s for s in d.steps if s.get("joint") == "contact_friction+windage"]
    assert pair and joint and joint[0]["whitened"] <= DEFAULT_POLICY.explained
    assert pair[0]["likelihood_ratio"] > 10 + np.log(80)       # the raw ratio would claim it ...
    assert not pair[0]["partner_claimed"]                       # ... under the dispersion it is not
    assert "windage" not in d.missing_effects


def test_the_nested_test_divides_by_the_misfit_dispersion():
    # n_eff 35, W from 2.6 to 2.45 with a 4-parameter partner: the raw ratio (26.6) would pass
    # 10 + 4 ln 35 = 24.2; under the dispersion 2.6^2 it is 3.9 and does not
    assert not partner_claimed(35.0, 2.6, 2.45, 4)
    assert partner_claimed(35.0, 8.0, 0.9, 1)          # a partner that takes a record to its floor


def test_what_is_not_claimed_gets_a_detection_limit_that_holds_the_truth():
    world = LinearWorld({"mu": 0.1, "Fy": 0.3})     # a side load far below what the record shows
    d = run(world)
    assert d.missing_effects == ["contact_friction"]
    limits = d.limits["side_load"]
    assert limits["Fy"] >= 0.3 and limits["Fx"] > 0.0
    assert limits["Fy"] < 20.0                       # a bound, a tenth of the catalog's range (200 N)
    assert "windage" in d.limits and d.limits["windage"]["b_w"] > 0.0
    # and the failure instant comes with its interval, holding the truth (0 here)
    low, high = d.t_fail_offset["interval"]
    assert low <= 0.0 <= high and not d.t_fail_offset["logged_is_off"]


class WearWorld(LinearEvaluator):
    """Friction beside a clearance grown past the rig file's (wear), on a linear world where
    a side load imitates most of what the clearance adds to the friction: on top of the
    friction fitted alone the side load ranks above the clearance (W06's bearing offset),
    and the clearance alone ranks below the other singles of round one."""
    scales = {"mu": 0.1, "b_w": 2e-5, "Fx": 20.0, "Fy": 20.0, "offset": 5e-4, "clearance": 1e-5}
    nominal_clearance = 2.5e-4

    def __init__(self, truth: dict, seed=1):
        rng = np.random.default_rng(seed)
        x = np.linspace(0.0, 2 * np.pi, N, endpoint=False)
        a, b, c, d, e = np.sin(2 * x), np.sin(13 * x), np.cos(7 * x), np.cos(3 * x), np.sin(5 * x)
        self.gradients = {k: 0.08 * g for k, g in {
            "mu": a, "clearance": 0.6 * a + 0.8 * b, "b_w": 0.9 * a + np.sqrt(0.19) * d,
            "Fx": 0.85 * a + np.sqrt(1 - 0.85 ** 2) * e, "Fy": 0.9 * b + np.sqrt(0.19) * c,
            "offset": np.sin(11 * x)}.items()}
        self.truth = {k: truth.get(k, 0.0) for k in self.scales}
        self.truth["clearance"] = truth.get("clearance", self.nominal_clearance)
        self.noise_draw = rng.normal(0.0, SIGMA, N)
        self.discrepancy = np.zeros(N)
        self.floor = Floor(np.full(N, SIGMA ** 2), np.zeros(N), np.zeros(N), np.full(N, SIGMA ** 2),
                           [Block("windows", 0, N, ROWS, 0, 1.0)])
        self.noise, self.simulations, self.progress = None, 0, None

    def parameters_of(self, model) -> dict:
        return {**parameters_of(model), "clearance": model.parameters.get("clearance", self.nominal_clearance)}


def test_an_effect_beside_a_mis_set_rig_parameter_is_found_as_a_pair():
    """Without the second round's other kind (pairs.second_round) this world is unexplained
    (21.8 floor units): the clearance alone ranks fourth in round one, so no pool pair
    holds it, and friction + side load stops at 3 floor units."""
    world = WearWorld({"mu": 0.4, "clearance": 2.7e-4})
    d = diagnose(Record(), ModelSpec(), effects=EFFECTS, parameters=("clearance",), evaluator=world, forms=False)
    seconds = [s["best"]["name"] for s in d.steps[1:2] if s.get("best")]
    assert seconds == ["side_load"]                 # on top of the friction, the imitation ranks first
    assert d.missing_effects == ["contact_friction"] and d.recalibrate == ["clearance"] and not d.unexplained
    assert d.final_model.effects["contact_friction"]["mu"] == pytest.approx(0.4, rel=0.02)
    assert d.final_model.parameters["clearance"] == pytest.approx(2.7e-4, rel=0.01)
