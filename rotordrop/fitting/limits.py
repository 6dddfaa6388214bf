"""Detection limits: how large an effect that was not claimed could be and still be
unseen in this record (docs/diagnosis.md, "Detection limits").

"Not found" is only useful with a size: friction smaller than 0.004, windage smaller than
3e-5 N m s.  For each candidate the final model lacks, the residual's sensitivity to
each of its coordinates is measured by one simulation per coordinate, a step of one unit
from its off value (the typical value; a rig parameter x2.2), on top of the final model.
In that linearisation the fit of the candidate's coordinates has the covariance
cov = (J^T J)^-1 s^2 n / n_eff (as for the intervals, ``fitting.uncertainty``), and the
95 % bound on each coordinate is |z_hat - z_off| + 1.96 sigma, z_hat the linear
least-squares estimate.  A magnitude-angle pair bounds the magnitude with the larger
eigenvalue of its covariance.  The bound is linear: an effect whose residual grows faster
than its size near off (an AMB decay's shift grows as tau^2) is bounded more loosely than
the record would allow, never more tightly than the step it was measured at.
"""
from __future__ import annotations

import math

import numpy as np

from ..parameter_units import unit_suffix as _unit
from .coordinates import DEFAULT_RATIO as RIG_RANGE, LogCoordinate, PolarCoordinate, RigCoordinate
from .uncertainty import allowance_bias


def _probe(c, off) -> np.ndarray:
    """The probe steps of coordinate ``c`` from ``off`` (rows: one per coordinate entry)."""
    if isinstance(c, RigCoordinate):
        return np.array([[0.5]])
    if isinstance(c, LogCoordinate):
        return np.array([[0.0 - off[0]]])           # to the typical value
    return np.eye(c.size)


def detection_limits(model, candidates, evaluator, floor) -> dict:
    """{candidate: {parameter: 95 % bound}} for ``candidates`` (untimed, on top of
    ``model``) under ``floor``; a rig parameter's bound is the factor (x/÷) it may be off.
    The probe simulations of all candidates are submitted together."""
    base = evaluator.evaluate(model)
    if base.failed:
        return {}
    r0 = evaluator.objective(base, floor)
    count = floor.effective_count(base.residuals)
    inflation = max(1.0, float(np.mean(r0 ** 2))) * r0.size / count
    jobs = []
    for candidate in candidates:
        if candidate.physical_size == 0:
            continue
        off, i = candidate.off_z(), 0
        for c in candidate.coordinates:
            steps = _probe(c, off[i:i + c.size])
            points = []
            for step in steps:
                z = off.copy()
                z[i:i + c.size] += step
                points.append((step, evaluator.submit(candidate.model(z))))
            jobs.append((candidate, c, off[i:i + c.size], points))
            i += c.size
    out = {}
    for candidate, c, off, points in jobs:
        rows, steps = [], []
        for step, future in points:
            evaluation = future.result()
            if evaluation.failed:
                break
            rows.append(evaluator.objective(evaluation, floor) - r0)
            steps.append(step)
        if len(rows) != len(points):
            continue
        jacobian = np.array(rows).T @ np.linalg.pinv(np.array(steps)).T    # d r / d z, per entry
        out.setdefault(candidate.name, {}).update(_bounds(c, off, jacobian, r0, inflation, floor,
                                                                      evaluator.policy.interval_z))
    return out


def _bounds(c, off, jacobian, r0, inflation, floor, z95: float) -> dict:
    """The 95 % bound of coordinate ``c``: the linear estimate's distance from off plus z95
    (1.96) x its statistical and systematic (allowance-shaped, ``uncertainty.allowance_bias``)
    standard errors in quadrature, as an interval's half-width is made."""
    information = jacobian.T @ jacobian
    covariance = np.linalg.pinv(information) * inflation
    z_hat = -covariance @ jacobian.T @ r0 / inflation
    bias = allowance_bias(jacobian, floor)
    if isinstance(c, PolarCoordinate):
        spread = math.sqrt(max(np.linalg.eigvalsh(covariance)[-1], 0.0) + float(np.max(bias)) ** 2)
        magnitude = float(np.hypot(*z_hat) + z95 * spread)
        return {c.names[0]: min(magnitude * c.step, c.m.upper)}
    reach = float(abs(z_hat[0]) + z95 * math.sqrt(max(covariance[0, 0], 0.0) + float(bias[0]) ** 2))
    if isinstance(c, RigCoordinate):
        return {c.names[0]: float(c.ratio ** min(reach, 1.0))}     # the factor x/÷
    if isinstance(c, LogCoordinate):
        # linear in the value between off and the typical value, where the probe was
        off_value, span = c.values(off)[c.names[0]], max(abs(off[0]), 1e-12)
        return {c.names[0]: float(min(off_value + reach / span * (c.p.typical - off_value), c.p.upper))}
    lo, hi = c.bounds()[0]
    values = [c.values([float(np.clip(off[0] + side * reach, lo, hi))])[c.names[0]] for side in (-1.0, 1.0)]
    return {c.names[0]: float(max(abs(v - c.values(off)[c.names[0]]) for v in values))}


def limit_lines(limits: dict) -> list[str]:
    """The text lines: each unclaimed candidate's bound."""
    lines = []
    for name, bounds in limits.items():
        parts = [(f"x/÷ {v:.4g}" + (" (its whole range: this record does not constrain it)" if v >= RIG_RANGE else "")
                  if k == name else f"|{k}| < {v:.3g}" + _unit(name, k)) for k, v in bounds.items()]
        lines.append(f"not claimed, 95 % detection limit: {name}: {', '.join(parts)}")
    return lines


def at_least_fitted(limits: dict, ranked: list) -> dict:
    """``limits`` with each bound raised to the size its own fit reached, where that fit
    removed part of the excess (``Ranked.reduction`` > 0): a value the record prefers to
    the effect's absence lies inside any honest 95 % bound, and the linearised bound
    (``detection_limits``) is local to the off value, so it can fall short of it for a
    residual that is not linear in the size.  A rig parameter's bound is its factor."""
    out = {name: dict(bounds) for name, bounds in limits.items()}
    for r in ranked:
        if r.name not in out or r.reduction <= 0.0:
            continue
        fitted = r.parameters
        for key, bound in out[r.name].items():
            if key not in fitted:
                continue
            if key == r.name and r.kind == "parameter":
                nominal = r.candidate.coordinates[0].nominal
                size = max(fitted[key] / nominal, nominal / fitted[key])
            else:
                size = abs(fitted[key])
            out[r.name][key] = max(bound, float(size))
    return out
