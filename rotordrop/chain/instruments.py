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
    pulse timer).  The noise is drawn in one order (positions plane by plane, x then y;
    the speed; the forces), so a seed gives one record."""
    chain = instruments.chain or MeasurementChain()
    noisy = instruments.position_noise or instruments.speed_noise or instruments.force_noise
    # no noise and no seed to check: nothing drawn, so no generator (numpy.random is ~7 ms of
    # a noise-free `rotordrop simulate`'s start-up); a seed given is still checked by numpy
    rng = np.random.default_rng(seed) if noisy or seed is not None else None
    readings = _readings(motion)
    for effect, values in effects:
        effect.measure(values, readings)
    x, y = _positions(readings, instruments, chain, rng)
    speed = _speed(readings, instruments.speed_noise, chain, rng)
    forces = _forces(readings, instruments.force_noise, rng)
    return DropRecord(name=name, t=readings.t, x=x, y=y, speed=speed, rig=instruments.rig_name,
                      speed0=float(instruments.speed0), t_fail=float(instruments.t_fail), rate=float(instruments.rate),
                      forces=forces, notes=dict(notes or {}), measurement=dict(instruments.measurement or {}))


def _readings(motion: TrueMotion) -> Readings:
    """What the sensors read before noise (measurement effects change it in place)."""
    forces = {f"F{axis}_{p}": f for p, pair in (motion.mount_forces or {}).items() for axis, f in zip("xy", pair)}
    return Readings(np.asarray(motion.t, dtype=float), motion.angle, {p: px for p, (px, _) in motion.positions.items()},
                    {p: py for p, (_, py) in motion.positions.items()}, motion.speed, forces)


def _positions(readings: Readings, instruments: Instruments, chain: MeasurementChain, rng) -> tuple[dict, dict]:
    """The position channels: gained, with noise, through the probe, with its zero and drift."""
    gained_x, gained_y = apply_gains(readings.x, readings.y, chain.gains)
    added = chain.added(readings.t)     # the probes' zeros and drifts: after the probe, in its electronics
    noise, rate = instruments.position_noise, instruments.rate
    x, y = {}, {}
    for plane in readings.x:
        x[plane] = _probe(gained_x[plane], rng, noise, rate, chain) + added.get(f"x_{plane}", 0.0)
        y[plane] = _probe(gained_y[plane], rng, noise, rate, chain) + added.get(f"y_{plane}", 0.0)
    return x, y


def _speed(readings: Readings, noise: float, chain: MeasurementChain, rng) -> np.ndarray:
    """The speed channel: with noise, or a tachometer's (no noise: a pulse timer)."""
    measured = readings.speed + (rng.normal(0.0, noise, readings.speed.size) if noise else 0.0)
    if chain.is_tachometer:
        measured = tachometer_speed(readings.t, readings.angle, sampled=chain.speed_sensor == "tachometer_sampled")
    return np.asarray(measured, float)


def _forces(readings: Readings, noise: float, rng) -> dict:
    """The mount-force channels (N), with noise."""
    forces = {}
    for channel in [c for c in readings.forces if c.startswith("Fx_")]:
        plane = channel[3:]
        fx, fy = readings.forces[f"Fx_{plane}"], readings.forces[f"Fy_{plane}"]
        forces[f"Fx_{plane}"] = fx + (rng.normal(0.0, noise, fx.size) if noise else 0.0)
        forces[f"Fy_{plane}"] = fy + (rng.normal(0.0, noise, fy.size) if noise else 0.0)
    return forces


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
