"""The record's chain estimated from the record itself (docs/records.md, "The measurement
chain"): what the rig and the record leave unknown filled from the data.

- ``effective_chain(record, rig)``: the record's chain with a probe bandwidth estimated
  from the noise when none is given and a tachometer when the speed channel holds its
  value between pulses, and notes saying so;
- ``probe_delay_uncertainty``: how well an estimated filter's delay is known, and
  ``widen_for_probe_delay`` the failure instant's interval widened by it.

Units: s, Hz.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..confidence import INTERVAL_Z
from ..levitation import settling_of
from ..records import DropRecord
from ..rig import Rig
from .model import MeasurementChain, record_chain
from .policy import DEFAULT_CHAIN_POLICY, ChainPolicy
from .spectrum import estimate_probe_bandwidth as _estimate_probe_bandwidth


_ESTIMATES: list = []     # (record, policy, hum key, start, result): the last few, by identity


def estimate_probe_bandwidth(record: DropRecord, policy: ChainPolicy, hum_lines=None, start: float = 0.0):
    """``spectrum.estimate_probe_bandwidth``, estimated once per record, policy, hum and
    start: resolving a record asks for the same estimate up to four times (the chain, the
    hum looked for through a low-pass, the second pass, the delay's uncertainty)."""
    key = (repr(hum_lines), float(start), record.n_samples)
    for kept, kept_policy, kept_key, result in _ESTIMATES:
        if kept is record and kept_policy is policy and kept_key == key:
            return result
    result = _estimate_probe_bandwidth(record, policy, hum_lines, start)
    _ESTIMATES.append((record, policy, key, result))
    del _ESTIMATES[:-4]
    return result

def probe_delay_uncertainty(record: DropRecord, chain: MeasurementChain, notes: dict,
                            policy: ChainPolicy = DEFAULT_CHAIN_POLICY, hum_lines=None, start: float = 0.0
                            ) -> dict | None:
    """How well the delay of an estimated probe filter is known (docs/diagnosis.md, "The
    failure instant"); None when the chain's bandwidth is given (or there is none).
    ``hum_lines``, ``start``: as for ``estimate_probe_bandwidth``.

    A first-order low-pass of cutoff f delays slow motion by tau = 1 / (2 pi f), and a
    failure-instant offset cannot be told from a delay: whatever the filter's delay is
    wrong by, the offset takes up.  So the offset's interval carries:

    - ``sigma`` (s): the delay's standard error, tau sigma_f / f, sigma_f the estimate's
      standard error (half its one-standard-error range) and, in quadrature, the
      disagreement of a second estimator of the same cutoff from the same noise
      (``lag_one_bandwidth``): zero where the noise is the modelled process, its model-form
      error where it is not;
    - ``realisation`` (s, (below, above)): a filter whose cutoff the record does not state
      is not known to be analog either.  A one-pole filter of pole a = exp(-2 pi f / rate)
      realised at the DAQ's samples is the recursion y[n] = a y[n-1] + (1 - a) x[n]
      (delay a / (1 - a) samples) or the same one sample later (x[n-1]: the step-invariant
      filter, 1 / (1 - a) samples); the analog filter the simulation applies (tau rate
      samples) lies between.  The physical offset may then lie up to
      tau - a / (1 - a) / rate above the fitted one and up to 1 / (1 - a) / rate - tau
      below: bounds added to the interval's ends, not a distribution."""
    if "probe_bandwidth" not in notes or not chain.probe_bandwidth:
        return None
    f, rate = chain.probe_bandwidth, record.rate
    _, detail = estimate_probe_bandwidth(record, policy, hum_lines, start)
    low, high = detail.get("bandwidth_range_hz", (f, f))
    if chain.probe_order == 2:
        # a second-order Butterworth delays slow motion by sqrt(2) / (2 pi f); the lag-1 estimator
        # is a first-order one's (no second opinion), and its realisation is taken as half a sample
        # either way (the first order's two ends are one sample apart)
        tau, sigma_f = math.sqrt(2.0) / (2.0 * math.pi * f), 0.5 * (high - low)
        return {"delay": tau, "sigma": tau * sigma_f / f, "bandwidth_sigma_hz": sigma_f,
                "lag_one_bandwidth_hz": None, "realisation": [0.5 / rate, 0.5 / rate]}
    spread = (detail.get("lag_one_bandwidth_hz") or f) - f
    sigma_f = math.hypot(0.5 * (high - low), spread)
    tau = 1.0 / (2.0 * math.pi * f)
    a = math.exp(-2.0 * math.pi * f / rate)
    return {"delay": tau, "sigma": tau * sigma_f / f, "bandwidth_sigma_hz": sigma_f,
            "lag_one_bandwidth_hz": detail.get("lag_one_bandwidth_hz"),
            "realisation": [max(0.0, 1.0 / (1.0 - a) / rate - tau), max(0.0, tau - a / (1.0 - a) / rate)]}


def widen_for_probe_delay(interval: list[float] | None, value: float, uncertainty: dict | None) -> list[float] | None:
    """A failure-instant ``interval`` (s, 95 %, around the fitted ``value``) with the probe
    filter's delay uncertainty (``probe_delay_uncertainty``): each side's half-width and
    1.96 sigma added in quadrature, then the realisation's bounds added to the ends."""
    if interval is None or not uncertainty:
        return interval
    spread = INTERVAL_Z * uncertainty["sigma"]
    below, above = uncertainty["realisation"]
    return [value - math.hypot(value - interval[0], spread) - below,
            value + math.hypot(interval[1] - value, spread) + above]


def looks_like_tachometer(record: DropRecord, policy: ChainPolicy = DEFAULT_CHAIN_POLICY) -> bool:
    """Whether the speed channel is a once-per-revolution pulse timer: it holds its value
    over most steps (a continuous channel with noise never repeats) and changes at least
    once, and at most once per revolution (give or take the policy's ``tachometer_pulse_share`` of the
    revolutions its own values make over the record); it keeps its value over steady
    revolutions.  A constant channel is not read as one."""
    speed = np.asarray(record.speed, dtype=float)
    steps = np.diff(speed)
    if steps.size == 0 or float(np.mean(steps == 0.0)) <= policy.tachometer_hold_share:
        return False
    revolutions = abs(float(np.sum(speed[1:] * np.diff(record.t)))) / (2.0 * math.pi)
    changes = int(np.count_nonzero(steps))
    return 1 <= changes <= (1.0 + policy.tachometer_pulse_share) * revolutions + 1


def periods_in_whole_samples(record: DropRecord) -> bool:
    """Whether every value a tachometer channel takes after its first change is 2 pi / (n
    dt) for a whole n (to 1e-6 of a sample): pulses seen at the DAQ's samples."""
    speed = np.asarray(record.speed, dtype=float)
    changed = np.flatnonzero(np.diff(speed) != 0.0) + 1
    values = speed[changed]
    values = values[values != 0.0]
    if values.size == 0:
        return False
    samples = 2.0 * math.pi / (np.abs(values) * record.dt)
    return bool(np.all(np.abs(samples - np.round(samples)) < 1e-6))


def coloured_chain(record: DropRecord, rig: Rig, chain: MeasurementChain,
                   policy: ChainPolicy = DEFAULT_CHAIN_POLICY) -> MeasurementChain | None:
    """Where ``chain`` (a record's ``effective_chain``) has no low-pass though the noise is
    not white and no low-pass explains it (both misfits above the policy's
    ``white_noise_rejection``): the chain with the best low-pass all the same, to look
    for hum through (lines beyond the 3rd, left in that noise, are what a low-pass cannot
    explain; ``chain.resolved.resolve``); else None."""
    if chain.probe_bandwidth:
        return None
    hz, detail = estimate_probe_bandwidth(record, policy, None, settling_of(record, rig)[1])
    if hz is not None or detail.get("white_noise_misfit_se", 0.0) <= policy.white_noise_rejection \
            or "best_bandwidth_hz" not in detail:
        return None
    return replace(chain, probe_bandwidth=detail["best_bandwidth_hz"], probe_order=detail["order"])


def effective_chain(record: DropRecord, rig: Rig, policy: ChainPolicy = DEFAULT_CHAIN_POLICY, hum_lines=None
                    ) -> tuple[MeasurementChain, dict]:
    """The record's chain (``record_chain``) with what it leaves unknown filled from the
    data, and notes (key -> sentence) saying what was filled: a probe bandwidth estimated
    from the noise when none is given (the levitation's settling from rest left out, and
    ``hum_lines``, the record's hum, taken out of that noise first), a tachometer when the
    speed channel holds its value between pulses."""
    chain = record_chain(record, rig)
    notes = {}
    if not chain.probe_bandwidth:
        hz, detail = estimate_probe_bandwidth(record, policy, hum_lines, settling_of(record, rig)[1])
        if hz is not None:
            order = detail["order"]
            chain = replace(chain, probe_bandwidth=hz, probe_order=order)
            notes["probe_bandwidth"] = (f"no probe bandwidth given; the noise before t_fail shows a "
                                        f"{('first', 'second')[order - 1]}-order low-pass of {hz:.0f} Hz "
                                        f"(white noise misfits by "
                                        f"{detail['white_noise_misfit_se']:.1f} standard errors)")
    if chain.speed_sensor == "continuous" and looks_like_tachometer(record, policy):
        sampled = periods_in_whole_samples(record)
        chain = replace(chain, speed_sensor="tachometer_sampled" if sampled else "tachometer")
        notes["speed_sensor"] = ("the speed channel holds its value between pulses: read as a tachometer"
                                 + (", its periods whole numbers of samples (pulses seen at the DAQ's samples)"
                                    if sampled else ""))
    return chain, notes
