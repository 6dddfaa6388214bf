"""The coupled system as an SSP file (System Structure and Parameterization 1.0).

``write_ssp`` packs a ``SystemDescription`` into an ``.ssp`` archive::

    SystemStructure.ssd          the SSD: components, connectors, parameter values,
                                 connections, default experiment, annotations
    resources/<kind>.fmu         one FMU per FMU kind, shared by its components

``read_ssp`` reads such an archive (or a plain ``.ssd`` with its FMUs beside it, or an
unpacked SSP folder) back into an equal ``SystemDescription``: same components,
bit-identical parameter values (written with ``repr``), same connections, times and
annotations.  Anything it cannot represent faithfully (nested systems, connection
transformations, parameter mappings...) is refused rather than dropped.

``write_osp_system_structure`` writes libcosim's native ``OspSystemStructure.xml``.

Every problem with a file is an ``SspError``: one line naming the file and what is wrong.
Only the standard library's ``xml.etree`` and ``zipfile`` are used, plus fmpy to read
the FMUs' model descriptions.  See docs/ssp.md.
"""
from __future__ import annotations

import json
import math
import os
import posixpath
import re
import shutil
import tempfile
import time
import urllib.parse
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree

from fmpy import read_model_description

from rotordrop.errors import InputError
from rotordrop.files import archive_limit, atomic_output

from .system import Component, Connection, SystemDescription, SystemError_

NS_SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
NS_SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
NS_SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
NS_OSP_ANNOTATIONS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
NS_OSP_STRUCTURE = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"
NS_ROTORDROP = "urn:rotordrop:ssp-annotations:1"

SSD_NAME = "SystemStructure.ssd"
FMU_MIME = "application/x-fmu-sharedlibrary"
PARAMETER_SET_MIME = "application/x-ssp-parameter-set"
ANNOTATION_TYPE = "org.rotordrop.annotations"
OSP_ANNOTATION_TYPE = "com.opensimulationplatform"
DEFAULT_MAX_UNCOMPRESSED_BYTES = None   # None: rotordrop.files.archive_limit()

CONNECTOR_KINDS = ("input", "output", "parameter", "calculatedParameter")
VALUE_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration", "Binary")
SUPPORTED_PARAMETER_TYPES = ("Real", "Integer", "Boolean")
_SAFE_KIND = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")
_BASE_UNIT_KEYS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


class SspError(InputError):
    """An SSP / SSD file is broken or holds something this reader cannot represent.
    The message names the file and what is wrong, on one line."""


# ===================================================================================
# What an FMU offers: its variables (causality, type, unit) and unit definitions
# ===================================================================================

@dataclass(frozen=True)
class Variable:
    name: str
    causality: str
    type: str               # Real, Integer, Boolean, String, Enumeration
    unit: str | None


@dataclass(frozen=True)
class FmuInterface:
    path: Path
    fmi_version: str
    co_simulation: bool
    variables: dict          # name -> Variable, in modelDescription order
    units: dict              # unit name -> {base unit key: value}, only non-defaults
    default_step_size: float | None

    def ports(self) -> dict[str, str]:
        """{variable name: causality}, the form ``SystemDescription.validate`` takes."""
        return {v.name: v.causality for v in self.variables.values()}


_interface_cache: dict = {}


def fmu_interface(path: str | Path) -> FmuInterface:
    """Read (and cache, keyed on path, size and mtime) an FMU's model description.
    Raises ``OSError`` / fmpy's exceptions on an unreadable FMU; callers wrap them."""
    path = Path(path).resolve()
    stat = path.stat()
    key = (str(path), stat.st_size, stat.st_mtime_ns)
    cached = _interface_cache.get(key)
    if cached is not None:
        return cached
    md = read_model_description(str(path), validate=False)
    variables = {}
    for v in md.modelVariables:
        unit = v.unit
        if unit is None and v.declaredType is not None:
            unit = getattr(v.declaredType, "unit", None)
        variables[v.name] = Variable(v.name, v.causality, v.type, unit or None)
    units = {}
    for u in md.unitDefinitions or []:
        base = {}
        if u.baseUnit is not None:
            for k in _BASE_UNIT_KEYS:
                if getattr(u.baseUnit, k):
                    base[k] = getattr(u.baseUnit, k)
            if u.baseUnit.factor != 1.0:
                base["factor"] = u.baseUnit.factor
            if u.baseUnit.offset != 0.0:
                base["offset"] = u.baseUnit.offset
        units[u.name] = base
    step = None
    if md.defaultExperiment is not None and md.defaultExperiment.stepSize is not None:
        step = float(md.defaultExperiment.stepSize)
    interface = FmuInterface(path, md.fmiVersion, md.coSimulation is not None, variables, units, step)
    if len(_interface_cache) > 64:
        _interface_cache.clear()
    _interface_cache[key] = interface
    return interface


