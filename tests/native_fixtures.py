"""Fixtures of the native-FMU tests (import them into a test module by name)."""
from __future__ import annotations

import shutil

import pytest


def require_gcc():
    if shutil.which("gcc") is None:
        pytest.skip("no gcc: the native FMUs cannot be built here")


@pytest.fixture(scope="session")
def native_fmus(tmp_path_factory):
    """backup_bearing.fmu and amb.fmu built natively, once per session."""
    require_gcc()
    from fmus.native.build import build_native_fmus
    return build_native_fmus(tmp_path_factory.mktemp("native_fmus"))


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
