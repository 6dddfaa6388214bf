"""A gain per position channel, measured where the rig and the record do not give it
(docs/diagnosis.md, "Channel gains").

A probe reads g x with g near 1: its calibration factor, off by a few per cent on a rig in
service.  The gain is a measurement effect: the kept simulation of a model is re-measured
through the chain with gains g (``Evaluator.remeasured``: no co-simulation) and the gains
are fitted by Gauss-Newton on the residuals whitened by the floor.  What makes it
identifiable is the clearance-limited orbit: in contact the journal rides the clearance
circle of the rig, so a gain on one channel reads as an ellipse that no physics of the
catalog draws; before the failure the rotor sits near the centre and a gain changes almost
nothing.

A gain is never physics: it is reported under ``measurement_chain`` (never a reason for a
verdict), and it is taken into the chain of the comparisons only where its 95 % interval
excludes 1 (``GainFit.significant``), so on a record without gains nothing changes.

    found = fit_gains(evaluator, model, floor)
    found.values["x_A"], found.intervals["x_A"]          # 1.03, [1.027, 1.033]
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..chain.zeros import NOT_CONSTRAINED
from ..confidence import INTERVAL_Z
from ..records.drop_record import POSITION_COLUMNS
from .chain_profile import measured_profile
from .policy import DEFAULT_POLICY
from .uncertainty import allowance_bias, value_spread, whitened_jacobian


@dataclass
class GainFit:
    """Gains fitted per position channel: ``values`` (all four channels; a given one as
    given), 95 % ``intervals`` of the fitted ones, ``given`` (channel -> the rig's or the
    record's gain, not fitted) and the whitened error before and after (floor units)."""
    values: dict
    intervals: dict
    given: dict = field(default_factory=dict)
    whitened_before: float = float("nan")
    whitened_after: float = float("nan")
    unconstrained: tuple = ()   # fitted channels the record does not constrain (see ``constrained``)

    def significant(self) -> dict:
        """The fitted gains whose interval excludes 1: what the record shows (never one
        it does not constrain)."""
        return {c: self.values[c] for c, (lo, hi) in self.intervals.items()
                if not lo <= 1.0 <= hi and c not in self.unconstrained}

    def as_dict(self) -> dict:
        """The JSON: an unconstrained channel's value and interval are null (never a
        number at a bound of the plausible range), and it is listed under
        ``not_constrained``."""
        def shown(c, v):
            return None if c in self.unconstrained else v
        return {"values": {c: shown(c, v) for c, v in self.values.items()},
                "intervals": {c: shown(c, list(v)) for c, v in self.intervals.items()},
                "not_constrained": list(self.unconstrained),
                "given": dict(self.given), "significant": self.significant(),
                "whitened_before": self.whitened_before, "whitened_after": self.whitened_after}


def given_gains(record, rig) -> dict:
    """The gains the rig's ``[measurement]`` or the record's own give (channel -> gain)."""
    return {**dict(rig.measurement.gains), **dict((record.measurement or {}).get("gains", {}))}


def fit_gains(evaluator, model, weights) -> GainFit | None:
    """The gains of the channels the rig and the record leave open, fitted to the record by
    re-measuring ``model``'s kept simulation, the others as given; None when the model
    cannot simulate the record or every gain is given.  ``weights``: the floor whitening
    the residuals.  Intervals: the Jacobian's covariance inflated as a parameter's
    (``uncertainty.parameter_intervals``: the misfit left where above the floor, the
    residuals' correlation) with the allowance's systematic part in quadrature.  The
    range, step and iterations are the policy's (``gain_range``, ``gain_step``,
    ``gain_iterations``)."""
    policy = evaluator.policy
    span, z95 = policy.gain_range, policy.interval_z
    given = given_gains(evaluator.record, evaluator.rig)
    free = [c for c in POSITION_COLUMNS if c not in given]
    if not free or evaluator.result_of(model) is None:
        return None
    base = {**{c: 1.0 for c in POSITION_COLUMNS}, **given}

    def gains_at(z):
        return {**base, **{c: 1.0 + float(v) for c, v in zip(free, z)}}

    def whitened(z):
        return evaluator.objective(evaluator.remeasured(model, gains_at(z)), weights)

    z = np.zeros(len(free))
    r = whitened(z)
    before = float(np.sqrt(np.mean(r ** 2)))
    for _ in range(policy.gain_iterations):
        jacobian = _jacobian(whitened, z, r, policy)
        step = np.linalg.lstsq(jacobian, -r, rcond=None)[0]
        trial = np.clip(z + step, -span, span)
        r_trial = whitened(trial)
        if np.sum(r_trial ** 2) >= np.sum(r ** 2):
            break
        z, r = trial, r_trial
        if np.max(np.abs(step)) < 0.1 * policy.gain_step:
            break
    jacobian = _jacobian(whitened, z, r, policy)
    count = weights.effective_count(r * np.sqrt(weights.variance))
    inflation = max(1.0, float(np.mean(r ** 2))) * r.size / count
    covariance = np.linalg.pinv(jacobian.T @ jacobian) * inflation
    sigma = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    half = z95 * np.sqrt(sigma ** 2 + allowance_bias(jacobian, weights) ** 2)
    # a channel whose gain, moved over the whole plausible range, changes the objective by
    # less than the 95 % threshold carries no information (pinv would give it zero width)
    blind = np.linalg.norm(jacobian, axis=0) * span < z95 * np.sqrt(inflation)
    half = np.where(blind, np.inf, half)
    values = gains_at(z)
    intervals = {c: [float(max(values[c] - h, 1.0 - span)), float(min(values[c] + h, 1.0 + span))]
                 for c, h in zip(free, half)}
    loose = tuple(c for c, h in zip(free, half) if not constrained(values[c], h, span))
    return GainFit(values, intervals, given, before, float(np.sqrt(np.mean(r ** 2))), loose)


def reported_gains(evaluator, model, weights) -> dict | None:
    """The JSON's channel gains of ``model`` under ``weights`` (a Floor; None: none): the
    floor's profile's (``chain_profile.ChainProfile.report``) where the floors profile
    them, else fitted by re-measuring (``fit_gains``, a rig stating ``gain_tolerance = 0``)."""
    if weights is None:
        return None
    if weights.profile is not None:
        return weights.profile.report(evaluator.evaluate(model).residuals, given_gains(evaluator.record, evaluator.rig))
    found = fit_gains(evaluator, model, weights)
    return found.as_dict() if found else None


def gains_read_through(report: dict | None) -> tuple[dict, dict]:
    """From the JSON's channel gains (``reported_gains``; None: none fitted): the gains a
    simulation is read through to be compared as the probes read it (channel -> gain, the
    constrained ones) and every fitted channel's std (1): its interval's, or its prior's
    where the record does not constrain it (there read at 1)."""
    if not report:
        return {}, {}
    gains, sds = {}, {}
    for c, interval in (report.get("intervals") or {}).items():
        if interval is not None:
            gains[c], sds[c] = report["values"][c], (interval[1] - interval[0]) / (2.0 * INTERVAL_Z)
        elif report.get("prior_95"):
            sds[c] = report["prior_95"] / INTERVAL_Z
    return gains, sds


def gain_jacobian(evaluator, model, weights) -> tuple[np.ndarray, list[str]]:
    """The whitened residuals' Jacobian in the gains the rig and the record leave open,
    at unit gains (the gains the evaluator's chain holds, for the ones taken), by
    re-measuring ``model``'s kept simulation (no co-simulation): (n_residuals x channels,
    the channels); an empty list when every gain is given or the model cannot simulate."""
    given = given_gains(evaluator.record, evaluator.rig)
    free = [c for c in POSITION_COLUMNS if c not in given]
    if not free or evaluator.result_of(model) is None:
        return np.zeros((0, 0)), []
    base = {**{c: 1.0 for c in POSITION_COLUMNS}, **dict(evaluator.chain.gains), **given}

    def whitened(z):
        return evaluator.objective(evaluator.remeasured(model, {**base, **{c: base[c] + float(v)
                                                                           for c, v in zip(free, z)}}), weights)

    z = np.zeros(len(free))
    return _jacobian(whitened, z, whitened(z), evaluator.policy), free


def gains_profiled(evaluator) -> bool:
    """Whether ``evaluator``'s floors profile the channel gains out of every residual
    vector they judge (``chain_profile``: a gain tolerance stated or by default, some
    channel's gain not given)."""
    priors = getattr(evaluator, "chain_priors", None)
    return priors is not None and bool(priors.gain_channels)


def held_jacobians(candidate, z, evaluator, weights) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Where the floors profile the gains: the whitened residuals' Jacobians in the
    candidate's coordinates and in the gains, both with the chain as it is (the physics'
    with the gains held, so that the profile does not absorb them; the gains' the floor's
    own, ``weights.profile``, or measured at ``candidate.model(z)`` by re-measuring), each
    gain's column per unit of its prior std: (physics columns, gain columns, channels)."""
    policy = evaluator.policy
    _, hi = candidate.bounds()
    h = np.where(z + policy.diff_step > hi, -policy.diff_step, policy.diff_step)
    models = [candidate.model(p) for p in [z] + [z + h[i] * np.eye(z.size)[i] for i in range(z.size)]]
    whitening = np.sqrt(weights.variance)
    rows = [f.result().residuals / whitening for f in [evaluator.submit(m) for m in models]]
    physics = np.array([(rows[i + 1] - rows[0]) / h[i] for i in range(z.size)]).T
    profile = weights.profile if weights.profile is not None else measured_profile(evaluator, models[0], weights)
    if profile is None:
        return physics, np.zeros((rows[0].size, 0)), []
    names = list(profile.channels)
    # the data counted as the profile counts them (its misfit's scale c) against the unit prior
    scale = math.sqrt(profile.fit(rows[0] * whitening)[1])
    return physics / scale, profile.whitened_jacobian() / scale, names