def ports_of_system(system: SystemDescription):
    """A ``ports_of(kind)`` for ``system.validate`` reading each FMU's model description."""
    def ports_of(kind):
        return fmu_interface(system.fmu_paths[kind]).ports()
    return ports_of


# ===================================================================================
# Value formatting: bit-exact floats, XML Schema spellings of the special values
# ===================================================================================

def _format_real(value) -> str:
    f = float(value)
    if math.isnan(f):
        return "NaN"
    if math.isinf(f):
        return "INF" if f > 0 else "-INF"
    return repr(f)          # shortest string that reads back to the same double


def _parse_real(text) -> float:
    if text is None:
        raise ValueError("no value")
    return float(text.strip())    # accepts repr output, INF, -INF, NaN


def _format_value(value, type_: str) -> str:
    if type_ == "Real":
        return _format_real(value)
    if type_ == "Integer":
        if isinstance(value, float) and not value.is_integer():
            raise ValueError(f"{value!r} is not an integer")
        return str(int(value))
    if type_ == "Boolean":
        return "true" if value else "false"
    raise ValueError(f"parameters of type {type_} are not supported")


def _parse_value(text, type_: str):
    if text is None:
        raise ValueError("no value attribute")
    if type_ == "Real":
        return _parse_real(text)
    if type_ == "Integer":
        return int(text.strip())
    if type_ == "Boolean":
        t = text.strip()
        if t in ("true", "1"):
            return True
        if t in ("false", "0"):
            return False
        raise ValueError(f"{text!r} is not a boolean")
    raise ValueError(f"parameters of type {type_} are not supported")


# ===================================================================================
# Writing
# ===================================================================================

def _element(parent, tag, **attributes):
    """A child element; tags carry the literal prefixes (ssd:, ssc:, ssv:) because some
    readers (libcosim's property-tree parser) match on prefixed names."""
    attrs = {k: v for k, v in attributes.items() if v is not None}
    if parent is None:
        return ElementTree.Element(tag, attrs)
    return ElementTree.SubElement(parent, tag, attrs)


