"""The thin FMI face shared by the three FMUs.

Each FMU class declares its ports in ``setup()`` (``add_parameter``, ``add_input``,
``add_output``, each with unit and description, as OpenMDAO components declare theirs),
builds its physics object from the parameter values in ``build_model()`` and moves it
forward in ``compute(t, h)``.  This base class does the FMI bookkeeping once: value
references, start values, FMU state save/restore (complete physics state, numpy arrays
included, deep-copied) and state serialisation.

The port table (``ports``) is also what ``fmus.build`` uses to write units,
descriptions and output dependencies into modelDescription.xml, which pythonfmu itself
does not emit.

The base class comes from a private copy of pythonfmu's Python runtime inside the FMU
(``rotordrop_pythonfmu_<version>``, named by ``fmus._packed_runtime``, both written by
``fmus.build``), not from the module ``pythonfmu``: every Python FMU in a process shares
one interpreter, so ``pythonfmu`` is whichever FMU imported it first, possibly one built
with another pythonfmu version whose Python side does not match our FMU's C++ side (and
ours would likewise break theirs).  In the source tree and at build time there is no
``fmus._packed_runtime`` and the installed pythonfmu is used, as its builder expects.
"""
from __future__ import annotations

import importlib
import pickle
from dataclasses import dataclass

try:
    from fmus._packed_runtime import RUNTIME_PACKAGE
except ImportError:
    RUNTIME_PACKAGE = "pythonfmu"
_runtime = importlib.import_module(RUNTIME_PACKAGE)
Fmi2Causality, Fmi2Initial, Fmi2Slave = _runtime.Fmi2Causality, _runtime.Fmi2Initial, _runtime.Fmi2Slave
Fmi2Variability, Real = _runtime.Fmi2Variability, _runtime.Real
Fmi2Status = importlib.import_module(RUNTIME_PACKAGE + ".enums").Fmi2Status


@dataclass(frozen=True)
class Port:
    name: str
    causality: str       # "parameter", "input" or "output"
    unit: str
    description: str
    start: float = 0.0
    depends_on: tuple[str, ...] = ()   # inputs this output depends on directly (feedthrough)


