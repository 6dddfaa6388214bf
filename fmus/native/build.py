"""Compile and pack the native rotor, backup-bearing and AMB FMUs, FMI 2.0 or FMI 3.0
co-simulation (``fmi_version``): one C core, one face per FMI version.

Each FMU holds:

* ``modelDescription.xml``, generated from the Python face's port table (ports.py);
* ``sources/``: the C sources with the generated ``model_ports.h``/``model_ports.c``
  (and, for the rotor, the generated tables of its modal reduction, rotor_tables.py),
  listed in ``<SourceFiles>`` (FMI 3.0: in ``sources/buildDescription.xml``), so any
  tool (or ``fmpy compile``) can build it for another platform; the FMI headers come
  from that tool, as the standard expects;
* ``binaries/linux64/<modelIdentifier>.so`` (gcc), and ``binaries/win64/...dll`` when
  the mingw-w64 cross compiler ``x86_64-w64-mingw32-gcc`` is on PATH (FMI 3.0: the
  folders ``x86_64-linux`` and ``x86_64-windows``);
* the rotor: ``resources/rotor_geometry.json``, the geometry it was reduced for (the
  Python rotor's file, so a host checks a native and a Python rotor alike).

The binaries depend on libc and libm only (no Python).  ``-ffp-contract=off`` keeps the
compiler from fusing multiply-adds, so the arithmetic is the Python model's, operation
for operation, on every platform.  ``-O3`` (no ``-ffast-math``: gcc reorders no floating-point
operation) runs the default drop's FMUs in 25 % less CPU than ``-O2``, its record
bit-identical (0.5.0, 2026-12-24, benchmarks/master_loop_benchmark.py).
"""
from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

from fmus.build import build_fmu
from fmus.loader import LoaderUnavailable, compile_loader_or_warn, fmi2_header_folder
from fmus.rotor.geometry import GEOMETRY_FILE

from .fmi3_description import PLATFORMS as FMI3_PLATFORMS
from .fmi3_description import build_description, fmi3_model_description
from .ports import NATIVE_KINDS, check_fmi_version, model_description, native_guid, reduction_files, sources, write_sources
from .rotor_tables import RotorBuild

LINUX_COMPILER = "gcc"
WINDOWS_COMPILER = "x86_64-w64-mingw32-gcc"
C_FLAGS = ("-O3", "-std=c99", "-ffp-contract=off", "-Wall", "-Wextra", "-Wno-unused-parameter")
PLATFORMS = {  # FMI platform folder: (compiler, binary suffix, extra flags)
    "linux64": (LINUX_COMPILER, ".so", ("-fPIC", "-fvisibility=hidden")),
    "win64": (WINDOWS_COMPILER, ".dll", ("-static-libgcc", "-D__USE_MINGW_ANSI_STDIO=1")),   # C99 printf (%zu)
}


class NativeBuildError(RuntimeError):
    """A native FMU cannot be built here (the message says why)."""


def fmi2_headers() -> Path:
    try:
        return fmi2_header_folder()
    except LoaderUnavailable as err:
        raise NativeBuildError(f"no FMI 2.0 headers to compile against: {err}") from None


def available_platforms() -> list[str]:
    """linux64 always (it needs gcc); win64 where the mingw-w64 cross compiler is."""
    if shutil.which(LINUX_COMPILER) is None:
        raise NativeBuildError(f"no C compiler ({LINUX_COMPILER}) on PATH: the native FMUs need one to build")
    return [p for p in PLATFORMS if shutil.which(PLATFORMS[p][0])]


def compile_sources(kind: str, source_dir: Path, target: Path, platform: str = "linux64",
                    export_all: bool = False, fmi_version: int = 2) -> Path:
    """Compile a kind's sources in source_dir (with its FMI version's face) into the
    shared library target.  ``export_all``: export every function (for tests calling
    the physics via ctypes)."""
    compiler, _, extra = PLATFORMS[platform]
    if export_all:
        extra = tuple(f for f in extra if f != "-fvisibility=hidden")
    command = [compiler, "-shared", *C_FLAGS, *extra, f"-I{source_dir}", f"-I{fmi2_headers()}",
               *(str(source_dir / name) for name in sources(kind, fmi_version)), "-o", str(target), "-lm"]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        raise NativeBuildError(f"{compiler} failed on the {kind} sources:\n{done.stderr.strip()}")
    return target


