"""ctypes bindings of the native bearing, AMB and rotor physics (fmus/native/c), for the
function-level tests that hold the C to the Python models."""
from __future__ import annotations

import ctypes
from dataclasses import fields

import numpy as np

from fmus.backup_bearing.model import BackupBearingParameters

N_STEP_STATES, N_PHYSICAL = 16, 9
DoubleArray = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")


class Parameters(ctypes.Structure):
    _fields_ = [(f.name, ctypes.c_double) for f in fields(BackupBearingParameters)]

    @classmethod
    def of(cls, params: BackupBearingParameters) -> "Parameters":
        return cls(*(getattr(params, f.name) for f in fields(BackupBearingParameters)))


class Contact(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in ("gap", "normal_force", "force_x", "force_y", "torque", "slip")]


class Prediction(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in ("x", "y", "vx", "vy", "ax", "ay", "spin", "effective_mass")]

    @classmethod
    def of(cls, prediction) -> "Prediction":
        return cls(*(getattr(prediction, n) for n, _ in cls._fields_))


class Bearing(ctypes.Structure):
    _fields_ = [("p", Parameters), ("rtol", ctypes.c_double), ("atol", ctypes.c_double * N_STEP_STATES),
                ("state", ctypes.c_double * N_PHYSICAL), ("next_internal_step", ctypes.c_double)]


class Stats(ctypes.Structure):
    _fields_ = [("steps", ctypes.c_longlong), ("rejected", ctypes.c_longlong)]


class LuFactors(ctypes.Structure):   # ros2.h
    _fields_ = [("n", ctypes.c_int), ("a", ctypes.c_double * (N_STEP_STATES * N_STEP_STATES)),
                ("pivots", ctypes.c_int * N_STEP_STATES), ("lower_count", ctypes.c_int * N_STEP_STATES),
                ("upper_count", ctypes.c_int * N_STEP_STATES),
                ("lower_column", (ctypes.c_ubyte * N_STEP_STATES) * N_STEP_STATES),
                ("upper_column", (ctypes.c_ubyte * N_STEP_STATES) * N_STEP_STATES)]


class StepResult(ctypes.Structure):
    _fields_ = [("mean_force_x", ctypes.c_double), ("mean_force_y", ctypes.c_double),
                ("mean_torque", ctypes.c_double), ("end_contact", Contact), ("min_gap", ctypes.c_double),
                ("predicted_x", ctypes.c_double), ("predicted_y", ctypes.c_double)]


class AmbParameters(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in ("stiffness", "damping", "lift_x", "lift_y", "t_fail", "decay_time",
                                               "negative_stiffness", "residual_c1", "residual_c2")]


class RotorMotion(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in ("x", "y", "vx", "vy", "ax", "ay")]


def bearing_library(path) -> ctypes.CDLL:
    lib = ctypes.CDLL(str(path))
    P, D = ctypes.POINTER, ctypes.c_double
    lib.bearing_contact.restype = Contact
    lib.bearing_contact.argtypes = [P(Parameters), DoubleArray, D, D, D, D, D]
    lib.bearing_step_rhs.argtypes = [P(Parameters), DoubleArray, P(Prediction), D, D, DoubleArray]
    lib.bearing_step_jacobian.argtypes = [P(Parameters), DoubleArray, P(Prediction), DoubleArray]
    lib.bearing_init.argtypes = [P(Bearing), P(Parameters), D]
    lib.bearing_step.argtypes = [P(Bearing), D, P(Prediction), P(StepResult), P(Stats), ctypes.c_char_p, ctypes.c_int]
    lib.bearing_energy.restype = D
    lib.bearing_energy.argtypes = [P(Bearing), ctypes.c_int, D, D]
    lib.lu_factor.argtypes = [P(LuFactors), ctypes.c_int]
    lib.lu_solve.argtypes = [P(LuFactors), DoubleArray]
    return lib


def amb_library(path) -> ctypes.CDLL:
    lib = ctypes.CDLL(str(path))
    P, D = ctypes.POINTER, ctypes.c_double
    lib.amb_force.argtypes = [P(AmbParameters), D, D, D, D, D, P(D), P(D)]
    lib.amb_mean_force.argtypes = [P(AmbParameters), D, D, P(RotorMotion), P(D), P(D)]
    lib.amb_next_event_time.restype = D
    lib.amb_next_event_time.argtypes = [P(AmbParameters), D]
    return lib


