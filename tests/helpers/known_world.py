"""A small world whose answer is known, for the fitting modules' direct tests
(tests/test_unit_*.py): one record's residual is a known function of the model's
parameters (linear, or with a quadratic term), over orthogonal signatures, plus one fixed
noise draw of known standard deviation, so no co-simulation runs and every least-squares
answer can be written down.

    world = KnownWorld({"mu": 0.1, "b_w": 2e-4})
    world.residuals(model)   # noise + sum_k g_k (value_k - truth_k) / scale_k (+ curvature)
"""
from dataclasses import dataclass

import numpy as np

from rotordrop.analysis.residuals import Block
from rotordrop.fitting.floor import Floor
from rotordrop.model_file import ModelSpec

from tests.helpers.linear_world import LinearEvaluator

ROWS, WINDOWS = 7, 60
N = ROWS * WINDOWS
SIGMA = 0.01                 # the noise's standard deviation (the floor is its variance)
SCALES = {"mu": 0.1, "b_w": 2e-4, "Fx": 20.0, "Fy": 20.0, "offset": 5e-4}
AMPLITUDE = 0.08             # each signature's RMS is AMPLITUDE / sqrt(2): ~5.7 floor units per scale
EFFECTS = ["contact_friction", "windage", "side_load"]


@dataclass
class Record:
    name: str = "known-world"
    path: str | None = None
    t_fail: float = 0.05


def parameters_of(model: ModelSpec) -> dict:
    effects = model.effects
    return {"mu": effects.get("contact_friction", {}).get("mu", 0.0),
            "b_w": effects.get("windage", {}).get("b_w", 0.0),
            "Fx": effects.get("side_load", {}).get("Fx", 0.0), "Fy": effects.get("side_load", {}).get("Fy", 0.0),
            "offset": model.t_fail_offset}


def signatures() -> dict:
    """Parameter -> its residual signature per scale: orthogonal sines and cosines."""
    x = np.linspace(0.0, 2 * np.pi, N, endpoint=False)
    return {"mu": AMPLITUDE * np.sin(2 * x), "b_w": AMPLITUDE * np.cos(3 * x), "Fx": AMPLITUDE * np.sin(5 * x),
            "Fy": AMPLITUDE * np.cos(7 * x), "offset": AMPLITUDE * np.sin(11 * x)}


class KnownWorld(LinearEvaluator):
    """What the fits ask of an ``Evaluator``, on a world with a known answer.  ``curvature``
    {parameter: c} adds c g_k ((value - truth) / scale)^2: the world is then quadratic in
    that parameter (its least-squares answer still the truth, up to the noise)."""
    scales = SCALES

    def __init__(self, truth: dict, seed: int = 1, curvature: dict | None = None, allowance: float = 0.0):
        rng = np.random.default_rng(seed)
        self.gradients = signatures()
        self.truth = {k: truth.get(k, 0.0) for k in SCALES}
        self.curvature = dict(curvature or {})
        self.noise_draw = rng.normal(0.0, SIGMA, N)
        self.floor = Floor(np.full(N, SIGMA ** 2), np.zeros(N), np.zeros(N), np.full(N, allowance ** 2),
                           [Block("windows", 0, N, ROWS, 0, 1.0)])
        self.weights, self.simulations, self.progress = None, 0, None

    def parameters_of(self, model) -> dict:
        return parameters_of(model)

    def residuals(self, model) -> np.ndarray:
        r = super().residuals(model)
        values = self.parameters_of(model)
        for key, c in self.curvature.items():
            r = r + c * self.gradients[key] * ((values[key] - self.truth[key]) / self.scales[key]) ** 2
        return r

    def whitened(self, model) -> float:
        """The RMS residual of ``model`` in floor units (what a ranking scores by)."""
        return float(np.sqrt(np.mean(self.residuals(model) ** 2 / self.floor.variance)))


def model_with(values: dict) -> ModelSpec:
    """The model with the named parameters' effects switched on at ``values``."""
    model = ModelSpec()
    if "mu" in values:
        model = model.with_effect("contact_friction", {"mu": values["mu"]})
    if "b_w" in values:
        model = model.with_effect("windage", {"b_w": values["b_w"]})
    if "Fx" in values or "Fy" in values:
        model = model.with_effect("side_load", {"Fx": values.get("Fx", 0.0), "Fy": values.get("Fy", 0.0)})
    return model
