"""The floor: what a *correct* model still leaves in the comparison's residual vector
(docs/diagnosis.md, "The floor").

A model with the right physics and the right parameters does not reproduce a record
exactly.  Per residual, four independent parts add up in variance:

- ``noise``: the record's measurement noise (``fitting.noise.noise_variance``: the model's own
  simulation re-measured with the record's noise);
- ``numerical``: the simulation's own error, estimated as the change when the master's
  tolerance is tightened by the policy's ``tighter`` and its step bound is the drop's default
  (the evaluations run at a 4x longer one: a rerun of the same model);
- ``predictability``: how far the drop itself lets a model predict.  The rotor's tilt
  and whirl late in a drop are chaotic: a perturbation far below anything measurable (a
  ``speed_nudge`` of 1e-3 rad/s on the speed at t_fail, 500 x below the speed sensor's
  noise) grows past the sensor noise within 0.1-0.2 s.  The spread between the model and
  its nudged twin is what no model can predict;
- ``allowance``: a stated model-form allowance per residual block
  (``model_file.DEFAULT_ALLOWANCE``, settable in the model file under ``[allowance]``): what a second, independent
  implementation of the same physics leaves beyond the three parts above (modal
  truncation, contact and coupling details).

Two runs give one-sample estimates of the numerical and predictability variances; they
are averaged over neighbouring residuals of the same kind (the policy's ``smooth_samples``
along the early trajectory, ``smooth_windows`` windows along the record), so the floor is a local
mean square rather than one chi-square draw per residual.

``Floor.whitened(r)`` is the RMS of r in floor units: about 1 for a correct model (0.75-0.92
on the seven independent development records with their true parameters).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import uniform_filter1d

from ..analysis.residuals import Block
from ..model_file import DEFAULT_ALLOWANCE
from ..simulation.cosim import CONTACT_MAX_STEP
from .policy import DEFAULT_POLICY, DiagnosisPolicy


def floor_variants(policy: DiagnosisPolicy = DEFAULT_POLICY) -> dict:
    """The floor's two reruns of a model: the numerical-error rerun at a tighter tolerance
    and the drop's step bound (the evaluations run at evaluator.EVALUATION_MAX_STEP), and
    the predictability twin nudged in its speed at t_fail."""
    return {"tight": {"tolerance_factor": policy.tighter, "max_step": CONTACT_MAX_STEP},
            "nudged": {"speed0_offset": policy.speed_nudge}}


VARIANTS = floor_variants()   # the default policy's


def _smooth(values: np.ndarray, blocks: list[Block], policy: DiagnosisPolicy) -> np.ndarray:
    out = np.array(values, dtype=float)
    for b in blocks:
        part = out[b.start:b.stop]
        if b.name == "features" or part.size == 0:
            continue
        if b.name == "trajectory":
            shaped = part.reshape(b.rows, -1)
            out[b.start:b.stop] = uniform_filter1d(shaped, policy.smooth_samples, axis=1, mode="nearest").ravel()
        else:
            shaped = part.reshape(-1, b.rows)
            out[b.start:b.stop] = uniform_filter1d(shaped, policy.smooth_windows, axis=0, mode="nearest").ravel()
    return out


def allowance_variance(blocks: list[Block], allowance: dict | None = None) -> np.ndarray:
    """Per residual, the allowance's variance in the metric's (scaled) units."""
    stds = {**DEFAULT_ALLOWANCE, **(allowance or {})}
    size = max((b.stop for b in blocks), default=0)
    out = np.zeros(size)
    for b in blocks:
        out[b.start:b.stop] = (stds.get(b.name, 0.0) * b.scale) ** 2
    return out


@dataclass
class Floor:
    """Per-residual variances of the four parts (see the module doc)."""
    noise: np.ndarray
    numerical: np.ndarray
    predictability: np.ndarray
    allowance: np.ndarray
    blocks: list
    coherent_spans: int = DEFAULT_POLICY.coherent_spans   # the policy's: evidence units per window statistic
    nuisances: int = 0    # the chain's parameters every comparison fits on the residuals' samples (gains, zeros)
    profile: object = None  # the channel gains profiled out of every residual vector judged
                            # (``chain_profile.ChainProfile``; None: none open)

    @property
    def variance(self) -> np.ndarray:
        return self.noise + self.numerical + self.predictability + self.allowance

    def profiled(self, residuals) -> np.ndarray:
        """``residuals`` (a whole vector) with the channel gains profiled out
        (``chain_profile``): what every judgement under this floor sees."""
        residuals = np.asarray(residuals, float)
        return residuals if self.profile is None else self.profile.profiled(residuals)

    def whitened(self, residuals, variance: np.ndarray | None = None) -> float:
        """RMS of ``residuals`` in units of the floor, the chain profiled out (or of ``variance``, as they are)."""
        residuals = np.asarray(residuals, float)
        if variance is None:
            residuals = self.profiled(residuals)
        variance = self.variance if variance is None else variance
        if residuals.size != variance.size:
            return float("inf")
        return float(np.sqrt(np.mean(residuals ** 2 / variance)))

    def noise_stds(self, residuals) -> float:
        """RMS of ``residuals`` in units of the measurement noise alone (the chain profiled out)."""
        return self.whitened(self.profiled(residuals), self.noise)

    def parts(self) -> dict:
        """Each part as the metric's RMS error it alone would give (drop-residual/1 units),
        and its share of the floor's variance."""
        total = float(np.sum(self.variance))
        return {name: {"rms": float(math.sqrt(np.mean(v))), "share": float(np.sum(v) / total) if total else 0.0}
                for name, v in (("noise", self.noise), ("numerical", self.numerical),
                                ("predictability", self.predictability), ("allowance", self.allowance))}

    def band(self) -> float:
        """The metric's RMS error a correct model reaches: sqrt(mean of the floor variance)."""
        return float(math.sqrt(np.mean(self.variance)))

    def effective_count(self, residuals) -> float:
        """Effective number of independent pieces of evidence in ``residuals`` (floor units).

        Per block, the floor's variance has a white part (the noise, share f) and parts
        that are coherent over long stretches (numerical error, predictability, allowance):
        a model-form discrepancy moves a whole phase of the drop the same way.  The white
        part counts n (1 - rho) / (1 + rho) residuals (the AR(1) effective sample size, rho
        the lag-1 autocorrelation along time); the coherent part counts one unit per
        coherent stretch (``coherent_units``).  They combine as the variance of a mean
        does: n_eff = 1 / (f^2 / n_white + (1 - f)^2 / n_coherent)."""
        return self.unprofiled_count(self.profiled(residuals) / np.sqrt(self.variance))

    def unprofiled_count(self, z) -> float:
        """``effective_count`` of a whitened vector ``z`` as it is (no gains profiled)."""
        z = np.asarray(z, float)
        total = 0.0
        for b in self.blocks:
            part = z[b.start:b.stop]
            if part.size < 3:
                total += part.size
                continue
            series = part.reshape(b.rows, -1) if b.along_time_axis else part.reshape(-1, b.rows).T
            rho = _lag1(series)
            white = part.size * (1.0 - rho) / (1.0 + rho)
            share = float(np.mean(self.noise[b.start:b.stop] / self.variance[b.start:b.stop]))
            coherent = coherent_units(b, self.coherent_spans)
            total += 1.0 / (share ** 2 / white + (1.0 - share) ** 2 / coherent)
        # what the comparison's own nuisance fits spend of it (their degrees of freedom)
        return max(total - self.nuisances, 1.0)

    def remaining(self, residuals) -> dict:
        """What is left: RMS in noise stds and in floor units, per block too (the chain profiled out)."""
        r = self.profiled(residuals)
        per_block = {}
        for b in self.blocks:
            sl = slice(b.start, b.stop)
            if b.stop > b.start:
                per_block[b.name] = {"noise_stds": self.whitened(r[sl], self.noise[sl]),
                                     "floor_units": self.whitened(r[sl], self.variance[sl])}
        return {"noise_stds": self.whitened(r, self.noise), "floor_units": self.whitened(r, self.variance),
                "blocks": per_block}

    def structure(self, residuals, labels: dict) -> dict:
        """The share of the excess over the floor carried by each labelled group of
        residuals (``labels``: group name -> index array): one plane, one direction, one
        phase standing out is the signature of physics outside the catalog."""
        r = self.profiled(residuals)
        excess = np.maximum(r ** 2 / self.variance - 1.0, 0.0)
        total = float(np.sum(excess))
        return {name: float(np.sum(excess[idx]) / total) if total else 0.0 for name, idx in labels.items()}


