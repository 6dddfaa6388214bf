"""FMU archives opened once per process and kept (``orchestrator.fmi.FmuArchive.kept``):
the same drop, simulated again and again on the kept native archives, is bit-identical
to one on freshly unpacked ones, a rebuilt file is opened again, and an FMU that runs
Python or may be instantiated only once per process gets a copy of its own each time.
A kept FMU's fmpy wrapper (its library loaded, its functions wrapped) serves the FMU's
next instance (issue 33): the runs above reuse them from the second on."""
from __future__ import annotations

import os
import shutil

import numpy as np

from orchestrator import fmi
from orchestrator.fmi import FmuArchive, FmuInstance
from rotordrop.model_file import ModelSpec
from rotordrop.rig import Scenario
from rotordrop.simulation import simulate
from rotordrop.simulation.fmu_cache import ensure_native_fmus

SHORT_DROP = Scenario(1047.2, 0.005, 0.03)


def _trajectory(result) -> np.ndarray:
    return np.concatenate([np.asarray(v, float).ravel() for _, v in sorted(result.step_values.items())])


def test_runs_on_kept_archives_equal_a_run_on_fresh_ones(monkeypatch):
    paths = ensure_native_fmus()
    model = ModelSpec().with_effect("contact_friction", {"mu": 0.2})
    kept = [_trajectory(simulate(model, SHORT_DROP, fmu_paths=paths, max_step=1e-4)) for _ in range(3)]
    monkeypatch.setattr(FmuArchive, "kept", classmethod(lambda cls, path: cls.open(path)))
    fresh = _trajectory(simulate(model, SHORT_DROP, fmu_paths=paths, max_step=1e-4))
    for run in kept:
        assert np.array_equal(run, fresh)


def test_a_kept_fmus_wrapper_serves_its_next_instance_and_a_fresh_ones_does_not(tmp_path):
    copy = tmp_path / "amb.fmu"
    shutil.copy(ensure_native_fmus()["amb"], copy)
    kept = FmuArchive.kept(copy)
    first = FmuInstance(kept, "amb_A")
    first.instantiate()
    first.free_instance()
    second = FmuInstance(kept, "amb_B")
    assert second._slave is first._slave and second._slave.instanceName == "amb_B"
    second.instantiate()                    # the FMU's own fmi2Instantiate: a new instance
    assert second._slave.component is not None
    second.free_instance()
    fresh = FmuArchive.open(copy)
    third = FmuInstance(fresh, "amb_A")
    third.instantiate()
    third.free_instance()                   # unloads its library, as fmpy's freeInstance does
    fourth = FmuInstance(fresh, "amb_A")
    assert fourth._slave is not third._slave and fourth._slave is not first._slave
    fresh.close()


def test_a_kept_archive_is_opened_once_and_again_when_its_file_changes(tmp_path):
    copy = tmp_path / "amb.fmu"
    shutil.copy(ensure_native_fmus()["amb"], copy)
    first = FmuArchive.kept(copy)
    assert FmuArchive.kept(copy) is first
    first.close()                                   # a host's close leaves a kept folder in place
    assert (first.unzip_dir / "modelDescription.xml").is_file()
    stat = copy.stat()
    os.utime(copy, ns=(stat.st_atime_ns, stat.st_mtime_ns + 1_000_000))   # rebuilt in place
    again = FmuArchive.kept(copy)
    assert again is not first and again.unzip_dir != first.unzip_dir


def test_a_python_fmu_gets_its_own_copy_each_time(fmu_paths):
    """A pythonfmu binary imports its class by a module name a physics plugin's variant
    of the FMU shares: each system unpacks it afresh, as before archives were kept."""
    one, two = FmuArchive.kept(fmu_paths["backup_bearing"]), FmuArchive.kept(fmu_paths["backup_bearing"])
    assert one is not two and one.unzip_dir != two.unzip_dir
    one.close()
    two.close()
    assert not one.unzip_dir.exists() and not two.unzip_dir.exists()


def test_an_fmu_instantiated_only_once_per_process_gets_its_own_copy(tmp_path, monkeypatch):
    copy = tmp_path / "backup_bearing.fmu"
    shutil.copy(ensure_native_fmus()["backup_bearing"], copy)
    monkeypatch.setattr(fmi, "_once_per_process", lambda description: True)
    one, two = FmuArchive.kept(copy), FmuArchive.kept(copy)
    assert one is not two and one.unzip_dir != two.unzip_dir
    one.close()
    assert not one.unzip_dir.exists() and two.unzip_dir.exists()
    two.close()
