"""Impacts at one bearing plane: sharp reversals of the radial velocity near the clearance
circle (docs/severity.md), what the severity indicators (``analysis.severity``) and a
drop's features (``analysis.features``) count.

Units: positions m, time s, velocities m/s.
"""
from __future__ import annotations

import numpy as np

IMPACT_SPAN = 0.0015      # s, look-back/ahead for in/out radial velocities (contact ~1 ms)
IMPACT_MIN_SPEED = 2e-3   # m/s, slower "impacts" are sliding or noise
IMPACT_NOISE_FACTOR = 5.0  # ... and so are reversals within 5 robust stds of the radial velocity
IMPACT_NEAR_CLEARANCE = 0.8  # impacts happen with r >= this fraction of the clearance


def detect_impacts(t: np.ndarray, x: np.ndarray, y: np.ndarray, clearance: float, rate: float,
                   t_start: float, t_stop: float) -> list[dict]:
    """Impacts at one plane: sharp reversals of the radial velocity near the clearance
    circle.  A candidate is a local maximum of r = |(x, y)| with r >= 0.8*clearance; its
    inbound speed is the largest outward radial velocity in the IMPACT_SPAN before it, the
    rebound the largest inward one in the IMPACT_SPAN after; both must exceed
    IMPACT_MIN_SPEED and IMPACT_NOISE_FACTOR times the robust std (MAD) of the radial
    velocity over the span, which during a whirl or at rest is the residual noise of the
    denoised trajectory.  Candidates closer than IMPACT_SPAN keep the strongest.
    Returns [{"t", "i", "i_in", "i_out", "r", "v_in", "v_out"}] (m, m/s; v_out < 0)."""
    r, v_r, span, min_speed = radial_motion(t, x, y, rate, t_start, t_stop)
    crossing = np.flatnonzero((v_r[:-1] > 0) & (v_r[1:] <= 0)) + 1
    crossing = crossing[(t_start <= t[crossing]) & (t[crossing] <= t_stop)
                        & ~(r[crossing] < IMPACT_NEAR_CLEARANCE * clearance)]
    i_in, i_out = _reversal_extremes(v_r, crossing, span)
    strong = ~(v_r[i_in] < min_speed) & ~(-v_r[i_out] < min_speed)
    found: list[dict] = []
    for i, j_in, j_out in zip(crossing[strong].tolist(), i_in[strong].tolist(), i_out[strong].tolist()):
        v_in, v_out = float(v_r[j_in]), float(v_r[j_out])
        event = {"t": float(t[i]), "i": i, "i_in": j_in, "i_out": j_out,
                 "r": float(r[i]), "v_in": v_in, "v_out": v_out}
        if found and i - found[-1]["i"] <= span:
            if v_in - v_out > found[-1]["v_in"] - found[-1]["v_out"]:
                found[-1] = event
            continue
        found.append(event)
    return found


def impact_span(rate: float) -> int:
    """IMPACT_SPAN in samples at ``rate`` (Hz), at least one."""
    return max(1, int(round(IMPACT_SPAN * rate)))


def radial_motion(t: np.ndarray, x: np.ndarray, y: np.ndarray, rate: float, t_start: float,
                  t_stop: float) -> tuple[np.ndarray, np.ndarray, int, float]:
    """(r (m), radial velocity (m/s), ``impact_span`` in samples, the speed an impact's
    inbound and rebound velocities must exceed (m/s): IMPACT_MIN_SPEED, or
    IMPACT_NOISE_FACTOR robust stds (MAD) of the radial velocity over [t_start, t_stop])."""
    r = np.hypot(x, y)
    v_r = np.gradient(r) * rate
    in_span = (t >= t_start) & (t <= t_stop)
    spread = 1.4826 * float(np.median(np.abs(v_r[in_span] - np.median(v_r[in_span])))) if in_span.any() else 0.0
    return r, v_r, impact_span(rate), max(IMPACT_MIN_SPEED, IMPACT_NOISE_FACTOR * spread)


def _reversal_extremes(v_r: np.ndarray, reversals: np.ndarray, span: int) -> tuple[np.ndarray, np.ndarray]:
    """(index of the largest ``v_r`` in the ``span`` samples up to each reversal, index of
    the smallest in the ``span`` after it), the record's ends cutting the spans: what
    ``np.argmax(v_r[max(0, i - span):i + 1])`` and ``np.argmin(v_r[i:i + span + 1])``
    give per reversal ``i`` (the first of equal values), for all reversals at once (the
    padding never wins: -inf before a maximum, +inf after a minimum)."""
    if reversals.size == 0:
        return reversals, reversals
    before = np.concatenate([np.full(span, -np.inf), v_r])
    after = np.concatenate([v_r, np.full(span, np.inf)])
    windows_in = np.lib.stride_tricks.sliding_window_view(before, span + 1)[reversals]
    windows_out = np.lib.stride_tricks.sliding_window_view(after, span + 1)[reversals]
    return reversals - span + np.argmax(windows_in, axis=1), reversals + np.argmin(windows_out, axis=1)
