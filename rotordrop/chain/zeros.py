"""The data sheet's tolerances of the measurement chain's linear nuisances (``ZeroPriors``:
the probes' gains, zeros and drifts; docs/rigs.md, "Priors"), and the drifts, fitted in
every comparison where a drift tolerance is stated (docs/records.md, "Zeros and drifts";
issue 28).  The gains and zeros are profiled out of the metric itself
(``fitting.chain_profile``): what tells a zero from a bearing offset or a static force is
the whole drop, and a model the record rejects must not have its zero take what it lacks.

A probe reads gain x position + zero + drift x t; it drifts with its temperature.  The
drift is linear in the reading, so it is solved in closed form for every simulation
compared, on **the levitated samples** (after the levitation has settled, before the
earliest physical failure, ``chain.spectrum.levitated_until``): per channel, record -
simulation on [1, t, cos/sin of the spin, the levitated rotor's free modes, the hum's
lines], the drift's prior (``drift_tolerance``, a 95 % half-width) as an extra residual
(a penalised least squares).  The level (column 1) is free: a static force the model
lacks (a side load on AMBs of finite stiffness: 24 um on D07) shifts the levitated rotor
as a zero does.  The drift (with the hum) is taken off the record over the whole record,
so the comparison sees the physics apart from the chain.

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
        return cls(float(stated.get("zero_tolerance", m.zero_tolerance)),
                   float(stated.get("drift_tolerance", m.drift_tolerance)),
                   float(stated.get("gain_tolerance", m.gain_tolerance)), known)


@dataclass
class ZeroFit:
    """The zeros (m; the comparison's are 0, the profile reads the record off its own,
    ``fitting.chain_profile``) and drifts (m/s, from the record's t = 0) per channel, with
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
    """The levitated samples the drifts are fitted on (``levitated``, a boolean mask over
    the record's samples) and their nuisance columns (``nuisances``: samples of
    ``levitated`` x columns; the hum's lines first, ``hum_columns`` of them)."""
    levitated: np.ndarray
    nuisances: np.ndarray
    hum_columns: int = 0

    @property
    def usable(self) -> bool:
        return np.count_nonzero(self.levitated) >= self.nuisances.shape[1] + 4


def fit_drifts(measured: DropRecord, simulated: DropRecord, rows: ZeroRows,
               priors: ZeroPriors) -> tuple[ZeroFit, dict]:
    """The drifts of ``measured`` against ``simulated`` on the levitated samples (the module
    doc), the zeros 0, and per channel the coefficients of the levitated stage's nuisances
    with their covariance (the hum's among them)."""
    t = measured.t[rows.levitated]
    design = np.column_stack([np.ones_like(t), t, rows.nuisances])
    fit, rest = ZeroFit(priors), {}
    drift_sd = max(priors.drift, KNOWN) / INTERVAL_Z    # a tolerance of 0: a prior too narrow for the data to move
    for name in POSITION_COLUMNS:
        difference = channel(measured, name)[rows.levitated] - np.interp(t, simulated.t, channel(simulated, name))
        sigma = _scatter(design, difference)
        # the level (column 0) is free: zero + a static shift the model may lack; the drift's prior as a residual
        penalty = np.zeros((1, design.shape[1]))
        penalty[0, 1] = sigma / drift_sd
        stacked = np.vstack([design, penalty])
        c = np.linalg.lstsq(stacked, np.concatenate([difference, [0.0]]), rcond=None)[0]
        covariance = sigma ** 2 * np.linalg.pinv(stacked.T @ stacked)
        fit.zeros[name], fit.drifts[name] = 0.0, float(c[1])
        fit.covariance[name] = np.array([[0.0, 0.0], [0.0, float(covariance[1, 1])]])
        rest[name] = (c[2:], covariance[2:, 2:])
    return fit, rest


def _scatter(design: np.ndarray, values: np.ndarray) -> float:
    """The std of what a least-squares fit on ``design`` leaves of ``values``."""
    left = values - design @ np.linalg.lstsq(design, values, rcond=None)[0]
    return math.sqrt(max(float(left @ left) / max(values.size - design.shape[1], 1), 1e-30))


def with_zeros(record: DropRecord, fit: ZeroFit) -> DropRecord:
    """``record`` with the fitted zeros and drifts added to its positions."""
    added = fit.added(record.t)
    x = {p: record.x[p] + added[f"x_{p}"] for p in record.x}
    y = {p: record.y[p] + added[f"y_{p}"] for p in record.y}
    return replace(record, x=x, y=y)


def spin_columns(t: np.ndarray, speed0: float) -> np.ndarray:
    """cos/sin of the spin (what a model without the right unbalance misses before t_fail)."""
    return quasi_static_design(t, speed0, hum_hz=())[:, 2:]