def widened_gains(found: dict | None, factors: dict) -> dict | None:
    """The profiled gains' report (``chain_profile.ChainProfile.report``) with each interval
    widened about its value by ``factors`` (``gain_coupling``'s widening; the factor under
    ``widened_by``), and what the intervals decide taken again: a gain whose interval then
    excludes 1 is significant; one whose half-width reaches the prior's is not constrained."""
    if not found or not found.get("profiled") or not factors:
        return found
    out = {**found, "values": dict(found["values"]), "intervals": dict(found["intervals"]),
           "not_constrained": list(found["not_constrained"]), "significant": {}, "widened_by": dict(factors)}
    for c, interval in found["intervals"].items():
        if interval is None:
            continue
        value, half = found["values"][c], 0.5 * (interval[1] - interval[0]) * factors.get(c, 1.0)
        if half >= NOT_CONSTRAINED * found["prior_95"]:
            out["values"][c] = out["intervals"][c] = None
            out["not_constrained"].append(c)
            continue
        out["intervals"][c] = [value - half, value + half]
        if not value - half <= 1.0 <= value + half:
            out["significant"][c] = value
    return out


def constrained(value: float, half: float, span: float = DEFAULT_POLICY.gain_range) -> bool:
    """True when the record, not the plausible range, bounds a gain: its whole 95 %
    interval (value +- half, before clipping) lies inside 1 +- ``span`` (the policy's
    ``gain_range``).  A gain whose
    interval reaches a bound (or that the fit pushed onto one) is what the range allows,
    not what the record shows: "not constrained by this record"."""
    return 1.0 - span < value - half and value + half < 1.0 + span


