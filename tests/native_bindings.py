"""ctypes bindings of the native bearing and AMB physics (fmus/native/c), for the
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


class StepResult(ctypes.Structure):
    _fields_ = [("mean_force_x", ctypes.c_double), ("mean_force_y", ctypes.c_double),
                ("mean_torque", ctypes.c_double), ("end_contact", Contact), ("min_gap", ctypes.c_double),
                ("predicted_x", ctypes.c_double), ("predicted_y", ctypes.c_double)]


class AmbParameters(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in ("stiffness", "damping", "lift_x", "lift_y", "t_fail", "decay_time",
                                               "negative_stiffness")]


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