def _check_system_for_writing(system: SystemDescription, target: Path) -> dict:
    """Validate the system against its FMUs; return {kind: FmuInterface}."""
    where = f"cannot write {target}"
    for kind in system.fmu_paths:
        if not _SAFE_KIND.match(kind):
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
            raise SspError(f"{where}: FMU {fmu_path} is not readable: {_one_line(e)}") from None
    try:
        system.validate(lambda kind: interfaces[kind].ports())
    except SystemError_ as e:
        raise SspError(f"{where}: {e}") from None
    try:
        json.dumps(system.annotations)
    except (TypeError, ValueError) as e:
        raise SspError(f"{where}: annotations are not JSON-serialisable: {_one_line(e)}") from None
    for c in system.components:
        variables = interfaces[c.fmu].variables
        for name, value in c.parameters.items():
            try:
                _format_value(value, variables[name].type)
            except (TypeError, ValueError) as e:
                raise SspError(f"{where}: component {c.name} parameter {name!r}: {_one_line(e)}") from None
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
    root = _element(None, "ssd:SystemStructureDescription", **namespaces, version="1.0", name=system.name)
    system_el = _element(root, "ssd:System", name=system.name)
    elements = _element(system_el, "ssd:Elements")
    used_units: dict[str, dict] = {}
    for component in system.components:
        interface = interfaces[component.fmu]
        comp_el = _element(elements, "ssd:Component", name=component.name, type=FMU_MIME,
                           source=f"resources/{component.fmu}.fmu", implementation="CoSimulation")
        connectors = _element(comp_el, "ssd:Connectors")
        for var in interface.variables.values():
            if var.causality not in CONNECTOR_KINDS or var.type not in VALUE_TYPES:
                continue
            connector = _element(connectors, "ssd:Connector", name=var.name, kind=var.causality)
            unit = var.unit if (var.type == "Real" and var.unit in interface.units) else None
            _element(connector, f"ssc:{var.type}", unit=unit)
            if unit is not None:
                base = interface.units[unit]
                if used_units.setdefault(unit, base) != base:
                    raise SspError(f"cannot write SSP of system {system.name}: unit {unit!r} is defined "
                                   f"differently by the FMUs ({used_units[unit]} and {base})")
        if component.parameters:
            bindings = _element(comp_el, "ssd:ParameterBindings")
            binding = _element(bindings, "ssd:ParameterBinding")
            values = _element(binding, "ssd:ParameterValues")
            parameter_set = _element(values, "ssv:ParameterSet", version="1.0", name=component.name)
            parameters = _element(parameter_set, "ssv:Parameters")
            for name, value in component.parameters.items():
                type_ = interface.variables[name].type
                parameter = _element(parameters, "ssv:Parameter", name=name)
                _element(parameter, f"ssv:{type_}", value=_format_value(value, type_))
    connections = _element(system_el, "ssd:Connections")
    for conn in system.connections:
        _element(connections, "ssd:Connection", startElement=conn.source, startConnector=conn.source_port,
                 endElement=conn.target, endConnector=conn.target_port)
    if used_units:
        units = _element(root, "ssd:Units")
        for name in sorted(used_units):
            unit_el = _element(units, "ssc:Unit", name=name)
            _element(unit_el, "ssc:BaseUnit", **{k: _format_base(v) for k, v in used_units[name].items()})
    experiment = _element(root, "ssd:DefaultExperiment", startTime=_format_real(system.start_time),
                          stopTime=_format_real(system.stop_time))
    if step_size is not None:
        # libcosim reads its fixed-step master's step from this annotation
        annotations = _element(experiment, "ssd:Annotations")
        annotation = _element(annotations, "ssc:Annotation", type=OSP_ANNOTATION_TYPE)
        algorithm = _element(annotation, "osp:Algorithm")
        _element(algorithm, "osp:FixedStepAlgorithm", baseStepSize=_format_real(step_size))
    if system.annotations:
        annotations = _element(root, "ssd:Annotations")
        annotation = _element(annotations, "ssc:Annotation", type=ANNOTATION_TYPE)
        payload = _element(annotation, "rd:JSON")
        payload.text = json.dumps(system.annotations, indent=1)
    ElementTree.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ElementTree.tostring(root, encoding="utf-8") + b"\n"


def _format_base(value) -> str:
    return str(value) if isinstance(value, int) else _format_real(value)


def _resolve_step_size(step_size, interfaces):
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
    interfaces = _check_system_for_writing(system, path)
    ssd = ssd_document(system, interfaces, _resolve_step_size(step_size, interfaces))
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
    interfaces = _check_system_for_writing(system, path)
    ssd = ssd_document(system, interfaces, _resolve_step_size(step_size, interfaces))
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


# ===================================================================================
# Reading
# ===================================================================================

def _q(ns, local):
    return f"{{{ns}}}{local}"


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def _prefixed(tag: str) -> str:
    names = {NS_SSD: "ssd", NS_SSC: "ssc", NS_SSV: "ssv"}
    if tag.startswith("{"):
        ns, local = tag[1:].split("}", 1)
        return f"{names.get(ns, '{' + ns + '}')}:{local}"
    return tag


def _one_line(error) -> str:
    return " ".join(str(error).split()) or type(error).__name__