def _jacobian(whitened, z, r0, policy) -> np.ndarray:
    """Forward differences of the whitened residuals in z (each column one re-measuring)."""
    columns = []
    gain_step = policy.gain_step
    for k in range(z.size):
        step = gain_step if z[k] + gain_step <= policy.gain_range else -gain_step
        moved = z.copy()
        moved[k] += step
        columns.append((whitened(moved) - r0) / step)
    return np.array(columns).T


def gain_lines(found: dict | None, applied: dict) -> list[str]:
    """The text output's lines of a ``GainFit.as_dict``; ``applied``: the gains of the
    chain the comparisons went through (channel -> gain)."""
    if not found:
        return []
    loose = found.get("not_constrained", [])
    parts = [f"{c} {v:.4f} (95 % {lo:.4f} .. {hi:.4f})" for c, v in found["values"].items()
             if c in found["intervals"] and c not in loose for lo, hi in [found["intervals"][c]]]
    parts += [f"{c} not constrained by this record" for c in loose]
    given = [f"{c} {v:g} (given)" for c, v in found["given"].items()]
    if found.get("profiled"):
        edge = set(found.get("at_prior_edge", []))
        parts = [p + (" (at its prior's edge)" if p.split()[0] in edge else "") for p in parts]
        return [f"  channel gains, profiled out of the metric (prior +-{found['prior_95'] * 100:g} %): "
                + ", ".join(given + parts)]
    used = {c: g for c, g in applied.items() if g != 1.0 and c not in found["given"]}
    verdict = ("; compared through " + ", ".join(f"{c} {v:.4f}" for c, v in used.items()) if used else
               "; every interval holds 1: compared through unit gains" if not found["significant"] else
               "; compared through unit gains")
    return ["  channel gains: " + ", ".join(given + parts) + verdict]


TRADED_OFF = 1.1    # a parameter whose standard error grows by this factor with the gains free is traded off


def gain_trade_offs(candidate, z, evaluator, weights) -> dict:
    """Which of ``candidate``'s parameters at its fit ``z`` trade off against the probe
    gains (issue 28): per parameter whose standard error grows by TRADED_OFF or more when
    the channel gains the rig and the record leave open are fitted beside it (the
    whitened Jacobian of the parameters, its simulations already made for the intervals,
    and of the gains, by re-measuring: no co-simulation), ``{"widening": factor,
    "channels": [the gains that widen it most, each alone by TRADED_OFF or more]}``;
    {name: {parameter: ...}}.  Empty when every gain is given."""
    return gain_coupling(candidate, z, evaluator, weights)[0]


