"""Built FMUs, cached by the hash of their sources (and of the physics plugins packed
into them) so that a simulation does not rebuild them every time.  The cache folder is
``$ROTORDROP_CACHE`` or ``~/.cache/rotordrop``."""
from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
import zipfile
from functools import lru_cache
from pathlib import Path
from xml.etree import ElementTree

import pythonfmu

from fmus.build import FMU_SOURCES, PACKAGE_DIR, build_fmus
from fmus.physics_terms import KIND_LOCATIONS, load_terms

from ..errors import InputError


def cache_root() -> Path:
    return Path(os.environ.get("ROTORDROP_CACHE", Path.home() / ".cache" / "rotordrop"))


def source_hash() -> str:
    digest = hashlib.sha256(pythonfmu.__version__.encode())
    for path in sorted([*PACKAGE_DIR.rglob("*.py"), *PACKAGE_DIR.rglob("*.c")]):   # the C loader too
        digest.update(str(path.relative_to(PACKAGE_DIR)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def build_hash(physics_plugins=()) -> str:
    """The FMUs' build hash: their sources' and, with physics plugins, each plugin file's
    content (in order: the order the FMU loads them in)."""
    if not physics_plugins:
        return source_hash()
    digest = hashlib.sha256(source_hash().encode())
    for plugin in physics_plugins:
        digest.update(b"\0plugin\0" + Path(plugin).read_bytes())
    return digest.hexdigest()[:16]


def ensure_fmus(physics_plugins=()) -> dict[str, Path]:
    """Paths of rotor.fmu, backup_bearing.fmu and amb.fmu built from the current sources,
    with the physics files ``physics_plugins`` packed in (fmus.build)."""
    physics_plugins = tuple(str(Path(p).resolve()) for p in physics_plugins)
    folder = cache_root() / "fmus" / build_hash(physics_plugins)
    paths = {kind: folder / f"{kind}.fmu" for kind in FMU_SOURCES}
    if all(p.is_file() for p in paths.values()):
        return paths
    folder.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".building_", dir=folder.parent))
    try:
        build_fmus(staging, physics_plugins=physics_plugins)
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
