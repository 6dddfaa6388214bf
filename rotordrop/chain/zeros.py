"""The probes' zeros and drifts, profiled out of every comparison (docs/records.md, "Zeros
and drifts"; issue 28).

A probe reads gain x position + zero + drift x t: its zero is where it was set (on the
bearing centre, found by touching the backup bearing round its clearance, to within tens
of um) and it drifts with its temperature.  Neither is physics, and both are linear in
the reading, so they are solved in closed form for every simulation compared, in two
stages, each under the data sheet's tolerances as Gaussian priors (``[measurement]``
``zero_tolerance`` and ``drift_tolerance``, 95 % half-widths; docs/rigs.md, "Priors"):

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
   hundreds of samples).  The zero moves the whole fall; a force the model lacks bends it.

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

from ..confidence import INTERVAL_Z
from ..planes import POSITION_COLUMNS
from ..records import DropRecord
from .policy import DEFAULT_CHAIN_POLICY
from .spectrum import channel, quasi_static_design


KNOWN = 1e-15    # m, m/s: the width a tolerance of 0 stands for


@dataclass(frozen=True)
class ZeroPriors:
    """The data sheet's 95 % half-widths of a probe's zero (m) and drift (m/s)."""
    zero: float
    drift: float

    @property
    def profiled(self) -> bool:
        """Whether any of them is unknown (a tolerance of 0: known exactly, not fitted)."""
        return self.zero > 0.0 or self.drift > 0.0

    @classmethod
    def of(cls, record: DropRecord, rig) -> "ZeroPriors":
        """The rig's ``[measurement]`` tolerances, the record's own where it states them."""
        stated = record.measurement or {}
        m = rig.measurement
        return cls(float(stated.get("zero_tolerance", m.zero_tolerance)),
                   float(stated.get("drift_tolerance", m.drift_tolerance)))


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
        out = {"prior_95": {"zero": self.priors.zero, "drift": self.priors.drift}, "channels": {},
               "not_constrained": self.not_constrained()}
        for c in self.zeros:
            se = np.sqrt(np.clip(np.diag(self.covariance[c]), 0.0, None))
            out["channels"][c] = {
                "zero": self.zeros[c], "zero_interval": [self.zeros[c] - INTERVAL_Z * se[0],
                                                         self.zeros[c] + INTERVAL_Z * se[0]],
                "drift": self.drifts[c], "drift_interval": [self.drifts[c] - INTERVAL_Z * se[1],
                                                            self.drifts[c] + INTERVAL_Z * se[1]],
                "at_prior_edge": bool(abs(self.zeros[c]) > self.priors.zero or abs(self.drifts[c]) > self.priors.drift)}
        return out


NOT_CONSTRAINED = 0.9   # an interval this share of its prior's or wider: the record says (almost) nothing


def _not_constrained(fit: "ZeroFit") -> list[str]:
    loose = []
    for c, covariance in fit.covariance.items():
        se = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
        for k, (what, prior) in enumerate((("zero", fit.priors.zero), ("drift", fit.priors.drift))):
            if prior > 0.0 and INTERVAL_Z * se[k] >= NOT_CONSTRAINED * prior:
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
    ``hum_columns`` of them)."""
    levitated: np.ndarray
    fall: np.ndarray
    nuisances: np.ndarray
    hum_columns: int = 0
    batches: int = DEFAULT_CHAIN_POLICY.fall_batches   # the fall's, for the zero's variance (_posterior_mean)

    @property
    def usable(self) -> bool:
        return np.count_nonzero(self.levitated) >= self.nuisances.shape[1] + 4 and np.count_nonzero(self.fall) >= 4


