"""Build the three FMUs with pythonfmu and complete their model descriptions.

pythonfmu packs the FMI face script, a copy of the ``fmus`` package (the physics) and
its own runtime into the FMU.  Two things are done on top of it:

* the face script is packed under a unique module name (``rotordrop_rotor_fmu`` ...):
  all Python FMUs in a process share one interpreter and import their script by name,
  so three FMUs whose scripts were all called ``fmu`` would collide;
* modelDescription.xml gets what pythonfmu does not write: a unit on every Real,
  UnitDefinitions, the outputs' direct dependencies on inputs, the default experiment;
* the linux64 binary is our loader (``fmus/loader``), with pythonfmu's library packed
  beside it: hosts that are not Python processes can then load the FMU too
  (docs/other_tools.md).  ``build_fmus(out_dir, loader=False)`` keeps pythonfmu's plain
  binary, and so does a machine without gcc, with a warning;
* pythonfmu's Python runtime, which its builder packs as ``resources/pythonfmu``, is
  renamed ``resources/rotordrop_pythonfmu_<version>`` and our faces import it under that
  name (``fmus/_packed_runtime.py`` says which), so they work beside Python FMUs built
  with other pythonfmu versions and do not hand those our ``pythonfmu`` (fmi_face.py);
* the rotor FMU carries its geometry (shaft sections, disks) as
  ``resources/rotor_geometry.json`` (``fmus/rotor/geometry.py``):
  ``build_fmus(out_dir, rotor_geometry=...)``, the reference rig's when not given;
* physics plugins (``physics_plugins``: files of ``fmus.physics_terms`` terms) are packed
  into ``resources/physics_plugins`` of the FMUs whose bodies they act on; the face reads
  them at instantiation and adds their parameters.
"""
from __future__ import annotations

import importlib.util
import os
import re
import shutil
import tempfile
import zipfile
from pathlib import Path

from .loader import RUNTIME_NAME, compile_loader_or_warn
from .physics_terms import KIND_LOCATIONS, RESOURCE_FOLDER, load_term_file
from .rotor.geometry import GEOMETRY_FILE, REFERENCE_GEOMETRY, RotorGeometry
from .units import BASE_UNITS

PACKAGE_DIR = Path(__file__).resolve().parent
FMU_SOURCES = {  # FMU file stem: (face script, module name inside the FMU, face class)
    "rotor": ("rotor/fmu.py", "rotordrop_rotor_fmu", "RotorFmu"),
    "backup_bearing": ("backup_bearing/fmu.py", "rotordrop_backup_bearing_fmu", "BackupBearingFmu"),
    "amb": ("amb/fmu.py", "rotordrop_amb_fmu", "AmbFmu"),
}


def pythonfmu_version() -> str:
    """pythonfmu's version, read from its package's ``_version.py`` without importing it
    (pythonfmu imports its builder: ~5 ms of every simulation command's start, which
    builds nothing when the FMUs are cached); imported where the file does not say."""
    spec = importlib.util.find_spec("pythonfmu")
    for folder in (spec.submodule_search_locations or []) if spec is not None else []:
        version_file = Path(folder) / "_version.py"
        found = re.search(r"__version__\s*=\s*[\"']([^\"']+)[\"']", version_file.read_text()) \
            if version_file.is_file() else None
        if found:
            return found.group(1)
    import pythonfmu
    return pythonfmu.__version__


PRIVATE_RUNTIME = "rotordrop_pythonfmu_" + re.sub(r"\W", "_", pythonfmu_version())
DEFAULT_EXPERIMENT = {"startTime": "0.0", "stopTime": "0.45", "stepSize": "2e-05", "tolerance": "1e-06"}


def face_class(kind: str):
    """The FMI face class of an FMU kind (imported from the source tree)."""
    import importlib
    script, _, class_name = FMU_SOURCES[kind]
    module = importlib.import_module("fmus." + script[:-3].replace("/", "."))
    return getattr(module, class_name)


