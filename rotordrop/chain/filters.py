"""The measurement chain's filters (docs/records.md, "The measurement chain"): plain functions
on arrays, used by the virtual instrumentation (``chain.instruments``) so that a
simulation passes through the same chain as the record it is compared with.

- ``lowpass``: a continuous first-order (or second-order Butterworth) low-pass,
  discretised exactly for piecewise-linear input (first-order hold: the motion) or for
  white noise held over each sample (zero-order hold: the noise);
- ``tachometer_speed``: a once-per-revolution pulse, the channel holding 2 pi / the last
  revolution's period;
- ``apply_gains``: a gain per position channel.

Units: s, Hz, rad, rad/s.
"""
from __future__ import annotations

import math

import numpy as np

# ----- the filters ------------------------------------------------------------------------------------------------------
HOLDS = {"linear": "foh", "step": "zoh"}   # how the input is taken between samples


def lowpass(signal, rate: float, bandwidth_hz: float | None, order: int = 1, hold: str = "linear") -> np.ndarray:
    """``signal`` (sampled at ``rate`` Hz) through a continuous low-pass of cutoff
    ``bandwidth_hz``: H(s) = 1 / (1 + s / w) (order 1) or w^2 / (s^2 + sqrt(2) w s + w^2)
    (order 2, Butterworth), w = 2 pi bandwidth.  ``hold`` says what the input does between
    samples: "linear" (first-order hold, exact for a motion linear between samples: the
    journal's) or "step" (zero-order hold: white noise, one independent value per sample,
    whose filtered samples then have exactly the spectrum of the continuous filter's
    output, an AR process for order 1).  The filter starts at rest on the first sample
    (the signal is taken as constant before the record).  No bandwidth: unchanged."""
    x = np.asarray(signal, dtype=float)
    if not bandwidth_hz or x.size == 0:
        return x.copy()
    b, a = discrete_lowpass(rate, bandwidth_hz, order, hold)
    from scipy.signal import lfilter, lfilter_zi   # scipy.signal costs start-up time; only filters need it
    return lfilter(b, a, x, zi=lfilter_zi(b, a) * x[0])[0]


def discrete_lowpass(rate: float, bandwidth_hz: float, order: int = 1, hold: str = "linear"
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(b, a) of ``lowpass``'s discrete filter."""
    from scipy.signal import cont2discrete   # scipy.signal costs start-up time; only filters need it
    w = 2.0 * math.pi * float(bandwidth_hz)
    if order == 1:
        system = ([w], [1.0, w])
    elif order == 2:
        system = ([w * w], [1.0, math.sqrt(2.0) * w, w * w])
    else:
        raise ValueError(f"probe_order must be 1 or 2, got {order!r}")
    num, den, _ = cont2discrete(system, 1.0 / float(rate), method=HOLDS[hold])
    return np.atleast_1d(np.squeeze(num)), np.atleast_1d(np.squeeze(den))


def impulse_response(rate: float, bandwidth_hz: float, order: int = 1, hold: str = "step",
                     decay: float = 40.0) -> np.ndarray:
    """``lowpass``'s discrete filter's response to a unit sample (from rest), over
    ``decay`` time constants 1 / (2 pi bandwidth) (at least 64 samples).  The default
    hold is the noise's ("step")."""
    from scipy.signal import lfilter   # scipy.signal costs start-up time; only filters need it
    n = max(64, int(math.ceil(decay * rate / (2.0 * math.pi * bandwidth_hz))))
    impulse = np.zeros(n)
    impulse[0] = 1.0
    return lfilter(*discrete_lowpass(rate, bandwidth_hz, order, hold), impulse)


def tachometer_speed(t, angle, sampled: bool = False) -> np.ndarray:
    """The speed a once-per-revolution tachometer reports (rad/s): a pulse where the
    unwrapped rotor ``angle`` (rad) crosses 2 pi k, its time interpolated linearly between
    samples (a timer with a fine clock) or, ``sampled``, the first sample at or after the
    crossing (a pulse input read at the DAQ's rate: periods in whole samples); from each
    pulse on, the channel holds 2 pi / the period of the revolution that pulse ends
    (signed by the direction of rotation); before the second pulse it holds the first
    period's value.  Fewer than two pulses: the mean speed over the record."""
    t, angle = np.asarray(t, dtype=float), np.asarray(angle, dtype=float)
    turns = np.floor(angle / (2.0 * math.pi))
    crossed = np.flatnonzero(np.diff(turns) != 0)
    if crossed.size < 2:
        mean = (angle[-1] - angle[0]) / (t[-1] - t[0]) if t.size > 1 else 0.0
        return np.full(t.shape, float(mean))
    level = 2.0 * math.pi * np.maximum(turns[crossed], turns[crossed + 1])
    share = (level - angle[crossed]) / (angle[crossed + 1] - angle[crossed])
    pulses = t[crossed + 1] if sampled else t[crossed] + share * (t[crossed + 1] - t[crossed])
    direction = np.sign(angle[crossed + 1] - angle[crossed])
    held = direction[1:] * 2.0 * math.pi / np.diff(pulses)   # value from pulse k+1 on
    index = np.searchsorted(pulses, t, side="right") - 2     # the last pulse at or before t, minus one
    return held[np.clip(index, 0, held.size - 1)]


def apply_gains(x: dict, y: dict, gains: dict) -> tuple[dict, dict]:
    """Position readings (plane -> array) scaled by the channel gains ("x_A": 1.02, ...)."""
    return ({p: v * gains.get(f"x_{p}", 1.0) for p, v in x.items()},
            {p: v * gains.get(f"y_{p}", 1.0) for p, v in y.items()})
