"""The whirl frequencies of an assembled rotor (fmus/rotor/fe.py's ``RotorFE``) on
isotropic supports: all complex roots, and the damped whirl frequencies with their
direction (forward, backward).

They use the exact complex form of fe.py's equations of motion: with
``r = q_x + i q_y`` (q_x, q_y the planar coordinates), ``M_p r'' + (C_p - i Omega G_p) r' +
K_p r = 0``; a root ``e^{lambda t}`` with Im(lambda) > 0 is forward whirl, < 0 backward.
This needs isotropic supports (the same in x and y), as whirl_frequencies takes.  It is
solved in the complete (untruncated) basis of the free shaft's undamped modes, with the
rigid-body modes' stiffness set to exactly zero, so that round-off cannot give a free rotor
spurious low frequencies.  Frequencies reported are damped, |Im lambda|.

No import from the ``rotordrop`` package (bundled inside the rotor FMU); numpy only.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .fe import RotorFE


def complex_whirl_eigenvalues(fe: RotorFE, speed: float, support_nodes: Sequence[int] = (),
                              support_stiffness: float = 0.0,
                              support_damping: float = 0.0) -> np.ndarray:
    """All eigenvalues lambda (1/s) of the complex-coordinate equations
    ``M_p r'' + (C_p + C_s - i speed G_p) r' + (K_p + K_s) r = 0`` (r = q_x + i q_y):
    Im(lambda) > 0 forward whirl, < 0 backward.  Supports are isotropic springs and
    dampers (N/m, N s/m, per axis) on the translations of support_nodes; speed in rad/s.

    Solved in the complete basis of the free shaft's undamped modes (no truncation):
    unit modal mass keeps the state matrix well scaled, and the rigid-body modes get
    exactly zero stiffness, where round-off would otherwise give them spurious
    frequencies of order sqrt(machine eps) * (highest shaft frequency)."""
    squared, modes = _free_undamped_modes(fe)
    support = np.zeros(len(squared))
    for node in support_nodes:
        support[2 * node] = 1.0                      # translation w of that node
    support_shape = modes.T * support @ modes        # Phi^T S Phi, S the support pattern
    stiffness = np.diag(squared) + support_stiffness * support_shape
    damping = (np.diag(fe.damping_beta * squared) + support_damping * support_shape
               - 1j * speed * (modes.T @ fe.planar_G @ modes))
    size = len(squared)
    state = np.block([[np.zeros((size, size)), np.eye(size)], [-stiffness, -damping]])
    return np.linalg.eigvals(state)


def _free_undamped_modes(fe: RotorFE, rigid_body_tolerance: float = 1e-7):
    """Squared natural frequencies (rad^2/s^2) and mass-normalised planar modes of the
    free-free, non-spinning shaft.  Those below rigid_body_tolerance times the highest
    frequency are rigid-body modes, set to exactly zero (their computed value is
    round-off, ~1e-8 of the highest)."""
    # numpy only (the FMU need not ship scipy): K phi = w^2 M phi via M = L L^T
    cholesky = np.linalg.cholesky(fe.planar_M)
    inverse = np.linalg.inv(cholesky)
    squared, vectors = np.linalg.eigh(inverse @ fe.planar_K @ inverse.T)
    modes = inverse.T @ vectors
    rigid = squared < (rigid_body_tolerance * math.sqrt(max(squared.max(), 0.0))) ** 2
    squared[rigid] = 0.0
    return squared, modes


def whirl_frequencies(fe: RotorFE, speed: float, support_nodes: Sequence[int] = (),
                      support_stiffness: float = 0.0, support_damping: float = 0.0,
                      n: int = 8, zero_tolerance: float = 1e-6,
                      max_damping_ratio: float = 0.95) -> list[tuple[float, str]]:
    """The n lowest damped whirl frequencies |Im lambda| (rad/s) at spin speed (rad/s),
    each with 'forward' or 'backward', sorted by frequency.

    Left out: rigid-body roots (frequency below zero_tolerance, rad/s) and overdamped
    roots (damping ratio -Re/|lambda| above max_damping_ratio): C = beta K overdamps the
    high shaft modes, and in the complex form the gyroscopic term gives their real roots
    a small imaginary part that is not a whirl frequency."""
    eigenvalues = complex_whirl_eigenvalues(fe, speed, support_nodes, support_stiffness,
                                            support_damping)
    modes = [(float(abs(lam.imag)), "forward" if lam.imag > 0 else "backward")
             for lam in eigenvalues
             if abs(lam.imag) > zero_tolerance and -lam.real < max_damping_ratio * abs(lam)]
    return sorted(modes)[:n]
