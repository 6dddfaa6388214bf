"""A model's floor is taken once per evaluator, chain and policy (``Evaluator.floor_of``):
asked again, it is the same floor without a simulation or a noise re-measurement more,
equal to the floor a fresh evaluator takes; another chain or policy takes its own."""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from rotordrop.fitting import evaluator as evaluator_module
from rotordrop.fitting.evaluator import EVALUATION_MAX_STEP, Evaluator
from rotordrop.model_file import ModelSpec
from rotordrop.simulation import scenario_for, simulate_record


def _counting_noise(monkeypatch) -> list:
    calls = []
    original = evaluator_module.noise_variance

    def counted(*args, **kwargs):
        calls.append(1)
        return original(*args, **kwargs)
    monkeypatch.setattr(evaluator_module, "noise_variance", counted)
    return calls


def test_a_floor_asked_again_is_taken_once_and_equals_a_fresh_one(fmu_paths, monkeypatch):
    truth = ModelSpec().with_effect("contact_friction", {"mu": 0.1})
    record = simulate_record(truth, scenario_for(truth, t_end=0.08), noise=True, seed=5, name="floor_once")
    noise_calls = _counting_noise(monkeypatch)
    evaluator = Evaluator(record, workers=1, max_step=EVALUATION_MAX_STEP)
    first = evaluator.floor_of(ModelSpec())
    simulations = evaluator.simulations
    again = evaluator.floor_of(ModelSpec(name="the same physics"))
    assert again is first and evaluator.simulations == simulations and len(noise_calls) == 1

    fresh = Evaluator(record, workers=1, max_step=EVALUATION_MAX_STEP).floor_of(ModelSpec())
    assert np.array_equal(fresh.variance, first.variance)

    other_policy = replace(evaluator.policy, noise_seeds=evaluator.policy.noise_seeds - 2)
    evaluator.policy = other_policy
    assert evaluator.floor_of(ModelSpec()) is not first and len(noise_calls) == 3
    evaluator.policy = replace(other_policy, noise_seeds=other_policy.noise_seeds + 2)   # the first policy again
    assert evaluator.floor_of(ModelSpec()) is not first    # one floor kept per model: the last one taken

    gains = {"x_A": 1.01}
    evaluator.use_gains(gains)           # another chain: the evaluations through the old one are gone
    assert evaluator.floor_of(ModelSpec()) is not first
    assert evaluator.floor_of(ModelSpec(), allowance={"trajectory": 0.5}) is not evaluator.floor_of(ModelSpec())


def test_a_siblings_simulations_count_in_its_parents(fmu_paths):
    """``Evaluator.sibling`` (a fresh compare's view, ``fitting.assessment``): what it
    simulates counts in the diagnosis's total too (the JSON's ``simulations``)."""
    record = simulate_record(ModelSpec(), scenario_for(ModelSpec(), t_end=0.08), noise=True, seed=6, name="sibling")
    parent = Evaluator(record, workers=1, max_step=EVALUATION_MAX_STEP)
    before = parent.simulations
    twin = parent.sibling()
    twin.evaluate(ModelSpec().with_effect("contact_friction", {"mu": 0.05}))
    assert twin.simulations == before + 1 and parent.simulations == before + 1
