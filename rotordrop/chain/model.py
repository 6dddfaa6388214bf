"""The measurement chain a record passed through (docs/records.md, "The measurement chain"):
the probes' low-pass, the speed sensor, and per position channel a gain, a zero and a
drift (a reading is gain x the filtered position + zero + drift x t).

The rig's ``[measurement]`` table describes its chain and a record may override it with
a ``[measurement]`` table of its own (``DropRecord.measurement``); ``record_chain``
merges them.  ``MeasurementChain.added`` gives the zero + drift x t each channel reads at given times;
the filters that apply the chain are in ``chain.filters``.

Units: s, Hz, rad, rad/s.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..rig import Rig
from ..rig_measurement import CHAIN_KEYS
from ..records.drop_record import POSITION_COLUMNS, DropRecord

MAX_OFFSET = 2.5e-3          # s: the trigger's latency bound: the failure instant
                             # is searched within +- this of the logged t_fail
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

    def added(self, t) -> dict[str, np.ndarray]:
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
    ``chain.estimate.effective_chain``)."""
    return rig_chain(rig).merged(record.measurement or {})


