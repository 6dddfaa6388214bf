"""How well a fit pins its parameters down: the Jacobian of the whitened residuals and
95 % intervals under the floor (docs/diagnosis.md, "Uncertainty").

    intervals = parameter_intervals(candidate, fit.z, evaluator, floor)
    intervals["contact_friction"]["mu"]      # [low, high]
"""
from __future__ import annotations

import numpy as np

from .coordinates import DIFF_STEP, Coordinate

INTERVAL_Z = 1.96            # 95 % two-sided, normal


def whitened_jacobian(candidate, evaluator, z, weights, h=None) -> np.ndarray:
    """Forward-difference Jacobian (n_residuals x size) in z of ``candidate``'s residuals
    whitened by ``weights``; the simulations of all columns are submitted together.
    ``h``: the steps (default DIFF_STEP, turned back inside at an upper bound)."""
    z = np.asarray(z, float)
    if h is None:
        _, hi = candidate.bounds()
        h = np.where(z + DIFF_STEP > hi, -DIFF_STEP, DIFF_STEP)
    points = [z] + [z + h[i] * np.eye(z.size)[i] for i in range(z.size)]
    futures = [evaluator.submit(candidate.model(p)) for p in points]
    rows = [evaluator.objective(f.result(), weights) for f in futures]
    return np.array([(rows[i + 1] - rows[0]) / h[i] for i in range(z.size)]).T


def parameter_intervals(candidate, z, evaluator, floor) -> dict:
    """95 % intervals of ``candidate``'s physical parameters at its fit ``z``.

    cov(z) = (J^T J)^-1 s^2 n / n_eff, J the Jacobian of the residuals whitened by
    ``floor``, s^2 = max(1, W^2) (the misfit left, where above the floor) and n / n_eff
    the correlation of neighbouring residuals (``Floor.effective_count``).  Each coordinate's
    interval is mapped through its own transform (asymmetric in log scale); a
    magnitude-angle pair goes through the delta method.  Returns {name: {parameter:
    [low, high]}}, one name per part of a joint candidate."""
    z = np.asarray(z, float)
    if candidate.size == 0:
        return {}
    jacobian = whitened_jacobian(candidate, evaluator, z, floor)
    whitened = evaluator.objective(evaluator.evaluate(candidate.model(z)), floor)
    count = floor.effective_count(whitened * np.sqrt(floor.variance))
    inflation = max(1.0, float(np.mean(whitened ** 2))) * whitened.size / count
    covariance = np.linalg.pinv(jacobian.T @ jacobian) * inflation
    sigma = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    out, i = {}, 0
    for part in (candidate.parts or [candidate]):
        values = {}
        for c in part.coordinates:
            block = slice(i, i + c.size)
            values.update(_coordinate_interval(c, z[block], covariance[block, block], sigma[block]))
            i += c.size
        out[part.name] = values
    return out


def _coordinate_interval(c: Coordinate, z, covariance, sigma) -> dict:
    if c.size == 1:
        lo, hi = c.bounds()[0]
        ends = [c.values([float(np.clip(z[0] + s * INTERVAL_Z * sigma[0], lo, hi))])[c.names[0]] for s in (-1, 1)]
        return {c.names[0]: [min(ends), max(ends)]}
    centre = c.values(list(z))
    derivative = np.zeros((c.size, c.size))
    for k in range(c.size):      # d(values)/dz numerically (the transforms are cheap)
        step = np.zeros(c.size)
        step[k] = 1e-6 * max(1.0, abs(z[k]))
        moved = c.values(list(z + step))
        derivative[:, k] = [(moved[name] - centre[name]) / step[k] for name in c.names]
    spread = np.sqrt(np.clip(np.diag(derivative @ covariance @ derivative.T), 0.0, None))
    return {name: [centre[name] - INTERVAL_Z * d, centre[name] + INTERVAL_Z * d] for name, d in zip(c.names, spread)}
