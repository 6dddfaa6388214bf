"""A thin face over one FMI 3.0 co-simulation instance, through fmpy (as fmi.py's
``FmuInstance`` is for FMI 2.0).

One method per FMI function, named after it (fmpy's ``fmi3.py`` names), nothing more;
fmpy checks every call's status (error or fatal raises ``FmuError`` here, naming the
instance, the function and the time).  The coupled system calls both faces alike:
``get_real``/``set_real`` are fmi3GetFloat64/fmi3SetFloat64 here (the FMI 2.0 face's
Real variables are FMI 3.0's Float64), and ``setup_experiment`` only keeps the start
and stop time that FMI 3.0 passes to fmi3EnterInitializationMode.

Early return: an FMU that declares ``mightReturnEarlyFromDoStep`` is instantiated with
early return allowed and with an intermediate-update callback, through which the FMU
asks before it ends a step early (at an event inside it).  The answer is
``accept_early_return`` (False by default: a step ends where the host asked, as in
FMI 2.0); a master that can use an early return sets it.  ``do_step`` then leaves
``time`` at the FMU's last successful time and ``returned_early`` True.

Event mode: an FMU that declares ``hasEventMode`` is instantiated with ``eventModeUsed``,
so that it can announce its time events (FMI 3.0's way; the AMB's t_fail).  After
initialisation, and after a step that ended where the FMU asked for event handling
(``eventHandlingNeeded``) or on the last ``nextEventTime``, the face enters event mode,
calls fmi3UpdateDiscreteStates until the FMU needs no further update, keeps its
``nextEventTime`` (``next_event_time``, inf when not defined; the masters end a step
there) and returns to step mode.  Event mode here is per FMU: these FMUs have no discrete
states, so it changes no value a connected FMU would need at the same instant.
"""
from __future__ import annotations

import ctypes
import math

from fmpy.fmi3 import FMU3Slave

from .fmi import DISCARD, TIME_RESOLUTION, FmuArchive, FmuError, InstanceFace, ValueGroup, fmpy_wrapper

EVENT_ITERATIONS = 100   # fmi3UpdateDiscreteStates calls at one instant before the event iteration is refused

class Fmi3Instance(InstanceFace):
    """One instance of an FMI 3.0 co-simulation FMU (fmi3InstantiateCoSimulation ...
    fmi3FreeInstance)."""

    fmi_version = "3.0"

    def __init__(self, archive: FmuArchive, instance_name: str):
        super().__init__(archive, instance_name)
        md = archive.description
        self.can_return_early = bool(md.coSimulation.mightReturnEarlyFromDoStep)
        self.uses_event_mode = bool(md.coSimulation.hasEventMode)
        self.accept_early_return = False
        self.returned_early = False
        self._experiment = (0.0, None)
        self._slave = fmpy_wrapper(archive, FMU3Slave, instance_name)

    def _log(self, environment, status, category, message):
        self.messages.append((message or b"").decode("utf-8", "replace"))

    def _intermediate_update(self, environment, update_time, set_requested, get_allowed, step_finished,
                             can_return_early, early_return_requested, early_return_time):
        """The FMU's question at an intermediate point: may it return early there?"""
        early_return_requested[0] = bool(can_return_early and self.accept_early_return)
        early_return_time[0] = update_time

    # ----- FMI functions -------------------------------------------------------------
    def instantiate(self):
        """fmi3InstantiateCoSimulation, with event mode where the FMU has one, early return
        allowed where it offers it."""
        self._call("instantiate", False, True, self.uses_event_mode, self.can_return_early, self._log,
                   self._intermediate_update if self.can_return_early else None)
        self._instantiated = True

    def setup_experiment(self, start_time: float = 0.0, stop_time: float | None = None):
        """No FMI 3.0 call: the experiment goes to fmi3EnterInitializationMode."""
        self.time = start_time
        self._experiment = (start_time, stop_time)

    def enter_initialization_mode(self):
        start, stop = self._experiment
        self._call("enterInitializationMode", None, start, stop)

    def exit_initialization_mode(self):
        """fmi3ExitInitializationMode; in event mode, the event iteration at the start time
        (the first nextEventTime) and step mode."""
        self._call("exitInitializationMode")
        if self.uses_event_mode:
            self._iterate_events()
            self.enter_step_mode()

    def enter_event_mode(self):
        self._call("enterEventMode")

    def update_discrete_states(self):
        return self._call("updateDiscreteStates")

    def enter_step_mode(self):
        self._call("enterStepMode")

    def _iterate_events(self):
        """fmi3UpdateDiscreteStates until the FMU needs no further update; keep its
        nextEventTime (inf when not defined)."""
        for _ in range(EVENT_ITERATIONS):
            need_update, terminate, _, _, defined, next_time = self.update_discrete_states()
            if terminate:
                self._failed = True
                raise FmuError(f"{self.name}: the FMU asked to terminate the simulation at t = {self.time:.9g} s "
                               f"(fmi3UpdateDiscreteStates){self._reason()}")
            if not need_update:
                self.next_event_time = next_time if defined else math.inf
                return
        self._failed = True
        raise FmuError(f"{self.name}: the event iteration at t = {self.time:.9g} s did not end in "
                       f"{EVENT_ITERATIONS} fmi3UpdateDiscreteStates calls{self._reason()}")

    def handle_event(self):
        """Event mode at the current time: enter it, iterate, return to step mode."""
        self.enter_event_mode()
        self._iterate_events()
        self.enter_step_mode()

    def set_float64(self, group: ValueGroup, values=None):
        """fmi3SetFloat64 of a group; values default to what is in group.view already."""
        if values is not None:
            group.view[:] = values
        self._raw("fmi3SetFloat64", group.references, group.size, group.buffer, group.size)

    def get_float64(self, group: ValueGroup):
        """fmi3GetFloat64 of a group into group.view (returned; copy it to keep it)."""
        self._raw("fmi3GetFloat64", group.references, group.size, group.buffer, group.size)
        return group.view

    set_real = set_float64   # the names the coupled system uses for either version
    get_real = get_float64

    def do_step(self, current_time: float, step_size: float) -> bool:
        """fmi3DoStep; False when the FMU discards the step.  After an early return,
        ``time`` is the FMU's last successful time and ``returned_early`` is True."""
        self.time = current_time
        event, terminate, early, last = (ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double())
        status = self._raw("fmi3DoStep", ctypes.c_double(current_time), ctypes.c_double(step_size), ctypes.c_bool(True),
                           ctypes.byref(event), ctypes.byref(terminate), ctypes.byref(early), ctypes.byref(last),
                           allow_discard=True)
        if status == DISCARD:
            return False
        self.returned_early = bool(early.value)
        self.time = last.value if self.returned_early else current_time + step_size
        if self.uses_event_mode and (event.value or self.time >= self.next_event_time - TIME_RESOLUTION):
            self.handle_event()   # the FMU asked for it, or its announced instant is reached
        return True

    def serialize_fmu_state(self, state) -> bytes:
        return bytes(self._call("serializeFMUState", state))

    def deserialize_fmu_state(self, serialized: bytes):
        return self._call("deserializeFMUState", serialized)


__all__ = ["Fmi3Instance"]
