"""Built FMUs, cached by the hash of their sources so that a simulation does not rebuild
them every time.  The cache folder is ``$ROTORDROP_CACHE`` or ``~/.cache/rotordrop``."""
from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from pathlib import Path

import pythonfmu

from fmus.build import FMU_SOURCES, PACKAGE_DIR, build_fmus


def cache_root() -> Path:
    return Path(os.environ.get("ROTORDROP_CACHE", Path.home() / ".cache" / "rotordrop"))


def source_hash() -> str:
    digest = hashlib.sha256(pythonfmu.__version__.encode())
    for path in sorted([*PACKAGE_DIR.rglob("*.py"), *PACKAGE_DIR.rglob("*.c")]):   # the C loader too
        digest.update(str(path.relative_to(PACKAGE_DIR)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def ensure_fmus() -> dict[str, Path]:
    """Paths of rotor.fmu, backup_bearing.fmu and amb.fmu built from the current sources."""
    folder = cache_root() / "fmus" / source_hash()
    paths = {kind: folder / f"{kind}.fmu" for kind in FMU_SOURCES}
    if all(p.is_file() for p in paths.values()):
        return paths
    folder.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".building_", dir=folder.parent))
    try:
        build_fmus(staging)
        try:
            os.replace(staging, folder)   # atomic: a concurrent builder may have won
        except OSError:
            if not all(p.is_file() for p in paths.values()):
                raise
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return paths
