"""The compiled master loop: the masters of ``orchestrator.masters`` in C, for systems
whose FMUs are all native (docs/masters.md, "The compiled master loop"), FMI 2.0 or 3.0.

``run_system`` (orchestrator.run) uses it when ``compiled_loop_refusal`` finds nothing
against it: the master is one of the three built-in ones (not a subclass, which may
change what a step does) and every FMU is *native*:

* it has a binary for this platform (``binaries/<platform>/<modelIdentifier>``), and
* it carries no Python: no ``resources/slavemodule.txt`` (the file by which a pythonfmu
  binary finds the Python class it runs), no Python source among its resources, and a
  generation tool that is not PythonFMU;
* for the adaptive master, it can get and set its FMU state (rollback).

A Python FMU runs Python on every call whatever the master, so there the Python master
(the reference) serves, and the run's statistics say why (``master_loop_note``).
"""
from __future__ import annotations

from fmpy import platform, platform_tuple, sharedLibraryExtension

from ..fmi import PYTHON_MARKER, python_inside  # noqa: F401  (re-exported: what runs Python)
from .build import MasterLoopUnavailable
from .layout import MasterKind
from .loop import KINDS, run_compiled

def not_native(archive, rollback: bool) -> str | None:
    """Why the FMU of ``archive`` cannot run in the compiled loop, or None."""
    cosimulation = archive.description.coSimulation
    if cosimulation is None:
        return "it has no co-simulation interface"
    folder = platform_tuple if str(archive.description.fmiVersion).startswith("3") else platform   # FMI 3.0: x86_64-linux
    binary = archive.unzip_dir / "binaries" / folder / f"{cosimulation.modelIdentifier}{sharedLibraryExtension}"
    if not binary.is_file():
        return f"it has no binary for {platform}"
    python = python_inside(archive)
    if python:
        return python
    if rollback and not cosimulation.canGetAndSetFMUstate:
        return "it cannot get and set its FMU state (the adaptive master's rollback)"
    return None


def compiled_loop_refusal(algorithm) -> str | None:
    """Why the compiled loop cannot run ``algorithm`` (a configured master over its
    system), naming the master or the component and its FMU; None when it can."""
    kind = KINDS.get(type(algorithm))
    if kind is None:
        return f"master {algorithm.name!r} is not one of the built-in masters the compiled loop ports"
    system = algorithm.system
    for component in system.description.components:
        archive = system.archives[component.fmu]
        reason = not_native(archive, rollback=kind == MasterKind.ADAPTIVE)
        if reason:
            return f"component {component.name}: FMU {archive.path.name} is not native: {reason}"
    return None


__all__ = ["MasterLoopUnavailable", "compiled_loop_refusal", "not_native", "python_inside", "run_compiled"]
