"""The native bearing FMU runs where there is no Python at all: the tests' C host
(tests/c_host/bearing_host.c) steps it inside a chroot that holds only the host, the
unpacked FMU and the C libraries ``ldd`` names for them.  Needs root (CI runs as root)."""
from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from tests.fmu_driver import unpack_fmu
from tests.test_other_tools import HOST_SOURCE, HOST_STEP, HOST_STEPS, parse_final, same_path_in_fmpy

LDD_PATH = re.compile(r"(/\S+)")


def shared_libraries(binary: Path) -> list[Path]:
    """Every library file ``ldd`` names for binary (the loader included)."""
    listing = subprocess.run(["ldd", str(binary)], capture_output=True, text=True, check=True).stdout
    paths = []
    for line in listing.splitlines():
        found = LDD_PATH.findall(line.split("=>")[-1])
        paths += [Path(p) for p in found if Path(p).is_file()]
    return paths


@pytest.fixture(scope="module")
def unpacked_native_bearing(native_fmus, tmp_path_factory):
    return unpack_fmu(native_fmus["backup_bearing"], tmp_path_factory.mktemp("native_bearing"))


@pytest.fixture(scope="module")
def host_binary(tmp_path_factory):
    if shutil.which("gcc") is None:
        pytest.skip("no gcc to compile the C host")
    from fmus.native.build import fmi2_headers
    binary = tmp_path_factory.mktemp("host") / "bearing_host"
    subprocess.run(["gcc", "-O1", "-Wall", f"-I{fmi2_headers()}", str(HOST_SOURCE), "-o", str(binary), "-ldl"],
                   check=True)
    return binary


def test_ldd_names_no_libpython(unpacked_native_bearing, host_binary):
    for binary in (unpacked_native_bearing["binary"], host_binary):
        libraries = shared_libraries(binary)
        assert libraries and not any("python" in p.name.lower() for p in libraries), libraries
    names = {p.name for p in shared_libraries(unpacked_native_bearing["binary"])}
    assert names <= {"libm.so.6", "libc.so.6", "ld-linux-x86-64.so.2"}, names


def build_root(root: Path, host: Path, fmu_folder: Path) -> None:
    """A root holding the host, the unpacked FMU and the libraries ldd names, at their paths."""
    for library in {*shared_libraries(host), *shared_libraries(next((fmu_folder / "binaries" / "linux64").glob("*.so")))}:
        target = root / library.relative_to("/")
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(library.resolve(), target)
    shutil.copy2(host, root / "bearing_host")
    shutil.copytree(fmu_folder, root / "fmu")


def test_the_c_host_runs_the_native_bearing_in_a_root_without_python(unpacked_native_bearing, host_binary,
                                                                      fmu_paths, tmp_path):
    if os.geteuid() != 0:
        pytest.skip("chroot needs root (CI runs as root); not root here")
    chroot = shutil.which("chroot") or shutil.which("chroot", path="/usr/sbin:/sbin")
    if chroot is None:
        pytest.skip("no chroot command (coreutils) on this machine")
    root = tmp_path / "root"
    build_root(root, host_binary, unpacked_native_bearing["folder"])
    files = sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.is_file())
    assert not any("python" in f.lower() for f in files), files
    refs = unpacked_native_bearing["refs"]
    command = [chroot, str(root), "/bearing_host", "/fmu/binaries/linux64/rotordrop_backup_bearing.so",
               "file:///fmu/resources", unpacked_native_bearing["guid"], str(HOST_STEPS), repr(HOST_STEP),
               *(str(refs[n]) for n in ("journal.y", "journal.vy", "journal.spin", "force.y", "normal_force"))]
    done = subprocess.run(command, env={"PATH": "/"}, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    # the same numbers as the Python bearing FMU stepped along the same path through fmpy
    expected = same_path_in_fmpy(fmu_paths["backup_bearing"])
    final = parse_final(done.stdout)
    for key, value in expected.items():
        assert final[key] == pytest.approx(value, rel=1e-9), (key, final, expected)


def test_the_python_bearing_fmu_cannot_run_in_that_root(unpacked_native_bearing, host_binary, fmu_paths, tmp_path):
    # the control: the root really has no Python (the failure issue 11 reported)
    if os.geteuid() != 0 or not shutil.which("chroot"):
        pytest.skip("chroot needs root and the chroot command")
    root = tmp_path / "root"
    build_root(root, host_binary, unpacked_native_bearing["folder"])
    python_fmu = unpack_fmu(fmu_paths["backup_bearing"], root / "python_fmu")
    refs = python_fmu["refs"]
    command = [shutil.which("chroot"), str(root), "/bearing_host",
               "/python_fmu/binaries/linux64/rotordrop_backup_bearing.so", "file:///python_fmu/resources",
               python_fmu["guid"], "10", repr(HOST_STEP),
               *(str(refs[n]) for n in ("journal.y", "journal.vy", "journal.spin", "force.y", "normal_force"))]
    done = subprocess.run(command, env={"PATH": "/"}, capture_output=True, text=True, timeout=60)
    assert done.returncode != 0 and "libpython" in done.stderr, (done.returncode, done.stderr[-500:])
