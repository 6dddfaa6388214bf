"""A small one-step stiff integrator for the inside of an FMU's ``do_step``.

Why not scipy here: an FMU advances over many short communication steps (10-100 us),
and each ``do_step`` must be restartable from a saved state with bit-identical results.
``solve_ivp``'s set-up costs ~5 ms a call, and LSODA/VODE (``scipy.integrate.ode``) keep
their history in Fortran globals, so two bearing FMUs in one process cannot both continue
an integration, and a restarted one costs ~150 us a step.  A one-step method needs no
history: its complete state is (y, next step size).

The method is ROS2 (Verwer, Spee, Blom & Hundsdorfer, SIAM J. Sci. Comput. 20, 1999):
a 2-stage, second-order, L-stable Rosenbrock W-method (second order for any
approximation of the Jacobian), with the embedded first-order solution y + h k1 for
error control.  Systems must be autonomous (put time-dependent inputs into the state).
scipy is used for what it is good at: the LU factorisation and solves (its LAPACK
``dgetrf``/``dgetrs`` directly: ``lu_factor``'s checking wrapper costs 8x more here).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.linalg import lapack

GAMMA = 1.0 + 1.0 / math.sqrt(2.0)
SAFETY = 0.9
MAX_GROWTH = 4.0
MIN_SHRINK = 0.2


class StepSizeUnderflow(RuntimeError):
    """The error control asked for a step below the minimum: the problem is singular."""


@dataclass
class IntegrationStats:
    steps: int = 0
    rejected: int = 0


def ros2_step(rhs: Callable, jacobian: Callable, y: np.ndarray, h: float):
    """One ROS2 step of size h from y.  Returns (y_new, error_vector)."""
    matrix = jacobian(y) * (-GAMMA * h)
    matrix.flat[::y.size + 1] += 1.0   # I - gamma h J without allocating I
    lu, pivots, info = lapack.dgetrf(matrix)
    if info != 0:
        raise StepSizeUnderflow(f"singular iteration matrix (LAPACK info {info})")
    k1 = lapack.dgetrs(lu, pivots, rhs(y))[0]
    k2 = lapack.dgetrs(lu, pivots, rhs(y + h * k1) - 2.0 * k1)[0]
    y_new = y + h * (1.5 * k1 + 0.5 * k2)
    # y_new minus the embedded first-order y + h k1, filtered through the iteration
    # matrix (Shampine): the embedded solution is not L-stable, and unfiltered its error
    # on the stiff, already-relaxed components (race vibration, friction slip) would
    # force steps far below what the accuracy of the smooth motion needs
    error = lapack.dgetrs(lu, pivots, 0.5 * h * (k1 + k2))[0]
    return y_new, error


@dataclass(frozen=True)
class AutonomousSystem:
    """y' = rhs(y), with the Jacobian to use at y (it may be a lagged one): the C port's
    ``Ros2System`` (fmus/native/c/ros2.h)."""
    rhs: Callable        # rhs(y) -> dy/dt
    jacobian: Callable   # jacobian(y) -> (n, n) matrix


def integrate(system: AutonomousSystem, y0: np.ndarray, duration: float, h_first: float, rtol: float,
              atol: np.ndarray | float, h_min: float = 1e-12, stats: IntegrationStats | None = None):
    """Integrate the autonomous ``system`` over ``duration`` from y0 with error
    control (weighted max norm, tolerances rtol/atol: every component meets its own
    tolerance; an RMS norm lets one state's error hide among many quiet ones).  Returns (y_end, h_next) where
    h_next is the step size to start the next call with (part of the caller's state)."""
    rhs, jacobian = system.rhs, system.jacobian
    y = np.array(y0, dtype=float)
    remaining = duration
    h = min(h_first, duration)
    while remaining > 0.0:
        last = h >= remaining * (1.0 - 1e-12)
        h_try = remaining if last else h
        y_new, error = ros2_step(rhs, jacobian, y, h_try)
        scale = atol + rtol * np.maximum(np.abs(y), np.abs(y_new))
        err_norm = float(np.max(np.abs(error / scale)))
        if not math.isfinite(err_norm):
            err_norm = 1e6
        factor = SAFETY * err_norm ** -0.5 if err_norm > 0 else MAX_GROWTH
        factor = min(MAX_GROWTH, max(MIN_SHRINK, factor))
        if err_norm <= 1.0:
            y = y_new
            remaining -= h_try
            if stats is not None:
                stats.steps += 1
            if last:
                # keep the proposal of the unshortened step: a short final step is no
                # evidence that the next call needs short steps
                return y, max(h, h_try * factor) if h_try < h else h_try * factor
            h = h_try * factor
        else:
            if stats is not None:
                stats.rejected += 1
            h = h_try * factor
            if h < h_min:
                raise StepSizeUnderflow(f"step size {h:.3e} s below minimum {h_min:.1e} s")
    return y, h
