"""The arithmetic of a prediction's band (docs/predictions.md): where to evaluate a model
to propagate a parameter covariance, and how the parts of the band combine.

Two propagations of z ~ N(z0, C) (the calibration's coordinates and covariance) through
an indicator f(z):

- ``central``: C = V diag(lambda) V^T; along each principal axis v_i, f at
  z0 +- sqrt(lambda_i) v_i (2P evaluations).  In the whitened coordinates u (z = z0 +
  V sqrt(lambda) u, u ~ N(0, I)), g_i = (f+ - f-)/2 is the slope and h_i = f+ + f- - 2 f0
  the curvature along axis i, and

      var f = sum_i (g_i^2 + h_i^2 / 2),    E f - f0 = sum_i h_i / 2,

  exact for any f that is quadratic in u without mixed terms u_i u_j (then the axes are
  independent: var(g u + h u^2 / 2) = g^2 + h^2 / 2 for a standard normal u), first-order
  (the delta method) otherwise;
- ``monte_carlo``: N draws of z, the sample standard deviation of f (its own standard
  error is about std / sqrt(2 (N - 1)), ``std_standard_error``).

The band (V&V 20, ASME 2009): each part is a standard uncertainty u in the indicator's
units; u_val = sqrt(u_num^2 + u_input^2 + u_D^2) is the validation uncertainty; the
prediction's 95 % band is value +- 1.96 sqrt(sum of every part^2).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..confidence import INTERVAL_Z

RELATIVE_RANK = 1e-12        # principal axes with a variance below this share of the largest carry nothing
CURVATURE_SHARE = 0.25      # a central-difference spread more than this share curvature is flagged
PARTS = ("input", "numerical", "predictability", "model_form", "data")


# ----- propagation points ------------------------------------------------------------------
def principal_axes(covariance) -> tuple[np.ndarray, np.ndarray]:
    """(standard deviations sqrt(lambda_i), axes v_i as columns) of a covariance, the
    axes without variance left out."""
    covariance = np.atleast_2d(np.asarray(covariance, float))
    if covariance.size == 0:
        return np.zeros(0), np.zeros((0, 0))
    symmetric = 0.5 * (covariance + covariance.T)
    eigenvalues, axes = np.linalg.eigh(symmetric)
    keep = eigenvalues > RELATIVE_RANK * max(float(eigenvalues.max()), 0.0)
    return np.sqrt(eigenvalues[keep]), axes[:, keep]


def central_points(z0, covariance) -> np.ndarray:
    """The 2P points z0 + sqrt(lambda_i) v_i, z0 - sqrt(lambda_i) v_i, axis by axis
    (rows: +axis 0, -axis 0, +axis 1, ...)."""
    z0 = np.asarray(z0, float)
    stds, axes = principal_axes(covariance)
    points = []
    for std, axis in zip(stds, axes.T):
        points += [z0 + std * axis, z0 - std * axis]
    return np.array(points, float).reshape(-1, z0.size)


def central_spread(f0, f_points) -> tuple[np.ndarray, np.ndarray]:
    """(std, mean shift) of f from its value ``f0`` (K indicators) and its values at
    ``central_points`` (2P x K, in their order); see the module doc."""
    f0 = np.asarray(f0, float)
    f_points = np.asarray(f_points, float).reshape(-1, 2, f0.size)
    if f_points.shape[0] == 0:
        return np.zeros_like(f0), np.zeros_like(f0)
    plus, minus = f_points[:, 0, :], f_points[:, 1, :]
    slope = 0.5 * (plus - minus)
    curvature = plus + minus - 2.0 * f0
    variance = np.sum(slope ** 2 + 0.5 * curvature ** 2, axis=0)
    return np.sqrt(variance), 0.5 * np.sum(curvature, axis=0)


def curvature_dominated(f0, f_points, share: float = CURVATURE_SHARE) -> np.ndarray:
    """Per indicator: does the curvature carry more than ``share`` of the central
    difference's variance (sum h_i^2 / 2 against sum g_i^2 + h_i^2 / 2)?  Then f is far
    from linear over one standard deviation, often not smooth at all (a maximum that moves
    from one impact to another), the neglected higher orders matter, and the spread can be
    wrong either way: Monte Carlo is the reference."""
    f0 = np.asarray(f0, float)
    f_points = np.asarray(f_points, float).reshape(-1, 2, f0.size)
    if f_points.shape[0] == 0:
        return np.zeros(f0.size, bool)
    slope = 0.5 * (f_points[:, 0, :] - f_points[:, 1, :])
    curvature = f_points[:, 0, :] + f_points[:, 1, :] - 2.0 * f0
    curved = np.sum(0.5 * curvature ** 2, axis=0)
    return curved > share * (np.sum(slope ** 2, axis=0) + curved)


def monte_carlo_points(z0, covariance, samples: int, seed: int = 0) -> np.ndarray:
    """``samples`` draws of N(z0, covariance) (rows), through the principal axes (a
    singular covariance is fine)."""
    z0 = np.asarray(z0, float)
    stds, axes = principal_axes(covariance)
    normal = np.random.default_rng(seed).standard_normal((int(samples), stds.size))
    return z0 + (normal * stds) @ axes.T


def sample_spread(values) -> tuple[np.ndarray, np.ndarray]:
    """(sample std, mean) over the rows of ``values`` (0 with fewer than two rows)."""
    values = np.asarray(values, float)
    if values.shape[0] < 2:
        return np.zeros(values.shape[1:]), values.mean(axis=0) if values.shape[0] else np.zeros(values.shape[1:])
    return values.std(axis=0, ddof=1), values.mean(axis=0)


def std_standard_error(values) -> np.ndarray:
    """The standard error of the sample std over the rows of ``values``, from their own
    fourth moment (for normal draws it is std / sqrt(2 (N - 1)); a skewed or heavy-tailed
    output has a larger one): var(s^2) = (m4 - s^4 (N - 3) / (N - 1)) / N, se(s) = se(s^2) / 2s."""
    values = np.asarray(values, float)
    n = values.shape[0]
    s2 = values.var(axis=0, ddof=1)
    m4 = np.mean((values - values.mean(axis=0)) ** 4, axis=0)
    var_s2 = np.maximum(m4 - s2 ** 2 * (n - 3) / (n - 1), 0.0) / n
    return np.sqrt(var_s2) / (2.0 * np.sqrt(s2))


def without_coordinates(z0, covariance, fixed: list[int]) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """(z0, covariance, kept indices) with the ``fixed`` coordinates removed: what the
    other coordinates' marginal distribution is while those are held."""
    kept = [i for i in range(len(z0)) if i not in set(fixed)]
    covariance = np.asarray(covariance, float)
    return np.asarray(z0, float)[kept], covariance[np.ix_(kept, kept)], kept


