"""The Python face of the compiled master loop: hand a configured Python master to
master_loop.c and collect what it records.

The Python master object (``orchestrator.masters``) is built as for a Python run: it
checks the options, picks the stepping order, the dense-output components, the
prediction, contact and event ports, and records the initial probes.  ``run_compiled``
then describes all that to the C loop (the very ctypes buffers of the system's ports,
so the Python side sees the loop's last values) and runs it in chunks of at most
``CHUNK_STEPS`` accepted steps; between chunks it moves the recorded rows into the
master's ``Probes``, updates its statistics, calls ``progress(t)`` and lets Python
handle a Ctrl-C (KeyboardInterrupt is raised between two chunks, no FMU state saved).
A failure inside the loop is raised as the Python master raises it.
"""
from __future__ import annotations

import ctypes

import numpy as np
from fmpy.fmi1 import FMICallException

from ..fmi import FmuError
from ..fmi3 import EVENT_ITERATIONS
from ..masters.adaptive import AdaptiveMaster, StepSizeTooSmall
from ..masters.base import FmuStepDiscarded
from ..masters.gauss_seidel import GaussSeidelMaster
from ..masters.jacobi import JacobiMaster
from .build import MasterLoopUnavailable, master_loop_library
from .layout import FailureCode, MasterKind, RunStatus, ctypes_structures, python_calls

KINDS = {JacobiMaster: MasterKind.JACOBI, GaussSeidelMaster: MasterKind.GAUSS_SEIDEL, AdaptiveMaster: MasterKind.ADAPTIVE}
# the loop's FMI calls, per FMI version: (the method the Python master goes through, fmpy's function name)
CALLS = {version: python_calls(version) for version in (2, 3)}
CHUNK_STEPS = 512      # accepted steps between two returns to Python (progress, Ctrl-C)
GRID_POINTS = 1 << 16  # Jacobi grid points computed at a time
DENSE_POINTS = 8192    # dense-output points a chunk holds at least

_STRUCTURES = ctypes_structures()   # master_loop.c's structures, from layout.py's table
Group, Unit, Route, Failure, Master = (_STRUCTURES[name] for name in ("Group", "Unit", "Route", "Failure", "Master"))


def _library():
    library = ctypes.CDLL(str(master_loop_library()))
    library.master_struct_size.restype = library.master_unit_size.restype = ctypes.c_size_t
    if library.master_struct_size() != ctypes.sizeof(Master) or library.master_unit_size() != ctypes.sizeof(Unit):
        raise MasterLoopUnavailable("master_loop.c and its ctypes face disagree on the layout of their structures")
    library.master_run.argtypes = [ctypes.POINTER(Master), ctypes.c_long, ctypes.c_void_p, ctypes.c_void_p]
    library.master_load.argtypes = library.master_unload.argtypes = [ctypes.POINTER(Master)]
    return library


def _address(array: np.ndarray) -> int:
    return array.ctypes.data


def fmi_version(instance) -> int:
    """2 or 3: the FMI functions the loop calls an instance (FmuInstance, Fmi3Instance) through."""
    return 3 if instance.fmi_version.startswith("3") else 2


