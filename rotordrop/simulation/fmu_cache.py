"""Built FMUs, cached so that a simulation does not rebuild them every time.  The cache
folder is ``$ROTORDROP_CACHE`` or ``~/.cache/rotordrop``.

The FMUs are keyed by their build hash: the sources' and the physics plugins' packed into
them (``build_hash``).  The backup-bearing and AMB FMUs depend on nothing else:
``fmus/<build hash>/common/``.  The rotor FMU also carries the rig's geometry
(``resources/rotor_geometry.json``, fmus/rotor/geometry.py), so it is keyed by the
geometry's hash too: ``fmus/<build hash>/rotor-<geometry hash>/rotor.fmu``.

A drop runs by default with the *native* (C) FMUs (``default_fmus``), built once with gcc
for this machine: the backup bearing and AMB in ``fmus/<source hash>/native/``, the rotor
in ``fmus/<source hash>/native/rotor-<structure hash>/``, because its modal reduction is
compiled in (fmus/native/rotor_tables.py): it is keyed by the geometry and the
structural parameters (mesh, mode cutoff, stations) it was reduced for.  The native
bearing and AMB are the same physics as the Python ones to round-off (7e-14 of the peak
force over a rub); the native rotor steps the same linear system with a shorter RK4
substep (round-off on equal substeps, tests/test_native_rotor.py).  Native bearings made
a drop 2.2x faster, the native rotor another 2.1x (benchmarks/native_benchmark.py).  An
FMU kind that a model's physics plugin acts on stays the Python one (C runs no Python
terms).  Where the native ones cannot be built (no gcc) the Python ones serve, with one
warning; ``ROTORDROP_FMUS=python`` asks for them.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
import warnings
import zipfile
from functools import lru_cache
from pathlib import Path

from fmus.build import FMU_SOURCES, PACKAGE_DIR, build_fmus, plugins_for, pythonfmu_version
from fmus.native.rotor_tables import RotorBuild
from fmus.physics_terms import KIND_LOCATIONS, load_terms
from fmus.rotor.geometry import REFERENCE_GEOMETRY, RotorGeometry

from ..errors import InputError

RIG_INDEPENDENT_KINDS = tuple(kind for kind in FMU_SOURCES if kind != "rotor")


def cache_root() -> Path:
    return Path(os.environ.get("ROTORDROP_CACHE", Path.home() / ".cache" / "rotordrop"))


def source_hash() -> str:
    """The FMU sources' hash (the pythonfmu version, each source's path and bytes), read
    again only when a source's size or modification time changed: every drop asks for it,
    and reading the sources is twice the cost of looking at them (2.4 against 1.4 ms), while
    an edited source must give a new key, so that no stale binary is reused."""
    paths = _sources()
    stamps = [(str(p), p.stat()) for p in paths]
    stamp = (str(PACKAGE_DIR), tuple((name, st.st_mtime_ns, st.st_size) for name, st in stamps))
    if _SOURCE_HASH.get("stamp") != stamp:
        digest = hashlib.sha256(pythonfmu_version().encode())
        for path in paths:
            digest.update(str(path.relative_to(PACKAGE_DIR)).encode())
            digest.update(path.read_bytes())
        _SOURCE_HASH.update(stamp=stamp, hash=digest.hexdigest()[:16])
    return _SOURCE_HASH["hash"]


_SOURCE_HASH: dict = {}


def _sources() -> list[Path]:
    """The FMU sources (Python, the C loader and native sources), listed again only when a
    folder of the package changed (a file added, removed or renamed changes its folder's
    modification time; a folder gone is a change too): walking the tree is 1.6 of the 2 ms
    every drop spent here, stating its few folders 0.05 ms (issue 33)."""
    folders = _SOURCE_LIST.get("folders")
    if _SOURCE_LIST.get("root") != str(PACKAGE_DIR) or any(_modified(f) != m for f, m in folders):
        paths = sorted([*PACKAGE_DIR.rglob("*.py"), *PACKAGE_DIR.rglob("*.c"), *PACKAGE_DIR.rglob("*.h")])
        folders = [PACKAGE_DIR, *(d for d in PACKAGE_DIR.rglob("*") if d.is_dir() and d.name != "__pycache__")]
        _SOURCE_LIST.update(root=str(PACKAGE_DIR), paths=paths,
                            folders=tuple((str(f), f.stat().st_mtime_ns) for f in folders))
    return _SOURCE_LIST["paths"]


_SOURCE_LIST: dict = {}


def _modified(folder: str) -> int | None:
    """A folder's modification time (ns), None where it is gone."""
    try:
        return os.stat(folder).st_mtime_ns
    except OSError:
        return None


def build_hash(physics_plugins=()) -> str:
    """The FMUs' build hash: their sources' and, with physics plugins, each plugin file's
    content (in order: the order the FMU loads them in)."""
    if not physics_plugins:
        return source_hash()
    digest = hashlib.sha256(source_hash().encode())
    for plugin in physics_plugins:
        digest.update(b"\0plugin\0" + Path(plugin).read_bytes())
    return digest.hexdigest()[:16]


