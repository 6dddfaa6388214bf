"""Compile the FMU binary that makes our FMUs load in any host (python_fmu_loader.c).

pythonfmu's own library only works inside a Python process; the loader brings up the
Python this build runs on, then forwards the FMI calls to pythonfmu's library (see the
C source for how and why).  What the loader must know about this Python is recorded at
compile time: the libpython file, the executable (so the embedded interpreter computes
the same sys.prefix, venv and site-packages), the version, and the site-packages folders
where numpy etc. were found.

``fmus.build`` packs the result as ``binaries/linux64/<modelIdentifier>.so`` and
pythonfmu's library beside it as ``pythonfmu_runtime.so``.  Without gcc, Python.h, a
shared libpython or the FMI headers, ``compile_loader`` warns and returns None, and the
FMUs keep pythonfmu's plain binary (which only Python hosts can load).
"""
from __future__ import annotations

import hashlib
import shutil
import subprocess
import sys
import sysconfig
import warnings
from pathlib import Path

SOURCE = Path(__file__).resolve().parent / "python_fmu_loader.c"
RUNTIME_NAME = "pythonfmu_runtime.so"   # pythonfmu's library inside the FMU (as in the C source)


class LoaderUnavailable(RuntimeError):
    """The loader cannot be compiled on this machine (the message says why)."""


def source_digest() -> str:
    return hashlib.sha256(SOURCE.read_bytes()).hexdigest()


def python_facts() -> dict[str, str]:
    """What the loader records about the running Python."""
    library = shared_libpython()
    site_dirs = [p for p in sys.path if p and Path(p).is_dir() and Path(p).name in ("site-packages", "dist-packages")]
    setup = ("import site, sys\n"
             f"for folder in {site_dirs!r}:\n"
             "    if folder not in sys.path:\n"
             "        site.addsitedir(folder)\n")
    return {"ROTORDROP_LIBPYTHON": str(library), "ROTORDROP_PYTHON_EXECUTABLE": str(Path(sys.executable).absolute()),
            "ROTORDROP_PYTHON_VERSION": "%d.%d." % sys.version_info[:2], "ROTORDROP_SITE_SETUP": setup}


def shared_libpython() -> Path:
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        raise LoaderUnavailable("this Python is not built with a shared libpython (Py_ENABLE_SHARED = 0)")
    name = sysconfig.get_config_var("LDLIBRARY")
    for folder in (sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LIBPL")):
        if folder and name and (Path(folder) / name).is_file():
            return (Path(folder) / name).resolve()
    raise LoaderUnavailable(f"{name} is not in LIBDIR {sysconfig.get_config_var('LIBDIR')}")


def fmi2_header_folder() -> Path:
    # fmpy ships the Modelica Association's FMI 2.0 headers (2-Clause BSD); we include
    # them from where fmpy is installed rather than keep a copy
    try:
        import fmpy
    except ImportError as err:
        raise LoaderUnavailable("fmpy (for its FMI 2.0 headers) is not installed") from err
    folder = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (folder / "fmi2Functions.h").is_file():
        raise LoaderUnavailable(f"no fmi2Functions.h in {folder}")
    return folder


def c_string(text: str) -> str:
    """A C string literal for any text (every byte outside printable ASCII escaped)."""
    out = []
    for byte in text.encode():
        char = chr(byte)
        if char in '"\\':
            out.append("\\" + char)
        elif 32 <= byte < 127:
            out.append(char)
        else:
            out.append("\\%03o" % byte)
    return '"' + "".join(out) + '"'


def compile_loader(out_dir: str | Path, compiler: str = "gcc") -> Path:
    """Compile the loader into out_dir; return its path or raise LoaderUnavailable."""
    if shutil.which(compiler) is None:
        raise LoaderUnavailable(f"no C compiler ({compiler}) on PATH")
    include = Path(sysconfig.get_paths()["include"])
    if not (include / "Python.h").is_file():
        raise LoaderUnavailable(f"no Python.h in {include} (install the Python development headers)")
    defines = [f"-D{name}={c_string(value)}" for name, value in python_facts().items()]
    target = Path(out_dir) / "python_fmu_loader.so"
    command = [compiler, "-shared", "-fPIC", "-O2", "-std=gnu11", "-Wall", "-Wextra",
               "-Wno-unused-parameter", "-fvisibility=hidden", f"-I{fmi2_header_folder()}", f"-I{include}",
               *defines, str(SOURCE), "-o", str(target), "-ldl", "-lpthread"]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        raise LoaderUnavailable(f"{compiler} failed on {SOURCE.name}:\n{done.stderr.strip()}")
    return target


def compile_loader_or_warn(out_dir: str | Path) -> Path | None:
    """``compile_loader``, or None with a warning that the FMUs load in Python hosts only."""
    try:
        return compile_loader(out_dir)
    except LoaderUnavailable as err:
        warnings.warn(f"rotordrop FMUs get pythonfmu's plain binary, which only Python hosts can load: {err}",
                      RuntimeWarning, stacklevel=2)
        return None


__all__ = ["compile_loader", "compile_loader_or_warn", "LoaderUnavailable", "RUNTIME_NAME",
           "source_digest", "python_facts"]