class PortedSlave(Fmi2Slave):
    """Base of the rotordrop FMUs: declare ports in ``setup``, work in ``compute``."""

    model_name = "rotordrop_component"   # the FMU's modelIdentifier; subclasses set theirs
    author = "rotordrop"
    license = "MIT"
    version = "0.1.0"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.modelName = self.model_name
        self.ports: list[Port] = []
        self.values: dict[str, float] = {}
        self.model = None
        self.failure = ""   # set once a step or the initialisation failed: the FMU is dead
        self.time = 0.0
        self.setup()
        for port in self.ports:
            self._register(port)
        # every port is a Real: index getters and setters by value reference once, so
        # the host's fmi2GetReal/fmi2SetReal skip the base class's per-variable checks
        self._getters = {vr: var.getter for vr, var in self.vars.items()}
        self._setters = {vr: var.setter for vr, var in self.vars.items() if var.setter is not None}

    # ----- declaration (called from setup) --------------------------------------------
    def add_parameter(self, name: str, start: float, unit: str, description: str):
        self._declare(Port(name, "parameter", unit, description, float(start)))

    def add_input(self, name: str, unit: str, description: str, start: float = 0.0):
        self._declare(Port(name, "input", unit, description, float(start)))

    def add_output(self, name: str, unit: str, description: str, depends_on: tuple[str, ...] = ()):
        self._declare(Port(name, "output", unit, description, 0.0, tuple(depends_on)))

    def _declare(self, port: Port):
        if port.name in self.values:
            raise ValueError(f"port {port.name!r} declared twice")
        self.ports.append(port)
        self.values[port.name] = port.start

    def _register(self, port: Port):
        name = port.name
        if port.depends_on:  # direct feedthrough: evaluated from the inputs set now
            getter = lambda: self._live(name)  # noqa: E731
        else:
            getter = lambda: self.values[name]  # noqa: E731 - closures over the port name
        if port.causality == "output":
            var = Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                       description=port.description, getter=getter)
        else:
            causality = Fmi2Causality.parameter if port.causality == "parameter" else Fmi2Causality.input
            variability = Fmi2Variability.fixed if port.causality == "parameter" else Fmi2Variability.continuous
            var = Real(name, causality=causality, variability=variability,
                       initial=Fmi2Initial.exact if port.causality == "parameter" else None,
                       description=port.description, getter=getter,
                       setter=lambda value: self.values.__setitem__(name, float(value)))
        self.register_variable(var, nested=False)

    def get_real(self, vrs):
        if self.failure:   # a dead FMU (its initialisation refused, or a step failed) has no values to read
            return [float("nan")] * len(vrs)
        getters = self._getters
        try:
            return [float(getters[vr]()) for vr in vrs]
        except Exception as err:  # noqa: BLE001 - must not reach pythonfmu's C++ (do_step)
            self.failure = self.failure or f"reading outputs failed: {type(err).__name__}: {err}"
            self.log(self.failure, Fmi2Status.error)
            return [float("nan")] * len(vrs)

    def set_real(self, vrs, values):
        setters = self._setters
        for vr, value in zip(vrs, values):
            setters[vr](value)

    # ----- what subclasses implement --------------------------------------------------
    def setup(self):
        raise NotImplementedError

    def build_model(self):
        """Return the physics object built from the parameter values."""
        raise NotImplementedError

    def compute(self, t: float, h: float):
        """Advance the physics from t by h (s), reading inputs and writing outputs."""
        raise NotImplementedError

    def update_outputs(self, t: float):
        """Write the outputs for the current state (called after initialisation)."""

    def live_output(self, name: str) -> float:
        """Value of a feedthrough output (one declared with ``depends_on``) for the
        inputs as they are set now, at the current time ``self.time``."""
        raise NotImplementedError

    def _live(self, name: str) -> float:
        # FMI 2.0 lets a host read outputs in initialisation mode, before
        # exit_initialization_mode builds the model: answer from a provisional one
        # built from the parameters as set so far (rebuilt on exit)
        if self.failure:
            raise RuntimeError(self.failure)
        if self.model is None:
            self.model = self.build_model()
        return self.live_output(name)

    # ----- FMI life cycle ---------------------------------------------------------------
    def parameter_values(self) -> dict[str, float]:
        return {p.name: self.values[p.name] for p in self.ports if p.causality == "parameter"}

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.time = float(start_time)

    # An out-of-range parameter (fmus/ranges.py: the parameter classes check their RANGES)
    # makes build_model raise: the FMU refuses it at initialisation, logged as an FMI
    # error naming the parameter; from then on every output reads NaN and every step is
    # discarded (pythonfmu ignores what exit_initialization_mode returns, hence no status).
    # No exception may leave these methods: pythonfmu 0.7.0's C++ side, on a Python
    # exception, releases its references to this object and then releases them again
    # in fmi2FreeInstance, which corrupts the interpreter (a crash at some later garbage
    # collection).  A failure is logged as an FMI error and the step discarded instead.
    def exit_initialization_mode(self):
        try:
            self.model = self.build_model()
            self.update_outputs(self.time)
        except Exception as err:  # noqa: BLE001 - see above
            self.failure = f"initialisation failed: {type(err).__name__}: {err}"
            self.log(self.failure, Fmi2Status.error)

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self.failure:
            self.log(self.failure, Fmi2Status.error)
            return False
        if step_size <= 0.0:
            self.log(f"do_step with non-positive step size {step_size}", Fmi2Status.error)
            return False
        try:
            self.compute(current_time, step_size)
        except Exception as err:  # noqa: BLE001 - see above
            self.failure = f"step from t = {current_time:.9g} s failed: {type(err).__name__}: {err}"
            self.log(self.failure, Fmi2Status.error)
            return False
        self.time = current_time + step_size
        return True

    def _get_fmu_state(self):
        # the physics object's get_state() copies every mutable array it owns; its
        # constant matrices are rebuilt from the parameters, so they are not copied here
        model = self.model.get_state() if self.model is not None else None   # None: failed to build
        return {"values": dict(self.values), "model": model, "time": self.time, "failure": self.failure}

    def _set_fmu_state(self, state):
        self.values = dict(state["values"])
        if self.model is not None and state["model"] is not None:
            self.model.set_state(state["model"])
        self.time = state["time"]
        self.failure = state["failure"]

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        return pickle.dumps(state)

    @staticmethod
    def _fmu_state_from_bytes(state: bytes):
        return pickle.loads(state)

    # ----- helpers for compute ----------------------------------------------------------
    def read(self, *names: str) -> list[float]:
        return [self.values[n] for n in names]

    def write(self, outputs: dict[str, float]):
        for name, value in outputs.items():
            self.values[name] = float(value)