def ensure_fmus(rotor_geometry: RotorGeometry | None = None, physics_plugins=()) -> dict[str, Path]:
    """Paths of rotor.fmu (carrying ``rotor_geometry``, a rig's ``Rig.rotor_geometry()``;
    default the reference rig's), backup_bearing.fmu and amb.fmu built from the current
    sources, with the physics files ``physics_plugins`` packed in (fmus.build)."""
    geometry = rotor_geometry or REFERENCE_GEOMETRY
    physics_plugins = tuple(str(Path(p).resolve()) for p in physics_plugins)
    folder = cache_root() / "fmus" / build_hash(physics_plugins)
    options = {"physics_plugins": physics_plugins}
    paths = _ensure(folder / "common", RIG_INDEPENDENT_KINDS, options)
    paths.update(_ensure(folder / f"rotor-{geometry.digest()}", ("rotor",), {**options, "rotor_geometry": geometry}))
    return {kind: paths[kind] for kind in FMU_SOURCES}


_NATIVE_UNAVAILABLE: list[str] = []   # why the native FMUs cannot be built here, once known


def ensure_native_fmus(rotor_build: RotorBuild | None = None) -> dict[str, Path] | None:
    """Paths of the native rotor.fmu (reduced for ``rotor_build``, default the reference
    rig's), backup_bearing.fmu and amb.fmu (linux64) built from the current sources, or
    None when they cannot be built on this machine (warned once)."""
    if _NATIVE_UNAVAILABLE:
        return None
    rotor_build = rotor_build or RotorBuild.of()
    folder = cache_root() / "fmus" / source_hash() / "native"
    common = RIG_INDEPENDENT_KINDS      # the native kinds are the Python ones (tests/test_native_fmus.py)
    paths = {kind: folder / f"{kind}.fmu" for kind in common}
    rotor = folder / f"rotor-{rotor_build.digest()}" / "rotor.fmu"
    if rotor.is_file() and all(p.is_file() for p in paths.values()):
        return {**paths, "rotor": rotor}     # built: the builder (fmus.native.build, ~6 ms to import) not loaded
    from fmus.native.build import NativeBuildError   # here: building only (the builder costs ~6 ms to import)
    try:
        paths = _ensure(folder, common, {}, _build_native)
        paths.update(_ensure(folder / f"rotor-{rotor_build.digest()}", ("rotor",), {"rotor_build": rotor_build},
                             _build_native))
        return paths
    except NativeBuildError as err:
        _NATIVE_UNAVAILABLE.append(str(err))
        warnings.warn(f"native FMUs unavailable, the Python ones serve (slower): {err}", RuntimeWarning)
        return None


def default_fmus(rotor_geometry: RotorGeometry | None = None, physics_plugins=(),
                 rotor_parameters: dict | None = None) -> dict[str, Path]:
    """The FMUs a drop runs with by default: the native ones where they can be built and
    no physics plugin acts on them, the rotor reduced for ``rotor_geometry`` and the
    structural values among ``rotor_parameters`` (its FMU parameters); else the Python
    ones (``ROTORDROP_FMUS=python``: the Python ones only)."""
    paths = ensure_fmus(rotor_geometry, physics_plugins)
    if os.environ.get("ROTORDROP_FMUS", "native") != "python":
        native = ensure_native_fmus(RotorBuild.of(rotor_geometry, rotor_parameters)) or {}
        paths.update({kind: path for kind, path in native.items() if not plugins_for(kind, physics_plugins)})
    return paths


def _build_native(folder: Path, kinds: tuple[str, ...], rotor_build: RotorBuild | None = None) -> None:
    from fmus.native.build import build_native_fmus   # here: building only, as above
    build_native_fmus(folder, kinds, rotor_build, ["linux64"])


def _build_python(folder: Path, kinds: tuple[str, ...], **options) -> None:
    build_fmus(folder, kinds=kinds, **options)


def _ensure(folder: Path, kinds: tuple[str, ...], options: dict, build=_build_python) -> dict[str, Path]:
    paths = {kind: folder / f"{kind}.fmu" for kind in kinds}
    if all(p.is_file() for p in paths.values()):
        return paths
    folder.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".building_", dir=folder.parent))
    try:
        build(staging, kinds, **options)
        try:
            os.replace(staging, folder)   # atomic: a concurrent builder may have won
        except OSError:
            if not all(p.is_file() for p in paths.values()):
                raise
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return paths


@lru_cache(maxsize=64)
def _parameters_of(path: str, mtime: float) -> frozenset:
    from xml.etree import ElementTree   # here: only physics plugins need it, and it costs ~3 ms at start-up
    with zipfile.ZipFile(path) as fmu:
        root = ElementTree.fromstring(fmu.read("modelDescription.xml"))
    return frozenset(v.get("name") for v in root.iter("ScalarVariable") if v.get("causality") == "parameter")


def require_physics(fmu_paths: dict, physics_plugins) -> None:
    """Refuse (InputError) FMUs that lack a physics plugin's parameters the model sets:
    the compiled C FMUs (fmus/native) cannot run Python terms, nor can FMUs built without
    the plugin (``rotordrop build-fmus --plugin`` packs them)."""
    for term in load_terms(physics_plugins):
        kind = next(k for k, locations in KIND_LOCATIONS.items() if term.acts_on in locations)
        path = Path(fmu_paths[kind])
        have = _parameters_of(str(path), path.stat().st_mtime)
        missing = [term.port(p.name) for p in term.parameters if term.port(p.name) not in have]
        if missing:
            raise InputError(f"{path}: the model's physics plugin term {term.name!r} needs FMU parameters "
                             f"{', '.join(missing)} that this {kind} FMU lacks; a native (C) FMU cannot run "
                             f"Python physics plugins: use the Python FMUs (no --system) or FMUs built with "
                             f"'rotordrop build-fmus --plugin'")
