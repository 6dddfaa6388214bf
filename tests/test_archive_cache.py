"""An FMU file is extracted once per process (orchestrator.fmi.FmuArchive.shared, issue 33):
the next system that runs it gets the same folder, which a system's close leaves in place;
a rebuilt file (another modification time or inode) is extracted anew, and runs; a drop
simulated twice is the same drop; FmuArchive.open still owns (and removes) its own
folder."""
from __future__ import annotations

import os
import shutil

import numpy as np

from orchestrator.coupling import CoupledSystem
from orchestrator.fmi import FmuArchive
from rotordrop.model_file import ModelSpec
from rotordrop.rig import Scenario
from rotordrop.simulation import simulate
from rotordrop.simulation.assembly import drop_system
from rotordrop.simulation.fmu_cache import default_fmus


def test_the_same_file_is_extracted_once_and_kept_after_a_system_closes():
    paths = default_fmus()
    scenario = Scenario(1047.2, 0.005, 0.007)
    with CoupledSystem(drop_system(ModelSpec(), paths, scenario)) as system:
        folders = {kind: archive.unzip_dir for kind, archive in system.archives.items()}
    assert all(folder.is_dir() for folder in folders.values())   # kept for the next system
    with CoupledSystem(drop_system(ModelSpec(), paths, scenario)) as again:
        assert {kind: archive.unzip_dir for kind, archive in again.archives.items()} == folders


def test_a_rebuilt_fmu_is_extracted_anew_and_a_drop_repeats_to_the_bit(tmp_path):
    paths = dict(default_fmus())
    first = FmuArchive.shared(paths["amb"])
    copy = tmp_path / "amb.fmu"
    shutil.copy2(paths["amb"], copy)
    os.utime(copy, ns=(first.path.stat().st_atime_ns, first.path.stat().st_mtime_ns + 1))
    rebuilt = FmuArchive.shared(copy)
    assert rebuilt.unzip_dir != first.unzip_dir and FmuArchive.shared(copy) is rebuilt
    scenario = Scenario(1047.2, 0.005, 0.012)
    before = simulate(ModelSpec(), scenario, fmu_paths=paths)
    after = simulate(ModelSpec(), scenario, fmu_paths={**paths, "amb": copy})
    assert np.array_equal(before.positions["A"][0], after.positions["A"][0])
    assert np.array_equal(before.mount_forces["B"][1], after.mount_forces["B"][1])


def test_an_archive_opened_on_its_own_removes_its_folder():
    archive = FmuArchive.open(default_fmus()["amb"])
    assert archive.unzip_dir.is_dir()
    archive.close()
    assert not archive.unzip_dir.exists()
