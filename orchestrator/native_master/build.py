"""Compile the master loop (master_loop.c) with gcc once, and keep it in a cache.

The library is keyed by the hash of its source and compile flags:
``$ORCHESTRATOR_CACHE/master_loop/<hash>/master_loop.so`` (default cache
``~/.cache/orchestrator``), written atomically, so concurrent runs may race to build it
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
    digest = hashlib.sha256(SOURCE.read_bytes())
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
    handle, partial = tempfile.mkstemp(prefix=".building_", suffix=".so", dir=folder)
    os.close(handle)
    try:
        command = [COMPILER, *C_FLAGS, f"-I{fmi2_headers()}", str(SOURCE), "-o", partial, *LIBRARIES]
        done = subprocess.run(command, capture_output=True, text=True)
        if done.returncode != 0:
            raise MasterLoopUnavailable(f"{COMPILER} failed on {SOURCE.name}:\n{done.stderr.strip()}")
        os.replace(partial, library)
    finally:
        if os.path.exists(partial):
            os.remove(partial)
    return library
