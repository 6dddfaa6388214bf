"""The rig's ``[measurement]`` table (docs/rigs.md, "Measurement"): the DAQ's rate, the
noise of its channels, and the measurement chain's stated values and data-sheet
tolerances (``chain.model.MeasurementChain`` is the chain built from them).  A record's
own ``[measurement]`` table is checked by the same ``chain_values``.

Units: Hz, m, rad/s, N, m/s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from .files import check_keys
from .planes import POSITION_COLUMNS
from .rig_geometry import RigError

CHAIN_KEYS = ("probe_bandwidth", "probe_order", "speed_sensor", "gains", "zeros", "drifts", "zero_tolerance",
              "drift_tolerance", "gain_tolerance")

# The zero and drift tolerances default to what a rig engineer setting up eddy-current
# probes would state (docs/rigs.md, "Priors"), so that a record whose probes sit off the
# bearing centre, or drift, is read right without stating anything (0.16.0; before, they
# were known, 0, by default: docs/records.md, "Decision: profiled by default").
DEFAULT_ZERO_TOLERANCE = 20e-6     # m: a probe zeroed on the bearing centre by touching the backup bearing
                                   # round its clearance (the centre of a measured circle) is off by this
DEFAULT_DRIFT_OVER_RECORD = 2e-6   # m: a probe's drift over one drop record (its thermal drift, ~0.05 % of
                                   # its range per K, over the few kelvin a drop's contact heats it)
DEFAULT_DRIFT_TOLERANCE = None     # m/s: None, the default's rate: DEFAULT_DRIFT_OVER_RECORD over the record
TYPICAL_DRIFT_TOLERANCE = 5e-6     # m/s: the default over a 0.4 s drop (2 um), as a rig would state it


def drift_tolerance_over(span: float) -> float:
    """The default drift tolerance (m/s) of a record ``span`` s long: DEFAULT_DRIFT_OVER_RECORD over it."""
    return DEFAULT_DRIFT_OVER_RECORD / max(float(span), 1e-3)


# A probe's gain is never known to better than its data sheet's scale factor, so it is profiled
# by default: an eddy-current system's incremental scale factor holds +-5 % on its calibration
# target (docs/rigs.md, "Priors"); a rig that calibrated its probes on the shaft states less.
DEFAULT_GAIN_TOLERANCE = 0.05      # 1: the 95 % half-width of a channel's gain about 1


@dataclass(frozen=True)
class Measurement:
    rate: float            # Hz
    position_noise: float  # m
    speed_noise: float     # rad/s
    force_noise: float     # N
    # the measurement chain (chain/model.py); the defaults are the identity
    probe_bandwidth: float = 0.0            # Hz, probes' low-pass cutoff; 0: none
    probe_order: int = 1                    # 1 or 2 (second-order Butterworth)
    speed_sensor: str = "continuous"        # or "tachometer", "tachometer_sampled"
    gains: dict = field(default_factory=dict)   # position channel -> gain (missing: 1)
    zeros: dict = field(default_factory=dict)   # position channel -> probe zero, m (missing: 0)
    drifts: dict = field(default_factory=dict)  # position channel -> drift, m/s (missing: 0)
    # the data sheet's tolerances (95 % half-widths) of what the chain leaves unknown: the
    # priors of the zeros and drifts every comparison profiles out (docs/rigs.md, "Priors")
    zero_tolerance: float = DEFAULT_ZERO_TOLERANCE     # m
    drift_tolerance: float | None = DEFAULT_DRIFT_TOLERANCE   # m/s; None: 2 um over the record
    gain_tolerance: float = DEFAULT_GAIN_TOLERANCE     # 1, of the gains neither the rig nor the record gives


SPEED_SENSORS = ("continuous", "tachometer", "tachometer_sampled")


def chain_values(table: dict, where: str, error=None) -> dict:
    """The measurement-chain keys of a ``[measurement]`` table (a rig's or a record's),
    validated; only the keys present.  A bad value raises ``error`` (default `RigError`)
    naming ``where`` and the key."""
    error = error or RigError
    out = {}
    if "probe_bandwidth" in table:
        value = table["probe_bandwidth"]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
            raise error(f"{where}: [measurement].probe_bandwidth must be a number of Hz >= 0 (0: no low-pass), "
                        f"got {value!r}")
        out["probe_bandwidth"] = float(value)
    if "probe_order" in table:
        value = table["probe_order"]
        if isinstance(value, bool) or value not in (1, 2):
            raise error(f"{where}: [measurement].probe_order must be 1 or 2, got {value!r}")
        out["probe_order"] = int(value)
    if "speed_sensor" in table:
        value = table["speed_sensor"]
        if value not in SPEED_SENSORS:
            raise error(f"{where}: [measurement].speed_sensor must be one of {', '.join(SPEED_SENSORS)}, got {value!r}")
        out["speed_sensor"] = value
    for key, positive in (("gains", True), ("zeros", False), ("drifts", False)):
        if key in table:
            out[key] = _per_channel(table[key], key, positive, where, error)
    for key in ("zero_tolerance", "drift_tolerance", "gain_tolerance"):
        if key in table:
            value = table[key]
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise error(f"{where}: [measurement].{key} must be a number >= 0 (0: known exactly), got {value!r}")
            out[key] = float(value)
    return out


def _per_channel(values, key: str, positive: bool, where: str, error) -> dict:
    """A ``[measurement]`` table of position channels (gains: positive; zeros, drifts: any
    finite number)."""
    if not isinstance(values, dict):
        raise error(f"{where}: [measurement].{key} must be a table of position channels, got {values!r}")
    check_keys(values, POSITION_COLUMNS, where, error, f"measurement.{key}.")
    for channel, value in values.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                or (positive and value <= 0):
            raise error(f"{where}: [measurement].{key}.{channel} must be a {'positive' if positive else 'finite'} "
                        f"number, got {value!r}")
    return {channel: float(value) for channel, value in values.items()}
