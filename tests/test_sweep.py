"""Batch runs on dask: the result store, resume, faults, interruption."""
import json
import os

import pytest

from rotordrop.cli import main
from rotordrop.workers.cluster import cluster
from rotordrop.records import read_record
from rotordrop.batch.sweep import ResultStore, read_sweep, run_sweep
from tests.helpers.sweep_runners import die_once_then_simulate, fail_on_high_speed

SWEEP = """format = "rotordrop-sweep/1"
t_end = 0.056
[grid]
speed0 = [600.0, 1047.2]
"contact_friction.mu" = [0.0, 0.1]
"""


@pytest.fixture(scope="module")
def markers(tmp_path_factory):
    return tmp_path_factory.mktemp("worker_markers")


@pytest.fixture(scope="module")
def client(private_fmu_cache, fmu_paths, markers):
    # set before the workers are spawned, so restarted workers inherit it too
    os.environ["ROTORDROP_TEST_MARKERS"] = str(markers)
    with cluster(workers=2) as c:
        yield c


@pytest.fixture
def sweep_file(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP)
    return path


def test_sweep_runs_every_combination_into_the_store(client, sweep_file, tmp_path):
    spec = read_sweep(sweep_file)
    assert len(spec.runs) == 4
    store = ResultStore(tmp_path / "store")
    counts = run_sweep(spec, store, client, progress=False)
    assert counts == {"total": 4, "skipped": 0, "ok": 4, "failed": 0}
    rows = store.rows()
    assert len(rows) == 4 and all(r["status"] == "ok" for r in rows.values())
    speeds = sorted(read_record(store.record_path(run)).speed0 for run in spec.runs)
    assert speeds == [600.0, 600.0, 1047.2, 1047.2]
    assert store.state()["complete"] is True
    # a re-run of the same sweep repeats nothing
    again = run_sweep(spec, store, client, progress=False)
    assert again["skipped"] == 4 and again["ok"] == 0


def test_resume_reruns_only_what_is_missing(client, sweep_file, tmp_path):
    spec = read_sweep(sweep_file)
    store = ResultStore(tmp_path / "store")
    run_sweep(spec, store, client, progress=False)
    lost = spec.runs[2]
    store.record_path(lost).unlink()
    counts = run_sweep(spec, store, client, progress=False)
    assert counts["ok"] == 1 and counts["skipped"] == 3
    assert store.record_path(lost).exists()


def test_a_worker_that_dies_has_its_run_retried_elsewhere(client, sweep_file, tmp_path, markers):
    spec = read_sweep(sweep_file)
    spec.runs = spec.runs[:2]
    store = ResultStore(tmp_path / "store")
    counts = run_sweep(spec, store, client, progress=False, runner=die_once_then_simulate, retries=3)
    assert counts["ok"] == 2 and counts["failed"] == 0
    assert len(list(markers.iterdir())) == 2          # each run's first worker really died
    client.wait_for_workers(2, timeout=60)


def test_a_failed_run_is_recorded_and_the_sweep_goes_on(client, sweep_file, tmp_path):
    spec = read_sweep(sweep_file)
    store = ResultStore(tmp_path / "store")
    counts = run_sweep(spec, store, client, progress=False, runner=fail_on_high_speed)
    assert counts["ok"] == 2 and counts["failed"] == 2
    failed = [r for r in store.rows().values() if r["status"] == "failed"]
    assert all("bearing_A" in r["message"] and "t = 0.0571 s" in r["message"] for r in failed)
    assert store.state()["complete"] is False


def test_ctrl_c_keeps_finished_runs_and_marks_the_store_incomplete(client, sweep_file, tmp_path):
    spec = read_sweep(sweep_file)
    store = ResultStore(tmp_path / "store")

    def interrupt(row):
        raise KeyboardInterrupt
    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, store, client, progress=False, on_result=interrupt)
    state = store.state()
    assert state["complete"] is False and state["interrupted"] is True
    assert len(store.finished()) == 1
    counts = run_sweep(spec, store, client, progress=False)   # resumes the rest
    assert counts["skipped"] == 1 and counts["ok"] == 3 and store.state()["complete"] is True


@pytest.mark.parametrize("text, message", [
    ('format = "other"', "format"),
    ('format = "rotordrop-sweep/1"\n[grid]\nspeed0 = []', "non-empty list"),
    ('format = "rotordrop-sweep/1"\n[grid]\nspeed0 = ["fast"]', "finite numbers"),
    ('format = "rotordrop-sweep/1"\n[grid]\n"contact_friction.mu" = [5.0]', "outside"),
    ('format = "rotordrop-sweep/1"\n[grid]\nno_such_key = [1.0]', "unknown rig parameter"),
    ('format = "rotordrop-sweep/1"\nmodel = "missing.toml"', "not found"),
    ("not toml [", "not valid TOML"),
])
def test_bad_sweep_files_exit_2(tmp_path, capsys, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["sweep", str(path), "--store", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and str(path.name) in err and "\n" not in err


def test_a_store_of_another_sweep_is_refused(client, sweep_file, tmp_path):
    store = ResultStore(tmp_path / "store")
    run_sweep(read_sweep(sweep_file), store, client, progress=False)
    other = tmp_path / "other.toml"
    other.write_text(SWEEP.replace("600.0", "700.0"))
    with pytest.raises(Exception, match="another sweep"):
        run_sweep(read_sweep(other), store, client, progress=False)
    assert json.loads((tmp_path / "store" / "store.json").read_text())["complete"] is True

