"""The virtual instrumentation (docs/spec/physics.md section 5): turn a simulation's true motion
into a drop record (``result_to_record``).

Sensors read the journal centre at the bearing planes, sampled instantaneously (no
anti-alias filter), with independent white Gaussian noise; the speed and optional
mount-force channels likewise.  The model's measurement effects (``Effect.measure``,
e.g. ``sensor_runout``) change the readings before the noise is added.  Then the
measurement chain (``chain.model``, docs/records.md): the channel gains on the
readings, the noise, the probes' low-pass on the noisy positions, their zeros and drifts,
and a tachometer in
place of the speed channel (from the true angle), so that a simulation passes through the
same chain as the record it is compared with.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..effects import Effect, get_effect
from .model import MeasurementChain, rig_chain
from .filters import apply_gains, lowpass, tachometer_speed
from ..records.drop_record import DropRecord


@dataclass
class Readings:
    """What the sensors read, before noise: measurement effects change it in place."""
    t: np.ndarray        # sample times, s
    angle: np.ndarray    # true rotor angle phi, rad
    x: dict              # plane -> position reading, m
    y: dict              # plane -> position reading, m
    speed: np.ndarray    # rad/s
    forces: dict         # channel ("Fx_A", ...) -> mount force, N


def sampling_rate(t) -> float:
    """The rate (Hz) of uniform sample times ``t``, to 12 significant digits: the
    simulator samples at k / rate, and 1 / (t[1] - t[0]) would carry its rounding into
    the record (49999.99999999999 for 50 kHz)."""
    t = np.asarray(t, dtype=float)
    return float(f"{(t.size - 1) / (t[-1] - t[0]):.12g}")


def measurement_effects(model) -> list[tuple[Effect, dict]]:
    """The model's measurement effects with their values, in the model's order."""
    found = [(get_effect(name), values) for name, values in model.effects.items()]
    return [(effect, values) for effect, values in found if effect.kind == "measurement"]


@dataclass(frozen=True)
class TrueMotion:
    """What the sensors would read without noise or chain: sample times ``t`` (s), the
    journal ``positions`` {plane: (x, y)} (m), the ``speed`` (rad/s), the rotor ``angle``
    (rad) and the optional ``mount_forces`` {plane: (Fx, Fy)} (N)."""
    t: np.ndarray
    positions: dict
    speed: np.ndarray
    angle: np.ndarray
    mount_forces: dict | None = None

    @classmethod
    def of(cls, result, with_forces: bool = True) -> "TrueMotion":
        """A ``SimulationResult``'s motion."""
        return cls(result.t, result.positions, result.speed, result.angle,
                   result.mount_forces if with_forces else None)


@dataclass(frozen=True)
class Instruments:
    """A record's instruments: what it logs (``rig_name``, ``speed0`` in rad/s, the logged
    ``t_fail`` in s, the sampling ``rate`` in Hz), the noise stds (m, rad/s, N; 0: none),
    the measurement ``chain`` (None: the identity) and the ``measurement`` overrides the
    record keeps (its ``[measurement]`` table)."""
    rig_name: str
    speed0: float
    t_fail: float
    rate: float
    position_noise: float = 0.0
    speed_noise: float = 0.0
    force_noise: float = 0.0
    chain: MeasurementChain | None = None
    measurement: dict | None = None


