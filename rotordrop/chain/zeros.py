"""The probes' zeros and drifts, profiled out of every comparison unless a record states
them known (docs/records.md, "Zeros and drifts"; issue 28), and the data sheet's
tolerances of the chain's linear nuisances (``ZeroPriors``: the gains' too, which are
profiled out of the metric itself, ``fitting.chain_profile``).

A probe reads gain x position + zero + drift x t: its zero is where it was set (on the
bearing centre, found by touching the backup bearing round its clearance, to within tens
of um) and it drifts with its temperature.  Neither is physics, and both are linear in
the reading, so they are solved in closed form for every simulation compared, in two
stages, each under the data sheet's tolerances as Gaussian priors (``[measurement]``
``zero_tolerance`` and ``drift_tolerance``, 95 % half-widths, by default 20 um and 2 um
over the record; docs/rigs.md, "Priors"):

1. **The levitated samples** (after the levitation has settled, before the earliest
   physical failure, ``chain.spectrum.levitated_until``): per channel, record -
   simulation on [1, t, cos/sin of the spin, the levitated rotor's free modes, the hum's
   lines], the drift's prior as an extra residual (a penalised least squares).  They give
   the drift, the hum and a *level*, but not the zero: a static force the model lacks (a
   side load on AMBs of finite stiffness: 24 um on D07) shifts the levitated rotor exactly
   as a zero does, so the level is zero + an unknown physical shift.
2. **The fall** (the metric's early span after t_fail, where two correct models agree to
   well under 1 um): per channel, the mean of record - simulation - drift x t - hum under
   the zero's prior (``_posterior_mean``: the mean's variance from batch means, so that
   the smooth mismatch a wrong model leaves counts as few independent pieces, not as
   hundreds of samples), and what the model leaves beyond the noise counted as one piece
   (``_coherent_misfit``: a wrong model's misfit says as little of the zero as of the
   physics).  The zero moves the whole fall; a force the model lacks bends it, and shifts
   the levitated samples the metric's early trajectory starts with.

What the levitated stage carries into the fall (the drift and the hum's lines) carries its
error into the zero (``Carried``), its samples counted by their long-run variance
(``correlation_inflation``); the zeros reported are fitted through the channel gains the
metric profiles, their variance carrying the gains' (``widened_for_gains``; 0.9.0).

The zero and drift (with the hum) are added to the simulation over the whole record, so
the comparison sees the physics apart from the chain; each candidate model gets its own
(a profile: what its fall leaves is the zero it would need, held by the prior).

The floor's noise part re-measures the model's simulation with noise through the same
comparison (``fitting.noise``), so what the fit's own noise does to every residual is in
the floor.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from scipy.stats import t as student_t

from ..confidence import INTERVAL_LEVEL, INTERVAL_Z
from ..planes import POSITION_COLUMNS
from ..records import DropRecord
from ..rig_measurement import drift_tolerance_over
from .long_run import correlation_inflation, long_run_variance
from .policy import DEFAULT_CHAIN_POLICY
from .spectrum import channel, quasi_static_design


KNOWN = 1e-15    # m, m/s: the width a tolerance of 0 stands for


@dataclass(frozen=True)
class ZeroPriors:
    """The data sheet's 95 % half-widths of a probe's zero (m), drift (m/s) and gain (1,
    about 1), and the channels whose gain the rig or the record gives (``known_gains``:
    not fitted)."""
    zero: float
    drift: float
    gain: float = 0.0
    known_gains: frozenset = frozenset()

    @property
    def profiled(self) -> bool:
        """Whether any of them is unknown (a tolerance of 0: known exactly, not fitted)."""
        return self.zeros_profiled or bool(self.gain_channels)

    @property
    def zeros_profiled(self) -> bool:
        return self.zero > 0.0 or self.drift > 0.0

    @property
    def gain_channels(self) -> tuple:
        """The channels whose gain is fitted: all the rig and the record leave open."""
        return () if self.gain <= 0.0 else tuple(c for c in POSITION_COLUMNS if c not in self.known_gains)

    @property
    def gain_sd(self) -> float:
        """The std (1) of the prior of each fitted channel gain: its 95 % half-width over z."""
        return self.gain / INTERVAL_Z

    @property
    def fall_parameters(self) -> int:
        """How many of them are fitted on the metric's own samples (the gains, profiled out
        of the metric, and the zeros, on the fall; the drifts and the hum come from the
        levitated samples): the degrees of freedom a comparison spends
        (``fitting.floor.Floor.effective_count``)."""
        return len(self.gain_channels) + (len(POSITION_COLUMNS) if self.zero > 0.0 else 0)

    @classmethod
    def of(cls, record: DropRecord, rig) -> "ZeroPriors":
        """The rig's ``[measurement]`` tolerances, the record's own where it states them."""
        stated = record.measurement or {}
        m = rig.measurement
        known = frozenset({**dict(m.gains), **dict(stated.get("gains", {}))})
        drift = stated.get("drift_tolerance", m.drift_tolerance)
        if drift is None:      # the rig states none: the default drift over this record's span
            drift = drift_tolerance_over(record.t[-1] - record.t[0]) if record.t.size > 1 else 0.0
        return cls(float(stated.get("zero_tolerance", m.zero_tolerance)), float(drift),
                   float(stated.get("gain_tolerance", m.gain_tolerance)), known)


@dataclass
class ZeroFit:
    """The zeros (m) and drifts (m/s, from the record's t = 0) fitted per channel, with
    their 2 x 2 covariances (posterior, the prior included), and the hum's coefficients
    when the fit carried its lines (``hum.HumFit``)."""
    priors: ZeroPriors
    zeros: dict = field(default_factory=dict)
    drifts: dict = field(default_factory=dict)
    covariance: dict = field(default_factory=dict)
    hum: object = None

    def added(self, t: np.ndarray) -> dict[str, np.ndarray]:
        """Per channel the zero + drift x t (m) the fit says the probe reads at times ``t``."""
        t = np.asarray(t, float)
        return {c: self.zeros[c] + self.drifts[c] * t for c in self.zeros}

    def not_constrained(self) -> list[str]:
        """The zeros and drifts whose interval is (nearly) the prior's: "zero x_A", ..."""
        return _not_constrained(self)

    def as_dict(self) -> dict:
        """For the JSON: per channel the zero (m) and drift (m/s) with 95 % intervals and
        the prior each was fitted under (never at a bound: a prior has none); a value the
        record leaves at its prior (its interval at least NOT_CONSTRAINED of the prior's)
        is listed under ``not_constrained`` as "zero x_A", "drift y_B"."""
        if not self.priors.zeros_profiled:
            return None
        out = {"prior_95": {"zero": self.priors.zero, "drift": self.priors.drift}, "channels": {},
               "not_constrained": self.not_constrained()}
        for c in self.zeros:
            se = np.sqrt(np.clip(np.diag(self.covariance[c]), 0.0, None))
            out["channels"][c] = {
                "zero": self.zeros[c], "zero_interval": [self.zeros[c] - INTERVAL_Z * se[0],
                                                         self.zeros[c] + INTERVAL_Z * se[0]],
                "drift": self.drifts[c], "drift_interval": [self.drifts[c] - INTERVAL_Z * se[1],
                                                            self.drifts[c] + INTERVAL_Z * se[1]],
                "at_prior_edge": bool(self.priors.zero > 0.0 and abs(self.zeros[c]) > self.priors.zero
                                      or self.priors.drift > 0.0 and abs(self.drifts[c]) > self.priors.drift)}
        return out


NOT_CONSTRAINED = 0.9   # an interval this share of its prior's or wider: the record says (almost) nothing


def _loose(variance: float, prior: float) -> bool:
    """A value the record leaves at its prior: its 95 % half-width NOT_CONSTRAINED of the prior's or more."""
    return prior > 0.0 and INTERVAL_Z * math.sqrt(max(variance, 0.0)) >= NOT_CONSTRAINED * prior


def _not_constrained(fit: "ZeroFit") -> list[str]:
    loose = []
    for c, covariance in fit.covariance.items():
        for k, (what, prior) in enumerate((("zero", fit.priors.zero), ("drift", fit.priors.drift))):
            if _loose(float(covariance[k, k]), prior):
                loose.append(f"{what} {c}")
    return loose


def levitated_window(record: DropRecord, settled_after: float, t_stop: float) -> np.ndarray:
    """The levitated samples the drifts are fitted on: from the levitation's settling to ``t_stop``."""
    keep = (record.t >= record.t[0] + settled_after) & (record.t <= t_stop)
    return keep if np.count_nonzero(keep) >= 16 else record.t <= t_stop


@dataclass(frozen=True)
class ZeroRows:
    """The samples of the two stages (``fit_zeros``): ``levitated`` and ``fall`` (boolean
    masks over the record's samples) and the levitated stage's nuisance columns
    (``nuisances``: samples of ``levitated`` x columns; the hum's lines first,
    ``hum_columns`` of them); ``gain_sds``: per channel whose gain is not known, its
    prior's std (1), whose share of the fall is not a model's misfit (``_less_gain``)."""
    levitated: np.ndarray
    fall: np.ndarray
    nuisances: np.ndarray
    hum_columns: int = 0
    batches: int = DEFAULT_CHAIN_POLICY.fall_batches   # the fall's, for the zero's variance (_posterior_mean)
    noise_inflation: float = 1.0   # the chain's noise model's long-run over plain variance (``noise_inflation``)
    gain_sds: dict = field(default_factory=dict)

    @property
    def usable(self) -> bool:
        return np.count_nonzero(self.levitated) >= self.nuisances.shape[1] + 4 and np.count_nonzero(self.fall) >= 4


def fit_zeros(measured: DropRecord, simulated: DropRecord, rows: ZeroRows, priors: ZeroPriors,
              hum_of=None) -> tuple[ZeroFit, dict]:
    """The zeros and drifts of ``measured`` against ``simulated`` (the module doc's two
    stages), and per channel the coefficients of the levitated stage's nuisances with
    their covariance (the hum's among them).  ``hum_of(t, coefficients)``: the hum those
    coefficients give at times ``t``, linear in them (None: the record has no hum)."""
    t = measured.t[rows.levitated]
    design = np.column_stack([np.ones_like(t), t, rows.nuisances])
    fit, rest, carried = ZeroFit(priors), {}, {}
    drift_sd = max(priors.drift, KNOWN) / INTERVAL_Z    # a tolerance of 0: a prior too narrow for the data to move
    hum_columns = rows.hum_columns if hum_of is not None else 0
    for name in POSITION_COLUMNS:
        difference = channel(measured, name)[rows.levitated] - np.interp(t, simulated.t, channel(simulated, name))
        left = _left(design, difference)
        # the remainder's own batch means, but never below what the chain's noise model says: the fit
        # on slow columns takes the remainder's low frequencies with it, so its batch means read the
        # low-passed noise as whiter than it is (``noise_inflation``)
        sigma = _scatter(left, design.shape[1]) * math.sqrt(max(correlation_inflation(left), rows.noise_inflation))
        # the level (column 0) is free: zero + a static shift the model may lack; the drift's prior as a residual
        penalty = np.zeros((1, design.shape[1]))
        penalty[0, 1] = sigma / drift_sd
        stacked = np.vstack([design, penalty])
        c = np.linalg.lstsq(stacked, np.concatenate([difference, [0.0]]), rcond=None)[0]
        covariance = sigma ** 2 * np.linalg.pinv(stacked.T @ stacked)
        kept = slice(1, 2 + hum_columns)              # the drift and the hum's lines: carried into the fall
        carried[name] = Carried(c[kept], covariance[kept, kept], hum_of, hum_columns, sigma ** 2)
        rest[name] = (c[2:], covariance[2:, 2:])
    fit_fall(fit, measured, simulated, rows, carried)
    return fit, rest


@dataclass(frozen=True)
class Carried:
    """What the levitated stage carries into the fall for one channel: the drift (m/s) and
    the hum's line coefficients, in that order (``coefficients``), their joint covariance,
    ``hum_of`` (t, line coefficients) -> hum (m), linear in them, and ``noise``: the
    long-run variance per sample (m^2) of what the levitated fit left, the noise as the
    fall's samples carry it (None: unknown)."""
    coefficients: np.ndarray
    covariance: np.ndarray
    hum_of: object = None
    hum_columns: int = 0
    noise: float | None = None

    def columns(self, t: np.ndarray) -> np.ndarray:
        """The carried terms' columns at times ``t``: (t, the hum's lines)."""
        if not self.hum_columns:
            return t[:, None]
        return np.column_stack([t, self.hum_of(t, np.eye(self.hum_columns))])

    @property
    def drift(self) -> float:
        return float(self.coefficients[0])


def fit_fall(fit: ZeroFit, measured: DropRecord, simulated: DropRecord, rows: ZeroRows,
             carried: dict) -> None:
    """The second stage into ``fit``: per channel the zero from the fall, what the record
    less ``simulated`` leaves there after the drift and the hum the levitated samples
    gave (``carried``: channel -> ``Carried``; a channel missing: neither), under the
    zero's prior, the variance of the mean from batch means and a model's coherent misfit
    beyond the gain's share (``_posterior_mean``, ``_less_gain``).  The
    levitated stage's own error, extrapolated into the fall (the drift's over the fall's
    mean time, the hum's over the fall's part of its periods, with their correlation), is
    the zero's too: a 0.2 um error of a 50 Hz line's fit does not average out over a fall
    of a few ms."""
    priors, t_fall = fit.priors, measured.t[rows.fall]
    zero_sd = max(priors.zero, KNOWN) / INTERVAL_Z
    for name in POSITION_COLUMNS:
        read = np.interp(t_fall, simulated.t, channel(simulated, name))
        fall = channel(measured, name)[rows.fall] - read
        terms = carried.get(name)
        if terms is None:
            drift, sensitivity, covariance, noise = 0.0, np.zeros(1), np.zeros((1, 1)), None
        else:
            columns = terms.columns(t_fall)
            fall = fall - columns @ terms.coefficients
            drift, sensitivity, covariance, noise = terms.drift, columns.mean(axis=0), terms.covariance, terms.noise
        coherent = _coherent_misfit(_less_gain(fall, read, rows.gain_sds.get(name, 0.0), noise), rows.batches, noise)
        zero, zero_variance = _posterior_mean(fall, zero_sd, rows.batches, coherent)
        fit.zeros[name], fit.drifts[name] = zero, drift
        # the zero is the fall's mean less the carried terms' mean: their error enters with the opposite sign
        carried_variance = float(sensitivity @ covariance @ sensitivity)
        cross = -float(sensitivity @ covariance[:, 0])
        fit.covariance[name] = np.array([[zero_variance + carried_variance, cross], [cross, covariance[0, 0]]])


def _posterior_mean(values: np.ndarray, prior_sd: float, batches: int,
                    coherent: float = 0.0) -> tuple[float, float]:
    """(mean, variance) of a constant seen in ``values`` under a zero-mean Gaussian prior of
    std ``prior_sd`` (``_posterior_regression`` on one column of ones), the mean's variance
    the noise's and ``coherent``'s, a model's coherent misfit (m^2, ``_coherent_misfit``)."""
    value, covariance = _posterior_regression(values, np.ones((values.size, 1)), np.array([prior_sd]), batches)
    if coherent <= 0.0:
        return float(value[0]), float(covariance[0, 0])
    data_variance = 1.0 / max(1.0 / covariance[0, 0] - 1.0 / prior_sd ** 2, 1e-300) + coherent
    variance = 1.0 / (1.0 / data_variance + 1.0 / prior_sd ** 2)
    return float(values.mean() / data_variance * variance), float(variance)


def _less_gain(fall: np.ndarray, read: np.ndarray, gain_sd: float, noise: float | None) -> np.ndarray:
    """``fall`` less what a channel gain off by its prior's std ``gain_sd`` (1; 0: the gain
    is known) would leave of it: the simulated reading ``read`` about its mean, fitted
    under that prior (``noise``: the samples' variance, m^2).  A gain error is the chain's,
    not a misfit of the model: a true model read through a probe 4 % off leaves 4 % of
    the fall's motion about its mean (5 um on a fall across half the clearance), which
    counted as a coherent misfit held its zeros at the prior's centre (a chain-matrix side
    load, probes 11-17 um off centre and gains of 0.97-1.04: the truth 2.78 floor units,
    1.25 with the gain's share left out; docs/records.md, "Zeros and drifts").  The mean
    is untouched: the gain's share of it is the zero's interval's (``widened_for_gains``)."""
    if gain_sd <= 0.0 or noise is None:
        return fall
    about = read - read.mean()
    share = float(about @ (fall - fall.mean())) / (float(about @ about) + noise / gain_sd ** 2)
    return fall - share * about


def _coherent_misfit(values: np.ndarray, batches: int, noise: float | None) -> float:
    """The variance (m^2) that a smooth misfit of the model adds to the mean of ``values``
    (the fall, less the model and the carried terms), counted as ONE piece of evidence:
    the floor's model of a model-form discrepancy, which acts alike over the early
    trajectory's span (``fitting.floor``: one unit per early row), so that what a wrong
    model leaves of the fall says as little of the zero as it says of the physics (as the
    gains' profile counts a misfit, ``fitting.chain_profile``).  Estimated as the batch
    means' variance beyond what the noise (``noise``, per sample) gives them; 0 where
    they are the noise's (a model that explains the fall: its samples set the zero)."""
    batches = min(batches, values.size // 2)
    if noise is None or batches < 2:
        return 0.0
    return max(long_run_variance(values - values.mean(), batches) - noise, 0.0) * batches / values.size


def _posterior_regression(values: np.ndarray, design: np.ndarray, prior_sds: np.ndarray,
                          batches: int) -> tuple[np.ndarray, np.ndarray]:
    """(coefficients, covariance) of ``values`` ~ ``design`` under zero-mean Gaussian priors
    of stds ``prior_sds``: ``_posterior_mean`` for several columns.  A sample's variance is
    taken from the batch means of what the least-squares fit leaves (batch means of size m:
    m times their variance), so that a smooth mismatch counts as few independent pieces
    (e.g. Law and Kelton, Simulation Modeling and Analysis, 9.5.3).  That variance has only
    batches - columns degrees of freedom, so it is widened by (t / z)^2 at 95 %: the
    intervals are Student's, which hold their coverage where z's would not (87 % at 8
    batches, tests/test_profiled_gains.py)."""
    batches = min(batches, values.size // 2)
    prior_precision = np.diag(1.0 / prior_sds ** 2)
    dof = batches - design.shape[1]
    if dof < 1:
        return np.zeros(design.shape[1]), np.linalg.inv(prior_precision)
    left = _left(design, values)
    widening = (student_t.ppf(0.5 + INTERVAL_LEVEL / 2, dof) / INTERVAL_Z) ** 2
    sample_variance = max(long_run_variance(left, batches) * widening, 1e-30)
    precision = design.T @ design / sample_variance + prior_precision
    covariance = np.linalg.inv(precision)
    return covariance @ (design.T @ values) / sample_variance, covariance


def _left(design: np.ndarray, values: np.ndarray) -> np.ndarray:
    """What a least-squares fit of ``values`` on ``design`` leaves."""
    return values - design @ np.linalg.lstsq(design, values, rcond=None)[0]


def _scatter(left: np.ndarray, columns: int) -> float:
    """The std of a fit's remainder ``left`` over its degrees of freedom (``columns`` fitted)."""
    return math.sqrt(max(float(left @ left) / max(left.size - columns, 1), 1e-30))


def widened_for_gains(fit: ZeroFit, t_fall: np.ndarray, simulated: DropRecord, gains: dict,
                      gain_sds: dict) -> None:
    """``fit``'s zero variances widened by the channel gains' uncertainty: ``t_fall``, the
    fall's sample times (s) the zeros were fitted on; ``gains``, the gain ``simulated``
    was read through per channel; ``gain_sds``, its std (1).  A gain scales what the
    probe reads of the fall, whose mean position is far from the centre (about half the
    clearance in y), so the zero fitted there moves by the gain's error times that mean
    position."""
    for name, sd in gain_sds.items():
        if name not in fit.covariance or sd <= 0.0:
            continue
        read = np.interp(t_fall, simulated.t, channel(simulated, name))
        mean_position = float(np.mean(read)) / gains.get(name, 1.0)
        fit.covariance[name] = fit.covariance[name] + np.diag([(mean_position * sd) ** 2, 0.0])


def with_zeros(record: DropRecord, fit: ZeroFit) -> DropRecord:
    """``record`` with the fitted zeros and drifts added to its positions."""
    added = fit.added(record.t)
    x = {p: record.x[p] + added[f"x_{p}"] for p in record.x}
    y = {p: record.y[p] + added[f"y_{p}"] for p in record.y}
    return replace(record, x=x, y=y)


def spin_columns(t: np.ndarray, speed0: float) -> np.ndarray:
    """cos/sin of the spin (what a model without the right unbalance misses before t_fail)."""
    return quasi_static_design(t, speed0, hum_hz=())[:, 2:]
