"""Rotor physics: flexible (FE, modally reduced) or rigid rotor with spin dynamics
(physics.md section 1 and the ``unbalance``, ``side_load``, ``windage`` and
``rotor_flexibility`` effects of section 4).

Equations, in the reduced coordinates eta (q = basis @ eta)::

    M_r eta'' + (C_r + Omega G_r) eta' + K_r eta = basis^T (f_gravity + f_stations + f_load)
    J_p Omega' = sum of station torques - b_w Omega          (after t_fail; before, Omega = speed0)
    phi' = Omega

The flexible basis is the mass-normalised free-free modes of the FE model below
``mode_cutoff`` (the four rigid-body modes included); the rigid rotor uses the four
rigid-body motions of the same FE mass matrix, so both carry the same mass and inertia.

Over a communication step the station forces are inputs held constant (the bearing and
AMB FMUs return step means, so the impulse is exact).  Between exchanges the rotor is
linear in (eta, eta') with slowly varying Omega; classical RK4 substeps, with the
substep below 1/omega_max of the reduced model, integrate it to ~1e-6 relative per step.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np
from scipy.linalg import eigh

from .fe import DiskSpec, RotorFE, build_rotor_fe

STATIONS = ("bearing_A", "bearing_B", "amb_A", "amb_B")  # force inputs, in this order
RK4_STABILITY_MARGIN = 1.0   # omega_max * substep: RK4 error ~ 1e-3 on the fastest mode,
                             # ~1e-9 on the contact-dominant ones


@dataclass
class RotorParameters:
    """Rotor geometry, loads and options (SI).  ``disks`` is a tuple of DiskSpec."""
    length: float = 0.6
    diameter: float = 0.03
    E: float = 2.1e11
    nu: float = 0.3
    rho: float = 7850.0
    damping_beta: float = 1.0e-5
    disks: tuple = ()
    bearing_z: tuple = (0.04, 0.56)     # backup-bearing stations A, B
    amb_z: tuple = (0.12, 0.48)         # AMB stations A, B
    sensor_z: tuple = (0.04, 0.56)      # sensor planes A, B
    load_z: float = 0.3                 # flywheel node: unbalance and side load act here
    max_element_length: float = 0.05
    flexible: bool = True               # rotor_flexibility
    mode_cutoff: float = 2.0e4          # highest retained free-free mode, Hz
    gravity: float = 9.81
    speed0: float = 1047.2              # spin held by the drive until t_fail, rad/s
    t_fail: float = 0.05
    support_stiffness: float = 3.0e5    # AMB stiffness for the initial equilibrium, N/m
    unbalance: float = 0.0              # u, kg m (unbalance effect); 0 = off
    unbalance_phase: float = 0.0        # rad
    side_load_x: float = 0.0            # N (side_load effect)
    side_load_y: float = 0.0
    windage: float = 0.0                # b_w, N m s (windage effect)

    @classmethod
    def names(cls) -> list[str]:
        return [f.name for f in fields(cls)]


@dataclass
class StationMotion:
    x: float
    y: float
    vx: float
    vy: float
    ax: float
    ay: float


class RotorModel:
    """The rotor: state [eta, eta', Omega, phi], station forces in, station motion out."""

    def __init__(self, params: RotorParameters):
        self.params = params
        self.fe = self._build_fe()
        self._build_reduced_model()
        self.station_forces = np.zeros(2 * len(STATIONS))   # N, held over a step
        self.station_torques = np.zeros(2)                  # N m on the spin, bearings A, B
        self.state = self.initial_state()

    # ----- set-up -----------------------------------------------------------------------
    def _build_fe(self) -> RotorFE:
        p = self.params
        stations = list(p.bearing_z) + list(p.amb_z) + list(p.sensor_z) + [p.load_z] + [d.z for d in p.disks]
        return build_rotor_fe(p.length, p.diameter, p.E, p.nu, p.rho, p.damping_beta,
                              p.disks, stations, p.max_element_length)

    def _dof_rows(self, z: float) -> tuple[int, int]:
        x, y, _, _ = self.fe.dofs(self.fe.node_index(z))
        return x, y

    def _build_reduced_model(self):
        p, fe = self.params, self.fe
        if p.flexible:
            omega2, modes = eigh(fe.K, fe.M)
            keep = np.sqrt(np.clip(omega2, 0.0, None)) <= 2 * math.pi * p.mode_cutoff
            self.basis = modes[:, keep]
            omega2 = np.clip(omega2[keep], 0.0, None)
            omega2[:4] = 0.0  # the rigid-body modes: round-off is not stiffness
            mass_r = np.eye(self.basis.shape[1])
            stiffness_r = np.diag(omega2)
            damping_r = p.damping_beta * stiffness_r
            self.mode_frequencies = np.sqrt(omega2) / (2 * math.pi)
        else:
            self.basis = fe.rigid_body_basis(self._centre_of_mass())
            mass_r = self.basis.T @ fe.M @ self.basis
            stiffness_r = np.zeros((4, 4))
            damping_r = np.zeros((4, 4))
            self.mode_frequencies = np.zeros(4)
        self.n_coordinates = self.basis.shape[1]
        inv_mass = np.linalg.inv(mass_r)
        self._stiffness_term = -inv_mass @ stiffness_r
        self._damping_term = -inv_mass @ damping_r
        self._gyroscopic_term = -inv_mass @ (self.basis.T @ fe.G @ self.basis)
        self._gravity_term = inv_mass @ (self.basis.T @ fe.gravity_force(p.gravity))
        rows = [r for z in (*p.bearing_z, *p.amb_z) for r in self._dof_rows(z)]
        self._station_rows = rows                                    # 8 DOF rows
        self._station_shapes = self.basis[rows]                      # (8, n)
        self._input_term = inv_mass @ self._station_shapes.T         # (n, 8)
        self._sensor_shapes = self.basis[[r for z in p.sensor_z for r in self._dof_rows(z)]]
        load_rows = list(self._dof_rows(p.load_z))
        self._load_term = inv_mass @ self.basis[load_rows].T         # (n, 2)
        self._side_load = np.array([p.side_load_x, p.side_load_y])
        # 1/m_eff = the instantaneous compliance of a station to a force there
        compliance = self._station_shapes @ inv_mass @ self._station_shapes.T
        self.effective_mass = 1.0 / np.diag(compliance)
        self._substep = self._stable_substep()

    def _centre_of_mass(self) -> float:
        p = self.params
        shaft_mass = p.rho * math.pi * p.diameter ** 2 / 4 * p.length
        moment = shaft_mass * p.length / 2 + sum(d.mass * d.z for d in p.disks)
        return moment / (shaft_mass + sum(d.mass for d in p.disks))

    def _stable_substep(self) -> float:
        n = self.n_coordinates
        first_order = np.block([[np.zeros((n, n)), np.eye(n)],
                                [self._stiffness_term,
                                 self._damping_term + abs(self.params.speed0) * self._gyroscopic_term]])
        omega_max = max(np.max(np.abs(np.linalg.eigvals(first_order))), 1.0)
        return RK4_STABILITY_MARGIN / omega_max

    def support_lift(self) -> np.ndarray:
        """Static AMB lift (Fx_A, Fy_A, Fx_B, Fy_B), N: the reactions of the rotor simply
        supported at the AMB nodes under its weight."""
        fe, p = self.fe, self.params
        rigid = fe.rigid_body_basis(0.0)
        amb_rows = [r for z in p.amb_z for r in self._dof_rows(z)]
        support_map = rigid[amb_rows].T                       # (4 rigid, 4 lift components)
        return np.linalg.solve(support_map, -rigid.T @ fe.gravity_force(p.gravity))

    def initial_state(self) -> np.ndarray:
        """Static equilibrium on the AMBs (stiffness support_stiffness, lift support_lift)
        under gravity and side load; zero velocity; Omega = speed0, phi = 0."""
        p, n = self.params, self.n_coordinates
        amb_shapes = self._station_shapes[4:]
        support = p.support_stiffness * amb_shapes.T @ amb_shapes
        stiffness = -self._stiffness_term + np.linalg.inv(np.eye(n) if p.flexible else
                                                           self._mass_reduced()) @ support
        forcing = self._gravity_term + self._input_term[:, 4:] @ self.support_lift() \
            + self._load_term @ self._side_load
        state = np.zeros(2 * n + 2)
        state[:n] = np.linalg.solve(stiffness, forcing)
        state[2 * n] = p.speed0
        return state

    def _mass_reduced(self) -> np.ndarray:
        return self.basis.T @ self.fe.M @ self.basis

    # ----- dynamics -----------------------------------------------------------------------
    def _spin_acceleration(self, t: float, spin: float) -> float:
        p = self.params
        if t < p.t_fail:
            return 0.0   # the drive holds the speed
        return (self.station_torques.sum() - p.windage * spin) / self.fe.polar_inertia

    def _acceleration(self, t, eta, eta_dot, spin, angle):
        p = self.params
        forcing = self._gravity_term + self._input_term @ self.station_forces + self._load_term @ self._side_load
        spin_acc = self._spin_acceleration(t, spin)
        if p.unbalance:
            a = angle + p.unbalance_phase
            ca, sa = math.cos(a), math.sin(a)
            f_unb = p.unbalance * np.array([spin * spin * ca - spin_acc * sa, spin * spin * sa + spin_acc * ca])
            forcing = forcing + self._load_term @ f_unb
        eta_acc = self._stiffness_term @ eta + (self._damping_term + spin * self._gyroscopic_term) @ eta_dot + forcing
        return eta_acc, spin_acc

    def _derivative(self, t, y):
        n = self.n_coordinates
        eta_acc, spin_acc = self._acceleration(t, y[:n], y[n:2 * n], y[2 * n], y[2 * n + 1])
        return np.concatenate([y[n:2 * n], eta_acc, (spin_acc, y[2 * n])])

    def _rk4(self, t, y, h):
        k1 = self._derivative(t, y)
        k2 = self._derivative(t + h / 2, y + (h / 2) * k1)
        k3 = self._derivative(t + h / 2, y + (h / 2) * k2)
        k4 = self._derivative(t + h, y + h * k3)
        return y + (h / 6) * (k1 + 2 * k2 + 2 * k3 + k4)

    def step(self, t: float, h: float):
        """Advance from t by h (s) with the station forces and torques held."""
        t_fail = self.params.t_fail
        if t < t_fail < t + h:   # the drive lets go inside the step: split it there
            self.step(t, t_fail - t)
            self.step(t_fail, t + h - t_fail)
            return
        n_sub = max(1, math.ceil(h / self._substep - 1e-9))
        dt = h / n_sub
        y = self.state
        for k in range(n_sub):
            y = self._rk4(t + k * dt, y, dt)
        self.state = y

    # ----- state for FMU save/restore -------------------------------------------------------
    def get_state(self):
        return (self.state.copy(), self.station_forces.copy(), self.station_torques.copy())

    def set_state(self, saved):
        state, forces, torques = saved
        self.state, self.station_forces[:], self.station_torques[:] = state.copy(), forces, torques

    # ----- outputs -------------------------------------------------------------------------
    def station_motion(self, t: float) -> list[StationMotion]:
        """Motion of bearing A, B and AMB A, B nodes now (acceleration with the held forces)."""
        n = self.n_coordinates
        eta, eta_dot = self.state[:n], self.state[n:2 * n]
        eta_acc, _ = self._acceleration(t, eta, eta_dot, self.state[2 * n], self.state[2 * n + 1])
        pos, vel, acc = self._station_shapes @ eta, self._station_shapes @ eta_dot, self._station_shapes @ eta_acc
        return [StationMotion(pos[2 * i], pos[2 * i + 1], vel[2 * i], vel[2 * i + 1], acc[2 * i], acc[2 * i + 1])
                for i in range(len(STATIONS))]

    def sensor_positions(self) -> np.ndarray:
        """(x_A, y_A, x_B, y_B) at the sensor planes, m."""
        return self._sensor_shapes @ self.state[:self.n_coordinates]

    def sensor_velocities(self) -> np.ndarray:
        """(vx_A, vy_A, vx_B, vy_B) at the sensor planes, m/s."""
        n = self.n_coordinates
        return self._sensor_shapes @ self.state[n:2 * n]

    @property
    def spin(self) -> float:
        return self.state[2 * self.n_coordinates]

    @property
    def spin_angle(self) -> float:
        return self.state[2 * self.n_coordinates + 1]

    def lateral_kinetic_energy(self) -> float:
        n = self.n_coordinates
        velocity = self.basis @ self.state[n:2 * n]
        return 0.5 * velocity @ self.fe.M @ velocity

    def energy(self) -> float:
        """Lateral kinetic + strain + gravitational energy, J (spin energy excluded)."""
        n = self.n_coordinates
        q = self.basis @ self.state[:n]
        return self.lateral_kinetic_energy() + 0.5 * q @ self.fe.K @ q - q @ self.fe.gravity_force(self.params.gravity)
