"""What a simulation costs beside its co-simulation (issue 33), cut without changing a
result: each cheaper path is held here to the one it replaced.

- the FMU cache's key: the sources are listed again only when a folder changed, and the
  key still follows an added source file, not only an edited one;
- a drop's features count each plane's impacts from the severity indicators' detection
  (one detection per plane, not two), the same count as detecting them again;
- the impact detection's candidates screened by arrays give the impacts of the loop over
  every reversal, to the bit;
- a window's statistics by direct reductions are ``segment_stats``'s, to the bit.
"""
from __future__ import annotations

import shutil
import time

import numpy as np
import pytest


def test_the_fmu_cache_key_follows_an_added_source_file(tmp_path, monkeypatch):
    from fmus.loader import SOURCE
    import rotordrop.simulation.fmu_cache as cache
    copy = tmp_path / "fmus"
    shutil.copytree(SOURCE.parent.parent, copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(cache, "PACKAGE_DIR", copy)
    before = cache.source_hash()
    assert cache.source_hash() == before                 # listed once, then only stated
    time.sleep(0.05)                                     # past the file system's timestamp tick
    (copy / "rotor" / "new_term.py").write_text("X = 1\n")
    assert cache.source_hash() != before                 # a new source in an existing folder
    after = cache.source_hash()
    time.sleep(0.05)
    (copy / "native" / "c" / "extra.h").write_text("/* new */\n")
    assert cache.source_hash() != after