def build_fmus(out_dir: str | Path, loader: bool = True, rotor_geometry: RotorGeometry | None = None,
               kinds=tuple(FMU_SOURCES), physics_plugins=()) -> dict[str, Path]:
    """Write rotor.fmu, backup_bearing.fmu and amb.fmu (or those of ``kinds``) into
    out_dir; return their paths.  ``loader``: make the linux64 binary our loader
    (compiled once for all); ``rotor_geometry``: the rotor's sections and disks (default:
    the reference rig's); ``physics_plugins``: physics files packed into the FMUs their
    terms act on."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="rotordrop_loader_") as tmp:
        loader_binary = compile_loader_or_warn(tmp) if loader else None
        return {kind: build_fmu(kind, out_dir / f"{kind}.fmu", loader_binary, rotor_geometry,
                                plugins_for(kind, physics_plugins)) for kind in kinds}


def plugins_for(kind: str, physics_plugins) -> list[Path]:
    """The physics files with a term acting on a body of FMU ``kind``."""
    locations = KIND_LOCATIONS.get(kind, ())
    return [Path(f) for f in physics_plugins if any(t.acts_on in locations for t in load_term_file(f))]


def build_fmu(kind: str, destination: Path, loader_binary: Path | None = None,
              rotor_geometry: RotorGeometry | None = None, physics_plugins=()) -> Path:
    script, module_name, _ = FMU_SOURCES[kind]
    extra_resources = {}
    if kind == "rotor":
        extra_resources[f"resources/{GEOMETRY_FILE}"] = (rotor_geometry or REFERENCE_GEOMETRY).to_json()
    with tempfile.TemporaryDirectory(prefix="rotordrop_build_") as tmp:
        tmp = Path(tmp)
        packed_script = tmp / f"{module_name}.py"
        shutil.copy2(PACKAGE_DIR / script, packed_script)
        package_copy = tmp / "fmus"
        shutil.copytree(PACKAGE_DIR, package_copy,
                        ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "build.py", "loader", "native"))
        project_files = [package_copy]
        if physics_plugins:
            plugin_folder = tmp / RESOURCE_FOLDER
            plugin_folder.mkdir()
            for index, plugin in enumerate(physics_plugins):   # numbered: two files may share a name
                shutil.copy2(plugin, plugin_folder / f"plugin_{index:02d}_{Path(plugin).name}")
            project_files.append(plugin_folder)
        from pythonfmu.builder import FmuBuilder   # here: importing pythonfmu costs every command's start
        built = Path(FmuBuilder.build_FMU(packed_script, dest=tmp / "out.fmu", project_files=project_files,
                                          canGetAndSetFMUstate=True, canSerializeFMUstate=True,
                                          canHandleVariableCommunicationStepSize=True))
        partial = destination.with_suffix(".fmu.partial")
        _rewrite_with_complete_description(built, partial, face_class(kind), loader_binary, extra_resources, tmp)
        os.replace(partial, destination)  # never leave a half-written FMU behind
    return destination


def _rewrite_with_complete_description(source: Path, target: Path, face, loader_binary: Path | None = None,
                                       extra_resources: dict[str, str] | None = None,
                                       resources: Path | None = None) -> None:
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as zout:
        linux_binary = f"binaries/linux64/{face.model_name}.so"
        zout.writestr("resources/fmus/_packed_runtime.py",
                      f"RUNTIME_PACKAGE = {PRIVATE_RUNTIME!r}   # written by fmus.build: see fmus/fmi_face.py\n")
        for name, text in (extra_resources or {}).items():
            zout.writestr(name, text)
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename.startswith("resources/pythonfmu/"):
                item.filename = f"resources/{PRIVATE_RUNTIME}/" + item.filename[len("resources/pythonfmu/"):]
            if item.filename == "modelDescription.xml":
                data = complete_model_description(data, face, resources)
            if item.filename == linux_binary and loader_binary is not None:
                # pythonfmu's library moves aside; the loader takes its name and loads it
                runtime = zipfile.ZipInfo(f"binaries/linux64/{RUNTIME_NAME}", item.date_time)
                runtime.external_attr = item.external_attr
                zout.writestr(runtime, data, zipfile.ZIP_DEFLATED)
                data = loader_binary.read_bytes()
            zout.writestr(item, data)


def complete_model_description(xml_bytes: bytes, face, resources: Path | None = None) -> bytes:
    """Add units, UnitDefinitions, output dependencies and the default experiment
    (``resources``: the folder the FMU's resources were packed from, for its plugins)."""
    from xml.etree import ElementTree   # here: building only; xml.etree costs ~3 ms of a cached drop's start-up
    root = ElementTree.fromstring(xml_bytes)
    kwargs = {"resources": str(resources)} if resources is not None else {}
    ports = {p.name: p for p in face(instance_name="describe", **kwargs).ports}
    variables = root.find("ModelVariables")
    index_of = {}
    used_units = set()
    for index, var in enumerate(variables.findall("ScalarVariable"), start=1):
        name = var.get("name")
        index_of[name] = index
        real = var.find("Real")
        port = ports.get(name)
        if real is not None and port is not None:
            real.set("unit", port.unit)
            used_units.add(port.unit)
    _insert_unit_definitions(root, sorted(used_units))
    _set_default_experiment(root)
    _write_output_dependencies(root, ports, index_of)
    ElementTree.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ElementTree.tostring(root, encoding="utf-8")


def _insert_unit_definitions(root, units):
    from xml.etree import ElementTree   # here: building only, as above
    definitions = ElementTree.Element("UnitDefinitions")
    for unit in units:
        element = ElementTree.SubElement(definitions, "Unit", name=unit)
        exponents = BASE_UNITS.get(unit)   # None: a plugin's unit with a non-integer exponent (N/m1.5)
        if exponents is not None:
            ElementTree.SubElement(element, "BaseUnit", {k: str(v) for k, v in exponents.items()})
    # FMI 2.0 element order: CoSimulation, UnitDefinitions, TypeDefinitions, LogCategories, ...
    position = list(root).index(root.find("CoSimulation")) + 1
    root.insert(position, definitions)


def _set_default_experiment(root):
    from xml.etree import ElementTree   # here: building only, as above
    experiment = root.find("DefaultExperiment")
    if experiment is None:
        experiment = ElementTree.Element("DefaultExperiment")
        root.insert(list(root).index(root.find("ModelVariables")), experiment)
    for key, value in DEFAULT_EXPERIMENT.items():
        experiment.set(key, value)


def _write_output_dependencies(root, ports, index_of):
    from xml.etree import ElementTree   # here: building only, as above
    structure = root.find("ModelStructure")
    for child in list(structure):
        structure.remove(child)
    outputs = ElementTree.SubElement(structure, "Outputs")
    initial = ElementTree.SubElement(structure, "InitialUnknowns")
    for name, port in ports.items():
        if port.causality != "output":
            continue
        deps = " ".join(str(index_of[d]) for d in port.depends_on)
        ElementTree.SubElement(outputs, "Unknown", index=str(index_of[name]), dependencies=deps)
        ElementTree.SubElement(initial, "Unknown", index=str(index_of[name]), dependencies=deps)
