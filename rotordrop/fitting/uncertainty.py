"""How well a fit pins its parameters down: the Jacobian of the whitened residuals and
95 % intervals under the floor (docs/diagnosis.md, "Uncertainty").

    intervals = parameter_intervals(candidate, fit.z, evaluator, floor)
    intervals["contact_friction"]["mu"]      # [low, high]
"""
from __future__ import annotations

import numpy as np

from .coordinates import Coordinate


def whitened_jacobian(candidate, evaluator, z, weights, h=None) -> np.ndarray:
    """Forward-difference Jacobian (n_residuals x size) in z of ``candidate``'s residuals
    whitened by ``weights``; the simulations of all columns are submitted together.
    ``h``: the steps (default the policy's ``diff_step``, turned back inside at an upper
    bound)."""
    z = np.asarray(z, float)
    if h is None:
        _, hi = candidate.bounds()
        step = evaluator.policy.diff_step
        h = np.where(z + step > hi, -step, step)
    points = [z] + [z + h[i] * np.eye(z.size)[i] for i in range(z.size)]
    futures = [evaluator.submit(candidate.model(p)) for p in points]
    rows = [evaluator.objective(f.result(), weights) for f in futures]
    return np.array([(rows[i + 1] - rows[0]) / h[i] for i in range(z.size)]).T


def parameter_intervals(candidate, z, evaluator, floor, profile: bool = True) -> dict:
    """95 % intervals of ``candidate``'s physical parameters at its fit ``z``
    (``parameter_uncertainty``'s first half)."""
    return parameter_uncertainty(candidate, z, evaluator, floor, profile)[0]


def parameter_uncertainty(candidate, z, evaluator, floor, profile: bool = True) -> tuple[dict, np.ndarray]:
    """95 % intervals of ``candidate``'s physical parameters at its fit ``z``, and the
    covariance of z they stand for (the statistical covariance's correlations, scaled so
    that 1.96 sqrt(diagonal) is each coordinate's wider half-width: what a prediction
    propagates).

    cov(z) = (J^T J)^-1 s^2 n / n_eff, J the Jacobian of the residuals whitened by
    ``floor``, s^2 = max(1, W^2) (the misfit left, where above the floor) and n / n_eff
    the correlation of neighbouring residuals (``Floor.effective_count``).  With
    ``profile``, each end is then checked on the objective itself (``profile_widths``)
    and moved out where the objective rises less than the Jacobian predicts.  The
    systematic part, the fit's shift under a model-form discrepancy of the allowance's
    size (``allowance_bias``), is added in quadrature.  Each
    coordinate's interval is mapped through its own transform (asymmetric in log scale); a
    magnitude-angle pair goes through the delta method.  Returns {name: {parameter:
    [low, high]}}, one name per part of a joint candidate, and "t_fail_offset" (s) for a
    timed one."""
    z, z95 = np.asarray(z, float), evaluator.policy.interval_z
    if candidate.size == 0:
        return {}, np.zeros((0, 0))
    jacobian = whitened_jacobian(candidate, evaluator, z, floor)
    whitened = evaluator.objective(evaluator.evaluate(candidate.model(z)), floor)
    count = floor.effective_count(whitened * np.sqrt(floor.variance))
    inflation = max(1.0, float(np.mean(whitened ** 2))) * whitened.size / count
    covariance = np.linalg.pinv(jacobian.T @ jacobian) * inflation
    sigma = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    widths = np.stack([z95 * sigma, z95 * sigma])          # (low side, high side)
    if profile:
        widths = profile_widths(candidate, z, evaluator, floor, covariance, inflation, float(np.sum(whitened ** 2)))
    widths = np.sqrt(widths ** 2 + (z95 * allowance_bias(jacobian, floor)) ** 2)
    out, i = {}, 0
    for name, coordinates in candidate.groups():
        values = {}
        for c in coordinates:
            block = slice(i, i + c.size)
            values.update(_coordinate_interval(c, z[block], covariance[block, block], widths[:, block], z95))
            i += c.size
        out[name] = values
    scale = np.ones_like(sigma)
    scale[sigma > 0] = np.max(widths, axis=0)[sigma > 0] / (z95 * sigma[sigma > 0])
    return out, covariance * np.outer(scale, scale)