class _Reader:
    """Reads one SSD; ``label`` is what error messages call the file."""

    def __init__(self, label: str, base_dir: Path, confined: bool, ssd_name: str | None = SSD_NAME):
        self.label = label
        self.ssd_name = ssd_name          # the SSD's name inside label, None if label is the SSD
        self.base_dir = base_dir          # folder the SSD's relative paths start from
        self.confined = confined          # paths must stay inside base_dir (SSP archive)

    def fail(self, message: str):
        raise SspError(f"{self.label}: {message}")

    # ----- files ------------------------------------------------------------------
    def resolve(self, reference: str, what: str) -> Path:
        if not reference:
            self.fail(f"{what}: empty file reference")
        if re.match(r"^[A-Za-z][A-Za-z0-9+.-]*:", reference) and not re.match(r"^[A-Za-z]:[\\/]", reference):
            self.fail(f"{what}: {reference!r} is a URI; only relative file references are supported")
        decoded = urllib.parse.unquote(reference)        # a URI reference: %20 and the like
        if decoded.startswith(("/", "\\")) or "\\" in decoded or re.match(r"^[A-Za-z]:", decoded):
            self.fail(f"{what}: {reference!r} is not a relative path with '/' separators")
        relative = posixpath.normpath(decoded)
        target = (self.base_dir / relative).resolve()
        if self.confined and not target.is_relative_to(self.base_dir.resolve()):
            self.fail(f"{what}: {reference!r} points outside the SSP")
        if not target.is_file():
            self.fail(f"{what}: file {reference!r} is missing")
        return target

    def parse_xml(self, data: bytes, what: str | None, root_tag: str):
        at = f"{what}: " if what else ""
        if b"<!DOCTYPE" in data or b"<!ENTITY" in data:
            self.fail(f"{at}DTDs and entity declarations are not allowed")
        try:
            root = ElementTree.fromstring(data)
        except ElementTree.ParseError as e:
            self.fail(f"{at}malformed XML: {_one_line(e)}")
        if root.tag != root_tag:
            self.fail(f"{at}root element is {_prefixed(root.tag)}, expected {_prefixed(root_tag)}")
        return root

    def attribute(self, element, name: str, what: str) -> str:
        value = element.get(name)
        if value is None or value == "":
            self.fail(f"{what}: {_prefixed(element.tag)} has no {name!r} attribute")
        return value

    def real_attribute(self, element, name: str, what: str, default=None):
        text = element.get(name)
        if text is None:
            return default
        try:
            return _parse_real(text)
        except ValueError:
            self.fail(f"{what}: {name}={text!r} is not a number")

    # ----- the SSD ----------------------------------------------------------------
    def read(self, data: bytes) -> SystemDescription:
        root = self.parse_xml(data, self.ssd_name, _q(NS_SSD, "SystemStructureDescription"))
        version = root.get("version")
        if version is None or not re.match(r"^[12]\.", version):
            self.fail(f"unsupported SSP version {version!r} (expected 1.0)")
        system_el = root.find(_q(NS_SSD, "System"))
        if system_el is None:
            self.fail("ssd:SystemStructureDescription has no ssd:System")
        name = system_el.get("name") or root.get("name") or ""
        if not name:
            self.fail("the system has no name")
        for unsupported, why in ((_q(NS_SSD, "ParameterBindings"), "system-level parameter bindings"),
                                 (_q(NS_SSD, "SignalDictionaries"), "signal dictionaries")):
            if system_el.find(unsupported) is not None:
                self.fail(f"system {name}: {why} are not supported")

        components, interfaces, kinds = self.read_components(system_el)
        connections = self.read_connections(system_el, components, interfaces)
        start, stop = self.read_experiment(root)
        annotations = self.read_annotations(root)

        fmu_paths = {kind: path for path, kind in kinds.items()}
        self.add_unreferenced_fmus(fmu_paths)
        system = SystemDescription(
            name=name,
            components=[c for c, _ in components.values()],
            connections=connections,
            fmu_paths=fmu_paths,
            start_time=start,
            stop_time=stop,
            annotations=annotations,
        )
        try:
            system.validate(lambda kind: fmu_interface(fmu_paths[kind]).ports())
        except SystemError_ as e:
            self.fail(_one_line(e))
        return system

    def read_components(self, system_el):
        components = {}      # name -> (Component, {connector name: (kind, type, unit)})
        interfaces = {}      # component name -> FmuInterface
        kinds = {}           # FMU path -> kind
        elements = system_el.find(_q(NS_SSD, "Elements"))
        for element in (elements if elements is not None else []):
            if element.tag == _q(NS_SSD, "System"):
                self.fail(f"nested system {element.get('name')!r} is not supported")
            if element.tag != _q(NS_SSD, "Component"):
                self.fail(f"element {_prefixed(element.tag)} in ssd:Elements is not supported")
            name = self.attribute(element, "name", "a component")
            what = f"component {name}"
            if name in components:
                self.fail(f"{what} is declared twice")
            type_ = element.get("type", FMU_MIME)
            if type_ != FMU_MIME:
                self.fail(f"{what}: type {type_!r} is not supported (only {FMU_MIME})")
            if element.get("implementation") == "ModelExchange":
                self.fail(f"{what}: implementation ModelExchange is not supported (only CoSimulation)")
            source = self.attribute(element, "source", what)
            fmu_path = self.resolve(source, f"{what}: FMU resource")
            try:
                interface = fmu_interface(fmu_path)
            except Exception as e:
                self.fail(f"{what}: {source!r} is not a readable FMU: {_one_line(e)}")
            if not interface.fmi_version.startswith("2.") or not interface.co_simulation:
                self.fail(f"{what}: {source!r} is not an FMI 2.0 co-simulation FMU")
            kind = kinds.get(fmu_path)
            if kind is None:
                kind = fmu_path.stem
                if kind in kinds.values():
                    self.fail(f"{what}: two different FMU files are named {kind}.fmu")
                kinds[fmu_path] = kind
            connectors = self.read_connectors(element, what, interface, source)
            parameters = self.read_parameters(element, what, interface, connectors)
            components[name] = (Component(name=name, fmu=kind, parameters=parameters), connectors)
            interfaces[name] = interface
        if not components:
            self.fail("the system has no components")
        return components, interfaces, kinds

    def read_connectors(self, element, what, interface: FmuInterface, source):
        connectors = {}
        container = element.find(_q(NS_SSD, "Connectors"))
        for connector in (container if container is not None else []):
            if connector.tag != _q(NS_SSD, "Connector"):
                continue
            name = self.attribute(connector, "name", f"{what}: a connector")
            kind = self.attribute(connector, "kind", f"{what}: connector {name!r}")
            where = f"{what}: connector {name!r}"
            if name in connectors:
                self.fail(f"{where} is declared twice")
            var = interface.variables.get(name)
            if var is None:
                self.fail(f"{where} is not a variable of FMU {source!r}")
            if kind != var.causality:
                self.fail(f"{where} has kind {kind!r} but FMU {source!r} gives it causality {var.causality!r}")
            type_, unit = None, None
            for child in connector:
                if child.tag.startswith("{" + NS_SSC + "}") and _local(child.tag) in VALUE_TYPES:
                    type_, unit = _local(child.tag), child.get("unit")
                    break
            if type_ is not None and type_ != var.type:
                self.fail(f"{where} is declared {type_} but is {var.type} in FMU {source!r}")
            if unit is not None and var.unit is not None and unit != var.unit:
                self.fail(f"{where} has unit {unit!r} but {var.unit!r} in FMU {source!r}")
            connectors[name] = (kind, var.type, unit if unit is not None else var.unit)
        return connectors

    def read_parameters(self, element, what, interface: FmuInterface, connectors) -> dict:
        parameters = {}
        bindings = element.find(_q(NS_SSD, "ParameterBindings"))
        for binding in (bindings if bindings is not None else []):
            if binding.tag != _q(NS_SSD, "ParameterBinding"):
                continue
            where = f"{what}: parameter binding"
            binding_type = binding.get("type", PARAMETER_SET_MIME)
            if binding_type != PARAMETER_SET_MIME:
                self.fail(f"{where}: type {binding_type!r} is not supported (only {PARAMETER_SET_MIME})")
            if binding.get("prefix"):
                self.fail(f"{where}: the prefix attribute is not supported")
            if binding.find(_q(NS_SSD, "ParameterMapping")) is not None:
                self.fail(f"{where}: ssd:ParameterMapping is not supported")
            source = binding.get("source")
            if source:
                ssv_path = self.resolve(source, f"{where}: parameter file")
                parameter_set = self.parse_xml(ssv_path.read_bytes(), f"{where}: {source}",
                                               _q(NS_SSV, "ParameterSet"))
            else:
                values = binding.find(_q(NS_SSD, "ParameterValues"))
                parameter_set = None if values is None else values.find(_q(NS_SSV, "ParameterSet"))
                if parameter_set is None:
                    self.fail(f"{where} has neither a source nor inline ssd:ParameterValues/ssv:ParameterSet")
            container = parameter_set.find(_q(NS_SSV, "Parameters"))
            for parameter in (container if container is not None else []):
                if parameter.tag != _q(NS_SSV, "Parameter"):
                    continue
                name = self.attribute(parameter, "name", f"{what}: a parameter")
                pwhere = f"{what}: parameter {name!r}"
                connector = connectors.get(name)
                if connector is None:
                    self.fail(f"{pwhere} binds no declared connector of the component")
                if connector[0] != "parameter":
                    self.fail(f"{pwhere} binds a connector of kind {connector[0]!r}, not a parameter")
                value_el = None
                for child in parameter:
                    if child.tag.startswith("{" + NS_SSV + "}") and _local(child.tag) in VALUE_TYPES:
                        value_el = child
                        break
                if value_el is None:
                    self.fail(f"{pwhere} has no value (ssv:Real, ssv:Integer or ssv:Boolean)")
                value_type = _local(value_el.tag)
                if value_type not in SUPPORTED_PARAMETER_TYPES:
                    self.fail(f"{pwhere}: values of type {value_type} are not supported")
                if value_type != connector[1]:
                    self.fail(f"{pwhere} is given as {value_type} but the FMU variable is {connector[1]}")
                try:
                    parameters[name] = _parse_value(value_el.get("value"), value_type)
                except ValueError as e:
                    self.fail(f"{pwhere}: bad value {value_el.get('value')!r} ({_one_line(e)})")
        return parameters

    def read_connections(self, system_el, components, interfaces):
        connections = []
        container = system_el.find(_q(NS_SSD, "Connections"))
        for element in (container if container is not None else []):
            if element.tag != _q(NS_SSD, "Connection"):
                continue
            ends = {}
            for end in ("start", "end"):
                comp = element.get(f"{end}Element")
                port = element.get(f"{end}Connector")
                if not port:
                    self.fail(f"a connection has no {end}Connector attribute")
                ends[end] = (comp, port)
            text = f"{ends['start'][0]}.{ends['start'][1]} -> {ends['end'][0]}.{ends['end'][1]}"
            where = f"connection {text}"
            for end, (comp, port) in ends.items():
                if not comp:
                    self.fail(f"{where}: no {end}Element (connections to system-level connectors "
                              f"are not supported)")
                if comp not in components:
                    self.fail(f"{where}: unknown component {comp!r}")
                if port not in components[comp][1]:
                    self.fail(f"{where}: component {comp} declares no connector {port!r}")
            for child in element:
                if _local(child.tag).endswith("Transformation"):
                    self.fail(f"{where}: {_prefixed(child.tag)} is not supported")
            start = components[ends["start"][0]][1][ends["start"][1]]
            end_ = components[ends["end"][0]][1][ends["end"][1]]
            if start[0] != "output":
                self.fail(f"{where}: start connector has kind {start[0]!r}, not output")
            if end_[0] != "input":
                self.fail(f"{where}: end connector has kind {end_[0]!r}, not input")
            if start[1] != end_[1]:
                self.fail(f"{where}: connects a {start[1]} to a {end_[1]}")
            if start[2] and end_[2] and start[2] != end_[2]:
                self.fail(f"{where}: connects unit {start[2]!r} to unit {end_[2]!r} "
                          f"(unit conversion is not supported)")
            connections.append(Connection(ends["start"][0], ends["start"][1], ends["end"][0], ends["end"][1]))
        return connections

    def read_experiment(self, root):
        defaults = SystemDescription("", [], [], {})
        experiment = root.find(_q(NS_SSD, "DefaultExperiment"))
        if experiment is None:
            return defaults.start_time, defaults.stop_time
        start = self.real_attribute(experiment, "startTime", "ssd:DefaultExperiment", defaults.start_time)
        stop = self.real_attribute(experiment, "stopTime", "ssd:DefaultExperiment", defaults.stop_time)
        if not (math.isfinite(start) and math.isfinite(stop)) or stop < start:
            self.fail(f"ssd:DefaultExperiment: startTime {start!r} and stopTime {stop!r} are not a time span")
        return start, stop

    def read_annotations(self, root) -> dict:
        container = root.find(_q(NS_SSD, "Annotations"))
        for annotation in (container if container is not None else []):
            if annotation.get("type") != ANNOTATION_TYPE:
                continue
            payload = annotation.find(_q(NS_ROTORDROP, "JSON"))
            text = (payload.text if payload is not None else annotation.text) or ""
            try:
                value = json.loads(text)
            except json.JSONDecodeError as e:
                self.fail(f"annotation {ANNOTATION_TYPE}: not valid JSON: {_one_line(e)}")
            if not isinstance(value, dict):
                self.fail(f"annotation {ANNOTATION_TYPE}: JSON is a {type(value).__name__}, not an object")
            return value
        return {}

    def add_unreferenced_fmus(self, fmu_paths: dict):
        """Keep FMUs in resources/ that no component uses (a written system's spare kinds)."""
        resources = self.base_dir / "resources"
        if not resources.is_dir():
            return
        known = {Path(p).resolve() for p in fmu_paths.values()}
        for fmu in sorted(resources.glob("*.fmu")):
            if fmu.is_file() and fmu.resolve() not in known and fmu.stem not in fmu_paths \
                    and _SAFE_KIND.match(fmu.stem):
                fmu_paths[fmu.stem] = fmu.resolve()


