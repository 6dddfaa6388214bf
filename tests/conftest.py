"""Shared fixtures: the FMUs are built once per test session into a private cache."""
import os

import pytest


@pytest.fixture(scope="session", autouse=True)
def private_fmu_cache(tmp_path_factory):
    """Build FMUs into a session folder, so tests never reuse a stale user cache."""
    folder = tmp_path_factory.mktemp("rotordrop_cache")
    previous = os.environ.get("ROTORDROP_CACHE")
    os.environ["ROTORDROP_CACHE"] = str(folder)
    yield folder
    if previous is None:
        os.environ.pop("ROTORDROP_CACHE", None)
    else:
        os.environ["ROTORDROP_CACHE"] = previous


@pytest.fixture(scope="session")
def fmu_paths(private_fmu_cache):
    from rotordrop.simulation.fmu_cache import ensure_fmus
    return ensure_fmus()


@pytest.fixture(scope="session")
def reference_rig():
    from rotordrop.rig import load_rig
    return load_rig("reference")
