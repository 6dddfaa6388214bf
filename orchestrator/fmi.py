"""A thin face over one FMI 2.0 co-simulation instance, through fmpy (the FMI 3.0 face is
orchestrator/fmi3.py; ``orchestrator.faces.open_instance`` picks the one an FMU needs).

One method per FMI function, named after it, nothing more; fmpy loads the binary and
checks every call's status (an error or fatal status raises ``FmuError`` here, naming the
instance, the function and the simulation time).  The one addition is ``ValueGroup``:
a fixed list of value references with preallocated ctypes buffers, so that the hot loop
of a master algorithm gets and sets its ports without building arrays on every call.
"""
from __future__ import annotations

import atexit
import ctypes
import math
import shutil
import tempfile
import threading
import zipfile
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

from .errors import InputError
from .files import archive_limit, unsafe_archive_member

OK, WARNING, DISCARD = 0, 1, 2   # the status codes, the same in FMI 2.0 and 3.0
TIME_RESOLUTION = 1e-12   # s: an instant this close to the current time has been reached (the masters' EVENT_EPSILON)


class FmuError(RuntimeError):
    """An FMU call failed: the message names the instance, the call and the time."""


class FmuArchiveError(InputError):
    """An FMU file is not a usable FMU archive (bad input: the message names the file)."""


def check_fmu_archive(path: Path) -> None:
    """Refuse what is not a zip, holds members escaping the extraction folder, or
    unpacks to more than the archive limit, before anything is extracted."""
    if not path.is_file():
        raise FmuArchiveError(f"{path}: FMU file not found")
    if not zipfile.is_zipfile(path):
        raise FmuArchiveError(f"{path}: not an FMU (not a zip archive)")
    with zipfile.ZipFile(path) as archive:
        members = archive.infolist()
        for member in members:
            if unsafe_archive_member(member.filename):
                raise FmuArchiveError(f"{path}: member {member.filename!r} would be extracted outside its folder")
        total, limit = sum(m.file_size for m in members), archive_limit()
        if total > limit:
            raise FmuArchiveError(f"{path}: unpacks to {total} bytes, more than the limit of {limit}")
        if "modelDescription.xml" not in {m.filename for m in members}:
            raise FmuArchiveError(f"{path}: not an FMU (no modelDescription.xml)")


@dataclass
class FmuArchive:
    """An extracted FMU file: its model description and its unpacked folder."""
    path: Path
    description: object
    unzip_dir: Path
    _owned_dir: bool = True

    @classmethod
    def open(cls, path: str | Path) -> "FmuArchive":
        path = Path(path)
        check_fmu_archive(path)
        try:
            description = read_model_description(str(path), validate=False)
        except Exception as err:   # fmpy raises plain exceptions for malformed XML
            raise FmuArchiveError(f"{path}: unreadable modelDescription.xml ({' '.join(str(err).split())})") from None
        unzip_dir = Path(extract(str(path), tempfile.mkdtemp(prefix=f"rotordrop_{path.stem}_")))
        return cls(path, description, unzip_dir)

    @classmethod
    def kept(cls, path: str | Path) -> "FmuArchive":
        """The FMU at ``path`` opened once in this process and kept, its folder removed at
        exit: a host running hundreds of simulations of the same FMUs (a diagnosis's
        worker) otherwise unpacks, parses and removes each FMU on every run (a third of a
        short run's cost; benchmarks/master_loop_benchmark.py).  Keyed by the file's
        resolved path, size and modification time, so a rebuilt FMU is opened again.  An
        FMU that can be instantiated only once per process is opened afresh each time
        (its copy's library then holds its own globals), and so is one that runs Python:
        a pythonfmu binary imports its class by a module name that a physics plugin's
        variant of the same FMU shares, and once one variant's folder was kept, the
        other's instance found its module but not its class (docs/masters.md, "Fixed
        costs").  ``close`` of a kept one does nothing."""
        path = Path(path)
        try:
            stat = path.stat()
        except OSError:
            return cls.open(path)          # the open names what is wrong
        key = (str(path.resolve()), stat.st_size, stat.st_mtime_ns)
        with _KEPT_LOCK:
            archive = _KEPT.get(key)
            if archive is not None:
                return archive
            archive = cls.open(path)
            if _once_per_process(archive.description) or python_inside(archive):
                return archive
            archive._owned_dir = False
            if not _KEPT:
                atexit.register(_remove_kept)
            _KEPT[key] = archive
            return archive

    def variables(self) -> dict:
        return {v.name: v for v in self.description.modelVariables}

    def close(self):
        if self._owned_dir:
            shutil.rmtree(self.unzip_dir, ignore_errors=True)


_KEPT: dict[tuple, FmuArchive] = {}    # FmuArchive.kept's: (path, size, mtime) -> the opened archive
_KEPT_LOCK = threading.Lock()


