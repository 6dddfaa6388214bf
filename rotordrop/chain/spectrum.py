"""The record's noise as it is (docs/records.md, "The measurement chain"): its colour, from
the probes' low-pass, measured from the record itself.

- ``estimate_probe_bandwidth(record)``: the cutoff and order (first, else second) of a
  low-pass the position noise went through, or None when white noise explains it;
- ``white_noise_sigma(record, chain)``: the std of the white noise before the chain's
  low-pass (what the virtual instrumentation adds before filtering), from the 4th
  differences, corrected for the low-pass;
- ``estimate_noise_sigma(values)``: the std of white noise on one channel, from its 4th
  differences.

Before t_fail the rotor levitates: the positions are quasi-static (a trend, the
once-per-revolution whirl, perhaps mains hum) plus noise.  ``quasi_static_design`` holds
those columns; what the least-squares fit on them leaves is the noise.

Units: Hz, s, m.
"""
from __future__ import annotations

import math
from math import comb

import numpy as np

from ..planes import POSITION_COLUMNS
from ..records import DropRecord
from .filters import impulse_response
from .model import MAX_OFFSET, MeasurementChain
from .policy import DEFAULT_CHAIN_POLICY, ChainPolicy

HUM_FAMILIES = (50.0, 60.0)      # Hz, mains frequencies
HUM_HARMONICS = (1, 2, 3)        # multiples of the mains frequency fitted
DIFFERENCE_ORDERS = (1, 2, 4)    # differences whose variances show the noise's colour
def estimate_noise_sigma(values: np.ndarray) -> float:
    """Std of white measurement noise on one channel, from the data itself (m).

    The 4th difference of a smooth motion sampled at 20 kHz is tiny, while white noise of
    std s gives a 4th difference of std s*sqrt(70); the median absolute value (MAD, scaled
    by 1.4826 for a Gaussian) ignores the few samples at impacts where the motion itself
    has a large 4th difference."""
    values = np.asarray(values, dtype=float)
    if values.size < 6:
        return 0.0
    d4 = np.diff(values, 4)
    return float(1.4826 * np.median(np.abs(d4)) / math.sqrt(70.0))


def channel(record: DropRecord, name: str) -> np.ndarray:
    axis, plane = name.split("_")
    return (record.x if axis == "x" else record.y)[plane]


def quasi_static_design(t: np.ndarray, speed0: float, hum_hz=HUM_FAMILIES) -> np.ndarray:
    """Columns of the levitating rotor's positions: 1, t, cos/sin of the spin (speed0,
    rad/s) and cos/sin at k f0 (k in HUM_HARMONICS) for each f0 of ``hum_hz``."""
    t = np.asarray(t, dtype=float)
    tc = t - t.mean()
    columns = [np.ones_like(t), tc]
    angles = [abs(speed0) * t] if speed0 else []
    angles += [2.0 * math.pi * k * f0 * t for f0 in hum_hz for k in HUM_HARMONICS]
    for angle in angles:
        columns += [np.cos(angle), np.sin(angle)]
    return np.column_stack(columns)


def sinusoid_columns(t: np.ndarray, frequencies) -> np.ndarray:
    """cos, sin at each of ``frequencies`` (Hz), in their order (columns)."""
    t = np.asarray(t, dtype=float)
    return np.column_stack([f(2.0 * math.pi * hz * t) for hz in frequencies for f in (np.cos, np.sin)])


def settling_columns(t: np.ndarray, modes, t_start: float, settled_after: float,
                     visible: float = DEFAULT_CHAIN_POLICY.mode_visible) -> np.ndarray:
    """cos/sin under each free mode's decay from ``t_start`` (``levitation.settling_of``),
    for the modes still visible ``settled_after`` s after it (amplitude above ``visible``
    of their start: the policy's ``mode_visible``): the columns of a fit on the levitated
    samples."""
    columns = []
    for root in modes:
        if math.exp(root.real * settled_after) < visible:
            continue
        envelope = np.exp(root.real * (t - t_start))
        columns += [envelope * np.cos(abs(root.imag) * t), envelope * np.sin(abs(root.imag) * t)]
    return np.column_stack(columns) if columns else np.zeros((t.size, 0))


def levitated_until(record: DropRecord) -> float:
    """The end of the samples known to be levitated (s): the earliest the physical failure
    may come, onset.MAX_OFFSET before the logged t_fail (a trigger, not the physics)."""
    return record.t_fail - MAX_OFFSET