def gain_coupling(candidate, z, evaluator, weights) -> tuple[dict, dict]:
    """(``gain_trade_offs``, the profiled gains' widening) of ``candidate`` at ``z`` from
    one pair of Jacobians: the physics' and the gains' (held, ``held_jacobians``, where
    the gains are profiled; else by re-measuring).  The widening: per profiled channel,
    the factor by which its gain's interval widens when the candidate's parameters are
    free beside it (the gain's variance in the Gaussian marginal of the joint Jacobian over
    its variance with them fixed).  A profiled gain's own interval is conditional on the
    model compared (issue 28's chain matrix: 84 % coverage at the fitted models); widened,
    it is the interval the record gives with the physics uncertain too.  ({}, {}) when
    every gain is given; the widening {} when the gains are not profiled."""
    z = np.asarray(z, float)
    if candidate.size == 0:
        return {}, {}
    profiled = gains_profiled(evaluator)
    if profiled:
        physics, gains, channels = held_jacobians(candidate, z, evaluator, weights)
    else:
        physics = whitened_jacobian(candidate, evaluator, z, weights)
        gains, channels = gain_jacobian(evaluator, candidate.model(z), weights)
    if not channels:
        return {}, {}
    prior = 1.0 if profiled else 0.0     # the profile's columns are per prior std; fit_gains' have no prior
    widening = _widening(physics, gains, channels, prior) if profiled else {}
    return _trade_offs(candidate, z, (physics, gains, prior), channels, evaluator.policy), widening


def _normal(physics: np.ndarray, nuisances: np.ndarray, prior: float) -> np.ndarray:
    """The joint normal matrix of [physics, nuisances], ``prior`` x I on the nuisances' block."""
    joint = np.column_stack([physics, nuisances])
    normal = joint.T @ joint
    k = physics.shape[1]
    normal[k:, k:] += prior * np.eye(nuisances.shape[1])
    return normal


def _widening(physics: np.ndarray, gains: np.ndarray, channels: list, prior: float) -> dict:
    """Per channel, sqrt(the nuisance's marginal variance with ``physics`` free / fixed)."""
    free = np.diag(np.linalg.pinv(_normal(physics, gains, prior)))[physics.shape[1]:]
    fixed = np.diag(np.linalg.pinv(gains.T @ gains + prior * np.eye(gains.shape[1])))
    return {c: float(math.sqrt(f / x)) if x > 0.0 and f > x else 1.0 for c, f, x in zip(channels, free, fixed)}


def _trade_offs(candidate, z, jacobians: tuple, channels, policy) -> dict:
    """``gain_trade_offs`` from the Jacobians (physics, nuisances, the nuisances' prior)."""
    physics, gains, prior = jacobians

    def marginal(columns):
        return np.linalg.pinv(_normal(physics, columns, prior))[:z.size, :z.size]

    fixed = np.linalg.pinv(physics.T @ physics)
    free = marginal(gains)
    off = np.asarray(candidate.off_z(), float)      # where the candidate does nothing
    z95 = policy.interval_z
    alone = {ch: marginal(gains[:, [k]]) for k, ch in enumerate(channels)}
    out, i = {}, 0
    for name, coordinates in candidate.groups():
        for c in coordinates:
            block = slice(i, i + c.size)
            base = value_spread(c, z[block], fixed[block, block])
            wide = value_spread(c, z[block], free[block, block])
            singles = {ch: value_spread(c, z[block], cov[block, block]) for ch, cov in alone.items()}
            for parameter, sigma in base.items():
                if c.names == ("t_fail_offset",) or sigma <= 0 or wide[parameter] < TRADED_OFF * sigma:
                    continue
                # the gains that carry it: each alone widens the variance by at least half what the one
                # that widens it most does (together gains can widen it by more than the sum of each alone)
                alone_by = {ch: singles[ch][parameter] ** 2 - sigma ** 2 for ch in channels}
                most = max(alone_by.values())
                by = sorted((ch for ch in channels if most > 0 and alone_by[ch] >= 0.5 * most),
                            key=lambda ch: -singles[ch][parameter])
                # with the gains free, does the parameter's interval still exclude "no effect"?
                apart = c.size != 1 or abs(z[block][0] - off[block][0]) > z95 * math.sqrt(max(free[i, i], 0.0))
                out.setdefault(name, {})[parameter] = {"widening": wide[parameter] / sigma, "channels": by,
                                                       "identifiable": bool(apart)}
            i += c.size
    return out