def _unsafe_member(name: str) -> bool:
    if not name or name.startswith(("/", "\\")) or "\\" in name or re.match(r"^[A-Za-z]:", name):
        return True
    return ".." in name.split("/")


def _extract(archive: zipfile.ZipFile, label: str, destination: Path, limit: int):
    """Extract every member, refusing (before anything is written) paths that escape
    ``destination`` and archives whose uncompressed size exceeds ``limit``."""
    infos = archive.infolist()
    root = destination.resolve()
    total = 0
    for info in infos:
        if _unsafe_member(info.filename):
            raise SspError(f"{label}: member {info.filename!r} has a path that escapes the extraction folder")
        target = (root / info.filename).resolve()
        if target != root and not target.is_relative_to(root):
            raise SspError(f"{label}: member {info.filename!r} has a path that escapes the extraction folder")
        total += info.file_size
    if total > limit:
        raise SspError(f"{label}: archive unpacks to {total} bytes, over the limit of {limit} bytes")
    written = 0
    for info in infos:
        target = root / info.filename
        if info.is_dir():
            target.mkdir(parents=True, exist_ok=True)
            continue
        target.parent.mkdir(parents=True, exist_ok=True)
        try:
            with archive.open(info) as source, open(target, "wb") as sink:
                while True:
                    chunk = source.read(1 << 20)
                    if not chunk:
                        break
                    written += len(chunk)
                    if written > limit:   # the headers lied about the sizes
                        raise SspError(f"{label}: archive unpacks to more than the limit of {limit} bytes")
                    sink.write(chunk)
        except (zipfile.BadZipFile, zlib.error, EOFError, NotImplementedError, RuntimeError) as e:
            raise SspError(f"{label}: member {info.filename!r} is damaged: {_one_line(e)}") from None


