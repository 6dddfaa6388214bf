"""Common base of the master algorithms (in the manner of scipy's ``OdeSolver``).

A master owns the time loop of a ``CoupledSystem``: each ``step()`` advances every FMU
by one accepted communication step.  What is common is done here once: clipping steps
so that none straddles an event instant announced by an FMU (outputs named
``next_event_time``), never overshooting the end time, recording probe outputs after
every accepted step, and the statistics.  A subclass implements ``_advance(h)``, which
performs one step of size h (it may accept a smaller one) and returns the step taken.

Dense output (``output_interval``, s): a component that makes no in-step prediction of
its inputs (it has no ``predicted.<input>`` outputs) holds its inputs over a step, a
zero-order hold, so cutting its step at the multiples of ``output_interval`` changes
nothing but where its outputs are read.  Such components (the probed ones) are stepped
in pieces that end on those instants, and their probes are recorded there too: a record
sampled at 1/output_interval then reads each sample from the FMU itself, not from an
interpolation across a long step (docs/masters.md, "Dense output").
"""
from __future__ import annotations

import math

import numpy as np

from ..coupling import EVENT_TIME, CoupledSystem
from ..fmi import TIME_RESOLUTION

EVENT_EPSILON = TIME_RESOLUTION   # s (1e-12): an event this close to the current time has happened


class MasterStatistics:
    def __init__(self):
        self.accepted = 0
        self.rejected = 0
        self.rejected_at_onset = 0
        self.early_returns = 0     # steps an FMU ended early (FMI 3.0), at an event inside them
        self.fmu_steps = 0
        self.smallest_step = math.inf
        self.largest_step = 0.0

    def as_dict(self) -> dict:
        return {"accepted": self.accepted, "rejected": self.rejected, "rejected_at_onset": self.rejected_at_onset,
                "early_returns": self.early_returns, "fmu_steps": self.fmu_steps,
                "smallest_step": self.smallest_step, "largest_step": self.largest_step}


class Probes:
    """Outputs recorded after every accepted step: {(component, port): list of values};
    and, for components stepped in pieces (dense output), also at the pieces' ends."""

    def __init__(self, system: CoupledSystem, probes: dict[str, list[str]]):
        self.system = system
        self.layout = [(comp, ports, system.instances[comp].group(ports)) for comp, ports in probes.items()]
        self.times: list[float] = []
        self.rows: list[np.ndarray] = []
        self.dense: dict[str, list[tuple[float, np.ndarray]]] = {comp: [] for comp in probes}

    def group_of(self, component: str):
        for comp, _, group in self.layout:
            if comp == component:
                return group
        raise KeyError(component)

    def record_dense(self, points: list[tuple[float, str, np.ndarray]]):
        for t, comp, values in points:
            self.dense[comp].append((t, values))

    def record(self, t: float):
        values = [self.system.read(comp, group).copy() for comp, _, group in self.layout]
        self.times.append(t)
        self.rows.append(np.concatenate(values) if values else np.zeros(0))

    def as_arrays(self) -> tuple[np.ndarray, dict[tuple[str, str], np.ndarray]]:
        data = np.array(self.rows)
        columns, k = {}, 0
        for comp, ports, _ in self.layout:
            for port in ports:
                columns[(comp, port)] = data[:, k]
                k += 1
        return np.array(self.times), columns

    def dense_arrays(self) -> dict[tuple[str, str], tuple[np.ndarray, np.ndarray]]:
        """{(component, port): (times, values)} at the step ends and, for a component
        stepped in pieces, at the pieces' ends too, in time order."""
        times, columns = self.as_arrays()
        result = {}
        for comp, ports, _ in self.layout:
            extra = self.dense[comp]
            t_all = np.concatenate([times, [t for t, _ in extra]])
            order = np.argsort(t_all, kind="stable")
            for k, port in enumerate(ports):
                values = np.concatenate([columns[(comp, port)], [row[k] for _, row in extra]])
                result[(comp, port)] = (t_all[order], values[order])
        return result