class NativeBearing:
    """One native bearing driven step by step like ``BackupBearing.step``."""

    def __init__(self, lib, params: BackupBearingParameters, rtol: float):
        self.lib = lib
        self.bearing = Bearing()
        self.stats = Stats()
        lib.bearing_init(ctypes.byref(self.bearing), ctypes.byref(Parameters.of(params)), rtol)

    def step(self, h: float, prediction) -> StepResult:
        result, why = StepResult(), ctypes.create_string_buffer(200)
        if self.lib.bearing_step(ctypes.byref(self.bearing), h, ctypes.byref(Prediction.of(prediction)),
                                 ctypes.byref(result), ctypes.byref(self.stats), why, 200) != 0:
            raise RuntimeError(why.value.decode())
        return result

    @property
    def state(self) -> np.ndarray:
        return np.array(self.bearing.state[:])


ROTOR_PARAMETER_FIELDS = ("damping_beta", "gravity", "speed0", "t_fail", "support_stiffness", "unbalance",
                          "unbalance_phase", "side_load_x", "side_load_y", "windage")


class RotorParameters(ctypes.Structure):
    _fields_ = [*((n, ctypes.c_double) for n in ROTOR_PARAMETER_FIELDS), ("flexible", ctypes.c_int)]

    @classmethod
    def of(cls, params) -> "RotorParameters":
        """From a fmus.rotor.model.RotorParameters."""
        return cls(*(float(getattr(params, n)) for n in ROTOR_PARAMETER_FIELDS), int(params.flexible))


def rotor_struct(n_max: int):
    """The C Rotor struct (rotor_model.h) of a build with ROTOR_N_MAX = n_max."""
    class Rotor(ctypes.Structure):
        _fields_ = [("p", RotorParameters), ("substep", ctypes.c_double), ("eta", ctypes.c_double * n_max),
                    ("eta_dot", ctypes.c_double * n_max), ("spin", ctypes.c_double), ("angle", ctypes.c_double),
                    ("forces", ctypes.c_double * 8), ("torques", ctypes.c_double * 2)]
    return Rotor


def rotor_library(path, n_max: int) -> ctypes.CDLL:
    lib = ctypes.CDLL(str(path))
    P, D = ctypes.POINTER, ctypes.c_double
    Rotor = rotor_struct(n_max)
    lib.rotor_init.argtypes = [P(Rotor), P(RotorParameters), ctypes.c_char_p, ctypes.c_int]
    lib.rotor_substep.restype = D
    lib.rotor_substep.argtypes = [P(RotorParameters)]
    lib.rotor_step.argtypes = [P(Rotor), D, D]
    lib.rotor_station_motion.argtypes = [P(Rotor), D, P(RotorMotion * 4)]
    lib.rotor_sensors.argtypes = [P(Rotor), P(D * 4), P(D * 4)]
    lib.rotor_energy.restype = D
    lib.rotor_energy.argtypes = [P(Rotor)]
    lib.Rotor = Rotor
    return lib


class NativeRotor:
    """One native rotor driven like ``RotorModel``: forces and torques held, ``step``."""

    def __init__(self, lib, params):
        self.lib, self.rotor = lib, lib.Rotor()
        why = ctypes.create_string_buffer(200)
        if lib.rotor_init(ctypes.byref(self.rotor), ctypes.byref(RotorParameters.of(params)), why, 200) != 0:
            raise RuntimeError(why.value.decode())

    def step(self, t: float, h: float, forces, torques):
        self.rotor.forces[:] = list(forces)
        self.rotor.torques[:] = list(torques)
        self.lib.rotor_step(ctypes.byref(self.rotor), t, h)

    def state(self, n: int) -> np.ndarray:
        return np.array([*self.rotor.eta[:n], *self.rotor.eta_dot[:n], self.rotor.spin, self.rotor.angle])

    def station_motion(self, t: float) -> np.ndarray:
        """(4 stations, x y vx vy ax ay)"""
        motion = (RotorMotion * 4)()
        self.lib.rotor_station_motion(ctypes.byref(self.rotor), t, ctypes.byref(motion))
        return np.array([[getattr(m, k) for k, _ in RotorMotion._fields_] for m in motion])

    def sensors(self) -> np.ndarray:
        position, velocity = (ctypes.c_double * 4)(), (ctypes.c_double * 4)()
        self.lib.rotor_sensors(ctypes.byref(self.rotor), ctypes.byref(position), ctypes.byref(velocity))
        return np.array([*position, *velocity])

    def energy(self) -> float:
        return self.lib.rotor_energy(ctypes.byref(self.rotor))