def read_ssp(path: str | Path, extract_dir: str | Path | None = None, *,
             max_uncompressed_bytes: int | None = DEFAULT_MAX_UNCOMPRESSED_BYTES) -> SystemDescription:
    """Read an SSP archive, a plain ``.ssd`` file (FMU paths relative to it) or an
    unpacked SSP folder into a validated ``SystemDescription``.

    An archive is extracted to ``extract_dir`` (or a new temporary folder, which the
    caller owns: the returned ``fmu_paths`` point into it).
    """
    path = Path(path)
    label = str(path)
    if path.is_dir():
        ssd = path / SSD_NAME
        if not ssd.is_file():
            raise SspError(f"{label}: folder holds no {SSD_NAME}")
        return _Reader(label, path, confined=False).read(ssd.read_bytes())
    if not path.is_file():
        raise SspError(f"{label}: no such file")
    if path.suffix.lower() == ".ssd":
        return _Reader(label, path.parent, confined=False, ssd_name=None).read(path.read_bytes())
    if not zipfile.is_zipfile(path):
        raise SspError(f"{label}: not a zip archive (an .ssp is a zip holding {SSD_NAME})")
    try:
        with zipfile.ZipFile(path) as archive:
            names = set(archive.namelist())
            if SSD_NAME not in names:
                raise SspError(f"{label}: the archive holds no {SSD_NAME}")
            created = extract_dir is None
            destination = Path(tempfile.mkdtemp(prefix="rotordrop_ssp_")) if created else Path(extract_dir)
            try:
                destination.mkdir(parents=True, exist_ok=True)
                _extract(archive, label, destination, max_uncompressed_bytes or archive_limit())
                return _Reader(label, destination, confined=True).read((destination / SSD_NAME).read_bytes())
            except BaseException:
                if created:
                    shutil.rmtree(destination, ignore_errors=True)
                raise
    except zipfile.BadZipFile as e:
        raise SspError(f"{label}: damaged zip archive: {_one_line(e)}") from None