def pre_failure_noise(record: DropRecord, hum_lines=None, start: float = 0.0) -> dict[str, np.ndarray]:
    """Per position channel, the levitated samples (``levitated_until``; from ``start`` s
    after the record's first: the levitation's settling from rest left out) minus their
    least-squares fit on ``quasi_static_design`` (50 and 60 Hz families both, harmonics
    1-3) and on the lines of ``hum_lines`` (``chain.hum.HumLines``: the record's hum, whose
    harmonics may reach the 10th) beyond those: the noise."""
    before = (record.t < levitated_until(record)) & (record.t >= record.t[0] + start)
    if np.count_nonzero(before) < 50:      # a record too short to leave its settling out
        before = record.t < levitated_until(record)
    t = record.t[before]
    design = quasi_static_design(t, record.speed0)
    extra = [k * hum_lines.f0 for k in (hum_lines.harmonics if hum_lines is not None else ()) if k not in HUM_HARMONICS]
    if extra:
        design = np.column_stack([design, sinusoid_columns(t, extra)])
    values = np.column_stack([channel(record, name)[before] for name in POSITION_COLUMNS])
    coefficients = np.linalg.lstsq(design, values, rcond=None)[0]
    residual = values - design @ coefficients
    return {name: residual[:, k] for k, name in enumerate(POSITION_COLUMNS)}


# ----- the colour of the noise ------------------------------------------------------------------------------------------
def difference_kernel(m: int) -> np.ndarray:
    """The m-th difference as a convolution kernel ([1, -1], [1, -2, 1], ...)."""
    return np.diff(np.r_[np.zeros(m), 1.0, np.zeros(m)], m)


def first_order_noise_response(rate: float, bandwidth: float, decay: float = 40.0) -> np.ndarray:
    """The first-order low-pass's response to one sample of held white noise
    (``chain.impulse_response(rate, bandwidth, 1, hold="step")``), in closed form: 0, then
    (1 - a) a^(k-1), a = exp(-2 pi bandwidth / rate); it spares the grid of
    ``estimate_probe_bandwidth`` a matrix exponential per cutoff."""
    a = math.exp(-2.0 * math.pi * bandwidth / rate)
    n = max(64, int(math.ceil(decay * rate / (2.0 * math.pi * bandwidth))))
    return np.r_[0.0, (1.0 - a) * a ** np.arange(n - 1)]


def _noise_response(rate: float, bandwidth: float, order: int, decay: float) -> np.ndarray:
    """The low-pass's response to one sample of held white noise: first order in closed
    form (``first_order_noise_response``), second order by the filter itself."""
    if order == 1:
        return first_order_noise_response(rate, bandwidth, decay)
    return impulse_response(rate, bandwidth, order, hold="step", decay=decay)


def _gains(rate: float, bandwidth: float | None, order: int = 1) -> np.ndarray:
    """Variance of each difference of unit white noise through a low-pass of cutoff
    ``bandwidth`` and ``order`` (None: no filter): sum of the squared filtered kernel."""
    if not bandwidth:
        return np.array([float(comb(2 * m, m)) for m in DIFFERENCE_ORDERS])
    h = _noise_response(rate, bandwidth, order, 40.0)
    return np.array([float(np.sum(np.convolve(h, difference_kernel(m)) ** 2)) for m in DIFFERENCE_ORDERS])


def _filtered_kernels(rate: float, bandwidth: float | None, order: int = 1) -> list[np.ndarray]:
    """Each difference kernel convolved with the low-pass's impulse response (the noise's
    hold; None: no filter), over 10 time constants (enough for covariances)."""
    if not bandwidth:
        return [difference_kernel(m) for m in DIFFERENCE_ORDERS]
    h = _noise_response(rate, bandwidth, order, 10.0)
    return [np.convolve(h, difference_kernel(m)) for m in DIFFERENCE_ORDERS]


def _log_variance_covariance(n: int, kernels: list[np.ndarray]) -> np.ndarray:
    """Covariance of the log sample variances of white noise (n samples) through each
    kernel: 2/n sum_k R_ab(k)^2 / (R_aa(0) R_bb(0)), R_ab the kernels' cross-correlation
    (for independent samples this is the 2/n of a single variance)."""
    size = len(kernels)
    cov = np.empty((size, size))
    for i in range(size):
        for j in range(size):
            r = np.correlate(kernels[i], kernels[j], mode="full")
            cov[i, j] = 2.0 / n * np.sum(r ** 2) / (np.sum(kernels[i] ** 2) * np.sum(kernels[j] ** 2))
    return cov


def _misfit(log_variances: np.ndarray, gains: np.ndarray, weight: np.ndarray) -> tuple[float, float]:
    """(chi-square, log sigma^2) of the model log v_m = log sigma^2 + log g_m, sigma^2
    profiled out by generalised least squares (``weight``: inverse covariance)."""
    e = log_variances - np.log(gains)
    ones = np.ones_like(e)
    level = float(ones @ weight @ e / (ones @ weight @ ones))
    r = e - level
    return float(r @ weight @ r), level


