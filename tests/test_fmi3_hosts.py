"""The FMI 3.0 bearing where there is no Python: the tests' FMI 3.0 C host
(tests/c_host/bearing_host3.c) steps it in a chroot that holds only the host, the
unpacked FMU and the C libraries ``ldd`` names (as tests/test_native_no_python.py does
for FMI 2.0), and, built with mingw-w64, steps the win64 binary under wine (as
tests/test_native_win64.py).  Both give the FMI 2.0 twin's numbers stepped through fmpy,
and return early at the contact onset when the host allows it.  Each test skips with
the reason when its tool (root and chroot, mingw-w64, wine64) is missing."""
from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from fmus.native.ports import ONSET_INDICATORS
from tests.fmu_driver import unpack_fmu
from tests.test_native_no_python import shared_libraries
from tests.test_native_win64 import MINGW, wine_command
from tests.test_other_tools import DEPTH, DROP_SPEED, HOST_STEP, HOST_STEPS, parse_final, same_path_in_fmpy

HOST3_SOURCE = Path(__file__).resolve().parent / "c_host" / "bearing_host3.c"
PORTS = ("journal.y", "journal.vy", "journal.spin", "force.y", "normal_force", "gap")
CLEARANCE = 250e-6
IDENTIFIER = "rotordrop_backup_bearing"
ONSET_TOLERANCE = ONSET_INDICATORS["backup_bearing"][2]   # m, how far past the onset a step may end


def headers() -> str:
    from fmus.native.build import fmi2_headers
    return str(fmi2_headers())   # fmpy's c-code folder: the FMI 3.0 headers too


@pytest.fixture(scope="module")
def unpacked(fmi3_fmus, tmp_path_factory):
    return unpack_fmu(fmi3_fmus["backup_bearing"], tmp_path_factory.mktemp("fmi3_bearing"), "x86_64-linux")


@pytest.fixture(scope="module")
def expected(native_fmus):
    """The host's path stepped through fmpy on the FMI 2.0 twin."""
    return same_path_in_fmpy(native_fmus["backup_bearing"])


def host_arguments(fmu: dict, early: bool) -> list[str]:
    return [fmu["guid"], str(HOST_STEPS), repr(HOST_STEP), "1" if early else "0", *(str(fmu["refs"][p]) for p in PORTS)]


def early_lines(stdout: str) -> list[dict[str, float]]:
    rows = [line.split()[1:] for line in stdout.splitlines() if line.startswith("early ")]
    return [{words[k]: float(words[k + 1]) for k in range(0, len(words), 2)} for words in rows]


def check_runs(plain: str, early: str, expected: dict) -> None:
    """Without early return: the FMI 2.0 twin's numbers; with it: one early return, on
    the onset, inside a step, and then the same rub."""
    final = parse_final(plain)
    for key, value in expected.items():
        assert final[key] == pytest.approx(value, rel=1e-12), (key, final, expected)
    assert not early_lines(plain)
    (onset,) = early_lines(early)
    assert -ONSET_TOLERANCE <= onset["gap"] <= -ONSET_TOLERANCE / 2 and onset["event"] == 1.0   # just past it
    assert onset["t"] / HOST_STEP % 1.0 > 1e-6   # inside a host step, not on its grid
    assert CLEARANCE / DROP_SPEED * 0.9 < onset["t"] < DEPTH / DROP_SPEED   # where the journal meets the race
    assert parse_final(early)["normal_force"] == pytest.approx(final["normal_force"], rel=1e-3)   # held there


@pytest.fixture(scope="module")
def host_binary(tmp_path_factory):
    if shutil.which("gcc") is None:
        pytest.skip("no gcc to compile the C host")
    binary = tmp_path_factory.mktemp("host3") / "bearing_host3"
    subprocess.run(["gcc", "-O1", "-Wall", "-Wextra", "-Werror", "-Wno-unused-parameter", f"-I{headers()}",
                    str(HOST3_SOURCE), "-o", str(binary), "-ldl"], check=True)
    return binary


def test_the_fmi3_binary_needs_only_libc_and_libm(unpacked):
    names = {p.name for p in shared_libraries(unpacked["binary"])}
    assert names <= {"libm.so.6", "libc.so.6", "ld-linux-x86-64.so.2"}, names


def test_the_c_host_runs_the_fmi3_bearing_in_a_root_without_python(unpacked, host_binary, expected, tmp_path):
    chroot = shutil.which("chroot") or shutil.which("chroot", path="/usr/sbin:/sbin")
    if os.geteuid() != 0 or chroot is None:
        pytest.skip("chroot needs root and the chroot command (CI runs as root)")
    root = tmp_path / "root"
    for library in {*shared_libraries(host_binary), *shared_libraries(unpacked["binary"])}:
        target = root / library.relative_to("/")
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(library.resolve(), target)
    shutil.copy2(host_binary, root / "bearing_host3")
    shutil.copytree(unpacked["folder"], root / "fmu")
    files = sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.is_file())
    assert not any("python" in f.lower() for f in files), files
    outputs = []
    for early in (False, True):
        command = [chroot, str(root), "/bearing_host3", f"/fmu/binaries/x86_64-linux/{IDENTIFIER}.so",
                   "/fmu/resources/", *host_arguments(unpacked, early)]
        done = subprocess.run(command, env={"PATH": "/"}, capture_output=True, text=True, timeout=60)
        assert done.returncode == 0, done.stderr
        outputs.append(done.stdout)
    check_runs(*outputs, expected)


def test_a_mingw_built_c_host_runs_the_win64_fmi3_bearing_under_wine(fmi3_fmus, expected, tmp_path):
    if shutil.which(MINGW) is None:
        pytest.skip(f"no mingw-w64 cross compiler ({MINGW}): no win64 binary built")
    wine = wine_command()
    if wine is None:
        pytest.skip("no wine64 (Debian: wine64) to run the win64 binary")
    fmu = unpack_fmu(fmi3_fmus["backup_bearing"], tmp_path / "fmu", "x86_64-windows", ".dll")
    listing = subprocess.run([f"{MINGW[:-3]}objdump", "-p", str(fmu["binary"])], capture_output=True, text=True,
                             check=True).stdout
    imported = {line.split()[-1].lower() for line in listing.splitlines() if "DLL Name:" in line}
    assert imported <= {"kernel32.dll", "msvcrt.dll"}, imported   # no Python, no mingw runtime DLL
    host = tmp_path / "bearing_host3.exe"
    subprocess.run([MINGW, "-O1", "-Wall", f"-I{headers()}", str(HOST3_SOURCE), "-o", str(host)], check=True)
    environment = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "WINEPREFIX": str(tmp_path / "wineprefix"),
                   "WINEDEBUG": "-all"}   # a private wine prefix: nothing of the user's is touched
    dll = "Z:" + str(fmu["binary"]).replace("/", "\\")
    outputs = []
    try:
        for early in (False, True):
            done = subprocess.run([wine, str(host), dll, "Z:\\resources\\", *host_arguments(fmu, early)],
                                  env=environment, capture_output=True, text=True, timeout=300)
            assert done.returncode == 0, done.stdout[-1000:] + done.stderr[-2000:]
            outputs.append(done.stdout)
    finally:   # stop the wineserver this prefix started
        server = shutil.which("wineserver") or "/usr/lib/wine/wineserver64"
        if os.access(server, os.X_OK):
            subprocess.run([server, "-k"], env=environment, capture_output=True, timeout=60)
    check_runs(*outputs, expected)