def allowance_bias(jacobian: np.ndarray, floor) -> np.ndarray:
    """Per coordinate, the shift of the fit (in z) that a model-form discrepancy of one
    allowance std per residual causes when it is shaped like that coordinate's own
    signature: sum_i |((J^T J)^-1 J^T)_ki| a_i, a_i the allowance's std in floor units.

    The allowance (``Floor.allowance``) is what a second implementation of the same
    physics may leave anywhere in the residual, with either sign; where it happens to look
    like a parameter's signature (a static shift like a side load's, a slow drift like
    friction's) it moves the fit instead of staying in the residual, and no amount of
    data averages it away.  This is the systematic part of the interval (one std), added
    in quadrature to the statistical part."""
    whitened_allowance = np.sqrt(floor.allowance / floor.variance)
    gain = np.linalg.pinv(jacobian.T @ jacobian) @ jacobian.T
    return np.abs(gain) @ whitened_allowance


def profile_widths(candidate, z, evaluator, floor, covariance, inflation, objective_at_fit) -> np.ndarray:
    """Per coordinate and side (rows: low, high), the interval's half-width in z, checked
    on the objective: the end is where the objective S = sum of whitened squares has risen
    by chi2_1(95 %) = 3.84 in units of ``inflation`` (the likelihood-ratio interval under
    the inflated noise model).

    The path is the linearised profile, z + t cov[:, k] / sigma_k, which moves the other
    coordinates to their conditional optimum; along it a linear model rises by exactly t^2,
    so the Jacobian's end is t = 1.96.  Where the measured rise is smaller (the Jacobian,
    taken with small steps, is steeper than the objective over the interval's span: the
    drop's late motion makes the residual jitter at small scales; or the fit is not
    linear there), the end moves out by a secant step in t^2, up to the policy's ``profile_rounds``
    measurements per end (their simulations submitted together; the step after the last
    measurement is taken without another).  The Jacobian's width is
    the least an end gets: a rise larger than predicted does not shrink it."""
    policy = evaluator.policy
    z95, growth = policy.interval_z, policy.profile_growth
    sigma = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    lo, hi = candidate.bounds()
    target = z95 ** 2
    t = np.full((2, z.size), z95)
    open_ends = [(side, k) for side in (0, 1) for k in range(z.size) if sigma[k] > 0]
    for _ in range(policy.profile_rounds):
        if not open_ends:
            break
        points = {}
        for side, k in open_ends:
            direction = covariance[:, k] / sigma[k] * (1.0 if side else -1.0)
            points[(side, k)] = np.clip(z + t[side, k] * direction, lo, hi)
        futures = {end: evaluator.submit(candidate.model(p)) for end, p in points.items()}
        still_open = []
        for (side, k), future in futures.items():
            evaluation = future.result()
            if evaluation.failed is not None:
                continue
            rise = (float(np.sum(evaluator.objective(evaluation, floor) ** 2)) - objective_at_fit) / inflation
            at_bound = abs(points[(side, k)][k] - (hi[k] if side else lo[k])) < 1e-12
            if rise >= target or at_bound:
                continue
            # S rises as t^2 near a minimum: the secant end, at most ``growth`` x further
            grow = growth if rise <= target / growth ** 2 else np.sqrt(target / rise)
            t[side, k] *= grow
            still_open.append((side, k))
        open_ends = still_open
    return t * sigma


def _coordinate_interval(c: Coordinate, z, covariance, widths, z95: float) -> dict:
    """``widths``: (2, size) half-widths in z, low side then high side; ``z95``: the
    interval's normal quantile."""
    if c.size == 1:
        lo, hi = c.bounds()[0]
        ends = [c.values([float(np.clip(z[0] + w, lo, hi))])[c.names[0]] for w in (-widths[0, 0], widths[1, 0])]
        return {c.names[0]: [min(ends), max(ends)]}
    # the pair's covariance scaled to the wider side's half-width of each coordinate
    sigma = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    known = sigma > 0
    scale = np.ones_like(sigma)
    scale[known] = np.max(widths, axis=0)[known] / (z95 * sigma[known])
    covariance = covariance * np.outer(scale, scale)
    centre = c.values(list(z))
    spread = value_spread(c, z, covariance)
    return {name: [centre[name] - z95 * spread[name], centre[name] + z95 * spread[name]] for name in c.names}


def value_spread(c: Coordinate, z, covariance) -> dict:
    """The standard deviation of each of ``c``'s physical values at ``z`` under the
    covariance of its coordinates (the delta method: d(values)/dz numerically, the
    transforms are cheap)."""
    z = np.asarray(z, float)
    centre = c.values(list(z))
    derivative = np.zeros((c.size, c.size))
    for k in range(c.size):
        step = np.zeros(c.size)
        step[k] = 1e-6 * max(1.0, abs(z[k]))
        moved = c.values(list(z + step))
        derivative[:, k] = [(moved[name] - centre[name]) / step[k] for name in c.names]
    spread = np.sqrt(np.clip(np.diag(derivative @ covariance @ derivative.T), 0.0, None))
    return dict(zip(c.names, (float(d) for d in spread)))