def _once_per_process(description) -> bool:
    """True when the FMU declares that it can be instantiated only once per process."""
    face = getattr(description, "coSimulation", None)
    return bool(getattr(face, "canBeInstantiatedOnlyOncePerProcess", False))


PYTHON_MARKER = Path("resources") / "slavemodule.txt"   # how a pythonfmu binary finds the class it runs


def python_inside(archive: FmuArchive) -> str | None:
    """Why the FMU of ``archive`` runs Python, or None."""
    tool = archive.description.generationTool or ""
    if tool.lower().startswith("pythonfmu"):
        return f"generated by {tool}"
    if (archive.unzip_dir / PYTHON_MARKER).is_file():
        return f"it carries {PYTHON_MARKER.as_posix()} (a pythonfmu FMU)"
    resources = archive.unzip_dir / "resources"
    if resources.is_dir() and next(resources.rglob("*.py"), None) is not None:
        return "it carries Python sources among its resources"
    return None


def _remove_kept() -> None:
    """At exit: the kept archives' folders removed."""
    with _KEPT_LOCK:
        for archive in _KEPT.values():
            shutil.rmtree(archive.unzip_dir, ignore_errors=True)
        _KEPT.clear()
        _IDLE.clear()


# A kept archive's fmpy wrappers whose instance was freed: (archive id, wrapper class) ->
# wrappers.  fmpy loads the library and wraps each of its FMI functions per wrapper (it
# reads every function's signature with ``inspect``: 3-4 ms of a diagnosis's 80 ms
# simulation, issue 33); a new instance of the same FMU takes an idle one and calls the
# FMU's own instantiate on it, so every instance is still a fresh one of the library.
# Only kept archives (native FMUs, no Python inside, not once per process): the library
# stays loaded between runs, as it does while any instance of it lives.
_IDLE: dict[tuple, list] = {}


def fmpy_wrapper(archive: FmuArchive, wrapper_class, instance_name: str):
    """An fmpy wrapper (``FMU2Slave``, ``FMU3Slave``) of ``archive``'s library named
    ``instance_name``: an idle one of a kept archive, else a new one."""
    if not archive._owned_dir:
        with _KEPT_LOCK:
            idle = _IDLE.get((id(archive), wrapper_class))
            wrapper = idle.pop() if idle else None
        if wrapper is not None:
            wrapper.instanceName = instance_name
            return wrapper
    md = archive.description
    return wrapper_class(guid=md.guid, unzipDirectory=str(archive.unzip_dir),
                         modelIdentifier=md.coSimulation.modelIdentifier, instanceName=instance_name)


def _release_wrapper(archive: FmuArchive, wrapper, free_function: str) -> None:
    """Free ``wrapper``'s instance; a kept archive's wrapper is kept for its next one,
    another's library is unloaded (fmpy's ``freeInstance``)."""
    if archive._owned_dir:
        wrapper.freeInstance()
        return
    getattr(wrapper, free_function)(wrapper.component)
    with _KEPT_LOCK:
        _IDLE.setdefault((id(archive), type(wrapper)), []).append(wrapper)


class ValueGroup:
    """Value references of Real variables with reusable ctypes buffers."""

    def __init__(self, references: list[int]):
        self.size = len(references)
        self.references = (ctypes.c_uint * self.size)(*references)
        self.buffer = (ctypes.c_double * self.size)()
        self.view = np.ctypeslib.as_array(self.buffer)   # shares memory with the buffer


