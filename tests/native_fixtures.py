"""Fixtures of the native-FMU tests, registered once in tests/conftest.py.  Never import a
fixture into a test module: pytest then sets a session fixture up again for every module
that imports it (the native FMUs were built 10 times a run, the FMI 3.0 ones 5 times)."""
from __future__ import annotations

import shutil

import pytest

from tests.fmu_driver import SingleFmu


def require_gcc():
    if shutil.which("gcc") is None:
        pytest.skip("no gcc: the native FMUs cannot be built here")


@pytest.fixture(scope="session")
def native_fmus(tmp_path_factory):
    """rotor.fmu (the reference rig's), backup_bearing.fmu and amb.fmu built natively, once per session."""
    require_gcc()
    from fmus.native.build import build_native_fmus
    return build_native_fmus(tmp_path_factory.mktemp("native_fmus"))


@pytest.fixture(scope="session")
def fmi3_fmus(tmp_path_factory):
    """rotor.fmu, backup_bearing.fmu and amb.fmu built natively as FMI 3.0, once per session."""
    require_gcc()
    from fmus.native.build import build_native_fmus
    return build_native_fmus(tmp_path_factory.mktemp("fmi3_fmus"), fmi_version=3)


@pytest.fixture(scope="session")
def native_bearing_lib(tmp_path_factory):
    require_gcc()
    from fmus.native.build import compile_test_library
    from tests.native_bindings import bearing_library
    return bearing_library(compile_test_library("backup_bearing", tmp_path_factory.mktemp("native_bearing_lib")))


@pytest.fixture(scope="session")
def native_amb_lib(tmp_path_factory):
    require_gcc()
    from fmus.native.build import compile_test_library
    from tests.native_bindings import amb_library
    return amb_library(compile_test_library("amb", tmp_path_factory.mktemp("native_amb_lib")))


class LoggedFmu(SingleFmu):
    """One FMU instance through fmpy's FMI 2.0 API, keeping every message it logs."""

    def __init__(self, path, name="instance", parameters=None, logging=True):
        self.messages: list[str] = []
        self.logging = logging
        super().__init__(path, name, parameters)

    def instantiate(self):
        from fmpy.fmi2 import defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

        def log(environment, instance, status, category, message):
            self.messages.append((message or b"").decode("utf-8", "replace"))
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(log)
        self._callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self._callbacks.freeMemory = defaultCallbacks.freeMemory
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=self.logging)

    def get(self, names) -> list[float]:
        return self.fmu.getReal([self.refs[n] for n in names])