def measure(motion: TrueMotion, instruments: Instruments, effects=(), seed: int | None = None,
            name: str = "simulated", notes: dict | None = None) -> DropRecord:
    """Build a drop record from true signals: ``effects`` ((Effect, values) pairs, see
    ``measurement_effects``) change the readings, the chain's gains scale them, then
    the noise is added (stds of 0 give a noise-free record), then the chain's low-pass
    filters the positions and its tachometer replaces the speed channel (no noise: a
    pulse timer)."""
    t, positions, speed, angle, mount_forces = (motion.t, motion.positions, motion.speed, motion.angle,
                                                motion.mount_forces)
    rig_name, speed0, t_fail, rate = instruments.rig_name, instruments.speed0, instruments.t_fail, instruments.rate
    position_noise, speed_noise, force_noise = (instruments.position_noise, instruments.speed_noise,
                                                instruments.force_noise)
    chain, measurement = instruments.chain, instruments.measurement
    chain = chain or MeasurementChain()
    rng = np.random.default_rng(seed)
    readings = Readings(np.asarray(t, dtype=float), angle, {p: px for p, (px, _) in positions.items()},
                        {p: py for p, (_, py) in positions.items()}, speed,
                        {f"F{axis}_{p}": f for p, pair in (mount_forces or {}).items() for axis, f in zip("xy", pair)})
    for effect, values in effects:
        effect.measure(values, readings)
    gained_x, gained_y = apply_gains(readings.x, readings.y, chain.gains)
    x, y = {}, {}
    added = chain.added(readings.t)     # the probes' zeros and drifts: after the probe, in its electronics
    for plane in positions:
        x[plane] = _probe(gained_x[plane], rng, position_noise, rate, chain) + added.get(f"x_{plane}", 0.0)
        y[plane] = _probe(gained_y[plane], rng, position_noise, rate, chain) + added.get(f"y_{plane}", 0.0)
    measured_speed = readings.speed + (rng.normal(0.0, speed_noise, readings.speed.size) if speed_noise else 0.0)
    if chain.is_tachometer:
        measured_speed = tachometer_speed(readings.t, readings.angle, sampled=chain.speed_sensor == "tachometer_sampled")
    forces = {}
    for plane in (mount_forces or {}):
        fx, fy = readings.forces[f"Fx_{plane}"], readings.forces[f"Fy_{plane}"]
        forces[f"Fx_{plane}"] = fx + (rng.normal(0.0, force_noise, fx.size) if force_noise else 0.0)
        forces[f"Fy_{plane}"] = fy + (rng.normal(0.0, force_noise, fy.size) if force_noise else 0.0)
    return DropRecord(name=name, t=readings.t, x=x, y=y, speed=np.asarray(measured_speed, float),
                      rig=rig_name, speed0=float(speed0), t_fail=float(t_fail), rate=float(rate),
                      forces=forces, notes=dict(notes or {}), measurement=dict(measurement or {}))


def _probe(reading: np.ndarray, rng, noise_std: float, rate: float, chain: MeasurementChain) -> np.ndarray:
    """One position channel: the reading plus white noise, through the probes' low-pass.
    The filter is linear, so the two parts go through it apart, each discretised exactly
    for what it is: the motion linear between samples, the noise held over each sample."""
    noise = rng.normal(0.0, noise_std, reading.size) if noise_std else None
    if not chain.probe_bandwidth:
        return reading + noise if noise is not None else reading
    out = lowpass(reading, rate, chain.probe_bandwidth, chain.probe_order, hold="linear")
    if noise is not None:
        out += lowpass(noise, rate, chain.probe_bandwidth, chain.probe_order, hold="step")
    return out


def logged_t_fail(result) -> float:
    """The failure instant a record of ``result`` logs (s): the trigger, which comes
    ``model.t_fail_offset`` before the physical failure (simulation.scenario_for)."""
    return result.scenario.t_fail - result.model.t_fail_offset


def result_to_record(result, noise: bool = False, seed: int | None = None,
                     name: str = "simulated", with_forces: bool = True,
                     position_noise: float | None = None, chain: MeasurementChain | None = None) -> DropRecord:
    """``result`` (a ``SimulationResult``) as measured by the rig's sensors; ``noise`` adds the rig's measurement
    noise, with ``position_noise`` (m, std) in place of the rig's position noise if given.  ``chain``: the
    measurement chain (default: the rig's); one other than the rig's is written into the record as its
    ``[measurement]`` overrides."""
    model = result.model
    rig = model.load_rig()
    m = rig.measurement
    base = rig_chain(rig)
    chain = chain or base
    if position_noise is None:
        position_noise = m.position_noise
    instruments = Instruments(model.rig, result.scenario.speed0, logged_t_fail(result), sampling_rate(result.t),
                              position_noise if noise else 0.0, m.speed_noise if noise else 0.0,
                              m.force_noise if noise else 0.0, chain, chain.overrides_against(base))
    return measure(TrueMotion.of(result, with_forces), instruments, measurement_effects(model), seed, name,
                   notes={"source": "rotordrop simulate", "model": model.describe(),
                          "noise": "rig measurement noise" if noise else "none",
                          **({"seed": str(seed)} if seed is not None else {})})
