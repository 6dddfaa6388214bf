"""The monolithic reference: the same physics classes as the FMUs (``RotorModel``,
``BackupBearing``, ``Amb``), integrated as one stiff ODE with scipy's ``solve_ivp`` at
tight tolerance, not through FMI.  It is the accuracy oracle of the masters.

Non-smooth instants are integrated *to*, not over: the integration restarts at t_fail
(the AMB force and the drive switch off) and at every contact onset, found as an event
(a zero of a bearing's gap) — there the contact damping force jumps from zero, which a
multistep method would otherwise smear over its step.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from fmus.amb.model import Amb, AmbParameters
from fmus.backup_bearing.model import N_PHYSICAL, BackupBearing, BackupBearingParameters
from fmus.physics_terms import bind, load_terms, split_values, terms_of
from fmus.rotor.model import RotorModel, RotorParameters
from ..model_file import ModelSpec
from ..rig import Scenario
from .assembly import PLANES, component_parameters
from .cosim import SimulationResult

RESTART_NUDGE = 1e-12   # s: restart just after an event so it does not fire again at once
EVENTLESS_SPAN = 1e-6   # s: integrated without events when event location fails at a restart


@dataclass
class MonolithicOptions:
    method: str = "LSODA"
    rtol: float = 1e-8
    position_atol: float = 1e-11   # m
    max_step: float = 1e-4         # s: bounds the step in free flight, so no onset is stepped over


def build_models(model: ModelSpec, scenario: Scenario, overrides: dict | None = None):
    rig = model.load_rig()
    roles = component_parameters(rig, model, scenario, overrides)
    rotor_values = dict(roles["rotor"])
    geometry = rig.rotor_geometry()   # what the rotor FMU carries for this rig
    stations = {f"{s}_z": (rotor_values.pop(f"{s}_A.z"), rotor_values.pop(f"{s}_B.z")) for s in ("bearing", "amb", "sensor")}
    terms = load_terms(model.physics_files())   # the physics plugins, as the FMUs would load them
    rotor_terms, bearing_terms = terms_of(terms, "rotor"), terms_of(terms, "backup_bearing")
    rotor_values, rotor_term_values = split_values(rotor_values, rotor_terms)
    rotor_values["flexible"] = rotor_values["flexible"] >= 0.5
    rotor = RotorModel(RotorParameters(**rotor_values, sections=geometry.sections, disks=geometry.disks,
                                       **stations), terms=bind(rotor_terms, rotor_term_values))
    bearings = []
    for p in PLANES:
        plain, term_values = split_values(roles[f"bearing_{p}"], bearing_terms)
        bearings.append(BackupBearing(BackupBearingParameters(**plain), terms=bind(bearing_terms, term_values)))
    ambs = [Amb(AmbParameters(**roles[f"amb_{p}"])) for p in PLANES]
    return rotor, bearings, ambs


class MonolithicDrop:
    """The coupled drop as one ODE: y = [rotor state, bearing A state, bearing B state]."""

    def __init__(self, model: ModelSpec, scenario: Scenario, options: MonolithicOptions | None = None,
                 overrides: dict | None = None):
        self.scenario = scenario
        self.options = options or MonolithicOptions()
        self.rotor, self.bearings, self.ambs = build_models(model, scenario, overrides)
        self.n_rotor = self.rotor.state.size
        self.rhs_calls = 0

    def initial_state(self) -> np.ndarray:
        return np.concatenate([self.rotor.state] + [b.state for b in self.bearings])

    def _split(self, y):
        r = self.n_rotor
        return y[:r], y[r:r + N_PHYSICAL], y[r + N_PHYSICAL:]

    def _station_kinematics(self, rotor_state):
        n = self.rotor.n_coordinates
        shapes = self.rotor._station_shapes
        return shapes @ rotor_state[:n], shapes @ rotor_state[n:2 * n]

    def contacts(self, y):
        rotor_state, *bearing_states = self._split(y)
        pos, vel = self._station_kinematics(rotor_state)
        spin = rotor_state[2 * self.rotor.n_coordinates]
        return [b.contact(s, pos[2 * i], pos[2 * i + 1], vel[2 * i], vel[2 * i + 1], spin)
                for i, (b, s) in enumerate(zip(self.bearings, bearing_states))]

    def derivative(self, t, y):
        self.rhs_calls += 1
        rotor_state, *bearing_states = self._split(y)
        pos, vel = self._station_kinematics(rotor_state)
        contacts = self.contacts(y)
        forces = self.rotor.station_forces
        for i, c in enumerate(contacts):
            forces[2 * i], forces[2 * i + 1] = c.force_x, c.force_y
        for i, amb in enumerate(self.ambs):
            k = 2 + i   # AMB stations follow the two bearing stations
            forces[2 * k], forces[2 * k + 1] = amb.force(t, pos[2 * k], pos[2 * k + 1], vel[2 * k], vel[2 * k + 1])
        self.rotor.station_torques[:] = [c.torque for c in contacts]
        parts = [self.rotor._derivative(t, rotor_state)]
        parts += [np.array(b.race_derivatives(s, c)) for b, s, c in zip(self.bearings, bearing_states, contacts)]
        return np.concatenate(parts)

    def _gap_event(self, index):
        def event(t, y):
            return self.contacts(y)[index].gap
        event.terminal = True
        event.direction = -1.0
        return event

    def _atol(self) -> np.ndarray:
        """Absolute tolerances scaled per state: positions, velocities, spin."""
        o, n = self.options, self.rotor.n_coordinates
        rotor = np.concatenate([np.full(n, o.position_atol), np.full(n, o.position_atol * 1e3), [1e-6, 1e-6]])
        bearing = np.array([o.position_atol] * 2 + [o.position_atol * 1e3] * 2
                           + [o.position_atol] * 2 + [o.position_atol * 1e3] * 2 + [1e-6])
        return np.concatenate([rotor, bearing, bearing])

    def solve(self, t_end: float, sample_times: np.ndarray):
        """Integrate to t_end; return the states at the sample times (len(times) x n)."""
        o = self.options
        y, t = self.initial_state(), 0.0
        breaks = [self.scenario.t_fail, t_end]
        events = [self._gap_event(i) for i in range(len(self.bearings))]
        samples = np.empty((len(sample_times), y.size))
        filled = 0
        atol = self._atol()
        while t < t_end:
            t_stop = next(b for b in breaks if b > t + RESTART_NUDGE)
            try:
                sol = solve_ivp(self.derivative, (t, t_stop), y, method=o.method, rtol=o.rtol, atol=atol,
                                max_step=o.max_step, events=events, dense_output=True)
            except ValueError:
                # scipy's root finder met a gap that is ~0 at both ends of a step right
                # after a restart (the dense output and the state differ by round-off
                # in its sign): integrate past that instant without events, then go on
                sol = solve_ivp(self.derivative, (t, min(t_stop, t + EVENTLESS_SPAN)), y, method=o.method,
                                rtol=o.rtol, atol=atol, max_step=o.max_step, dense_output=True)
            if sol.status < 0:
                raise RuntimeError(f"monolithic reference failed at t = {sol.t[-1]:.9g} s: {sol.message}")
            t_reached = sol.t[-1]
            upto = np.searchsorted(sample_times, t_reached, side="right")
            if upto > filled:
                samples[filled:upto] = sol.sol(sample_times[filled:upto]).T
                filled = upto
            t, y = t_reached, sol.y[:, -1]
            if sol.status == 1:   # a contact onset: restart from just after it
                t += RESTART_NUDGE
        return samples

    def sensor_positions(self, states: np.ndarray) -> dict:
        n = self.rotor.n_coordinates
        sensors = states[:, :n] @ self.rotor._sensor_shapes.T
        return {p: (sensors[:, 2 * i], sensors[:, 2 * i + 1]) for i, p in enumerate(PLANES)}


def simulate_monolithic(model: ModelSpec | None = None, scenario: Scenario | None = None,
                        rate: float | None = None, options: MonolithicOptions | None = None,
                        overrides: dict | None = None) -> SimulationResult:
    model = model or ModelSpec()
    rig = model.load_rig()
    scenario = scenario or Scenario.of_rig(rig)
    rate = rate or rig.measurement.rate
    drop = MonolithicDrop(model, scenario, options, overrides)
    samples = np.arange(0, int(np.floor(scenario.t_end * rate + 1e-9)) + 1) / rate
    started = time.perf_counter()
    states = drop.solve(scenario.t_end, samples)
    wall = time.perf_counter() - started
    n = drop.rotor.n_coordinates
    mount = {}
    r = drop.n_rotor
    for i, (p, bearing) in enumerate(zip(PLANES, drop.bearings)):
        s = states[:, r + i * N_PHYSICAL: r + (i + 1) * N_PHYSICAL]
        bp = bearing.params
        mount[p] = (bp.mount_stiffness * (s[:, 4] - bp.anchor_x) + bp.mount_damping * s[:, 6],
                    bp.mount_stiffness * (s[:, 5] - bp.anchor_y) + bp.mount_damping * s[:, 7])
    return SimulationResult(t=samples, positions=drop.sensor_positions(states), speed=states[:, 2 * n],
                            angle=states[:, 2 * n + 1], mount_forces=mount, step_times=samples,
                            step_values={}, statistics={"rhs_calls": drop.rhs_calls, "method": drop.options.method},
                            scenario=scenario, model=model, wall_time=wall)