# ===================================================================================
# libcosim's native format
# ===================================================================================

def write_osp_system_structure(system: SystemDescription, path: str | Path, *,
                               step_size: float | None = None) -> Path:
    """Write ``system`` as libcosim's ``OspSystemStructure.xml`` (format version 0.1).

    Simulators refer to the FMUs where ``system.fmu_paths`` has them (relative to the
    file's folder where possible).  ``step_size`` is the fixed-step master's step; by
    default the smallest ``stepSize`` of the FMUs' default experiments.  The stop time
    and the annotations have no place in this format.
    """
    path = Path(path)
    interfaces = _check_system_for_writing(system, path)
    step = _resolve_step_size(step_size, interfaces)
    if not step:
        raise SspError(f"cannot write {path}: no step size given and none in the FMUs' default experiments")
    root = _element(None, "OspSystemStructure", xmlns=NS_OSP_STRUCTURE, version="0.1")
    _element(root, "StartTime").text = _format_real(system.start_time)
    _element(root, "BaseStepSize").text = _format_real(step)
    _element(root, "Algorithm").text = "fixedStep"
    simulators = _element(root, "Simulators")
    folder = path.parent.resolve()
    for component in system.components:
        fmu = Path(system.fmu_paths[component.fmu]).resolve()
        try:   # a relative URI reference (percent-encoded), else an absolute file URI
            source = urllib.parse.quote(Path(os.path.relpath(fmu, folder)).as_posix())
        except ValueError:          # another drive (Windows)
            source = fmu.as_uri()
        simulator = _element(simulators, "Simulator", name=component.name, source=source)
        if component.parameters:
            values = _element(simulator, "InitialValues")
            variables = interfaces[component.fmu].variables
            for name, value in component.parameters.items():
                type_ = variables[name].type
                initial = _element(values, "InitialValue", variable=name)
                _element(initial, type_, value=_format_value(value, type_))
    if system.connections:
        connections = _element(root, "Connections")
        for conn in system.connections:
            connection = _element(connections, "VariableConnection")
            _element(connection, "Variable", simulator=conn.source, name=conn.source_port)
            _element(connection, "Variable", simulator=conn.target, name=conn.target_port)
    ElementTree.indent(root)
    data = b'<?xml version="1.0" encoding="UTF-8"?>\n' + ElementTree.tostring(root, encoding="utf-8") + b"\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_output(path, "wb") as handle:
        handle.write(data)
    return path
