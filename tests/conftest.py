"""Shared fixtures: the FMUs are built once per test session into a private cache."""
import os

import pytest

# the native FMUs' session fixtures, registered here once: imported into each test module
# instead, pytest set them up once per importing module (ten native builds a run, five FMI 3.0)
from tests.native_fixtures import fmi3_fmus, native_amb_lib, native_bearing_lib, native_fmus  # noqa: F401


@pytest.fixture(scope="session", autouse=True)
def private_fmu_cache(tmp_path_factory):
    """Build FMUs into a session folder, so tests never reuse a stale user cache."""
    folder = tmp_path_factory.mktemp("rotordrop_cache")
    caches = {"ROTORDROP_CACHE": folder, "ORCHESTRATOR_CACHE": folder / "orchestrator"}   # the compiled master loop's
    previous = {name: os.environ.get(name) for name in caches}
    os.environ.update({name: str(path) for name, path in caches.items()})
    yield folder
    for name, value in previous.items():
        if value is None:
            os.environ.pop(name, None)
        else:
            os.environ[name] = value


@pytest.fixture(scope="session")
def fmu_paths(private_fmu_cache):
    from rotordrop.simulation.fmu_cache import ensure_fmus
    return ensure_fmus()


@pytest.fixture(scope="session")
def reference_rig():
    from rotordrop.rig import load_rig
    return load_rig("reference")