class InstanceFace:
    """What the faces of both FMI versions share: names to value references, and the
    FMU's latest log messages for error reports."""

    fmi_version = "2.0"
    can_return_early = False   # FMI 3.0: the FMU may end a step early (at an event inside it)
    returned_early = False     # the last do_step ended early (FMI 3.0), at ``time``
    uses_event_mode = False    # FMI 3.0: instantiated with eventModeUsed (the FMU has an event mode)
    next_event_time = math.inf  # FMI 3.0 event mode: the FMU's nextEventTime (s), inf when not defined

    def __init__(self, archive: FmuArchive, instance_name: str):
        self.archive = archive
        self.name = instance_name
        self.time = 0.0
        md = archive.description
        self._references = {v.name: v.valueReference for v in md.modelVariables}
        self._instantiated = False
        self._failed = False       # a call returned an error or worse: only freeing the instance is left
        self.messages: deque[str] = deque(maxlen=8)   # the FMU's latest log messages

    def last_message(self) -> str:
        """The FMU's latest log message, on one line."""
        return " ".join(self.messages[-1].split()) if self.messages else ""

    def _reason(self) -> str:
        return f" (the FMU said: {self.last_message()})" if self.messages else ""

    # ----- name lookup -------------------------------------------------------------
    def reference(self, variable: str) -> int:
        try:
            return self._references[variable]
        except KeyError:
            raise FmuError(f"{self.name}: FMU {self.archive.path.name} has no variable {variable!r}") from None

    def group(self, variables: list[str]) -> ValueGroup:
        return ValueGroup([self.reference(v) for v in variables])

    def _call(self, function: str, *args):
        try:
            return getattr(self._slave, function)(*args)
        except Exception as err:  # fmpy raises on error/fatal status
            self._failed = True
            raise FmuError(f"{self.name}: {function} failed at t = {self.time:.9g} s: {err}{self._reason()}") from err

    # ----- FMI functions alike in both versions (fmpy names them alike) ---------------
    def get_fmu_state(self):
        return self._call("getFMUState")

    def set_fmu_state(self, state, time: float):
        self._call("setFMUState", state)
        self.time = time

    def free_fmu_state(self, state):
        self._call("freeFMUState", state)

    def terminate(self):
        """Terminate, unless a call failed: after an error status the FMI state machine
        (2.0 and 3.0) leaves only freeing the instance (and reset), and a pythonfmu FMU
        that raised has already released its Python objects, so terminating it would
        touch freed memory."""
        if not self._failed:
            self._call("terminate")

    def free_instance(self):
        if self._instantiated:
            self._instantiated = False
            _release_wrapper(self.archive, self._slave, f"fmi{self.fmi_version[0]}FreeInstance")

    def _raw(self, function: str, *args, allow_discard: bool = False):
        try:
            status = getattr(self._slave, function)(self._slave.component, *args)
        except Exception as err:
            if allow_discard and "status 2 (discard)" in str(err):  # fmpy raises on a discard too
                return DISCARD
            self._failed = True
            raise FmuError(f"{self.name}: {function} failed at t = {self.time:.9g} s: {err}{self._reason()}") from err
        if status not in (OK, WARNING):
            if allow_discard and status == DISCARD:
                return status
            self._failed = True
            raise FmuError(f"{self.name}: {function} returned status {status} at t = {self.time:.9g} s")
        return status


class FmuInstance(InstanceFace):
    """One instance of an FMI 2.0 FMU (fmi2Instantiate ... fmi2FreeInstance)."""

    def __init__(self, archive: FmuArchive, instance_name: str):
        super().__init__(archive, instance_name)
        self._slave = fmpy_wrapper(archive, FMU2Slave, instance_name)
        self._callbacks = self._logging_callbacks()

    def _logging_callbacks(self):
        """FMI callbacks whose logger keeps the FMU's messages, so that an error names
        what the FMU itself said went wrong."""
        def log(environment, instance, status, category, message):
            self.messages.append((message or b"").decode("utf-8", "replace"))
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(log)
        callbacks.allocateMemory = defaultCallbacks.allocateMemory
        callbacks.freeMemory = defaultCallbacks.freeMemory
        return callbacks

    # ----- FMI functions -------------------------------------------------------------
    def instantiate(self):
        self._call("instantiate", False, self._callbacks, True)
        self._instantiated = True

    def setup_experiment(self, start_time: float = 0.0, stop_time: float | None = None):
        self.time = start_time
        self._call("setupExperiment", None, start_time, stop_time)

    def enter_initialization_mode(self):
        self._call("enterInitializationMode")

    def exit_initialization_mode(self):
        self._call("exitInitializationMode")

    def set_real(self, group: ValueGroup, values=None):
        """fmi2SetReal of a group; values default to what is in group.view already."""
        if values is not None:
            group.view[:] = values
        self._raw("fmi2SetReal", group.references, group.size, group.buffer)

    def get_real(self, group: ValueGroup) -> np.ndarray:
        """fmi2GetReal of a group into group.view (returned; copy it to keep it)."""
        self._raw("fmi2GetReal", group.references, group.size, group.buffer)
        return group.view

    def do_step(self, current_time: float, step_size: float) -> bool:
        """fmi2DoStep; False when the FMU discards the step."""
        self.time = current_time
        status = self._raw("fmi2DoStep", ctypes.c_double(current_time), ctypes.c_double(step_size),
                           ctypes.c_int(1), allow_discard=True)
        if status == DISCARD:
            return False
        self.time = current_time + step_size
        return True


def check_finite(instance: InstanceFace, values: np.ndarray, what: str):
    """Raise FmuError naming the instance and time if an output is NaN or infinite."""
    if not np.all(np.isfinite(values)):
        bad = int(np.flatnonzero(~np.isfinite(values))[0])
        raise FmuError(f"{instance.name}: {what} output {bad} is not finite at t = {instance.time:.9g} s"
                       f"{instance._reason()}")


__all__ = ["FmuArchive", "FmuInstance", "InstanceFace", "ValueGroup", "FmuError", "TIME_RESOLUTION", "check_finite"]
