"""Mains hum on the position channels (docs/records.md, "The measurement chain"): lines at
k f0 (f0 = 50 or 60 Hz; every multiple k that the record's spectrum shows, chosen by a
test, not a fixed list) with an amplitude and phase per channel.

- ``detect_hum(record)``: whether the record carries hum, from the record alone;
- ``fit_hum(measured, simulated, lines, t_stop)``: the hum of the record against a
  simulation of it, a linear nuisance profiled out of every comparison
  (``residuals.Comparator``): no co-simulation.

Units: s, Hz, m, rad.
"""
from __future__ import annotations

import hashlib
import math
import threading
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..planes import POSITION_COLUMNS
from ..records import DropRecord
from .model import MeasurementChain
from ..levitation import settling_of
from ..rig import Rig, load_rig
from .spectrum import (HUM_FAMILIES, HUM_HARMONICS, channel, levitated_until, quasi_static_design, settling_columns,
                       sinusoid_columns, white_noise_sigma)
from .estimate import effective_chain
from .policy import DEFAULT_CHAIN_POLICY, ChainPolicy


@dataclass(frozen=True)
class HumLines:
    """Hum found on a record: the mains frequency f0 (Hz) and its harmonics, with the test
    that found it (the chi-square statistic, its threshold and degrees of freedom) and the
    levitated rotor's free modes it was told from (``levitated_modes``: complex
    eigenvalues, 1/s) and the settling time left out at the record's start (s)."""
    f0: float
    harmonics: tuple[int, ...] = HUM_HARMONICS
    statistic: float = 0.0
    threshold: float = 0.0
    dof: int = 0
    settling: tuple = ()          # the levitated rotor's free modes (complex eigenvalues, 1/s)
    settled_after: float = 0.0    # s after the record's first sample where the window starts

    @property
    def frequencies(self) -> tuple[float, ...]:
        return tuple(k * self.f0 for k in self.harmonics)


def hum_columns(t: np.ndarray, lines: HumLines) -> np.ndarray:
    """cos, sin at each line's frequency (columns, in the order of ``lines.frequencies``)."""
    return sinusoid_columns(t, lines.frequencies)


def detect_hum(record: DropRecord, chain: MeasurementChain | None = None, rig: Rig | None = None,
               policy: ChainPolicy = DEFAULT_CHAIN_POLICY) -> HumLines | None:
    """The hum family (50 or 60 Hz) the record carries, with the harmonics its spectrum
    shows, or None.

    On the samples before t_fail (the rotor levitates: quasi-static; up to the earliest
    physical failure allowed, ``chain.spectrum.levitated_until``), per position channel
    a least-squares fit on [1, t, cos/sin of the spin] (the spin: speed0 / 2 pi, physical
    motion, not hum).  Every multiple k f0 the record can carry is a candidate
    (``candidate_harmonics``: below 0.4 x the sampling rate, and as many as the window's
    samples can tell apart), and the harmonics are chosen by forward selection: the
    candidate whose cos/sin columns reduce the residual sum of squares most, summed over
    the 4 channels and divided by the noise variance (chi-square with 4 x 2 degrees of
    freedom where it carries no hum), is taken while that exceeds the chi-square quantile
    at the policy's false-alarm rate ``hum_false_alarm`` shared among the candidates
    (Bonferroni), each test given the lines already taken.  A family is detected when it
    takes a harmonic; of two detected families the larger total statistic wins.  The
    noise variance is that of the white noise before the chain's low-pass
    (``chain.spectrum.white_noise_sigma``; the low-pass passes the hum frequencies nearly
    unchanged).  ``chain`` None: the record's effective chain
    (``chain.estimate.effective_chain``).

    The rotor is quasi-static only once it has settled on its AMBs: the first decay time
    of ``levitation_settling`` after the record's first sample is left out, and the free
    response of every mode of the levitated rotor still visible then (``levitated_modes``:
    cos/sin under its decay) is a column of every fit, so that a settling drop is not read
    as hum.  A family with fewer than one cycle of f0 in what
    remains before t_fail is not tried (nothing is detected on a record that has none),
    nor one whose fit leaves more than ``hum_noise_consistency`` times the noise variance (the
    chi-square law needs the rest to be that noise), nor a record whose noise is below
    ``noise_free_share`` of the rig's stated position noise (a noise-free simulation)."""
    rig = rig or load_rig(record.rig, relative_to=Path(record.path).parent if record.path else None)
    modes, settled_after = settling_of(record, rig)
    start = record.t[0] + settled_after
    window = (record.t >= start) & (record.t < levitated_until(record))
    t = record.t[window]
    if t.size < 2:
        return None
    if chain is None:
        chain, _ = effective_chain(record, rig, policy)
    variance = white_noise_sigma(record, chain) ** 2
    if variance <= (policy.noise_free_share * rig.measurement.position_noise) ** 2:
        return None       # a noise-free simulation: no noise for the chi-square law to stand on
    values = np.column_stack([channel(record, name)[window] for name in POSITION_COLUMNS])
    base = np.column_stack([quasi_static_design(t, record.speed0, hum_hz=()),
                            settling_columns(t, modes, record.t[0], settled_after, policy.mode_visible)])
    found = []
    for f0 in HUM_FAMILIES:
        if t[-1] - t[0] < 1.0 / f0:
            continue
        candidates = candidate_harmonics(f0, record.rate, t.size, base.shape[1])
        lines = _select_harmonics(t, values, base, f0, candidates, variance, policy.hum_false_alarm)
        if lines is None:
            continue
        design = np.column_stack([base, hum_columns(t, lines)])
        left = _rss(design, values)
        if float(np.sum(left)) > policy.hum_noise_consistency * variance * (values.size - values.shape[1] * design.shape[1]):
            continue
        found.append(replace(lines, settling=modes, settled_after=settled_after))
    return max(found, key=lambda lines: lines.statistic) if found else None