class MasterAlgorithm:
    """Base class.  ``step_size`` is the fixed step, or the first step of an adaptive one."""

    name = "base"

    def __init__(self, system: CoupledSystem, t_end: float, step_size: float = 1e-5,
                 probes: dict[str, list[str]] | None = None, output_interval: float | None = None):
        if output_interval is not None and not output_interval > 0:
            raise ValueError(f"output_interval must be positive, got {output_interval!r}")
        self.system = system
        self.t = system.description.start_time
        self.t_end = float(t_end)
        self.step_size = float(step_size)
        self.stats = MasterStatistics()
        self._events = system.outputs_named(EVENT_TIME)
        self._event_mode = [n for n in system.names if system.instances[n].uses_event_mode]   # FMI 3.0 nextEventTime
        self.probes = Probes(system, probes or {})
        self.probes.record(self.t)
        self.output_interval = output_interval
        predicting = {name for name, _, _ in system.prediction_pairs()}
        self._pieced = {c for c in (probes or {}) if c not in predicting} if output_interval else set()
        self._pending: list[tuple[float, str, np.ndarray]] = []   # dense points of the step being tried

    def next_event(self) -> float:
        """The next instant announced ahead: by an output named next_event_time, or by an
        FMI 3.0 FMU in event mode as its nextEventTime (fmi3UpdateDiscreteStates)."""
        upcoming = [self.system.read(name, group)[0] for name, group in self._events]
        upcoming += [self.system.instances[name].next_event_time for name in self._event_mode]
        upcoming = [e for e in upcoming if e > self.t + EVENT_EPSILON]
        return min(upcoming, default=math.inf)

    def step(self) -> float:
        """Advance by one accepted step; return its size."""
        h = min(self.step_size, self.t_end - self.t, self.next_event() - self.t)
        if self.t + h > self.t_end - EVENT_EPSILON:
            h = self.t_end - self.t   # do not leave a sliver of a step at the end
        taken = self._advance(h)
        self.probes.record_dense([p for p in self._pending if p[0] < self.t + taken - EVENT_EPSILON])
        self._pending = []
        self.t += taken
        stats = self.stats
        stats.accepted += 1
        stats.smallest_step = min(stats.smallest_step, taken)
        stats.largest_step = max(stats.largest_step, taken)
        self.probes.record(self.t)
        return taken

    def run(self, progress=None):
        """Step to t_end.  ``progress(t)`` is called after each step (e.g. a progress bar)."""
        while self.t < self.t_end - EVENT_EPSILON:
            self.step()
            if progress is not None:
                progress(self.t)
        return self

    def _advance(self, h: float) -> float:
        raise NotImplementedError

    def _step_all(self, order, t, h):
        """Step the components in ``order``; each sees the inputs pushed before it."""
        self._pending = []
        for name in order:
            self.system.push(name)
            self._step_component(name, t, h)
            self.system.exchange(name)
        self.stats.fmu_steps += len(order)

    def _step_component(self, name, t, h):
        """Step one component over [t, t + h]; one held in pieces ending on the output
        instants inside the step (dense output), recording its probes at each."""
        if name not in self._pieced:
            self._checked_step(name, t, h)   # h as given: a fixed-step master's exact grid step
            return
        start, group = t, self.probes.group_of(name)
        for point in self._output_points(t, t + h):
            self._checked_step(name, start, point - start)
            self._pending.append((point, name, self.system.read(name, group).copy()))
            start = point
        self._checked_step(name, start, t + h - start)

    def _output_points(self, t0: float, t1: float) -> list[float]:
        """Multiples of output_interval strictly inside (t0, t1), none within
        EVENT_EPSILON of either end."""
        dt = self.output_interval
        first, last = math.floor(t0 / dt) + 1, math.ceil(t1 / dt) - 1
        return [k * dt for k in range(first, last + 1) if t0 + EVENT_EPSILON < k * dt < t1 - EVENT_EPSILON]

    def _checked_step(self, name, t, h):
        if not self.system.step(name, t, h):
            raise FmuStepDiscarded(name, t, h, self.system.instances[name].last_message())


class FmuStepDiscarded(RuntimeError):
    def __init__(self, name, t, h, reason: str = ""):
        said = f" (the FMU said: {reason})" if reason else ""
        super().__init__(f"{name}: the FMU discarded the step from t = {t:.9g} s (h = {h:.3g} s){said}")
        self.component, self.t, self.h = name, t, h
