"""libcosim's native format: ``OspSystemStructure.xml``."""
from __future__ import annotations

import os
import urllib.parse
from pathlib import Path
from xml.etree import ElementTree

from ..files import atomic_output
from ..system import SystemDescription
from .values import NS_OSP_STRUCTURE, SspError, format_real, format_value
from .write import check_system_for_writing, element, resolve_step_size


def write_osp_system_structure(system: SystemDescription, path: str | Path, *,
                               step_size: float | None = None) -> Path:
    """Write ``system`` as libcosim's ``OspSystemStructure.xml`` (format version 0.1).

    Simulators refer to the FMUs where ``system.fmu_paths`` has them (relative to the
    file's folder where possible).  ``step_size`` is the fixed-step master's step; by
    default the smallest ``stepSize`` of the FMUs' default experiments.  The stop time
    and the annotations have no place in this format.
    """
    path = Path(path)
    interfaces = check_system_for_writing(system, path)
    step = resolve_step_size(step_size, interfaces)
    if not step:
        raise SspError(f"cannot write {path}: no step size given and none in the FMUs' default experiments")
    root = element(None, "OspSystemStructure", xmlns=NS_OSP_STRUCTURE, version="0.1")
    element(root, "StartTime").text = format_real(system.start_time)
    element(root, "BaseStepSize").text = format_real(step)
    element(root, "Algorithm").text = "fixedStep"
    simulators = element(root, "Simulators")
    folder = path.parent.resolve()
    for component in system.components:
        fmu = Path(system.fmu_paths[component.fmu]).resolve()
        try:   # a relative URI reference (percent-encoded), else an absolute file URI
            source = urllib.parse.quote(Path(os.path.relpath(fmu, folder)).as_posix())
        except ValueError:          # another drive (Windows)
            source = fmu.as_uri()
        simulator = element(simulators, "Simulator", name=component.name, source=source)
        if component.parameters:
            values = element(simulator, "InitialValues")
            variables = interfaces[component.fmu].variables
            for name, value in component.parameters.items():
                type_ = variables[name].type
                initial = element(values, "InitialValue", variable=name)
                element(initial, type_, value=format_value(value, type_))
    if system.connections:
        connections = element(root, "Connections")
        for conn in system.connections:
            connection = element(connections, "VariableConnection")
            element(connection, "Variable", simulator=conn.source, name=conn.source_port)
            element(connection, "Variable", simulator=conn.target, name=conn.target_port)
    ElementTree.indent(root)
    data = b'<?xml version="1.0" encoding="UTF-8"?>\n' + ElementTree.tostring(root, encoding="utf-8") + b"\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_output(path, "wb") as handle:
        handle.write(data)
    return path

