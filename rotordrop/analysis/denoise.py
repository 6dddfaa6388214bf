"""The noise-robust trajectory every analysis works on (docs/severity.md).

A path length summed over noisy samples counts the noise too (at the reference rig's
1 um noise and 20 kHz a resting journal "travels" about 1.8 um per sample, some 50
clearance radii over a 0.4 s record).  ``denoise_plane`` therefore estimates the true
trajectory: local quadratic fits whose window is chosen per sample by the
intersection-of-confidence-intervals rule from the noise level measured in the record
itself, with a small corner restoration at impacts, and a spectral recovery of slow
oscillations whose amplitude is below the noise but whose spectral line is not.

Units: positions m, rates Hz.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.ndimage import minimum_filter1d, uniform_filter1d
from scipy.signal import fftconvolve, get_window, istft, savgol_coeffs, stft

from ..chain.spectrum import estimate_noise_sigma

# Local-polynomial scales (half widths in samples), ratio ~sqrt(2) from 1 sample (0.1 ms
# at 20 kHz, short enough for a contact of ~1 ms) to 512 (51 ms, long enough that a
# resting journal's smoothed noise adds < 2 % of a typical bounce sequence's path).
HALF_WIDTHS = (1, 2, 3, 4, 6, 8, 11, 16, 23, 32, 45, 64, 90, 128, 181, 256, 362, 512)
POLY_ORDER = 2            # a free flight under gravity is exactly quadratic
ICI_GAMMA = 2.5           # confidence-interval width, in standard deviations
SCALE_GUARD = 9           # samples: the scale never exceeds the smallest one nearby ...
SCALE_AVERAGE = 61        # ... and is averaged over this many samples (no switching noise)
CORNER_HALF_WIDTH = 3     # samples: local fit of the residual to restore impact corners
CORNER_THRESHOLD = 3.5    # standard deviations of that fit before a residual counts

# Spectral recovery of what the local fits flatten: a journal rattling on the contact at a
# few hundred Hz with 0.3-0.7 um amplitude (the frictionless reference drop, ~4 % of its
# path) is far below 1 um of white noise sample by sample, but its spectral line stands
# 5-15 times above the noise floor.  The residual's short-time spectrum keeps the bins
# whose power, averaged over RECOVERY_FRAMES frames, exceeds RECOVERY_THRESHOLD times the
# noise's; RECOVERY_BAND caps it above the rigid-body rattling frequencies, because the
# broadband residual of a sharp impact would otherwise let noise through.
RECOVERY_SEGMENT = 0.0128   # s, short-time Fourier segment (78 Hz bins), hop a quarter of it
RECOVERY_FRAMES = 9         # frames (~29 ms) over which a bin's power is averaged
RECOVERY_THRESHOLD = 4.0    # averaged power / noise power per bin before a bin counts
RECOVERY_BAND = 2000.0      # Hz, highest frequency recovered


@lru_cache(maxsize=64)
def _smoothing_kernel(window: int) -> np.ndarray:
    """Savitzky-Golay smoothing coefficients of ``window`` samples (POLY_ORDER), read-only."""
    coefficients = savgol_coeffs(window, POLY_ORDER)
    coefficients.setflags(write=False)
    return coefficients


@lru_cache(maxsize=64)
def _edge_fit(window: int) -> tuple[np.ndarray, np.ndarray]:
    """scipy's ``mode="interp"`` edge as two small linear maps: (POLY_ORDER + 1, window),
    the least-squares polynomial of the first ``window`` samples (linear in them, so
    computed once per window instead of a polynomial fit per call), and
    (window // 2, POLY_ORDER + 1), its values at the first window // 2.  In a centred,
    scaled time, for conditioning (the fit does not depend on the basis).  Two thin
    products rather than their (window // 2, window) product: no large matrix product,
    which a threaded BLAS would spread over cores the workers share."""
    half = window // 2
    u = (np.arange(window, dtype=float) - half) / max(half, 1)
    fit = np.linalg.pinv(np.vander(u, POLY_ORDER + 1))
    at_edge = np.vander(u[:half], POLY_ORDER + 1)
    fit.setflags(write=False)
    at_edge.setflags(write=False)
    return fit, at_edge


def local_quadratic(values: np.ndarray, windows: tuple[int, ...]) -> np.ndarray:
    """``savgol_filter(values[..., :], w, POLY_ORDER, mode="interp")`` for each odd window w
    (each <= the last axis' length), stacked on a new second-last axis.  The interior is one
    FFT convolution for all windows (an O(n w) direct one per window cost most of a
    denoising), the edges ``_edge_fit``'s; equal to scipy's to round-off."""
    values = np.asarray(values, dtype=float)
    widest = max(windows)
    kernels = np.zeros((len(windows), widest))
    for row, window in zip(kernels, windows):
        pad = (widest - window) // 2
        row[pad:pad + window] = _smoothing_kernel(window)
    kernels = kernels.reshape((1,) * (values.ndim - 1) + kernels.shape)
    full = fftconvolve(values[..., None, :], kernels, mode="full", axes=-1)
    out = full[..., widest // 2:widest // 2 + values.shape[-1]]   # centred: each output on its window's middle
    for k, window in enumerate(windows):
        half = window // 2
        if half:   # the right edge: the left one's fit of the reversed samples, reversed
            fit, at_edge = _edge_fit(window)
            out[..., k, :half] = (values[..., :window] @ fit.T) @ at_edge.T
            out[..., k, -half:] = ((values[..., :-window - 1:-1] @ fit.T) @ at_edge.T)[..., ::-1]
    return out


def _scale_stack(values: np.ndarray, half_widths: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Estimates of ``values`` (channels on the first axis) from each scale (row 0: the
    raw samples) and the noise gain of each (std of the estimate / std of the noise)."""
    windows = tuple(2 * h + 1 for h in half_widths)
    stack = np.concatenate([values[:, None, :], local_quadratic(values, windows)], axis=1)
    gains = [1.0] + [float(np.sqrt(np.sum(_smoothing_kernel(n) ** 2))) for n in windows]
    return stack, np.array(gains)


def _ici_scale(stack: np.ndarray, sds: np.ndarray, gamma: float) -> np.ndarray:
    """Intersection of confidence intervals: per sample, the largest scale whose interval
    [estimate +- gamma*sd] still overlaps those of all smaller scales.  Beyond it the
    estimate has moved by more than noise explains, i.e. the window has hit a corner or a
    curvature it cannot fit.

    The running intersection scale by scale, a row at a time: the same maxima, minima and
    counts as ``np.maximum.accumulate(..., axis=0)`` and its kin, to the bit, in a
    thirteenth of the time (numpy accumulates along the first axis element by element)."""
    lows, highs = stack - gamma * sds[:, None], stack + gamma * sds[:, None]
    lower, upper = lows[0].copy(), highs[0].copy()
    consistent = lower <= upper
    count = consistent.astype(np.intp)
    for low, high in zip(lows[1:], highs[1:]):
        np.maximum(lower, low, out=lower)
        np.minimum(upper, high, out=upper)
        consistent &= lower <= upper
        count += consistent
    return count - 1


def _at_scale(stack: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Estimate at a fractional scale index per sample (linear blend of neighbours)."""
    idx = np.arange(stack.shape[1])
    low = np.floor(scale).astype(int)
    high = np.minimum(low + 1, stack.shape[0] - 1)
    frac = scale - low
    return (1.0 - frac) * stack[low, idx] + frac * stack[high, idx]


@dataclass
class DenoisedPlane:
    x: np.ndarray          # m
    y: np.ndarray          # m
    sigma_x: float         # estimated noise std, m
    sigma_y: float
    scale: np.ndarray      # chosen scale index per sample (0 = raw samples)


def denoise_plane(x: np.ndarray, y: np.ndarray, rate: float, sigma_x: float | None = None,
                  sigma_y: float | None = None) -> DenoisedPlane:
    """Estimate the true journal-centre trajectory of one plane from noisy samples (m)
    taken at ``rate`` Hz.

    1. Noise std per axis from the data (`estimate_noise_sigma`) unless given.
    2. Local quadratic (Savitzky-Golay) estimates at 18 scales; per sample the
       intersection-of-confidence-intervals rule picks the largest scale consistent with
       the smaller ones, the same for x and y (a corner in either is a corner of the path).
    3. The scale field is made conservative near corners (running minimum) and slowly
       varying (running mean), because jumping between scales sample by sample would add
       path length of its own.
    4. Corners: the smoothed tip of a sharp reversal is cut by about gamma*sd.  A short
       local fit of the residual (data - estimate) that exceeds CORNER_THRESHOLD of its
       own noise is added back, soft-thresholded so the correction starts continuously.
    5. Slow sub-noise oscillations: `recover_oscillations` of the remaining residual is
       added back.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    sx = estimate_noise_sigma(x) if sigma_x is None else float(sigma_x)
    sy = estimate_noise_sigma(y) if sigma_y is None else float(sigma_y)
    n = x.size
    half_widths = tuple(h for h in HALF_WIDTHS if 2 * h + 1 <= n)
    if not half_widths or (sx == 0.0 and sy == 0.0):
        return DenoisedPlane(x.copy(), y.copy(), sx, sy, np.zeros(n))
    (stack_x, stack_y), gains = _scale_stack(np.stack([x, y]), half_widths)
    scale = np.minimum(_ici_scale(stack_x, sx * gains, ICI_GAMMA),
                       _ici_scale(stack_y, sy * gains, ICI_GAMMA)).astype(float)
    scale = uniform_filter1d(minimum_filter1d(scale, SCALE_GUARD), SCALE_AVERAGE, mode="nearest")
    smooth = []
    for raw, stack, sigma in ((x, stack_x, sx), (y, stack_y, sy)):
        estimate = _at_scale(stack, scale)
        window = 2 * CORNER_HALF_WIDTH + 1
        if window <= n:
            residual = local_quadratic(raw - estimate, (window,))[0]
            threshold = CORNER_THRESHOLD * sigma * math.sqrt(float(np.sum(_smoothing_kernel(window) ** 2)))
            estimate = estimate + np.sign(residual) * np.maximum(np.abs(residual) - threshold, 0.0)
        smooth.append(estimate + recover_oscillations(raw - estimate, sigma, rate))
    return DenoisedPlane(smooth[0], smooth[1], sx, sy, scale)


def recover_oscillations(residual: np.ndarray, sigma: float, rate: float) -> np.ndarray:
    """The part of ``residual`` (data - smooth estimate, m) that is a persistent oscillation
    below RECOVERY_BAND rather than white noise of std ``sigma`` (m), sampled at ``rate`` Hz.

    Short-time spectrum (Hann, RECOVERY_SEGMENT, 75 % overlap); a bin counts when its power
    averaged over RECOVERY_FRAMES neighbouring frames exceeds RECOVERY_THRESHOLD times the
    noise power per bin.  Its two frequency neighbours are kept with it, because a Hann
    window spreads a line over three bins and the peak bin alone gives back about half
    the amplitude (half the path).  Kept bins pass unchanged: scaling them down by a
    power-subtraction gain would shrink the amplitude, and the path with it.  Zeros when
    the record is shorter than one segment or noise-free."""
    residual = np.asarray(residual, dtype=float)
    segment = int(round(RECOVERY_SEGMENT * rate))
    if sigma <= 0.0 or segment < 16 or residual.size < segment:
        return np.zeros_like(residual)
    overlap = segment * 3 // 4
    window = get_window("hann", segment)
    frequency, _, spectrum = stft(residual, fs=rate, window=window, nperseg=segment, noverlap=overlap)
    noise_power = sigma ** 2 * np.sum(window ** 2) / np.sum(window) ** 2   # stft's scaling
    power = np.abs(spectrum) ** 2
    averaged = uniform_filter1d(power, RECOVERY_FRAMES, axis=1, mode="nearest")
    line = averaged > RECOVERY_THRESHOLD * noise_power
    line[1:] |= line[:-1].copy()
    line[:-1] |= line[1:].copy()
    in_band = (frequency > 0.0) & (frequency <= RECOVERY_BAND)
    kept = np.where(line & in_band[:, None], spectrum, 0.0)
    _, recovered = istft(kept, fs=rate, window=window, nperseg=segment, noverlap=overlap)
    return recovered[:residual.size]
