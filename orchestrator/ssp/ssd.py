"""One SSD document read into a validated ``SystemDescription`` (``SsdReader``): its
components and their FMUs, connectors and parameter bindings, its connections, default
experiment and annotations.  Anything it cannot represent faithfully (nested systems,
connection transformations, parameter mappings...) is refused rather than dropped, in
an ``SspError`` naming the file.  Where the SSD comes from (an archive, a folder, a plain
``.ssd``) is read.py's."""
from __future__ import annotations

import json
import math
import posixpath
import re
import urllib.parse
from pathlib import Path
from xml.etree import ElementTree

from ..system import Component, Connection, SystemDescription, SystemError_
from .interface import FmuInterface, fmu_interface
from .values import (ANNOTATION_TYPE, FMU_MIME, NS_ROTORDROP, NS_SSC, NS_SSD, NS_SSV, PARAMETER_SET_MIME, SAFE_KIND,
                     SSD_NAME, SUPPORTED_PARAMETER_TYPES, VALUE_TYPES, SspError, one_line, parse_real, parse_value)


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


class SsdReader:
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
            self.fail(f"{at}malformed XML: {one_line(e)}")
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
            return parse_real(text)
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
            self.fail(one_line(e))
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
                self.fail(f"{what}: {source!r} is not a readable FMU: {one_line(e)}")
            if not interface.fmi_version.startswith(("2.", "3.")) or not interface.co_simulation:
                self.fail(f"{what}: {source!r} is not an FMI 2.0 or 3.0 co-simulation FMU")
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
                    parameters[name] = parse_value(value_el.get("value"), value_type)
                except ValueError as e:
                    self.fail(f"{pwhere}: bad value {value_el.get('value')!r} ({one_line(e)})")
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
                self.fail(f"annotation {ANNOTATION_TYPE}: not valid JSON: {one_line(e)}")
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
                    and SAFE_KIND.match(fmu.stem):
                fmu_paths[fmu.stem] = fmu.resolve()