def fit_zeros(measured: DropRecord, simulated: DropRecord, rows: ZeroRows, priors: ZeroPriors,
                hum_of=None) -> tuple[ZeroFit, dict]:
    """The zeros and drifts of ``measured`` against ``simulated`` (the module doc's two
    stages), and per channel the coefficients of the levitated stage's nuisances with
    their covariance (the hum's among them).  ``hum_of(t, coefficients)``: the hum those
    coefficients give at times ``t`` (None: the record has no hum)."""
    t = measured.t[rows.levitated]
    t_fall = measured.t[rows.fall]
    design = np.column_stack([np.ones_like(t), t, rows.nuisances])
    fit, rest = ZeroFit(priors), {}
    # a tolerance of 0 is a value known exactly: a prior too narrow for the data to move
    zero_sd, drift_sd = max(priors.zero, KNOWN) / INTERVAL_Z, max(priors.drift, KNOWN) / INTERVAL_Z
    for name in POSITION_COLUMNS:
        difference = channel(measured, name)[rows.levitated] - np.interp(t, simulated.t, channel(simulated, name))
        sigma = _scatter(design, difference)
        # the level (column 0) is free: zero + a static shift the model may lack; the drift's prior as a residual
        penalty = np.zeros((1, design.shape[1]))
        penalty[0, 1] = sigma / drift_sd
        stacked = np.vstack([design, penalty])
        c = np.linalg.lstsq(stacked, np.concatenate([difference, [0.0]]), rcond=None)[0]
        covariance = sigma ** 2 * np.linalg.pinv(stacked.T @ stacked)
        drift, lines = float(c[1]), c[2:2 + rows.hum_columns]
        fall = channel(measured, name)[rows.fall] - np.interp(t_fall, simulated.t, channel(simulated, name))
        fall = fall - drift * t_fall - (hum_of(t_fall, lines) if hum_of is not None and lines.size else 0.0)
        zero, zero_variance = _posterior_mean(fall, zero_sd, rows.batches)
        # the drift's own error carried into the zero over the fall's mean time
        t_mean, drift_variance = float(np.mean(t_fall)), float(covariance[1, 1])
        fit.zeros[name], fit.drifts[name] = zero, drift
        fit.covariance[name] = np.array([[zero_variance + t_mean ** 2 * drift_variance, -t_mean * drift_variance],
                                         [-t_mean * drift_variance, drift_variance]])
        rest[name] = (c[2:], covariance[2:, 2:])
    return fit, rest


def _scatter(design: np.ndarray, values: np.ndarray) -> float:
    """The std of what a least-squares fit on ``design`` leaves of ``values``."""
    left = values - design @ np.linalg.lstsq(design, values, rcond=None)[0]
    return math.sqrt(max(float(left @ left) / max(values.size - design.shape[1], 1), 1e-30))


def _posterior_mean(values: np.ndarray, prior_sd: float, batches: int) -> tuple[float, float]:
    """(mean, variance) of a constant seen in ``values`` under a zero-mean Gaussian prior of
    std ``prior_sd``.  The mean's variance is that of ``batches`` batch means over their
    number (batch means: exact for white noise, and for a correlated series, such as what
    a wrong model leaves of the fall, it counts the series' few independent pieces, so
    that a smooth mismatch cannot outweigh the prior by its many samples)."""
    batches = min(batches, values.size // 2)
    if batches < 2:
        return 0.0, prior_sd ** 2
    means = np.array([part.mean() for part in np.array_split(values, batches)])
    mean_variance = max(float(np.var(means, ddof=1)) / batches, 1e-30)
    precision = 1.0 / mean_variance + 1.0 / prior_sd ** 2
    return float(np.mean(values) / mean_variance / precision), 1.0 / precision


def with_zeros(record: DropRecord, fit: ZeroFit) -> DropRecord:
    """``record`` with the fitted zeros and drifts added to its positions."""
    added = fit.added(record.t)
    x = {p: record.x[p] + added[f"x_{p}"] for p in record.x}
    y = {p: record.y[p] + added[f"y_{p}"] for p in record.y}
    return replace(record, x=x, y=y)


def spin_columns(t: np.ndarray, speed0: float) -> np.ndarray:
    """cos/sin of the spin (what a model without the right unbalance misses before t_fail)."""
    return quasi_static_design(t, speed0, hum_hz=())[:, 2:]
