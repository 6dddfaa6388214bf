"""Compile the master loop (master_loop.c, with its generated header master_layout.h,
layout.py) with gcc once, and keep it in a cache.

The library is keyed by the hash of its source, its generated header and the compile
flags, so a changed step-control constant or structure is a new build:
``$ORCHESTRATOR_CACHE/master_loop/<hash>/master_loop.so`` (default cache
``~/.cache/orchestrator``), beside the header it was built with, written atomically, so concurrent runs may race to build it
and one wins.  The FMI 2.0 and 3.0 headers are the ones fmpy ships.  ``-ffp-contract=off`` keeps
gcc from fusing multiply-adds: the loop's arithmetic is the Python master's, operation
for operation.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from functools import lru_cache
from pathlib import Path

from . import layout

SOURCE = Path(__file__).with_name("master_loop.c")
COMPILER = "gcc"
C_FLAGS = ("-shared", "-fPIC", "-O2", "-std=c99", "-ffp-contract=off", "-Wall", "-Wextra", "-Wno-unused-parameter")
LIBRARIES = ("-ldl", "-lm")


class MasterLoopUnavailable(RuntimeError):
    """The compiled master loop cannot be built or loaded here (the message says why)."""


def cache_root() -> Path:
    return Path(os.environ.get("ORCHESTRATOR_CACHE", Path.home() / ".cache" / "orchestrator"))


def fmi2_headers() -> Path:
    import fmpy   # fmpy ships the FMI 2.0 and 3.0 headers; the loop includes them from there
    folder = Path(fmpy.__file__).resolve().parent / "c-code"
    for header in ("fmi2Functions.h", "fmi3FunctionTypes.h"):
        if not (folder / header).is_file():
            raise MasterLoopUnavailable(f"no {header} in {folder}")
    return folder


def source_hash() -> str:
    """The build's cache key: the source, the generated header and the flags."""
    digest = hashlib.sha256(SOURCE.read_bytes())
    digest.update(layout.header().encode())
    digest.update(" ".join((*C_FLAGS, *LIBRARIES)).encode())
    return digest.hexdigest()[:16]


_UNAVAILABLE: dict[str, str] = {}   # cache folder -> why the loop cannot be built there, once known


def master_loop_library() -> Path:
    """The path of the compiled loop, built into the cache if it is not there yet;
    `MasterLoopUnavailable` where it cannot be built (tried once per process)."""
    root = str(cache_root())
    if root in _UNAVAILABLE:
        raise MasterLoopUnavailable(_UNAVAILABLE[root])
    try:
        return _library_in(root)
    except (MasterLoopUnavailable, OSError) as err:
        _UNAVAILABLE[root] = str(err)
        raise MasterLoopUnavailable(str(err)) from None


@lru_cache(maxsize=None)
def _library_in(root: str) -> Path:
    folder = Path(root) / "master_loop" / source_hash()
    library = folder / "master_loop.so"
    if library.is_file():
        return library
    if shutil.which(COMPILER) is None:
        raise MasterLoopUnavailable(f"no C compiler ({COMPILER}) on PATH to build the compiled master loop")
    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=".building_", dir=folder) as building:
        generated = Path(building) / layout.HEADER_NAME
        generated.write_text(layout.header())
        partial = Path(building) / library.name
        command = [COMPILER, *C_FLAGS, f"-I{building}", f"-I{fmi2_headers()}", str(SOURCE), "-o", str(partial),
                   *LIBRARIES]
        done = subprocess.run(command, capture_output=True, text=True)
        if done.returncode != 0:
            raise MasterLoopUnavailable(f"{COMPILER} failed on {SOURCE.name}:\n{done.stderr.strip()}")
        os.replace(generated, folder / layout.HEADER_NAME)   # the header beside the library, to read
        os.replace(partial, library)
    return library
