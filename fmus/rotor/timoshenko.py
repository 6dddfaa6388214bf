"""The planar Timoshenko beam element of the rotor's FE model (fmus/rotor/fe.py): the
shear coefficient of a (hollow) circle, the interdependent shape functions and the
element's mass, stiffness and polar-inertia matrices.

Plain numbers in, numpy matrices out; no import from the ``rotordrop`` package (bundled
inside the rotor FMU).  SI units throughout.  The element's DOF are (w1, psi1, w2, psi2),
w the deflection in one bending plane and psi the bending rotation in the sense of the
slope dw/dz (fe.py maps both planes onto the rotor's 4 DOF per node).  The matrices come
from the interdependent (exact static) Timoshenko shape functions, integrated with
4-point Gauss quadrature (exact: the integrands are degree-6 polynomials).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np


@cache
def _gauss_rule() -> tuple[np.ndarray, np.ndarray]:
    """The 4-point Gauss-Legendre points and weights on [-1, 1], computed on first use:
    numpy.polynomial costs ~3 ms to import, and a drop whose rotor is cached assembles no
    element."""
    return np.polynomial.legendre.leggauss(4)


@dataclass(frozen=True)
class BeamSection:
    """Shaft section and material: the per-length properties an element needs (fe.py
    makes them from a ``SectionSpec``)."""
    E: float; shear_modulus: float; rho: float; area: float; second_moment: float; kappa: float


def shear_coefficient_solid_circle(nu: float) -> float:
    """Timoshenko shear coefficient of a solid circular section, kappa = 6(1+nu)/(7+6nu)."""
    return 6.0 * (1.0 + nu) / (7.0 + 6.0 * nu)


def shear_coefficient_hollow_circle(nu: float, diameter_ratio: float) -> float:
    """Timoshenko shear coefficient of a hollow circle, m = inner / outer diameter:

        kappa = 6 (1+nu) (1+m^2)^2 / ((7+6nu) (1+m^2)^2 + (20+12nu) m^2)

    G. R. Cowper, "The shear coefficient in Timoshenko's beam theory", J. Appl. Mech. 33
    (1966) 335-340, Table 1 (hollow circular tube).  ROSS's ShaftElement uses the same
    form (its default ``shear_method_calc="cowper"``); J. R. Hutchinson, J. Appl. Mech. 68
    (2001) 87-92 gives a slightly different one, not used here.  It is the solid circle's
    6(1+nu)/(7+6nu) at m = 0 (returned exactly so that a solid shaft's numbers do not
    change by round-off)."""
    if diameter_ratio == 0:
        return shear_coefficient_solid_circle(nu)
    m2 = diameter_ratio ** 2
    return 6.0 * (1.0 + nu) * (1.0 + m2) ** 2 / ((7.0 + 6.0 * nu) * (1.0 + m2) ** 2 + (20.0 + 12.0 * nu) * m2)


def timoshenko_shape_functions(xi: np.ndarray, length: float, phi: float):
    """Interdependent Timoshenko shape functions at xi = s/length in [0, 1].

    phi = 12 E I / (kappa G A length^2).  Returns (N_w, N_psi, dN_w/ds, dN_psi/ds), each
    of shape (len(xi), 4), for planar element DOF (w1, psi1, w2, psi2).  They solve the
    unloaded Timoshenko beam exactly, so the shear strain dw/ds - psi is constant."""
    xi = np.asarray(xi, dtype=float)[:, None]
    L, d = length, 1.0 + phi
    x2, x3 = xi ** 2, xi ** 3
    n_w = np.hstack([1 - 3 * x2 + 2 * x3 + (1 - xi) * phi,
                     L * (xi - 2 * x2 + x3 + (xi - x2) * phi / 2),
                     3 * x2 - 2 * x3 + xi * phi,
                     L * (-x2 + x3 - (xi - x2) * phi / 2)]) / d
    n_psi = np.hstack([6 * (x2 - xi) / L,
                       1 - 4 * xi + 3 * x2 + (1 - xi) * phi,
                       6 * (xi - x2) / L,
                       -2 * xi + 3 * x2 + xi * phi]) / d
    dn_w = np.hstack([(-6 * xi + 6 * x2 - phi) / L,
                      1 - 4 * xi + 3 * x2 + (1 - 2 * xi) * phi / 2,
                      (6 * xi - 6 * x2 + phi) / L,
                      -2 * xi + 3 * x2 - (1 - 2 * xi) * phi / 2]) / d
    dn_psi = np.hstack([6 * (2 * xi - 1) / L ** 2,
                        (-4 + 6 * xi - phi) / L,
                        6 * (1 - 2 * xi) / L ** 2,
                        (-2 + 6 * xi + phi) / L]) / d
    return n_w, n_psi, dn_w, dn_psi


def planar_element_matrices(length: float, section: BeamSection):
    """Planar element (4x4) mass (translation + rotary inertia), stiffness, polar-inertia
    (gyroscopic, unit spin) matrices and the consistent load vector of unit line load
    (4,), for DOF (w1, psi1, w2, psi2)."""
    s = section
    phi = 12 * s.E * s.second_moment / (s.kappa * s.shear_modulus * s.area * length ** 2)
    points, gauss_weights = _gauss_rule()
    xi = (points + 1) / 2
    weights = gauss_weights * length / 2            # ds = length/2 dxi_gauss
    n_w, n_psi, dn_w, dn_psi = timoshenko_shape_functions(xi, length, phi)
    shear_strain = dn_w - n_psi

    def integral(a, b, per_length):
        return per_length * (a.T * weights) @ b

    mass = integral(n_w, n_w, s.rho * s.area) + integral(n_psi, n_psi, s.rho * s.second_moment)
    stiffness = (integral(dn_psi, dn_psi, s.E * s.second_moment)
                 + integral(shear_strain, shear_strain, s.kappa * s.shear_modulus * s.area))
    polar = integral(n_psi, n_psi, s.rho * 2 * s.second_moment)   # polar area moment J = 2I
    unit_load = n_w.T @ weights
    return mass, stiffness, polar, unit_load
