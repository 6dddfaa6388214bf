"""Writing a ``SystemDescription`` as an SSP archive (``write_ssp``) or as a plain SSD with
its FMUs beside it (``write_ssd``)."""
from __future__ import annotations

import json
import os
import shutil
import time
import zipfile
from pathlib import Path
from xml.etree import ElementTree

from ..files import atomic_output
from ..system import SystemDescription, SystemError_
from .interface import fmu_interface
from .values import (ANNOTATION_TYPE, CONNECTOR_KINDS, FMU_MIME, NS_OSP_ANNOTATIONS, NS_ROTORDROP, NS_SSC, NS_SSD,
                     NS_SSV, OSP_ANNOTATION_TYPE, SAFE_KIND, SSD_NAME, VALUE_TYPES, SspError, format_real,
                     format_value, one_line)


def element(parent, tag, **attributes):
    """A child element; tags carry the literal prefixes (ssd:, ssc:, ssv:) because some
    readers (libcosim's property-tree parser) match on prefixed names."""
    attrs = {k: v for k, v in attributes.items() if v is not None}
    if parent is None:
        return ElementTree.Element(tag, attrs)
    return ElementTree.SubElement(parent, tag, attrs)


def check_system_for_writing(system: SystemDescription, target: Path) -> dict:
    """Validate the system against its FMUs; return {kind: FmuInterface}."""
    where = f"cannot write {target}"
    for kind in system.fmu_paths:
        if not SAFE_KIND.match(kind):
            raise SspError(f"{where}: FMU kind {kind!r} is not usable as a file name")
    try:
        system.validate()
    except SystemError_ as e:
        raise SspError(f"{where}: {e}") from None
    interfaces = {}
    for kind, fmu_path in system.fmu_paths.items():
        try:
            interfaces[kind] = fmu_interface(fmu_path)
        except Exception as e:  # fmpy raises plain Exceptions on a bad model description
            raise SspError(f"{where}: FMU {fmu_path} is not readable: {one_line(e)}") from None
    try:
        system.validate(lambda kind: interfaces[kind].ports())
    except SystemError_ as e:
        raise SspError(f"{where}: {e}") from None
    try:
        json.dumps(system.annotations)
    except (TypeError, ValueError) as e:
        raise SspError(f"{where}: annotations are not JSON-serialisable: {one_line(e)}") from None
    for c in system.components:
        variables = interfaces[c.fmu].variables
        for name, value in c.parameters.items():
            try:
                format_value(value, variables[name].type)
            except (TypeError, ValueError) as e:
                raise SspError(f"{where}: component {c.name} parameter {name!r}: {one_line(e)}") from None
    return interfaces


def _default_step_size(interfaces) -> float | None:
    steps = [i.default_step_size for i in interfaces.values() if i.default_step_size]
    return min(steps) if steps else None


