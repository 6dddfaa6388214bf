"""The FMI 3.0 modelDescription.xml and sources/buildDescription.xml of a native FMU,
from the same port table as its FMI 2.0 twin (ports.py).

The FMI 3.0 description is the FMI 2.0 one translated, element by element: every port
keeps its name, value reference, causality, variability, unit, start and description,
as a ``<Float64>``; the units, log categories and default experiment are the same;
output dependencies are given by value reference (FMI 3.0) instead of by index.  What
FMI 3.0 adds: the independent variable ``time`` (value reference after the ports), the
instantiation token (a hash as for FMI 2.0, of the FMI 3.0 face's sources), and for a
kind with an onset indicator (ports.ONSET_INDICATORS) the event-mode and early-return
capabilities, for a kind with time events (an output ports.TIME_EVENT_OUTPUT: the AMB)
event mode, where fmi3UpdateDiscreteStates returns the next scheduled instant, and early
return, where fmi3DoStep ends a step that would pass it on it (docs/other_tools.md).
"""
from __future__ import annotations

from xml.etree import ElementTree

from .ports import GENERATION_TOOL, face, has_event_mode, might_return_early, model_description, sources

PLATFORMS = {"linux64": "x86_64-linux", "win64": "x86_64-windows"}   # FMI 2.0 folder: FMI 3.0 platform tuple
CO_SIMULATION = {"needsExecutionTool": "false", "canHandleVariableCommunicationStepSize": "true",
                 "canBeInstantiatedOnlyOncePerProcess": "false", "canGetAndSetFMUState": "true",
                 "canSerializeFMUState": "true"}
EVENT_MODE = {"hasEventMode": "true"}   # fmi3UpdateDiscreteStates announces the next scheduled instant (AMB: t_fail)
EARLY_RETURN = {"mightReturnEarlyFromDoStep": "true",   # at an onset (bearing), at a time event stepped past (AMB)
                "canReturnEarlyAfterIntermediateUpdate": "true", "providesIntermediateUpdate": "true"}
ROOT_ATTRIBUTES = ("modelName", "description", "author", "version", "license", "variableNamingConvention")
VARIABLE_ATTRIBUTES = ("name", "valueReference", "description", "causality", "variability", "initial")


def fmi3_model_description(kind: str, token: str) -> bytes:
    """The FMI 3.0 modelDescription.xml of a native FMU kind, with instantiation ``token``."""
    fmi2 = ElementTree.fromstring(model_description(kind, token))
    root = ElementTree.Element("fmiModelDescription", fmiVersion="3.0")
    for key in ROOT_ATTRIBUTES:
        if fmi2.get(key) is not None:
            root.set(key, fmi2.get(key))
    root.set("instantiationToken", token)
    root.set("generationTool", GENERATION_TOOL)
    identifier = fmi2.find("CoSimulation").get("modelIdentifier")
    attributes = {"modelIdentifier": identifier, **CO_SIMULATION, **(EVENT_MODE if has_event_mode(kind) else {}),
                  **(EARLY_RETURN if might_return_early(kind) else {})}
    ElementTree.SubElement(root, "CoSimulation", attributes)
    root.append(fmi2.find("UnitDefinitions"))
    categories = ElementTree.SubElement(root, "LogCategories")
    for category in fmi2.find("LogCategories"):
        ElementTree.SubElement(categories, "Category", name=category.get("name"),
                               description=category.get("description", "").replace("fmi2", "fmi3"))
    root.append(fmi2.find("DefaultExperiment"))
    variables = ElementTree.SubElement(root, "ModelVariables")
    outputs = []
    for scalar in fmi2.find("ModelVariables"):
        real = scalar.find("Real")
        float64 = ElementTree.SubElement(variables, "Float64", {k: scalar.get(k) for k in VARIABLE_ATTRIBUTES
                                                                 if scalar.get(k) is not None})
        for key in ("start", "unit", "min", "max"):
            if real.get(key) is not None:
                float64.set(key, real.get(key))
        if scalar.get("causality") == "output":
            outputs.append(scalar.get("name"))
    time_reference = len(variables)
    ElementTree.SubElement(variables, "Float64", name="time", valueReference=str(time_reference),
                           causality="independent", variability="continuous",
                           description="simulation time")
    _write_model_structure(root, kind, outputs)
    ElementTree.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ElementTree.tostring(root, encoding="utf-8")


def _write_model_structure(root, kind: str, outputs: list[str]) -> None:
    ports = face(kind).ports
    reference = {p.name: vr for vr, p in enumerate(ports)}
    structure = ElementTree.SubElement(root, "ModelStructure")
    depends = {p.name: " ".join(str(reference[d]) for d in p.depends_on) for p in ports}
    for element in ("Output", "InitialUnknown"):   # FMI 3.0 order: all Outputs, then InitialUnknowns
        for name in outputs:
            ElementTree.SubElement(structure, element, valueReference=str(reference[name]), dependencies=depends[name])


def build_description(kind: str) -> bytes:
    """sources/buildDescription.xml (FMI 3.0 replaces <SourceFiles>): one source file
    set, compiled as C99 with the sources folder on the include path."""
    identifier = face(kind).model_name
    root = ElementTree.Element("fmiBuildDescription", fmiVersion="3.0")
    configuration = ElementTree.SubElement(root, "BuildConfiguration", modelIdentifier=identifier)
    file_set = ElementTree.SubElement(configuration, "SourceFileSet", language="C99")
    for name in sources(kind, 3):
        ElementTree.SubElement(file_set, "SourceFile", name=name)
    ElementTree.SubElement(configuration, "Library", name="m", description="libm (not on Windows)")
    ElementTree.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ElementTree.tostring(root, encoding="utf-8")
