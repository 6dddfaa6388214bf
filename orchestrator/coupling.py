"""The running coupled system: FMU instances and the data exchange between their ports.

Built from a ``SystemDescription``.  It knows the FMUs only through their model
descriptions and the connections; the masters use four operations on it:
``step(name, t, h)``, ``exchange(name)`` (read a component's connected outputs and
write them into the input buffers of its targets), ``push(name)`` (fmi2SetReal of a
component's inputs) and ``save``/``restore`` of every instance's FMU state.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .faces import open_instance
from .fmi import FmuArchive, FmuError, InstanceFace, ValueGroup, check_finite
from .system import SystemDescription

PREDICTION_PREFIX = "predicted."   # an output "predicted.<input>" is the FMU's in-step prediction of that input
CONTACT_INDICATOR = "gap"          # outputs named so must not jump from > 0 to < 0 inside a step
EVENT_TIME = "next_event_time"     # outputs named so are instants a step must not straddle


@dataclass
class _Route:
    source_index: np.ndarray   # into the source's output group
    target: str
    target_index: np.ndarray   # into the target's input group


class CoupledSystem:
    def __init__(self, description: SystemDescription, archives: dict[str, FmuArchive] | None = None):
        self.description = description
        self._own_archives = archives is None
        self.archives = archives or {k: FmuArchive.kept(p) for k, p in description.fmu_paths.items()}
        self.instances: dict[str, InstanceFace] = {}   # either FMI version's face
        self.names = [c.name for c in description.components]
        try:
            self._instantiate()
            self._build_routes()
        except BaseException:
            self.close()
            raise

    # ----- set-up -------------------------------------------------------------------------
    def _instantiate(self):
        for comp in self.description.components:
            inst = open_instance(self.archives[comp.fmu], comp.name)
            self.instances[comp.name] = inst
            inst.instantiate()
            inst.setup_experiment(self.description.start_time, self.description.stop_time)
            inst.enter_initialization_mode()
            if comp.parameters:
                names = list(comp.parameters)
                inst.set_real(inst.group(names), [comp.parameters[n] for n in names])

    def initialize(self):
        """Exit initialisation in data-flow order and exchange the initial outputs."""
        for name in self.names:
            self.instances[name].exit_initialization_mode()
        for name in self.names:
            self.exchange(name)
        for name in self.names:
            self.push(name)

    def _build_routes(self):
        conns = self.description.connections
        self.output_ports = {n: [] for n in self.names}
        self.input_ports = {n: [] for n in self.names}
        for c in conns:
            if c.source_port not in self.output_ports[c.source]:
                self.output_ports[c.source].append(c.source_port)
            self.input_ports[c.target].append(c.target_port)
        self.output_groups = {n: self.instances[n].group(p) for n, p in self.output_ports.items()}
        self.input_groups = {n: self.instances[n].group(p) for n, p in self.input_ports.items()}
        self.routes = {n: [] for n in self.names}
        for source in self.names:
            for target in self.names:
                pairs = [(self.output_ports[source].index(c.source_port), self.input_ports[target].index(c.target_port))
                         for c in conns if c.source == source and c.target == target]
                if pairs:
                    src, tgt = zip(*pairs)
                    self.routes[source].append(_Route(np.array(src), target, np.array(tgt)))

    def variables_of(self, name: str) -> dict:
        return self.instances[name].archive.variables()

    def outputs_named(self, port: str) -> list[tuple[str, ValueGroup]]:
        """(component, group) for every component that has an output called ``port``."""
        found = []
        for name in self.names:
            if port in self.variables_of(name):
                found.append((name, self.instances[name].group([port])))
        return found

    def prediction_pairs(self) -> list[tuple[str, ValueGroup, np.ndarray]]:
        """For each component with ``predicted.<input>`` outputs: (name, group of those
        outputs, indices of the matching inputs in its input group)."""
        pairs = []
        for name in self.names:
            variables = self.variables_of(name)
            predicted = [p for p in self.input_ports[name] if PREDICTION_PREFIX + p in variables]
            if predicted:
                group = self.instances[name].group([PREDICTION_PREFIX + p for p in predicted])
                index = np.array([self.input_ports[name].index(p) for p in predicted])
                pairs.append((name, group, index))
        return pairs

    # ----- operations used by the masters -------------------------------------------------------
    def step(self, name: str, t: float, h: float) -> bool:
        return self.instances[name].do_step(t, h)

    def exchange(self, name: str):
        inst = self.instances[name]
        values = inst.get_real(self.output_groups[name])
        check_finite(inst, values, "a connected")
        for route in self.routes[name]:
            self.input_groups[route.target].view[route.target_index] = values[route.source_index]

    def push(self, name: str):
        self.instances[name].set_real(self.input_groups[name])

    def inputs(self, name: str) -> np.ndarray:
        return self.input_groups[name].view

    def read(self, name: str, group: ValueGroup) -> np.ndarray:
        return self.instances[name].get_real(group)

    def save(self) -> dict:
        """Every instance's FMU state, its inputs and the nextEventTime its host keeps
        (FMI 3.0 event mode: learnt at the last event, so a rollback sets it back too)."""
        return {n: (inst.get_fmu_state(), self.input_groups[n].view.copy(), inst.next_event_time)
                for n, inst in self.instances.items()}

    def restore(self, saved: dict, t: float):
        for n, (state, inputs, next_event_time) in saved.items():
            self.instances[n].set_fmu_state(state, t)
            self.instances[n].next_event_time = next_event_time
            self.input_groups[n].view[:] = inputs

    def free(self, saved: dict):
        for n, (state, _, _) in saved.items():
            self.instances[n].free_fmu_state(state)

    def close(self):
        errors = []
        for inst in self.instances.values():
            try:
                inst.terminate()
            except FmuError as err:
                errors.append(str(err))
            finally:
                inst.free_instance()
        self.instances = {}
        if self._own_archives:
            for archive in self.archives.values():
                archive.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
