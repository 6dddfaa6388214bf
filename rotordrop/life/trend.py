"""Trends against drop number (docs/life.md, "Trends"): plain arithmetic, no simulation.

- ``weighted_line``: y_i = a + b n_i with known standard errors s_i (weighted least
  squares); the slope's 95 % interval b +- 1.96 / sqrt(S_nn), S_nn = sum w_i (n_i - n_w)^2,
  and the line's own chi-square (N - 2 degrees of freedom): whether one slope fits;
- ``change_point``: where one slope does not fit (P(chi^2_{N-2} >= chi^2) < ALPHA), the
  broken line a + b n + c max(0, n - n_k) at the best knot n_k (the drops inside), and
  the chi-square difference of the line against it (1 degree of freedom; the knot is
  searched, so it is reported, never used to forecast);
- ``joint_trend``: the generalised least squares of P parameters over N drops with each
  drop's full P x P covariance C_i, each parameter drifting (a + b n) or held (a): the
  forecast's parameters and their covariance at any drop number;
- ``indicator_trend``: an indicator measured per drop, whose own error is not known: the
  ordinary least-squares slope with its Student-t 95 % interval.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from ..confidence import INTERVAL_Z

ALPHA = 0.01               # a 1 % chance of a false flag (the consistency check's)


@dataclass
class Line:
    intercept: float
    slope: float
    covariance: np.ndarray      # of (intercept, slope)
    chi2: float
    dof: int

    @property
    def slope_std(self) -> float:
        return math.sqrt(max(self.covariance[1, 1], 0.0))

    @property
    def slope_interval(self) -> list[float]:
        return [self.slope - INTERVAL_Z * self.slope_std, self.slope + INTERVAL_Z * self.slope_std]

    @property
    def p_value(self) -> float | None:
        return float(stats.chi2.sf(self.chi2, self.dof)) if self.dof > 0 else None

    @property
    def fits(self) -> bool:
        """One slope fits the drops (not rejected at ALPHA)."""
        return self.p_value is None or self.p_value >= ALPHA

    def at(self, n) -> tuple[np.ndarray, np.ndarray]:
        """(value, standard error) of the line at drop number(s) ``n``."""
        n = np.asarray(n, float)
        value = self.intercept + self.slope * n
        var = self.covariance[0, 0] + 2 * n * self.covariance[0, 1] + n ** 2 * self.covariance[1, 1]
        return value, np.sqrt(np.maximum(var, 0.0))

    def to_json(self, unit: str = "") -> dict:
        return {"slope": self.slope, "slope_interval": self.slope_interval, "slope_std": self.slope_std,
                "intercept": self.intercept, "unit": f"{unit} per drop".strip(), "chi2": self.chi2,
                "dof": self.dof, "p_value": self.p_value, "one_slope_fits": self.fits,
                "significant": bool(self.slope_interval[0] > 0 or self.slope_interval[1] < 0)}


def _wls(design: np.ndarray, y: np.ndarray, sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """(coefficients, their covariance, chi-square) of y = design @ beta, errors sigma."""
    w = 1.0 / sigma ** 2
    normal = design.T @ (design * w[:, None])
    covariance = np.linalg.pinv(normal)
    beta = covariance @ (design.T @ (w * y))
    chi2 = float(np.sum(w * (y - design @ beta) ** 2))
    return beta, covariance, chi2


def weighted_line(n, y, sigma) -> Line:
    """The weighted least-squares line of ``y`` (standard errors ``sigma``) against ``n``."""
    n, y, sigma = (np.asarray(v, float) for v in (n, y, sigma))
    design = np.column_stack([np.ones_like(n), n])
    beta, covariance, chi2 = _wls(design, y, sigma)
    return Line(float(beta[0]), float(beta[1]), covariance, chi2, int(len(n) - 2))


def change_point(n, y, sigma) -> dict | None:
    """The broken line's best knot, its slopes before and after, and the chi-square
    difference against one line with its p-value (None with fewer than 4 drops)."""
    n, y, sigma = (np.asarray(v, float) for v in (n, y, sigma))
    if len(n) < 4:
        return None
    line = weighted_line(n, y, sigma)
    best = None
    for knot in n[1:-1]:
        design = np.column_stack([np.ones_like(n), n, np.maximum(0.0, n - knot)])
        beta, covariance, chi2 = _wls(design, y, sigma)
        if best is None or chi2 < best[2]:
            best = (float(knot), beta, chi2, covariance)
    knot, beta, chi2, covariance = best
    drop = max(line.chi2 - chi2, 0.0)
    after_std = math.sqrt(max(covariance[1, 1] + 2 * covariance[1, 2] + covariance[2, 2], 0.0))
    return {"after_drop": knot, "slope_before": float(beta[1]), "slope_after": float(beta[1] + beta[2]),
            "slope_after_interval": [float(beta[1] + beta[2] - INTERVAL_Z * after_std),
                                     float(beta[1] + beta[2] + INTERVAL_Z * after_std)],
            "chi2": chi2, "chi2_drop": drop, "p_value": float(stats.chi2.sf(drop, 1))}


@dataclass
class JointTrend:
    """P parameters' trends: beta (per parameter its intercept, then its slope if it
    drifts), its covariance, and which drift."""
    names: list
    drifting: list             # bool per parameter
    beta: np.ndarray
    covariance: np.ndarray
    chi2: float
    dof: int

    def design(self, n: float) -> np.ndarray:
        """The P x K matrix mapping beta to the parameters at drop number ``n``."""
        k, out = 0, np.zeros((len(self.names), len(self.beta)))
        for p, drifts in enumerate(self.drifting):
            out[p, k] = 1.0
            if drifts:
                out[p, k + 1] = n
            k += 2 if drifts else 1
        return out

    def at(self, n: float) -> tuple[np.ndarray, np.ndarray]:
        """(parameters, their P x P covariance) at drop number ``n``."""
        x = self.design(n)
        return x @ self.beta, x @ self.covariance @ x.T


def joint_trend(names: list, drifting: list, numbers, values, covariances) -> JointTrend:
    """The generalised least squares of every drop's parameter vector (``values`` N x P,
    ``covariances`` N x P x P) on the trend's design (module doc)."""
    values, covariances = np.asarray(values, float), np.asarray(covariances, float)
    shell = JointTrend(list(names), list(drifting), np.zeros(sum(2 if d else 1 for d in drifting)), None, 0.0, 0)
    normal, rhs, inverses = 0.0, 0.0, []
    for n, v, c in zip(numbers, values, covariances):
        x = shell.design(float(n))
        inverse = np.linalg.pinv(c)
        inverses.append(inverse)
        normal = normal + x.T @ inverse @ x
        rhs = rhs + x.T @ inverse @ v
    covariance = np.linalg.pinv(normal)
    beta = covariance @ rhs
    chi2 = sum(float((v - shell.design(float(n)) @ beta) @ inv @ (v - shell.design(float(n)) @ beta))
               for n, v, inv in zip(numbers, values, inverses))
    return JointTrend(shell.names, shell.drifting, beta, covariance, chi2, int(values.size - beta.size))


def indicator_trend(n, y) -> dict | None:
    """Ordinary least squares of a measured indicator against drop number, with the
    slope's Student-t 95 % interval (None with fewer than 3 drops)."""
    n, y = np.asarray(n, float), np.asarray(y, float)
    if len(n) < 3 or np.ptp(n) == 0:
        return None
    fit = stats.linregress(n, y)
    half = float(stats.t.ppf(0.975, len(n) - 2) * fit.stderr)
    return {"slope": float(fit.slope), "slope_interval": [float(fit.slope - half), float(fit.slope + half)],
            "intercept": float(fit.intercept), "significant": bool(abs(fit.slope) > half)}
