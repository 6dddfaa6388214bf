"""The native FMUs' win64 binary: built by the mingw-w64 cross compiler where it is
installed (Debian's gcc-mingw-w64-x86-64; .ci/run installs it), and run by the tests' C
host, itself built with mingw-w64, under Debian's wine64.  Each test skips with the
reason when its tool is missing."""
from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from tests.fmu_driver import unpack_fmu
from tests.test_other_tools import HOST_SOURCE, HOST_STEP, HOST_STEPS, parse_final, same_path_in_fmpy

MINGW = "x86_64-w64-mingw32-gcc"
FMI2_CO_SIMULATION_FUNCTIONS = 34   # every FMI 2.0 function a co-simulation FMU exports


def wine_command() -> str | None:
    return shutil.which("wine64") or next((p for p in ("/usr/lib/wine/wine64",) if os.access(p, os.X_OK)), None)


@pytest.fixture(scope="module")
def win64_bearing(native_fmus, tmp_path_factory):
    if shutil.which(MINGW) is None:
        pytest.skip(f"no mingw-w64 cross compiler ({MINGW}; Debian: gcc-mingw-w64-x86-64): no win64 binary built")
    unpacked = unpack_fmu(native_fmus["backup_bearing"], tmp_path_factory.mktemp("win64_bearing"), "win64", ".dll")
    return {**unpacked, "dll": unpacked["binary"]}


def exported_names(dll: Path) -> set[str]:
    objdump = shutil.which("x86_64-w64-mingw32-objdump")
    if objdump is None:
        pytest.skip("no x86_64-w64-mingw32-objdump to read the DLL's export table")
    listing = subprocess.run([objdump, "-p", str(dll)], capture_output=True, text=True, check=True).stdout
    return {line.split()[-1] for line in listing.splitlines() if line.strip().startswith("[") and "fmi2" in line}


def test_the_win64_dll_exports_the_fmi_functions_and_needs_only_windows_dlls(win64_bearing):
    dll = win64_bearing["dll"]
    assert dll.is_file()
    names = exported_names(dll)
    assert len(names) == FMI2_CO_SIMULATION_FUNCTIONS and {"fmi2DoStep", "fmi2SerializeFMUstate"} <= names
    listing = subprocess.run(["x86_64-w64-mingw32-objdump", "-p", str(dll)], capture_output=True, text=True).stdout
    imported = {line.split()[-1].lower() for line in listing.splitlines() if "DLL Name:" in line}
    assert imported <= {"kernel32.dll", "msvcrt.dll"}, imported   # no Python, no mingw runtime DLL


def test_a_mingw_built_c_host_runs_the_win64_bearing_under_wine(win64_bearing, fmu_paths, tmp_path):
    wine = wine_command()
    if wine is None:
        pytest.skip("no wine64 (Debian: wine64) to run the win64 binary")
    from fmus.native.build import fmi2_headers
    host = tmp_path / "bearing_host.exe"
    subprocess.run([MINGW, "-O1", "-Wall", f"-I{fmi2_headers()}", str(HOST_SOURCE), "-o", str(host)], check=True)
    refs = win64_bearing["refs"]
    prefix = tmp_path / "wineprefix"   # a private wine prefix: nothing of the user's is touched
    environment = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "WINEPREFIX": str(prefix), "WINEDEBUG": "-all"}
    command = [wine, str(host), "Z:" + str(win64_bearing["dll"]).replace("/", "\\"),
               (win64_bearing["folder"] / "resources").as_uri(), win64_bearing["guid"], str(HOST_STEPS),
               repr(HOST_STEP), *(str(refs[n]) for n in ("journal.y", "journal.vy", "journal.spin", "force.y",
                                                          "normal_force"))]
    try:
        done = subprocess.run(command, env=environment, capture_output=True, text=True, timeout=300)
    finally:   # stop the wineserver this prefix started
        server = shutil.which("wineserver") or "/usr/lib/wine/wineserver64"
        if os.access(server, os.X_OK):
            subprocess.run([server, "-k"], env=environment, capture_output=True, timeout=60)
    assert done.returncode == 0, done.stdout[-1000:] + done.stderr[-2000:]
    expected = same_path_in_fmpy(fmu_paths["backup_bearing"])
    final = parse_final(done.stdout)
    for key, value in expected.items():
        assert final[key] == pytest.approx(value, rel=1e-9), (key, final, expected)
