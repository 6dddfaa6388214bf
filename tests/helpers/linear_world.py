"""The evaluator of a linear world: a record whose residual is linear in each parameter's
value, so a fit's answer is known and costs no co-simulation.  A world sets
``gradients`` (parameter -> signature), ``scales``, ``truth``, ``noise_draw`` and
``floor``, and reads a model's parameters with ``parameters_of`` (tests/test_pair_search.py,
tests/test_campaign.py)."""
import copy
from concurrent.futures import Future
from dataclasses import dataclass

import numpy as np

from rotordrop.fitting.evaluator import Evaluation
from rotordrop.fitting.policy import DEFAULT_POLICY


@dataclass
class DropStub:
    """What a campaign's code reads of a drop record in a linear world."""
    name: str
    speed0: float
    t_fail: float = 0.05
    t_end: float = 0.45
    path: str | None = None


class LinearEvaluator:
    policy = DEFAULT_POLICY
    """What the fits ask of an ``Evaluator``, on a linear world."""
    inline = True
    delay_uncertainty = None             # no probe filter in a linear world

    def parameters_of(self, model) -> dict:
        raise NotImplementedError

    def residuals(self, model) -> np.ndarray:
        values = self.parameters_of(model)
        r = self.noise_draw + getattr(self, "discrepancy", 0.0)
        for key, g in self.gradients.items():
            r = r + g * (values[key] - self.truth[key]) / self.scales[key]
        return r

    def submit(self, model, keep=False, variant=None):
        self.simulations += 1
        r = self.residuals(model)
        future = Future()
        future.set_result(Evaluation(model, r, float(np.sqrt(np.mean(r ** 2)))))
        return future

    def evaluate(self, model, keep=False):
        return self.submit(model).result()

    def objective(self, evaluation, weights=None):
        weights = weights or self.weights or self.floor
        return evaluation.residuals / np.sqrt(weights.variance)

    def score(self, evaluation, weights=None):
        return float(np.sqrt(np.mean(self.objective(evaluation, weights) ** 2)))

    def floor_of(self, model, allowance=None):
        return self.floor

    def use_floor_of(self, model):
        self.weights = self.floor
        return self.floor

    def aligned(self, model):
        return model

    def measurement_chain(self, model=None, weights=None):
        return {}

    def sibling(self):
        """The same world with no floor taken yet (``Evaluator.sibling``)."""
        twin = copy.copy(self)
        twin.weights = None
        return twin

    def fit_gains(self, model, weights):
        return None                      # nor channel gains
