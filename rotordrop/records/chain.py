"""The measurement chain a record passed through (docs/records.md, "The measurement chain"):
the probes' low-pass, the speed sensor, and per position channel a gain, a zero and a
drift (a reading is gain x the filtered position + zero + drift x t).

The rig's ``[measurement]`` table describes its chain and a record may override it with
a ``[measurement]`` table of its own (``DropRecord.measurement``); ``record_chain``
merges them.  The filters are plain functions on arrays, used by the virtual
instrumentation (``simulation.measurement``) so that a simulation passes through the
same chain as the record it is compared with:

- ``lowpass``: a continuous first-order (or second-order Butterworth) low-pass,
  discretised exactly for piecewise-linear input (first-order hold: the motion) or for
  white noise held over each sample (zero-order hold: the noise);
- ``tachometer_speed``: a once-per-revolution pulse, the channel holding 2 pi / the last
  revolution's period;
- ``apply_gains``: a gain per position channel;
- ``MeasurementChain.offsets``: the zero and drift of each channel at given times.

Units: s, Hz, rad, rad/s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..rig import CHAIN_KEYS, SPEED_SENSORS, Rig
from .drop_record import POSITION_COLUMNS, DropRecord

PER_CHANNEL = ("gains", "zeros", "drifts")   # the chain's tables of one value per position channel


def _unit_gains() -> dict[str, float]:
    return {channel: 1.0 for channel in POSITION_COLUMNS}


def _none() -> dict[str, float]:
    return {channel: 0.0 for channel in POSITION_COLUMNS}


@dataclass(frozen=True)
class MeasurementChain:
    """What lies between the journal and the record.  The default is the identity: no
    low-pass, a continuous speed channel, unit gains."""
    probe_bandwidth: float | None = None   # Hz, cutoff of the probes' low-pass; None: none
    probe_order: int = 1                   # 1: first order; 2: second-order Butterworth
    speed_sensor: str = "continuous"       # or "tachometer" (once per revolution, pulse times
                                           # to the timer's fine clock) or "tachometer_sampled"
                                           # (pulses seen at the DAQ's samples)
    gains: dict = field(default_factory=_unit_gains)   # position channel ("x_A", ...) -> gain
    zeros: dict = field(default_factory=_none)         # position channel -> the probe's zero, m
    drifts: dict = field(default_factory=_none)        # position channel -> its drift from t = 0, m/s

    def __post_init__(self):
        bandwidth = self.probe_bandwidth
        object.__setattr__(self, "probe_bandwidth", float(bandwidth) if bandwidth else None)
        object.__setattr__(self, "gains", {**_unit_gains(), **{k: float(v) for k, v in self.gains.items()}})
        object.__setattr__(self, "zeros", {**_none(), **{k: float(v) for k, v in self.zeros.items()}})
        object.__setattr__(self, "drifts", {**_none(), **{k: float(v) for k, v in self.drifts.items()}})

    def __hash__(self):
        return hash((self.probe_bandwidth, self.probe_order, self.speed_sensor,
                     *(tuple(sorted(table.items())) for table in (self.gains, self.zeros, self.drifts))))

    def merged(self, overrides: dict) -> "MeasurementChain":
        """This chain with ``overrides`` (validated ``[measurement]`` values) applied;
        gains, zeros and drifts are overridden channel by channel."""
        values = {key: overrides[key] for key in CHAIN_KEYS
                  if key in overrides and key in ("probe_bandwidth", "probe_order", "speed_sensor")}
        tables = {key: {**getattr(self, key), **overrides.get(key, {})} for key in PER_CHANNEL}
        return replace(self, **values, **tables)

    def offsets(self, t) -> dict[str, np.ndarray]:
        """Per position channel, zero + drift x t (m) at times ``t`` (s); {} when none."""
        if not any(self.zeros.values()) and not any(self.drifts.values()):
            return {}
        t = np.asarray(t, float)
        return {c: self.zeros[c] + self.drifts[c] * t for c in POSITION_COLUMNS}

    @property
    def is_tachometer(self) -> bool:
        return self.speed_sensor in ("tachometer", "tachometer_sampled")

    @property
    def is_identity(self) -> bool:
        return self == MeasurementChain()

    def as_table(self) -> dict:
        """The chain as a ``[measurement]`` table (0 for no low-pass)."""
        return {"probe_bandwidth": self.probe_bandwidth or 0.0, "probe_order": self.probe_order,
                "speed_sensor": self.speed_sensor, **{key: dict(getattr(self, key)) for key in PER_CHANNEL}}

    def overrides_against(self, base: "MeasurementChain") -> dict:
        """The ``[measurement]`` table that turns ``base`` into this chain (only what differs)."""
        mine, theirs = self.as_table(), base.as_table()
        out = {k: v for k, v in mine.items() if k not in PER_CHANNEL and v != theirs[k]}
        for key in PER_CHANNEL:
            differing = {k: v for k, v in getattr(self, key).items() if v != getattr(base, key)[k]}
            if differing:
                out[key] = differing
        return out

    def describe(self) -> str:
        parts = []
        if self.probe_bandwidth:
            parts.append(f"{'first' if self.probe_order == 1 else 'second'}-order {self.probe_bandwidth:g} Hz low-pass")
        if self.is_tachometer:
            parts.append("once-per-revolution tachometer"
                         + (" (pulses at the DAQ's samples)" if self.speed_sensor == "tachometer_sampled" else ""))
        gains = {k: v for k, v in self.gains.items() if v != 1.0}
        if gains:
            parts.append("gains " + ", ".join(f"{k} {v:g}" for k, v in gains.items()))
        for key, unit, scale in (("zeros", "um", 1e6), ("drifts", "um/s", 1e6)):
            shown = {k: v for k, v in getattr(self, key).items() if v != 0.0}
            if shown:
                parts.append(f"{key} " + ", ".join(f"{k} {v * scale:+.3g} {unit}" for k, v in shown.items()))
        return "; ".join(parts) or "identity"


def rig_chain(rig: Rig) -> MeasurementChain:
    """The chain the rig's ``[measurement]`` table describes."""
    m = rig.measurement
    return MeasurementChain(m.probe_bandwidth, m.probe_order, m.speed_sensor, dict(m.gains), dict(m.zeros),
                            dict(m.drifts))


def record_chain(record: DropRecord, rig: Rig) -> MeasurementChain:
    """The chain ``record`` passed through: the rig's, with the record's own
    ``[measurement]`` overrides.  Nothing is estimated here (see
    ``analysis.noise_spectrum.effective_chain``)."""
    return rig_chain(rig).merged(record.measurement or {})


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