def candidate_harmonics(f0: float, rate: float, samples: int, base_columns: int) -> tuple[int, ...]:
    """The multiples k of f0 a record can show as hum: k f0 below 0.4 x the sampling rate
    (nearer Nyquist an anti-aliasing filter takes them, and a line there is told from the
    noise by few samples per cycle), and no more than a quarter of the levitated window's
    samples spent on columns (two per harmonic, with the quasi-static ones), so that the
    noise keeps three quarters of the degrees of freedom."""
    by_rate = int(math.floor(0.4 * rate / f0 + 1e-9))
    by_samples = (samples // 4 - base_columns) // 2
    return tuple(range(1, max(0, min(by_rate, by_samples)) + 1))


def _select_harmonics(t, values, base, f0, candidates, variance, false_alarm: float) -> HumLines | None:
    """Forward selection of ``detect_hum``: the harmonics of f0 the levitated ``values``
    (samples x channels) show beyond ``base``, as HumLines (statistic: their total
    reduction in noise variances; threshold: the per-test quantile), or None."""
    if not candidates:
        return None
    from scipy.stats import chi2   # scipy.stats costs start-up time; only the test needs it
    dof = 2 * values.shape[1]
    threshold = float(chi2.isf(false_alarm / len(candidates), dof))
    factors = _factors(t, base, f0, candidates)
    chosen, total = [], 0.0
    while len(chosen) < len(candidates):
        q, bases = factors.given(chosen)
        rest = values - q @ (q.T @ values)
        gains = {k: float(np.sum((basis.T @ rest) ** 2)) / variance for k, basis in bases.items()}
        best = max(gains, key=gains.get)
        if gains[best] <= threshold:
            break
        chosen.append(best)
        total += gains[best]
    if not chosen:
        return None
    return HumLines(f0, tuple(sorted(chosen)), total, threshold, dof * len(chosen))


class _Factors:
    """The QR factors of one forward selection's designs (``_select_harmonics``): for the
    lines already chosen, the orthonormal basis ``q`` of the base and their columns, and
    for each candidate k the orthonormal basis of its cos/sin columns made orthogonal to
    ``q``, whose squared projection of the rest is the residual sum of squares that line
    removes.  They depend on the times, the base and the lines alone, not on the samples."""

    def __init__(self, t, base, f0, candidates):
        self._columns = {k: hum_columns(t, HumLines(f0, (k,))) for k in candidates}
        self._base = base
        self._given = {}

    def given(self, chosen) -> tuple:
        """(q, {k: the candidate's basis} for every candidate not in ``chosen``) with the
        lines ``chosen`` taken."""
        key = tuple(chosen)
        if key not in self._given:
            q, _ = np.linalg.qr(np.column_stack([self._base] + [self._columns[k] for k in key]))
            self._given[key] = (q, {k: np.linalg.qr(lines - q @ (q.T @ lines))[0]
                                    for k, lines in self._columns.items() if k not in key})
        return self._given[key]


# A floor's noise part re-measures one simulation with several noise seeds and tests each
# re-measurement for hum as the record was (fitting.noise): the same times, spin and
# candidate lines every time, so the selections share their QR factors, kept here by the
# bytes of what they depend on (D14's eight twins: 1.9-2.6 s -> 0.4-0.5 s in one process with
# a threaded BLAS, 0.46-0.54 -> 0.41 s with one thread as the workers run; docs/diagnosis.md,
# "Cost").  A process keeps the last few records' (memory: samples x 2 floats per candidate
# and selection step).
_KEPT_FACTORS: dict = {}
_KEPT_LOCK = threading.Lock()
KEPT_SELECTIONS = 8      # two hum families of four records (a campaign's)


def _factors(t, base, f0, candidates) -> _Factors:
    key = hashlib.blake2b(np.ascontiguousarray(t).tobytes() + np.ascontiguousarray(base).tobytes()
                          + repr((f0, tuple(candidates), base.shape)).encode(), digest_size=16).digest()
    with _KEPT_LOCK:
        factors = _KEPT_FACTORS.pop(key, None) or _Factors(t, base, f0, candidates)
        _KEPT_FACTORS[key] = factors                      # the newest last
        while len(_KEPT_FACTORS) > KEPT_SELECTIONS:
            _KEPT_FACTORS.pop(next(iter(_KEPT_FACTORS)))
    return factors


def _rss(design: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Residual sum of squares of each column of ``values`` after a least-squares fit."""
    coefficients = np.linalg.lstsq(design, values, rcond=None)[0]
    return np.sum((values - design @ coefficients) ** 2, axis=0)


@dataclass
class HumFit:
    """The hum fitted on a record: per channel the cos/sin coefficients of each line (m)
    and their covariance."""
    lines: HumLines
    coefficients: dict = field(default_factory=dict)   # channel -> array (cos, sin per line)
    covariance: dict = field(default_factory=dict)     # channel -> matrix of those

    def signals(self, t: np.ndarray) -> dict[str, np.ndarray]:
        """The hum of each channel at times ``t`` (m)."""
        columns = hum_columns(t, self.lines)
        return {name: columns @ c for name, c in self.coefficients.items()}

    def as_dict(self) -> dict:
        """For the JSON: per channel and line, amplitude A (m) with its standard error and
        phase (rad) with its standard error, the hum being A cos(2 pi f t - phase)."""
        out = {"hum_hz": self.lines.f0, "statistic": self.lines.statistic, "threshold": self.lines.threshold,
               "channels": {}}
        for name, c in self.coefficients.items():
            lines = []
            for j, hz in enumerate(self.lines.frequencies):
                a, b = c[2 * j], c[2 * j + 1]
                cov = self.covariance[name][2 * j:2 * j + 2, 2 * j:2 * j + 2]
                amplitude = math.hypot(a, b)
                grad_a = np.array([a, b]) / max(amplitude, 1e-300)
                grad_p = np.array([-b, a]) / max(amplitude ** 2, 1e-300)
                lines.append({"hz": hz, "amplitude": amplitude,
                              "amplitude_se": math.sqrt(max(float(grad_a @ cov @ grad_a), 0.0)),
                              "phase": math.atan2(b, a),
                              "phase_se": math.sqrt(max(float(grad_p @ cov @ grad_p), 0.0))})
            out["channels"][name] = lines
        return out


def fit_hum_lines(measured: DropRecord, simulated: DropRecord, lines: HumLines, t_stop: float) -> HumFit:
    """Per channel, least squares of (measured - simulated) on [1, t, the hum columns] plus
    the quasi-static nuisances of ``detect_hum`` (cos/sin of the spin, the levitation's
    settling mode: what a model without unbalance misses before t_fail), over the samples
    from the first settling time after the record's start up to ``t_stop``; the
    simulation is taken on the record's samples (linear interpolation where its grid
    differs).  ``Comparator`` stops where the levitation may end
    (``chain.spectrum.levitated_until``): after it a wrong model's mismatch (or a wrong
    failure instant) would leak into the lines."""
    start = measured.t[0] + lines.settled_after
    keep = (measured.t >= start) & (measured.t <= t_stop)
    if np.count_nonzero(keep) < 4 * len(lines.frequencies) + 8:
        keep = measured.t <= t_stop        # too short a window after the settling: all of it
    t = measured.t[keep]
    design = np.column_stack([hum_columns(t, lines), quasi_static_design(t, measured.speed0, hum_hz=()),
                              settling_columns(t, lines.settling, measured.t[0], lines.settled_after)])
    hum = slice(0, 2 * len(lines.frequencies))
    fit = HumFit(lines)
    gram_inverse = np.linalg.pinv(design.T @ design)
    for name in POSITION_COLUMNS:
        model = np.interp(t, simulated.t, channel(simulated, name))
        difference = channel(measured, name)[keep] - model
        c = np.linalg.lstsq(design, difference, rcond=None)[0]
        residual = difference - design @ c
        scale = float(residual @ residual) / max(t.size - design.shape[1], 1)
        fit.coefficients[name] = c[hum]
        fit.covariance[name] = scale * gram_inverse[hum, hum]
    return fit


def fit_hum(measured: DropRecord, simulated: DropRecord, lines: HumLines, t_stop: float) -> dict[str, np.ndarray]:
    """The hum of each position channel ("x_A", ...) over the whole record (m): the line
    part of ``fit_hum_lines``, evaluated at the record's samples."""
    return fit_hum_lines(measured, simulated, lines, t_stop).signals(measured.t)


def with_hum(record: DropRecord, fit: HumFit) -> DropRecord:
    """``record`` with the fitted hum added to its positions (at its own samples)."""
    hum = fit.signals(record.t)
    x = {p: record.x[p] + hum[f"x_{p}"] for p in record.x}
    y = {p: record.y[p] + hum[f"y_{p}"] for p in record.y}
    return replace(record, x=x, y=y)
