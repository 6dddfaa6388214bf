"""The measurement chain's channel gains profiled out of the metric itself (issue 28;
docs/diagnosis.md, "Channel gains: profiled out of the metric").

A probe reads g x with g near 1 (its scale factor, +-5 % on an eddy-current system).  The
gain is linear in the reading but the metric is not (features, window statistics), so it
is profiled by variable projection on the metric linearised in the gains: at a reference
simulation (the floor's model) each free channel's gain is stepped once by re-measuring
(no co-simulation, ``measured_profile``), which gives the residuals' Jacobian J in the
gains.  Every residual vector judged under that floor is then the one the best gains
leave,

    dg = argmin |W (r + J dg)|^2 / c + |dg / s|^2,        r_profiled = r + J dg,

W the floor's whitening, s the data sheet's prior std (``gain_tolerance`` / 1.96) and c
the misfit's scale (``ChainProfile.fit``): a penalised least squares, the prior as extra
residuals, solved in closed form for every residual vector at no extra simulation or
comparison.

Why the metric and not a regression on the fall (0.7.0): on the fall a gain is confounded
with whatever physics moves the journal there.  With a side load the model misses (D07:
Fx -11.9 N for -15 N) the x readings are 24 um off-centre during the whole fall, and a
regression of record - simulation on the simulation read the missing load as an x gain of
1.24, nine prior widths away; the whole metric, its residuals counted as independent
floor-level noise, asks for the same 1.24: the data overrule the prior because a wrong
model's misfit is read as evidence.  Counted as what it is (a misfit of W floor units
correlated over n / n_eff residuals: c = max(1, W^2) n / n_eff, the inflation a
parameter's interval gets), it holds the x gains at 1.06-1.10 there, and the landscape
the fits walk is the known gains' again (the joint fit had stopped at 5 floor units).  At
the truth c ~ 74 and the gains come out at 1.000.  The zeros and drifts stay the
comparison's (``chain.zeros``, on the fall): profiled out of the metric, a zero with a
bearing offset took a missing side load's static shift (docs/records.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..chain.zeros import NOT_CONSTRAINED
from ..confidence import INTERVAL_Z
from ..planes import POSITION_COLUMNS

ROUNDS = 8          # fixed-point rounds of the nuisances and the misfit's scale (converged to 1e-4 in 3-5 on D07)


@dataclass(frozen=True)
class ChainProfile:
    """The free gains (``channels``: the position channel of each column) and their linearised effect
    on a residual vector: ``jacobian`` (residuals x gains, metric units per unit gain, at
    the reference simulation read through the chain as it is), fitted under the whitening
    ``variance`` (the floor's) and the prior stds ``prior_sds`` (per column).  ``count(whitened)``: the effective number of
    independent pieces of a whitened residual vector (``Floor.unprofiled_count``)."""
    channels: tuple
    jacobian: np.ndarray
    variance: np.ndarray
    prior_sds: np.ndarray
    count: object = None

    @property
    def size(self) -> int:
        return int(self.jacobian.shape[0])

    def whitened_jacobian(self) -> np.ndarray:
        """J in whitened residuals per prior std of each nuisance (the scale all fits see)."""
        return self.jacobian / np.sqrt(self.variance)[:, None] * self.prior_sds[None, :]

    def _inflation(self, left: np.ndarray) -> float:
        """The factor by which what ``left`` (whitened) says of the nuisances counts less
        than independent floor-level residuals would: its misfit where above the floor,
        and its correlation (n over the effective count), as a parameter's interval is
        inflated (``uncertainty.parameter_intervals``)."""
        correlated = left.size / max(float(self.count(left)), 1.0) if self.count is not None else 1.0
        return max(1.0, float(np.mean(left ** 2))) * correlated

    def fit(self, residuals: np.ndarray) -> tuple[np.ndarray, float]:
        """(dq in units of the prior stds, the inflation c) for ``residuals``: the
        nuisances and the noise scale found together, the maximum a posteriori of a
        Gaussian whose variance is the floor's times c, c estimated from what they leave
        (a fixed point from the prior's mean).  A model the record rejects leaves a misfit
        that says little of the chain, so the prior holds it and a gain never
        stands in for missing physics; once the model explains the record, the data set it."""
        w = np.asarray(residuals, float) / np.sqrt(self.variance)
        j = self.whitened_jacobian()
        unit = np.eye(len(self.channels))
        du, inflation = np.zeros(len(self.channels)), self._inflation(w)
        for _ in range(ROUNDS):
            moved = -np.linalg.solve(j.T @ j / inflation + unit, j.T @ w / inflation)
            inflation = self._inflation(w + j @ moved)
            done = np.max(np.abs(moved - du)) < 1e-4
            du = moved
            if done:
                break
        return du, inflation

    def step(self, residuals: np.ndarray) -> np.ndarray:
        """q (gain - 1 per column) that ``residuals`` asks for (``fit``)."""
        return self.fit(residuals)[0] * self.prior_sds

    def profiled(self, residuals: np.ndarray) -> np.ndarray:
        """``residuals`` with the best nuisances' effect taken out (same units)."""
        residuals = np.asarray(residuals, float)
        if residuals.size != self.size:
            return residuals
        return residuals + self.jacobian @ self.step(residuals)

    def covariance(self, residuals: np.ndarray) -> np.ndarray:
        """The nuisances' posterior covariance (units of dq) under ``fit``'s inflation."""
        return self._covariance(self.fit(residuals)[1])

    def _covariance(self, inflation: float) -> np.ndarray:
        j = self.whitened_jacobian()
        unit = np.linalg.inv(j.T @ j / inflation + np.eye(len(self.channels)))
        return unit * np.outer(self.prior_sds, self.prior_sds)

    def report(self, residuals: np.ndarray, given: dict | None = None) -> dict | None:
        """The JSON's ``measurement_chain.gains`` (None without profiled gains): per
        channel the gain with its 95 % interval, ``not_constrained`` where the interval is
        NOT_CONSTRAINED of the prior's or wider (never a value the prior alone gives),
        ``significant`` where it excludes 1, ``at_prior_edge`` beyond the prior's 95 %
        half-width."""
        if not self.channels:
            return None
        units, inflation = self.fit(residuals)          # once: the gains and their covariance share it
        dq, covariance = units * self.prior_sds, self._covariance(inflation)
        prior_95 = INTERVAL_Z * float(self.prior_sds[0])
        values, intervals, significant, loose, edge = {}, {}, {}, [], []
        for k, c in enumerate(self.channels):
            g, half = 1.0 + float(dq[k]), INTERVAL_Z * math.sqrt(max(float(covariance[k, k]), 0.0))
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


def stacked_profile(floors: list) -> ChainProfile | None:
    """Several drops' profiles side by side (a campaign's stacked floor, ``floors`` in its
    order): each drop's nuisances are its own (a block-diagonal Jacobian; a drop without a
    profile has rows and no columns); None when no drop has one."""
    profiles = [getattr(f, "profile", None) for f in floors]
    if not any(p is not None for p in profiles):
        return None
    sizes = [f.variance.size for f in floors]
    jacobian = np.zeros((sum(sizes), sum(len(p.channels) for p in profiles if p is not None)))
    row = col = 0
    channels, sds = [], []
    for k, (p, size) in enumerate(zip(profiles, sizes)):
        if p is not None:
            jacobian[row:row + size, col:col + len(p.channels)] = p.jacobian
            channels += [f"{c}[{k}]" for c in p.channels]
            sds += list(p.prior_sds)
            col += len(p.channels)
        row += size
    variance = np.concatenate([np.asarray(f.variance, float) for f in floors])
    return ChainProfile(tuple(channels), jacobian, variance, np.array(sds), _stacked_count(floors))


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


def measured_profile(evaluator, model, floor) -> ChainProfile | None:
    """The profile of the gains the rig and the record leave open (``chain.zeros.ZeroPriors``
    ``gain_channels``, under its ``gain`` tolerance) at ``model``'s kept simulation, a
    column per gain by re-measuring it through the gain stepped by +-GAIN_SECANT of its
    prior (the central secant over the gains' middle range: on a side-load drop read
    through a y gain of 0.957, a 0.2 % forward step found it at 0.981 and left 2.58 floor
    units, the secant finds 0.957 [0.952, 0.962]), always at the chain as it is (a profile linearised at one model's own
    best nuisances carries that model's answer into every other's judged under its
    floor); None when no gain is open or the model cannot simulate the record."""
    priors = evaluator.chain_priors
    names = list(priors.gain_channels)
    if not names or evaluator.result_of(model) is None:
        return None
    step = GAIN_SECANT * priors.gain
    columns = [(_reread(evaluator, model, names, step * np.eye(len(names))[k])
                - _reread(evaluator, model, names, -step * np.eye(len(names))[k])) / (2.0 * step)
               for k in range(len(names))]
    return ChainProfile(tuple(names), np.array(columns).T, np.asarray(floor.variance, float),
                        np.full(len(names), priors.gain_sd), floor.unprofiled_count)


GAIN_SECANT = 0.5    # of the gain's prior 95 % half-width: the central secant's half-span, the gains' middle range


def _gains(evaluator, names, q) -> dict:
    gains = {**{c: 1.0 for c in POSITION_COLUMNS}, **dict(evaluator.chain.gains)}
    for c, value in zip(names, q):
        gains[c] += float(value)
    return gains


def _reread(evaluator, model, names, q) -> np.ndarray:
    """``model``'s residuals with the gains at 1 + ``q`` of the chain's (a re-measuring)."""
    return evaluator.remeasured(model, _gains(evaluator, names, q)).residuals
