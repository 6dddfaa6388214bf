"""The probes' zeros and drifts, profiled out of every comparison (docs/records.md, "Zeros
and drifts"; issue 28).

A probe reads gain x position + zero + drift x t: its zero is where it was set (on the
bearing centre, found by touching the backup bearing round its clearance, to within tens
of um) and it drifts with its temperature.  Neither is physics, and both are linear in
the reading, so they are solved in closed form for every simulation compared: on the
samples where the rotor is known to levitate (before the earliest physical failure,
``chain.spectrum.levitated_until``, after the levitation has settled), the difference
record - simulation, per channel, is fitted by least squares on

    [1, t, cos/sin of the spin, the levitated rotor's free modes, the hum's lines]

with the data sheet's tolerances as Gaussian priors on the zero and the drift (a
penalised least squares: the prior as two extra residuals, ``[measurement]``
``zero_tolerance`` and ``drift_tolerance``, 95 % half-widths; docs/rigs.md, "Priors").
The fitted zero and drift (with the hum when the record has it) are then added to the
simulation over the whole record, so the comparison sees the physics apart from the
chain.  The levitated samples are no part of the metric (it starts at t_fail), so the
fit takes nothing from the evidence the physics is judged by; what it gives up is that
a physical cause of a static shift before the failure (a side load pushing the rotor off
its AMBs' centre) can no longer be told from a zero by the levitated position alone: it
is then told by the drop itself (where the rotor rests, how it whirls).

The floor's noise part re-measures the model's simulation with noise through the same
comparison (``fitting.noise``), so what the fit's own noise does to every residual (a
drift fitted over ~40 ms and carried over the record) is in the floor.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..confidence import INTERVAL_Z
from ..planes import POSITION_COLUMNS
from ..records import DropRecord
from .spectrum import channel, quasi_static_design


@dataclass(frozen=True)
class OffsetPriors:
    """The data sheet's 95 % half-widths of a probe's zero (m) and drift (m/s)."""
    zero: float
    drift: float

    @classmethod
    def of(cls, record: DropRecord, rig) -> "OffsetPriors":
        """The rig's ``[measurement]`` tolerances, the record's own where it states them."""
        stated = record.measurement or {}
        m = rig.measurement
        return cls(float(stated.get("zero_tolerance", m.zero_tolerance)),
                   float(stated.get("drift_tolerance", m.drift_tolerance)))


@dataclass
class OffsetFit:
    """The zeros (m) and drifts (m/s, from the record's t = 0) fitted per channel, with
    their 2 x 2 covariances (posterior, the prior included), and the hum's coefficients
    when the fit carried its lines (``hum.HumFit``)."""
    priors: OffsetPriors
    zeros: dict = field(default_factory=dict)
    drifts: dict = field(default_factory=dict)
    covariance: dict = field(default_factory=dict)
    hum: object = None

    def offsets(self, t: np.ndarray) -> dict[str, np.ndarray]:
        t = np.asarray(t, float)
        return {c: self.zeros[c] + self.drifts[c] * t for c in self.zeros}

    def as_dict(self) -> dict:
        """For the JSON: per channel the zero (m) and drift (m/s) with 95 % intervals and
        the prior each was fitted under (never at a bound: a prior has none)."""
        out = {"prior_95": {"zero": self.priors.zero, "drift": self.priors.drift}, "channels": {}}
        for c in self.zeros:
            se = np.sqrt(np.clip(np.diag(self.covariance[c]), 0.0, None))
            out["channels"][c] = {
                "zero": self.zeros[c], "zero_interval": [self.zeros[c] - INTERVAL_Z * se[0],
                                                         self.zeros[c] + INTERVAL_Z * se[0]],
                "drift": self.drifts[c], "drift_interval": [self.drifts[c] - INTERVAL_Z * se[1],
                                                            self.drifts[c] + INTERVAL_Z * se[1]],
                "at_prior_edge": bool(abs(self.zeros[c]) > self.priors.zero or abs(self.drifts[c]) > self.priors.drift)}
        return out


def levitated_window(record: DropRecord, settled_after: float, t_stop: float) -> np.ndarray:
    """The samples the offsets are fitted on: from the levitation's settling to ``t_stop``."""
    keep = (record.t >= record.t[0] + settled_after) & (record.t <= t_stop)
    return keep if np.count_nonzero(keep) >= 16 else record.t <= t_stop


def fit_offsets(measured: DropRecord, simulated: DropRecord, keep: np.ndarray, nuisances: np.ndarray,
                priors: OffsetPriors) -> tuple[OffsetFit, dict]:
    """Per channel, the penalised least squares of (measured - simulated) on ``keep``'s
    samples over [1, t, ``nuisances``] (columns on those samples: the spin, the free
    modes, the hum's lines), the zero and drift under ``priors``.  Returns the fit and,
    per channel, the coefficients of ``nuisances`` (the hum's among them)."""
    t = measured.t[keep]
    n_extra = nuisances.shape[1]
    design = np.column_stack([np.ones_like(t), t, nuisances])
    fit, rest = OffsetFit(priors), {}
    prior_sd = np.array([priors.zero, priors.drift]) / INTERVAL_Z
    for name in POSITION_COLUMNS:
        model = np.interp(t, simulated.t, channel(simulated, name))
        difference = channel(measured, name)[keep] - model
        plain = np.linalg.lstsq(design, difference, rcond=None)[0]
        left = difference - design @ plain
        sigma = math.sqrt(max(float(left @ left) / max(t.size - design.shape[1], 1), 1e-30))
        # the prior as two extra residuals, in the data's units: (coefficient / prior sd) x sigma
        penalty = np.zeros((2, design.shape[1]))
        penalty[0, 0], penalty[1, 1] = sigma / prior_sd[0], sigma / prior_sd[1]
        stacked = np.vstack([design, penalty])
        target = np.concatenate([difference, np.zeros(2)])
        c = np.linalg.lstsq(stacked, target, rcond=None)[0]
        covariance = sigma ** 2 * np.linalg.pinv(stacked.T @ stacked)
        fit.zeros[name], fit.drifts[name] = float(c[0]), float(c[1])
        fit.covariance[name] = covariance[:2, :2]
        rest[name] = (c[2:2 + n_extra], covariance[2:, 2:])
    return fit, rest


def with_offsets(record: DropRecord, fit: OffsetFit) -> DropRecord:
    """``record`` with the fitted zeros and drifts added to its positions."""
    offsets = fit.offsets(record.t)
    x = {p: record.x[p] + offsets[f"x_{p}"] for p in record.x}
    y = {p: record.y[p] + offsets[f"y_{p}"] for p in record.y}
    return replace(record, x=x, y=y)


def spin_columns(t: np.ndarray, speed0: float) -> np.ndarray:
    """cos/sin of the spin (what a model without the right unbalance misses before t_fail)."""
    return quasi_static_design(t, speed0, hum_hz=())[:, 2:]