def compile_test_library(kind: str, out_dir: str | Path, rotor_build: RotorBuild | None = None) -> Path:
    """A linux64 library of a kind's sources with every function exported (ctypes tests)."""
    out_dir = Path(out_dir)
    reduction = reduction_files(kind, rotor_build)
    source_dir = write_sources(kind, out_dir / f"{kind}_sources", native_guid(kind, reduction), reduction)
    return compile_sources(kind, source_dir, out_dir / f"lib{kind}_native.so", export_all=True)


def build_native_fmu(kind: str, destination: str | Path, platforms: list[str] | None = None,
                     rotor_build: RotorBuild | None = None, fmi_version: int = 2) -> Path:
    """Write the native FMU of ``kind`` (rotor, backup_bearing or amb) to destination,
    FMI 2.0 or 3.0 (``fmi_version``); a rotor is reduced for ``rotor_build`` (default:
    the reference rig's)."""
    check_fmi_version(fmi_version)
    destination = Path(destination)
    platforms = available_platforms() if platforms is None else platforms
    reduction = reduction_files(kind, rotor_build)
    guid = native_guid(kind, reduction, fmi_version)
    with tempfile.TemporaryDirectory(prefix=f"rotordrop_native_{kind}_") as tmp:
        tmp = Path(tmp)
        source_dir = write_sources(kind, tmp / "sources", guid, reduction, fmi_version)
        identifier = f"rotordrop_{kind}"
        binaries = {}
        for platform in platforms:
            suffix = PLATFORMS[platform][1]
            binary = compile_sources(kind, source_dir, tmp / f"{platform}{suffix}", platform, fmi_version=fmi_version)
            folder = FMI3_PLATFORMS[platform] if fmi_version == 3 else platform
            binaries[f"binaries/{folder}/{identifier}{suffix}"] = binary
        partial = destination.with_suffix(".fmu.partial")
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as fmu:
            if fmi_version == 3:
                fmu.writestr("modelDescription.xml", fmi3_model_description(kind, guid))
                fmu.writestr("sources/buildDescription.xml", build_description(kind))
            else:
                fmu.writestr("modelDescription.xml", model_description(kind, guid))
            for name, binary in binaries.items():
                fmu.write(binary, name)
            for source in sorted(source_dir.iterdir()):
                fmu.write(source, f"sources/{source.name}")
            if kind == "rotor":
                fmu.writestr(f"resources/{GEOMETRY_FILE}", (rotor_build or RotorBuild.of()).geometry.to_json())
        os.replace(partial, destination)   # never leave a half-written FMU behind
    return destination


def build_native_fmus(out_dir: str | Path, kinds=tuple(NATIVE_KINDS), rotor_build: RotorBuild | None = None,
                      platforms: list[str] | None = None, fmi_version: int = 2) -> dict[str, Path]:
    """Write the native FMUs of ``kinds`` (default all three; the rotor reduced for
    ``rotor_build``), FMI 2.0 or 3.0 (``fmi_version``), into out_dir; return their paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    platforms = available_platforms() if platforms is None else platforms
    return {kind: build_native_fmu(kind, out_dir / f"{kind}.fmu", platforms, rotor_build, fmi_version)
            for kind in kinds}


def build_system_fmus(out_dir: str | Path, rotor_build: RotorBuild | None = None, rotor_plugins=(),
                      fmi_version: int = 2) -> dict[str, Path]:
    """The drop system's FMUs in out_dir, as native as they can be: native
    backup_bearing.fmu and amb.fmu, and a native rotor.fmu reduced for ``rotor_build``
    (default the reference rig's) unless ``rotor_plugins`` (physics files of rotor terms)
    are given: C runs no Python terms, so then the rotor is the Python FMU (fmus.build,
    with its C loader where it can be compiled; FMI 2.0, pythonfmu's) carrying them.
    ``fmi_version``: the native FMUs' FMI version (2 or 3)."""
    out_dir = Path(out_dir)
    kinds = tuple(k for k in NATIVE_KINDS if not (rotor_plugins and k == "rotor"))
    paths = build_native_fmus(out_dir, kinds, rotor_build, fmi_version=fmi_version)
    if "rotor" not in paths:
        geometry = rotor_build.geometry if rotor_build else None
        with tempfile.TemporaryDirectory(prefix="rotordrop_loader_") as tmp:
            paths["rotor"] = build_fmu("rotor", out_dir / "rotor.fmu", compile_loader_or_warn(tmp), geometry,
                                       rotor_plugins)
    return {kind: paths[kind] for kind in ("rotor", "backup_bearing", "amb")}
