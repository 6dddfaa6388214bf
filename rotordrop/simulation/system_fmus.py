"""The FMUs of a drop system read from an SSP file, for the commands' ``--system
DROP.ssp`` (e.g. the native bearings and AMBs of ``rotordrop build-fmus --native``).

Only the SSP's FMU files are taken: every simulation still assembles its system from the
rig and the model (``assembly.drop_system``), so catalog effects and rig parameters are
set as FMU parameters on top, as with the Python FMUs.

    with system_fmus("build/drop.ssp") as fmu_paths:     # {FMU kind: file}, plain strings
        simulate(model, scenario, fmu_paths=fmu_paths)

The archive is extracted once into a temporary folder that lives as long as the
``with`` block: worker processes open the FMUs from there, so they must see this
machine's file system (a process pool or a local dask cluster does).
"""
from __future__ import annotations

import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from orchestrator.ssp import ports_of_system, read_ssp
from orchestrator.system import SystemDescription, SystemError_

from ..errors import InputError
from ..model_file import ModelSpec
from .assembly import ROLE_KINDS, drop_system


@contextmanager
def system_fmus(path: str | Path) -> Iterator[dict[str, str]]:
    """Yield {FMU kind: file} of the drop system in the SSP at ``path`` (an ``.ssp``
    archive, an ``.ssd`` file or an unpacked folder); the extracted files are removed
    when the block ends.  A file that is not a drop system is an InputError naming it."""
    folder = tempfile.mkdtemp(prefix="rotordrop_system_")
    try:
        description = read_ssp(path, folder)
        yield checked_drop_fmus(description, str(path))
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def drop_fmus(description: SystemDescription, label: str) -> dict[str, str]:
    """{FMU kind: file} of the drop's component roles in ``description``; ``label``
    names the file in errors."""
    paths: dict[str, str] = {}
    for role, kind in ROLE_KINDS.items():
        try:
            component = description.component(role)
        except SystemError_:
            raise InputError(f"{label}: not a drop system: it has no component {role!r} "
                             f"(a drop system has {', '.join(ROLE_KINDS)})") from None
        path = str(description.fmu_paths[component.fmu])
        # the assembly gives every role of a kind the same FMU
        if paths.setdefault(kind, path) != path:
            raise InputError(f"{label}: the {kind} components use different FMUs "
                             f"({Path(paths[kind]).name}, {Path(path).name}); a drop system uses one per kind")
    return paths


def checked_drop_fmus(description: SystemDescription, label: str) -> dict[str, str]:
    """``drop_fmus``, checked against the drop's connections now rather than in the
    first worker's simulation: every connected port must exist on these FMUs."""
    paths = drop_fmus(description, label)
    system = drop_system(ModelSpec(), paths, check_geometry=False)   # the ports; the model's rig checks the geometry
    try:
        system.validate(ports_of_system(system))
    except SystemError_ as err:
        raise InputError(f"{label}: its FMUs do not fit the drop system: {err}") from None
    return paths