# ----- the band ------------------------------------------------------------------------
@dataclass
class Band:
    """One indicator's prediction: ``value`` and its parts as standard uncertainties (the
    indicator's units).  ``data`` is None without a record; ``comparable`` (S) and
    ``measured`` (D) come with it."""
    value: float
    input: float = 0.0
    numerical: float = 0.0
    predictability: float = 0.0
    model_form: float = 0.0
    data: float | None = None
    comparable: float | None = None
    measured: float | None = None
    input_mean: float | None = None     # the input propagation's mean of f (its shift from value)
    input_interval: tuple | None = None  # Monte Carlo: the input draws' 2.5 and 97.5 % quantiles of f
    as_measured: tuple | None = None    # (S, u_D) as measured (the record's chain, else the rig's); in the band only with a record

    def parts(self) -> dict:
        return {name: getattr(self, name) for name in PARTS}

    @property
    def standard_uncertainty(self) -> float:
        return math.sqrt(sum((u or 0.0) ** 2 for u in self.parts().values()))

    @property
    def half_width(self) -> float:
        return INTERVAL_Z * self.standard_uncertainty

    @property
    def u_val(self) -> float:
        """V&V 20's validation uncertainty sqrt(u_num^2 + u_input^2 + u_D^2)."""
        return math.sqrt(self.numerical ** 2 + self.input ** 2 + (self.data or 0.0) ** 2)

    @property
    def error(self) -> float | None:
        """V&V 20's comparison error E = S - D (None without a record)."""
        if self.comparable is None or self.measured is None:
            return None
        return self.comparable - self.measured

    def to_json(self, unit: str) -> dict:
        out = {"value": self.value, "unit": unit, "low": self.value - self.half_width,
               "high": self.value + self.half_width, "half_width": self.half_width,
               "standard_uncertainty": self.standard_uncertainty, "parts": self.parts(), "u_val": self.u_val}
        if self.input_mean is not None:
            out["input_mean"] = self.input_mean
        if self.input_interval is not None:
            out["input_interval"] = list(self.input_interval)
        if self.as_measured is not None:
            out["as_measured"] = {"S": self.as_measured[0], "u_D": self.as_measured[1]}
        if self.data is not None:
            out.update({"S": self.comparable, "D": self.measured, "E": self.error,
                        # like with like: D against the prediction as it would be measured (S),
                        # within the band whose parts include the data's own u_D
                        "D_in_band": bool(abs(self.error) <= self.half_width)})
        return out