def estimate_probe_bandwidth(record: DropRecord, policy: ChainPolicy = DEFAULT_CHAIN_POLICY, hum_lines=None,
                             start: float = 0.0) -> tuple[float | None, dict]:
    """The cutoff (Hz) of a low-pass that the record's position noise went through, from
    the noise before t_fail (``pre_failure_noise``), or None; its order in ``detail``: the
    first, or the second where no first-order cutoff explains the noise.

    The variances of the 1st, 2nd and 4th differences of white noise of variance s^2
    are s^2 (2, 6, 70); through a low-pass they fall, the higher differences most.  Each
    cutoff f of a log grid from the policy's ``lowest_bandwidth`` to rate/2 predicts s^2 g_m(f) (g_m: the sum
    of squares of the discretised filter's impulse response convolved with the
    difference kernel); s^2 is profiled out and the log-variances compared by
    generalised least squares, with their covariance for white noise (about 2/N each).
    The best f is taken only when "no filter" misfits by more than ``white_noise_rejection`` standard
    errors (chi-square > 25) and the best f does not, or misfits by that factor less than
    "no filter" does (else what is left is no probe noise at all, e.g. a noise-free
    simulation's); ``detail`` gives the figures, with the range of cutoffs
    within one standard error (chi-square within 1 of its minimum).  ``hum_lines``: the
    record's hum, taken out of the noise first, and ``start`` (s) the levitation's settling
    left out (``pre_failure_noise``)."""
    noise = pre_failure_noise(record, hum_lines, start)
    n = sum(v.size for v in noise.values())
    if n < 50 * len(POSITION_COLUMNS):
        return None, {"reason": "fewer than 50 samples per channel before t_fail"}
    diffs = [np.concatenate([np.diff(v, m) for v in noise.values()]) for m in DIFFERENCE_ORDERS]
    log_variances = np.log([np.mean(d ** 2) for d in diffs])
    weight = np.linalg.inv(_log_variance_covariance(n, _filtered_kernels(record.rate, None)))
    white, _ = _misfit(log_variances, _gains(record.rate, None), weight)
    reject = policy.white_noise_rejection
    grid = np.geomspace(policy.lowest_bandwidth, 0.5 * record.rate, policy.bandwidth_grid)
    # a low-pass explains the noise when its misfit is under the threshold, or under the white noise's
    # by as much again (white / reject in standard errors): with thousands of samples the statistic
    # resolves what the noise model leaves out (a 4.7 kHz second-order probe: 50 SE white, 5.7 best)
    explains = max(reject ** 2, white / reject ** 2)
    for order in (1, 2):    # a second-order probe only where no first-order one explains the noise
        gains = [_gains(record.rate, f, order) for f in grid]
        fits = [_misfit(log_variances, g, weight)[0] for g in gains]
        best = int(np.argmin(fits))
        if fits[best] <= explains:
            break
    # the interval: chi-square within 1 of its minimum, with the covariance of noise so filtered
    weight = np.linalg.inv(_log_variance_covariance(n, _filtered_kernels(record.rate, grid[best], order)))
    fits_at_best = np.array([_misfit(log_variances, g, weight)[0] for g in gains])
    inside = grid[fits_at_best <= fits_at_best.min() + 1.0]
    detail = {"white_noise_misfit_se": math.sqrt(white), "best_bandwidth_hz": float(grid[best]), "order": order,
              "bandwidth_range_hz": (float(inside.min()), float(inside.max())),
              "lag_one_bandwidth_hz": lag_one_bandwidth(noise, record.rate),
              "best_misfit_se": math.sqrt(fits[best]), "threshold_se": reject, "samples": n}
    if white <= reject ** 2 or fits[best] > explains:
        return None, detail   # white noise explains it, or no low-pass of either order does either
    return float(grid[best]), detail


def lag_one_bandwidth(noise: dict[str, np.ndarray], rate: float) -> float | None:
    """A second estimate of the cutoff (Hz) from another statistic of the same noise: held
    white noise through a first-order low-pass is an AR(1) process whose lag-1
    autocorrelation is a = exp(-2 pi f / rate), so f = -rate ln(rho_1) / (2 pi), rho_1 the
    channels' mean lag-1 autocorrelation; None when rho_1 is not in (0, 1)."""
    rho = float(np.mean([np.sum(v[1:] * v[:-1]) / np.sum(v * v) for v in noise.values() if np.any(v)]))
    return -rate * math.log(rho) / (2.0 * math.pi) if 0.0 < rho < 1.0 else None


def white_noise_sigma(record: DropRecord, chain: MeasurementChain | None = None) -> float:
    """Std (m) of the white position noise before the chain's low-pass: the 4th-difference
    estimate (``denoise.estimate_noise_sigma``, which takes white noise: 70 s^2) divided by
    sqrt(g_4 / 70), g_4 the 4th-difference variance of unit white noise through the
    low-pass.  Re-measuring with white noise of this std through the same low-pass gives
    noise of the record's spectrum."""
    measured = float(np.mean([estimate_noise_sigma(channel(record, name)) for name in POSITION_COLUMNS]))
    if chain is None or not chain.probe_bandwidth:
        return measured
    h = impulse_response(record.rate, chain.probe_bandwidth, chain.probe_order, hold="step")
    g4 = float(np.sum(np.convolve(h, difference_kernel(4)) ** 2))
    return measured / math.sqrt(g4 / 70.0)


