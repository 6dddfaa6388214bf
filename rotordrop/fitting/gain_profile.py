"""The channel gains profiled out of the metric itself (issue 28; docs/diagnosis.md,
"Channel gains: profiled in every comparison").

A probe reads g x with g near 1 (its scale factor, +-5 % on an eddy-current system).  The
gain is linear in the reading but the metric is not (features, window statistics), so
it is profiled by variable projection on the metric linearised in the gains: at a
reference simulation (the floor's model) each free channel's gain is stepped once by
re-measuring (no co-simulation), which gives the residuals' Jacobian J in the gains.
Every residual vector judged under that floor is then the one the best gains leave,

    dg = argmin |W (r + J dg)|^2 / c + |dg / s|^2,        r_profiled = r + J dg,

W the floor's whitening, s the data sheet's prior std (``gain_tolerance`` / 1.96) and c
the misfit's scale (``GainProfile.fit``): a penalised least squares, the prior as extra
residuals, solved in closed form for every residual vector at no extra simulation or
comparison.

Why the metric and not a regression of the fall (0.7.0): on the fall a gain is confounded
with whatever physics moves the journal there.  With a side load the model misses (D07:
Fx -11.9 N for -15 N) the x readings are 24 um off-centre during the whole fall, and a
regression of record - simulation on the simulation read the missing load as an x gain of
1.24, nine prior widths away, and the whole metric, under residuals counted as
independent floor-level noise, asks for the same 1.24: the data overrule the prior
because a wrong model's misfit is read as evidence.  Counted as what it is (a misfit of
W floor units, correlated over n / n_eff residuals: c = max(1, W^2) n / n_eff, the
inflation a parameter's interval gets), it holds the x gains at 1.06-1.10 there, and the
landscape the fits walk is the known gains' again (the joint fit stopped at 5 floor
units with the fall's gains).  At the truth c ~ 74 and the gains come out at 1.000.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..chain.zeros import NOT_CONSTRAINED
from ..confidence import INTERVAL_Z


ROUNDS = 8          # fixed-point rounds of the gains and the misfit's scale (converged to 1e-4 in 3-5 on D07)


@dataclass(frozen=True)
class GainProfile:
    """The free channels' gains and their linearised effect on a residual vector:
    ``jacobian`` (residuals x channels, metric units per unit gain, at the reference
    simulation read through unit gains of the chain), fitted under the whitening
    ``variance`` (the floor's) and the prior std ``prior_sd`` (1, per channel alike).
    ``count(whitened)``: the effective number of independent pieces in a whitened
    residual vector (``Floor.effective_count`` without the profile)."""
    channels: tuple
    jacobian: np.ndarray
    variance: np.ndarray
    prior_sd: float
    count: object = None

    @property
    def size(self) -> int:
        return int(self.jacobian.shape[0])

    def whitened_jacobian(self) -> np.ndarray:
        return self.jacobian / np.sqrt(self.variance)[:, None]

    def _inflation(self, left: np.ndarray) -> float:
        """The factor by which what ``left`` (whitened) says of the gains counts less than
        independent floor-level residuals would: its misfit where above the floor, and
        its correlation (n over the effective count), as a parameter's interval is
        inflated (``uncertainty.parameter_intervals``)."""
        correlated = left.size / max(float(self.count(left)), 1.0) if self.count is not None else 1.0
        return max(1.0, float(np.mean(left ** 2))) * correlated

    def fit(self, residuals: np.ndarray) -> tuple[np.ndarray, float]:
        """(dg, the inflation) for ``residuals``: the gains (gain - 1 per channel) and the
        noise scale found together, the maximum a posteriori of a Gaussian whose variance
        is the floor's times the inflation, estimated from what the gains leave (a fixed
        point from the prior's mean).  A model the record rejects leaves a misfit that
        says little of the gains, so the prior holds them and a gain never stands in for
        missing physics; once the model explains the record, the data set them."""
        w = np.asarray(residuals, float) / np.sqrt(self.variance)
        j = self.whitened_jacobian()
        prior = np.eye(len(self.channels)) / self.prior_sd ** 2
        dg, inflation = np.zeros(len(self.channels)), self._inflation(w)
        for _ in range(ROUNDS):
            moved = -np.linalg.solve(j.T @ j / inflation + prior, j.T @ w / inflation)
            inflation = self._inflation(w + j @ moved)
            done = np.max(np.abs(moved - dg)) < 1e-4 * self.prior_sd
            dg = moved
            if done:
                break
        return dg, inflation

    def step(self, residuals: np.ndarray) -> np.ndarray:
        """dg (gain - 1 per channel) that the residual vector ``residuals`` asks for (``fit``)."""
        return self.fit(residuals)[0]

    def profiled(self, residuals: np.ndarray) -> np.ndarray:
        """``residuals`` with the best gains' linearised effect taken out (same units)."""
        residuals = np.asarray(residuals, float)
        if residuals.size != self.size:
            return residuals
        return residuals + self.jacobian @ self.step(residuals)

    def covariance(self, residuals: np.ndarray) -> np.ndarray:
        """The gains' posterior covariance under ``fit``'s inflation."""
        _, inflation = self.fit(residuals)
        j = self.whitened_jacobian()
        return np.linalg.inv(j.T @ j / inflation + np.eye(len(self.channels)) / self.prior_sd ** 2)

    def report(self, residuals: np.ndarray, given: dict | None = None) -> dict:
        """The JSON's ``measurement_chain.gains``: per channel the gain with its 95 %
        interval, ``not_constrained`` where the interval is NOT_CONSTRAINED of the prior's
        or wider (never a value the prior alone gives), ``significant`` where it excludes 1,
        ``at_prior_edge`` where the value lies beyond the prior's 95 % half-width."""
        dg = self.step(residuals)
        covariance = self.covariance(residuals)
        prior_95 = INTERVAL_Z * self.prior_sd
        values, intervals, significant, loose, edge = {}, {}, {}, [], []
        for k, c in enumerate(self.channels):
            g, half = 1.0 + float(dg[k]), INTERVAL_Z * math.sqrt(max(float(covariance[k, k]), 0.0))
            if half >= NOT_CONSTRAINED * prior_95:
                values[c] = intervals[c] = None
                loose.append(c)
                continue
            values[c], intervals[c] = g, [g - half, g + half]
            if not g - half <= 1.0 <= g + half:
                significant[c] = g
            if abs(g - 1.0) > prior_95:
                edge.append(c)
        return {"values": values, "intervals": intervals, "not_constrained": loose, "given": dict(given or {}),
                "significant": significant, "prior_95": prior_95, "profiled": True, "at_prior_edge": edge}


def stacked_profile(floors: list) -> GainProfile | None:
    """Several drops' profiles side by side (a campaign's stacked floor, ``floors`` in its
    order): each drop's gains are its own (a block-diagonal Jacobian; a drop without a
    profile has rows and no columns); None when no drop has one."""
    profiles = [getattr(f, "gains", None) for f in floors]
    if not any(p is not None for p in profiles):
        return None
    sizes = [f.variance.size for f in floors]
    columns = sum(len(p.channels) for p in profiles if p is not None)
    jacobian = np.zeros((sum(sizes), columns))
    row = col = 0
    channels = []
    for k, (p, size) in enumerate(zip(profiles, sizes)):
        if p is not None:
            jacobian[row:row + size, col:col + len(p.channels)] = p.jacobian
            channels += [f"{c}[{k}]" for c in p.channels]
            col += len(p.channels)
        row += size
    prior_sd = next(p.prior_sd for p in profiles if p is not None)
    variance = np.concatenate([np.asarray(f.variance, float) for f in floors])
    return GainProfile(tuple(channels), jacobian, variance, prior_sd, _stacked_count(floors))


def _stacked_count(floors: list):
    """The effective count of a whitened stacked vector: the drops' counts added."""
    def count(whitened):
        total, start = 0.0, 0
        for f in floors:
            size = f.variance.size
            total += f.unprofiled_count(whitened[start:start + size])
            start += size
        return total
    return count


def measured_profile(evaluator, model, floor) -> GainProfile | None:
    """The profile of the gains the rig and the record leave open (``chain.zeros.ZeroPriors``
    ``gain_channels``, under its ``gain`` tolerance) at ``model``'s kept simulation: one
    re-measuring per channel, the gain stepped by the policy's ``gain_step``; None when no
    gain is open or the model cannot simulate the record."""
    priors = evaluator.gain_priors
    channels = priors.gain_channels
    if not channels or evaluator.result_of(model) is None:
        return None
    base_gains = {**{c: 1.0 for c in ("x_A", "y_A", "x_B", "y_B")}, **dict(evaluator.chain.gains)}
    step = evaluator.policy.gain_step
    base = evaluator.remeasured(model, base_gains).residuals
    columns = [(evaluator.remeasured(model, {**base_gains, c: base_gains[c] + step}).residuals - base) / step
               for c in channels]
    return GainProfile(tuple(channels), np.array(columns).T, np.asarray(floor.variance, float),
                       priors.gain / INTERVAL_Z, floor.unprofiled_count)
