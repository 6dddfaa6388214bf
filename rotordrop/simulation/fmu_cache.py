"""Built FMUs, cached so that a simulation does not rebuild them every time.  The cache
folder is ``$ROTORDROP_CACHE`` or ``~/.cache/rotordrop``.

The backup-bearing and AMB FMUs depend on the sources only: ``fmus/<source hash>/common/``.
The rotor FMU also carries the rig's geometry (``resources/rotor_geometry.json``,
fmus/rotor/geometry.py), so it is keyed by source hash and geometry hash:
``fmus/<source hash>/rotor-<geometry hash>/rotor.fmu``.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from pathlib import Path

import pythonfmu

from fmus.build import FMU_SOURCES, PACKAGE_DIR, build_fmus
from fmus.rotor.geometry import REFERENCE_GEOMETRY, RotorGeometry

RIG_INDEPENDENT_KINDS = tuple(kind for kind in FMU_SOURCES if kind != "rotor")


def cache_root() -> Path:
    return Path(os.environ.get("ROTORDROP_CACHE", Path.home() / ".cache" / "rotordrop"))


def source_hash() -> str:
    digest = hashlib.sha256(pythonfmu.__version__.encode())
    for path in sorted([*PACKAGE_DIR.rglob("*.py"), *PACKAGE_DIR.rglob("*.c")]):   # the C loader too
        digest.update(str(path.relative_to(PACKAGE_DIR)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def ensure_fmus(rotor_geometry: RotorGeometry | None = None) -> dict[str, Path]:
    """Paths of rotor.fmu (carrying ``rotor_geometry``, a rig's ``Rig.rotor_geometry()``;
    default the reference rig's), backup_bearing.fmu and amb.fmu built from the current
    sources."""
    geometry = rotor_geometry or REFERENCE_GEOMETRY
    folder = cache_root() / "fmus" / source_hash()
    paths = _ensure(folder / "common", RIG_INDEPENDENT_KINDS, {})
    paths.update(_ensure(folder / f"rotor-{geometry.digest()}", ("rotor",), {"rotor_geometry": geometry}))
    return {kind: paths[kind] for kind in FMU_SOURCES}


def _ensure(folder: Path, kinds: tuple[str, ...], options: dict) -> dict[str, Path]:
    paths = {kind: folder / f"{kind}.fmu" for kind in kinds}
    if all(p.is_file() for p in paths.values()):
        return paths
    folder.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".building_", dir=folder.parent))
    try:
        build_fmus(staging, kinds=kinds, **options)
        try:
            os.replace(staging, folder)   # atomic: a concurrent builder may have won
        except OSError:
            if not all(p.is_file() for p in paths.values()):
                raise
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return paths