def coherent_units(block: Block, spans: int = DEFAULT_POLICY.coherent_spans) -> int:
    """Stretches of ``block`` over which a model-form discrepancy is taken as coherent: the
    early trajectory's rows each over its whole span; each window statistic over
    ``spans`` stretches of the record; each feature alone."""
    if block.name == "trajectory":
        return block.rows
    if block.name == "windows":
        windows = (block.stop - block.start) // block.rows
        return block.rows * min(spans, max(windows, 1))
    return block.stop - block.start


def _lag1(series: np.ndarray) -> float:
    """Mean lag-1 autocorrelation of the rows of ``series`` (clipped to [0, 0.99])."""
    x = series - series.mean(axis=1, keepdims=True)
    num = np.sum(x[:, 1:] * x[:, :-1])
    den = np.sum(x * x)
    return float(np.clip(num / den, 0.0, 0.99)) if den > 0 else 0.0


def build_floor(noise_variance: np.ndarray, residuals: np.ndarray, tight: np.ndarray | None,
                nudged: np.ndarray | None, blocks: list[Block], allowance: dict | None = None,
                policy: DiagnosisPolicy = DEFAULT_POLICY) -> Floor:
    """The floor of a model from its residuals, those of its tighter-tolerance rerun and
    those of its nudged twin (either may be None: that part is then zero), averaged and
    counted as ``policy`` says."""
    zero = np.zeros_like(noise_variance)
    numerical = zero if tight is None else _smooth((tight - residuals) ** 2, blocks, policy)
    # two members: the sample variance of (r, r_nudged) is half their squared difference
    predictability = zero if nudged is None else _smooth(0.5 * (nudged - residuals) ** 2, blocks, policy)
    return Floor(noise_variance, numerical, predictability, allowance_variance(blocks, allowance), blocks,
                 policy.coherent_spans)


def information_criterion(floor_count: float, whitened: float, n_parameters: int) -> float:
    """BIC under the inflated Gaussian noise model, up to a constant shared by all
    candidates of one record: n_eff W^2 + k ln n_eff (lower is better)."""
    return floor_count * whitened ** 2 + n_parameters * math.log(max(floor_count, 2.0))