class CompiledRun:
    """One run of the compiled loop over the system of a configured Python master."""

    def __init__(self, algorithm, timing: bool = False):
        kind = KINDS.get(type(algorithm))
        if kind is None:
            raise MasterLoopUnavailable(f"master {algorithm.name!r} is not one the compiled loop ports")
        self.algorithm, self.system, self.kind = algorithm, algorithm.system, kind
        self.names = list(self.system.names)
        self._keep = []   # arrays whose addresses the C structures hold
        self.master = Master()
        self._describe_units()
        self._describe_master()
        self.master.timing = int(timing)
        self.library = _library()
        self.gaps = np.zeros(len(self.names)), np.zeros(len(self.names))

    def _array(self, values, dtype) -> np.ndarray:
        array = np.ascontiguousarray(values, dtype=dtype)
        self._keep.append(array)
        return array

    def _group(self, group) -> Group:
        if group is None:
            return Group(0, None, None)
        return Group(group.size, ctypes.addressof(group.references), ctypes.addressof(group.buffer))

    def _describe_units(self):
        algorithm, system = self.algorithm, self.system
        probes, offset = {}, 0
        for comp, ports, group in algorithm.probes.layout:
            probes[comp] = (group, offset)
            offset += len(ports)
        self.row_width = offset
        self.dense_width = max([g.size for g, _ in probes.values()], default=0)
        predictions = {n: (g, i) for n, g, i in getattr(algorithm, "_predictions", [])}
        gaps = dict(getattr(algorithm, "_gaps", []))
        events = dict(algorithm._events)
        self.units = (Unit * len(self.names))()
        for k, name in enumerate(self.names):
            instance = system.instances[name]
            unit = self.units[k]
            unit.library_path = instance._slave.dll._name.encode()
            unit.component = instance._slave.component
            unit.fmi_version = fmi_version(instance)
            unit.returned_early = int(instance.returned_early)
            unit.event_mode = int(instance.uses_event_mode)
            unit.next_event_time = unit.saved_next_event_time = instance.next_event_time
            unit.time = instance.time
            unit.pieced = int(name in algorithm._pieced)
            probe_group, unit.probe_offset = probes.get(name, (None, 0))
            predicted, index = predictions.get(name, (None, []))
            unit.inputs, unit.outputs = self._group(system.input_groups[name]), self._group(system.output_groups[name])
            unit.probes, unit.predicted = self._group(probe_group), self._group(predicted)
            unit.gap, unit.event = self._group(gaps.get(name)), self._group(events.get(name))
            unit.predicted_index = _address(self._array(index, np.int64))
        routes = [(k, r) for k, name in enumerate(self.names) for r in system.routes[name]]
        self.routes = (Route * max(1, len(routes)))()
        for i, (k, route) in enumerate(routes):
            self.routes[i] = Route(k, self.names.index(route.target), len(route.source_index),
                                   _address(self._array(route.source_index, np.int64)),
                                   _address(self._array(route.target_index, np.int64)))
        self.n_routes = len(routes)

    def _describe_master(self):
        a, m = self.algorithm, self.master
        order = [self.names.index(n) for n in getattr(a, "order", self.names)]
        m.kind, m.n_units, m.n_order, m.n_routes = self.kind, len(self.names), len(order), self.n_routes
        m.units, m.routes = ctypes.addressof(self.units), ctypes.addressof(self.routes)
        m.order = _address(self._array(order, np.int32))
        m.t, m.t_end, m.step_size = a.t, a.t_end, a.step_size
        control = getattr(a, "control", None)   # the adaptive master's StepControl
        for option in ("tolerance", "onset_tolerance", "min_step", "max_step", "max_rejections"):
            setattr(m, option, getattr(control, option, 0))
        m.sweep = int(bool(getattr(a, "_returning_early", [])))   # the adaptive master's early-return sweep
        m.output_interval = a.output_interval or 0.0
        m.smallest_step, m.largest_step = a.stats.smallest_step, a.stats.largest_step
        m.early_returns = a.stats.early_returns
        m.row_width, m.dense_width = self.row_width, self.dense_width
        adaptive = self.kind == MasterKind.ADAPTIVE
        longest = min(a.control.max_step, a.t_end - a.t) if adaptive else a.step_size
        per_step = (int(longest / a.output_interval) + 2) * len(a._pieced) if a.output_interval else 0
        self._buffers(CHUNK_STEPS, max(DENSE_POINTS, 2 * per_step))
        if self.kind == MasterKind.JACOBI:
            m.steps_from_anchor = a._steps_from_anchor
            self._grid(base=a._steps_from_anchor + 1)

    def _buffers(self, rows: int, dense: int):
        m = self.master
        self.row_times, self.rows = self._array(np.zeros(rows), float), self._array(np.zeros((rows, self.row_width)), float)
        self.dense_times = self._array(np.zeros(dense), float)
        self.dense_values = self._array(np.zeros((dense, max(1, self.dense_width))), float)
        self.dense_units = self._array(np.zeros(dense), np.int32)
        m.rows_capacity, m.dense_capacity = rows, dense
        m.row_times, m.rows = _address(self.row_times), _address(self.rows)
        m.dense_times, m.dense_values, m.dense_units = (_address(self.dense_times), _address(self.dense_values),
                                                        _address(self.dense_units))

    def _grid(self, base: int):
        """Jacobi's grid points base, base+1, ... from its anchor, each float(anchor + n h)
        rounded once from exact rationals (int / int is correctly rounded)."""
        a, m = self.algorithm, self.master
        anchor, step = a._anchor, a._step_exact
        count = min(GRID_POINTS, int((a.t_end - a.t) / a.step_size) + 3)
        numerator, denominator = anchor.numerator * step.denominator, anchor.denominator * step.denominator
        increment = step.numerator * anchor.denominator
        self.grid = np.array([(numerator + n * increment) / denominator for n in range(base, base + count)])
        m.grid, m.grid_base, m.grid_size = _address(self.grid), base, count   # the previous grid may go

    def run(self, progress=None):
        m, a = self.master, self.algorithm
        if self.library.master_load(ctypes.byref(m)) != 0:
            self.library.master_unload(ctypes.byref(m))
            unit = self.units[m.failure.unit]
            raise MasterLoopUnavailable(f"cannot load the FMI {unit.fmi_version}.0 functions of "
                                        f"{unit.library_path.decode()}")
        try:
            while True:
                status = self.library.master_run(ctypes.byref(m), CHUNK_STEPS, _address(self.gaps[0]),
                                                 _address(self.gaps[1]))
                self._collect(status)
                if status < 0:
                    raise self._failure()
                if status == RunStatus.RUN_DONE:
                    return a
                if status == RunStatus.RUN_NEED_GRID:
                    self._next_grid()
                if progress is not None:
                    progress(a.t)
        finally:
            self.library.master_unload(ctypes.byref(m))

    def _next_grid(self):
        a, m = self.algorithm, self.master
        if m.anchor_moved:
            from fractions import Fraction   # here: a Jacobi grid only, as in masters/jacobi.py (~2 ms at start-up)
            a._anchor, m.anchor_moved, m.steps_from_anchor = Fraction(m.anchor), 0, 0
        self._grid(base=m.steps_from_anchor + 1)

    def _collect(self, status: int):
        """Move the chunk's rows and dense points into the master's Probes; its time,
        step and statistics to the Python master; the instances' times to them."""
        a, m, probes = self.algorithm, self.master, self.algorithm.probes
        probes.times.extend(self.row_times[:m.n_rows].tolist())
        probes.rows.extend(self.rows[:m.n_rows].copy())
        for i in range(m.n_dense):
            name = self.names[self.dense_units[i]]
            width = probes.group_of(name).size
            probes.dense[name].append((float(self.dense_times[i]), self.dense_values[i, :width].copy()))
        if status == RunStatus.RUN_CHUNK and m.n_rows == 0:   # the next step has more dense points than there is room
            self._buffers(CHUNK_STEPS, 4 * int(m.dense_capacity))
        m.n_rows = m.n_dense = 0
        a.t, a.step_size = m.t, m.step_size
        if self.kind == MasterKind.JACOBI:
            a._steps_from_anchor = m.steps_from_anchor
        for field in ("accepted", "rejected", "rejected_at_onset", "fmu_steps", "early_returns", "smallest_step",
                      "largest_step"):
            setattr(a.stats, field, getattr(m, field))
        for k, name in enumerate(self.names):
            self.system.instances[name].time = self.units[k].time
            self.system.instances[name].returned_early = bool(self.units[k].returned_early)
            self.system.instances[name].next_event_time = self.units[k].next_event_time

    def _failure(self) -> Exception:
        """The exception the Python master raises for the loop's failure."""
        f, a = self.master.failure, self.algorithm
        if f.code == FailureCode.FAIL_STEP_TOO_SMALL:
            return StepSizeTooSmall(f"adaptive master: step {f.h:.3g} s below {a.control.min_step:.1g} s "
                                    f"at t = {f.t:.9g} s")
        if f.code == FailureCode.FAIL_REJECTIONS:
            return StepSizeTooSmall(f"adaptive master: {a.control.max_rejections} rejections in a row at t = {f.t:.9g} s")
        name = self.names[f.unit]
        instance = self.system.instances[name]
        if f.code == FailureCode.FAIL_DISCARD:
            return FmuStepDiscarded(name, f.t, f.h, instance.last_message())
        if f.code == FailureCode.FAIL_TERMINATE:
            instance._failed = True
            return FmuError(f"{name}: the FMU asked to terminate the simulation at t = {f.time:.9g} s "
                            f"(fmi3UpdateDiscreteStates){instance._reason()}")
        if f.code == FailureCode.FAIL_EVENT_ITERATION:
            instance._failed = True
            return FmuError(f"{name}: the event iteration at t = {f.time:.9g} s did not end in "
                            f"{EVENT_ITERATIONS} fmi3UpdateDiscreteStates calls{instance._reason()}")
        if f.code == FailureCode.FAIL_NOT_FINITE:
            return FmuError(f"{name}: a connected output {f.index} is not finite at t = {f.time:.9g} s"
                            f"{instance._reason()}")
        method, function = CALLS[fmi_version(instance)][f.call]
        instance._failed = True   # as after the Python master's failed call: only fmi2FreeInstance is left
        return FmuError(f"{name}: {method} failed at t = {f.time:.9g} s: "
                        f"{FMICallException(function, f.status)}{instance._reason()}")


    def fmi_seconds(self) -> dict[str, float]:
        """{component: s spent inside its FMI calls} (measured with ``timing``)."""
        return {name: self.units[k].fmi_seconds for k, name in enumerate(self.names)}


def run_compiled(algorithm, progress=None, timing: bool = False) -> dict:
    """Run a configured built-in master (``JacobiMaster``, ``GaussSeidelMaster``,
    ``AdaptiveMaster``, not a subclass) to its end time with the compiled loop;
    `MasterLoopUnavailable` (before any step) when the loop cannot run it here.
    Returns, with ``timing``, {component: s spent inside its FMI calls}, else {}."""
    run = CompiledRun(algorithm, timing)
    run.run(progress)
    return run.fmi_seconds() if timing else {}