def ssd_document(system: SystemDescription, interfaces: dict, step_size: float | None = None) -> bytes:
    """The SystemStructure.ssd text of a system, whose FMUs live at resources/<kind>.fmu."""
    # Every namespace is declared on the root: libcosim's parser takes an xmlns
    # attribute on an inner element for a child element.
    namespaces = {"xmlns:ssd": NS_SSD, "xmlns:ssc": NS_SSC, "xmlns:ssv": NS_SSV}
    if step_size is not None:
        namespaces["xmlns:osp"] = NS_OSP_ANNOTATIONS
    if system.annotations:
        namespaces["xmlns:rd"] = NS_ROTORDROP
    root = element(None, "ssd:SystemStructureDescription", **namespaces, version="1.0", name=system.name)
    system_el = element(root, "ssd:System", name=system.name)
    elements = element(system_el, "ssd:Elements")
    used_units: dict[str, dict] = {}
    for component in system.components:
        interface = interfaces[component.fmu]
        comp_el = element(elements, "ssd:Component", name=component.name, type=FMU_MIME,
                           source=f"resources/{component.fmu}.fmu", implementation="CoSimulation")
        connectors = element(comp_el, "ssd:Connectors")
        for var in interface.variables.values():
            if var.causality not in CONNECTOR_KINDS or var.type not in VALUE_TYPES:
                continue
            connector = element(connectors, "ssd:Connector", name=var.name, kind=var.causality)
            unit = var.unit if (var.type == "Real" and var.unit in interface.units) else None
            element(connector, f"ssc:{var.type}", unit=unit)
            if unit is not None:
                base = interface.units[unit]
                if used_units.setdefault(unit, base) != base:
                    raise SspError(f"cannot write SSP of system {system.name}: unit {unit!r} is defined "
                                   f"differently by the FMUs ({used_units[unit]} and {base})")
        if component.parameters:
            bindings = element(comp_el, "ssd:ParameterBindings")
            binding = element(bindings, "ssd:ParameterBinding")
            values = element(binding, "ssd:ParameterValues")
            parameter_set = element(values, "ssv:ParameterSet", version="1.0", name=component.name)
            parameters = element(parameter_set, "ssv:Parameters")
            for name, value in component.parameters.items():
                type_ = interface.variables[name].type
                parameter = element(parameters, "ssv:Parameter", name=name)
                element(parameter, f"ssv:{type_}", value=format_value(value, type_))
    connections = element(system_el, "ssd:Connections")
    for conn in system.connections:
        element(connections, "ssd:Connection", startElement=conn.source, startConnector=conn.source_port,
                 endElement=conn.target, endConnector=conn.target_port)
    if used_units:
        units = element(root, "ssd:Units")
        for name in sorted(used_units):
            unit_el = element(units, "ssc:Unit", name=name)
            element(unit_el, "ssc:BaseUnit", **{k: _format_base(v) for k, v in used_units[name].items()})
    experiment = element(root, "ssd:DefaultExperiment", startTime=format_real(system.start_time),
                          stopTime=format_real(system.stop_time))
    if step_size is not None:
        # libcosim reads its fixed-step master's step from this annotation
        annotations = element(experiment, "ssd:Annotations")
        annotation = element(annotations, "ssc:Annotation", type=OSP_ANNOTATION_TYPE)
        algorithm = element(annotation, "osp:Algorithm")
        element(algorithm, "osp:FixedStepAlgorithm", baseStepSize=format_real(step_size))
    if system.annotations:
        annotations = element(root, "ssd:Annotations")
        annotation = element(annotations, "ssc:Annotation", type=ANNOTATION_TYPE)
        payload = element(annotation, "rd:JSON")
        payload.text = json.dumps(system.annotations, indent=1)
    ElementTree.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ElementTree.tostring(root, encoding="utf-8") + b"\n"


def _format_base(value) -> str:
    return str(value) if isinstance(value, int) else format_real(value)


def resolve_step_size(step_size, interfaces):
    if step_size is None:
        return _default_step_size(interfaces)
    if step_size is False:
        return None
    return float(step_size)


def write_ssp(system: SystemDescription, path: str | Path, *, step_size: float | None | bool = None) -> Path:
    """Write ``system`` as an SSP archive at ``path`` (atomically) and return the path.

    ``step_size`` goes into the OSP fixed-step annotation of the default experiment, so
    libcosim can run the file as it is; by default the smallest ``stepSize`` of the FMUs'
    default experiments, ``False`` for none.
    """
    path = Path(path)
    interfaces = check_system_for_writing(system, path)
    ssd = ssd_document(system, interfaces, resolve_step_size(step_size, interfaces))
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_output(path, "wb") as handle, zipfile.ZipFile(handle, "w") as archive:
        archive.writestr(zipfile.ZipInfo(SSD_NAME, date_time=time.localtime()[:6]), ssd,
                         compress_type=zipfile.ZIP_DEFLATED)
        for kind, fmu_path in system.fmu_paths.items():
            # an FMU is already a zip: store it as it is
            archive.write(fmu_path, f"resources/{kind}.fmu", compress_type=zipfile.ZIP_STORED)
    return path


def write_ssd(system: SystemDescription, path: str | Path, *, step_size: float | None | bool = None) -> Path:
    """Write ``system`` as a plain ``.ssd`` at ``path`` with its FMUs copied to
    ``resources/<kind>.fmu`` beside it (an unpacked SSP).  Returns the .ssd path."""
    path = Path(path)
    interfaces = check_system_for_writing(system, path)
    ssd = ssd_document(system, interfaces, resolve_step_size(step_size, interfaces))
    resources = path.parent / "resources"
    resources.mkdir(parents=True, exist_ok=True)
    for kind, fmu_path in system.fmu_paths.items():
        destination = resources / f"{kind}.fmu"
        if destination.exists() and os.path.samefile(destination, fmu_path):
            continue
        with atomic_output(destination, "wb") as handle, open(fmu_path, "rb") as source:
            shutil.copyfileobj(source, handle)
    with atomic_output(path, "wb") as handle:
        handle.write(ssd)
    return path

