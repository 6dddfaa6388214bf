"""The physics plugins' terms on the rotor (fmus/physics_terms.py): forces on a node at an
axial position z (with an optional torque on the spin) and torques on the spin.  Only
called when a term is switched on, so the plain rotor's hot path is unchanged.

In a communication step the lateral motion is advanced by RK4 substeps of the linear
system with the terms' modal forcing added at every stage (the spin frozen at its step
mean, as for the gyroscopic term; the angle at the step start); the exact propagator
(expm) cannot hold a nonlinear force, so it is not used.  A torque is evaluated at the
step start and held over the step, like the station torques from the bearings.
"""
from __future__ import annotations

import math

import numpy as np

from ..physics_terms import BodyState


def node_positions(bound_terms) -> list[float]:
    """The axial positions the FE mesh needs a node at."""
    return [b.term.z for b in bound_terms if b.term.acts_on == "rotor_node"]


def prepare(rotor, inv_mass) -> list:
    """[(bound term, node shapes (2, n) or None, modal input (n, 2) or None)] per term."""
    prepared = []
    for bound in rotor.terms:
        if bound.term.acts_on == "rotor_node":
            rows = list(rotor._dof_rows(bound.term.z))
            shapes = rotor.basis[rows]
            prepared.append((bound, shapes, inv_mass @ shapes.T))
        else:
            prepared.append((bound, None, None))
    return prepared


def forcing(rotor, eta, eta_dot, spin, angle) -> tuple[np.ndarray, float]:
    """(modal acceleration of the node forces, total torque on the spin, N m)."""
    modal = np.zeros(rotor.n_coordinates)
    torque = 0.0
    for bound, shapes, modal_input in rotor._terms:
        if shapes is None:
            torque += bound.load(BodyState(0.0, 0.0, 0.0, 0.0, spin, angle))[2]
            continue
        x, y = shapes @ eta
        vx, vy = shapes @ eta_dot
        fx, fy, tz = bound.load(BodyState(x, y, vx, vy, spin, angle))
        modal += modal_input @ np.array([fx, fy])
        torque += tz
    return modal, torque


def held_torque(rotor, t: float) -> float:
    """The terms' torque at the step start (0 before t_fail: the drive holds the speed)."""
    if t < rotor.params.t_fail:
        return 0.0
    n = rotor.n_coordinates
    state = rotor.state
    return forcing(rotor, state[:n], state[n:2 * n], rotor.spin, rotor.spin_angle)[1]


def rk4(rotor, a: np.ndarray, z: np.ndarray, h: float, spin: float, angle: float) -> np.ndarray:
    """z after h under z' = a z + the terms' forcing, by classical RK4 substeps."""
    n = rotor.n_coordinates
    n_sub = max(1, math.ceil(h / rotor._substep - 1e-9))
    dt = h / n_sub

    def rate(w):
        out = a @ w
        out[n:2 * n] += forcing(rotor, w[:n], w[n:2 * n], spin, angle)[0]
        return out
    for _ in range(n_sub):
        k1 = rate(z)
        k2 = rate(z + (dt / 2) * k1)
        k3 = rate(z + (dt / 2) * k2)
        k4 = rate(z + dt * k3)
        z = z + (dt / 6) * (k1 + 2 * k2 + 2 * k3 + k4)
    return z
