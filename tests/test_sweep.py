"""Batch runs on dask: the result store, resume, faults, interruption."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rotordrop.batch.sweep import ResultStore, read_sweep, run_sweep
from rotordrop.cli import main
from rotordrop.records import read_record
from rotordrop.workers.cluster import cluster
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


# ----- what a run id covers: a store never serves a run made with other settings --------
def _spec(tmp_path, text, name="sweep.toml"):
    path = tmp_path / name
    path.write_text(text)
    return read_sweep(path)


def test_the_shared_scenario_changes_every_run_id(tmp_path):
    short = _spec(tmp_path, SWEEP.replace("t_end = 0.056", "t_end = 0.07"), "short.toml")
    long = _spec(tmp_path, SWEEP.replace("t_end = 0.056", "t_end = 0.3"), "long.toml")
    assert not {r.run_id for r in short.runs} & {r.run_id for r in long.runs}
    assert short.digest() != long.digest()
    again = _spec(tmp_path, SWEEP.replace("t_end = 0.056", "t_end = 0.07"), "again.toml")
    assert [r.run_id for r in again.runs] == [r.run_id for r in short.runs]   # the same sweep resumes


def test_the_model_content_changes_every_run_id(tmp_path):
    model = tmp_path / "model.toml"
    model.write_text('format = "rotordrop-model/1"\n[effects.windage]\nb_w = 1e-5\n')
    text = 'format = "rotordrop-sweep/1"\nmodel = "model.toml"\n[grid]\nspeed0 = [600.0, 800.0]\n'
    before = _spec(tmp_path, text)
    model.write_text('format = "rotordrop-model/1"\n[effects.windage]\nb_w = 2e-5\n')   # "calibrated"
    after = _spec(tmp_path, text)
    assert not {r.run_id for r in before.runs} & {r.run_id for r in after.runs}


def test_the_rig_file_content_changes_every_run_id(tmp_path):
    reference = (Path(__file__).resolve().parent.parent / "rotordrop" / "rigs" / "reference.toml").read_text()
    rig = tmp_path / "rig.toml"
    rig.write_text(reference)
    (tmp_path / "model.toml").write_text('format = "rotordrop-model/1"\nrig = "rig.toml"\n')
    text = 'format = "rotordrop-sweep/1"\nmodel = "model.toml"\n[grid]\nspeed0 = [600.0]\n'
    before = _spec(tmp_path, text)
    rig.write_text(reference.replace("rate = 20000.0", "rate = 10000.0"))          # the sampling rate
    after = _spec(tmp_path, text)
    assert before.runs[0].run_id != after.runs[0].run_id


def test_the_fmu_build_hash_changes_every_run_id(tmp_path, monkeypatch):
    from rotordrop.batch import sweep
    before = _spec(tmp_path, SWEEP)
    monkeypatch.setattr(sweep, "source_hash", lambda: "rebuilt")
    after = _spec(tmp_path, SWEEP)
    assert not {r.run_id for r in before.runs} & {r.run_id for r in after.runs}


def _spec_with_plugin(tmp_path, plugin_text, sweep_text):
    """read_sweep of ``sweep_text`` with a plugin file of ``plugin_text`` loaded, then unloaded."""
    from rotordrop.effects import CATALOG
    from rotordrop.workers import plugins
    plugin = tmp_path / "plugin_effect.py"
    plugin.write_text(plugin_text)
    plugins.load_plugin(plugin)
    try:
        return _spec(tmp_path, sweep_text)
    finally:
        plugins._PLUGINS.remove(str(plugin.resolve()))
        del CATALOG["sweep_test_softening"]


def test_a_plugin_source_changes_the_run_ids_of_its_effect(tmp_path):
    text = 'format = "rotordrop-sweep/1"\n[grid]\n"sweep_test_softening.factor" = [0.5, 0.8]\n'
    before = _spec_with_plugin(tmp_path, PLUGIN.format(value=1.0), text)
    after = _spec_with_plugin(tmp_path, PLUGIN.format(value=2.0), text)
    assert not {r.run_id for r in before.runs} & {r.run_id for r in after.runs}


PLUGIN = '''
from rotordrop.effects import Effect, EffectParameter, register_effect


def softening(values):
    return {{"bearing_A": {{"mount_stiffness": {value} * 5.0e7 * values["factor"]}}}}


register_effect(Effect("sweep_test_softening", "a softer mount A", (EffectParameter("factor", "1", 0.1, 1.0, 1.0, 0.8),),
                       softening))
'''


def test_a_store_made_with_another_t_end_is_refused(tmp_path, capsys):
    short = tmp_path / "short.toml"
    short.write_text(SWEEP.replace("t_end = 0.056", "t_end = 0.07").replace("[600.0, 1047.2]", "[600.0]"))
    assert main(["sweep", str(short), "--store", str(tmp_path / "store")]) == 0
    kept = sorted(p.name for p in (tmp_path / "store" / "runs").iterdir())
    capsys.readouterr()
    long = tmp_path / "long.toml"
    long.write_text(short.read_text().replace("t_end = 0.07", "t_end = 0.3"))
    assert main(["sweep", str(long), "--store", str(tmp_path / "store")]) == 2
    err = capsys.readouterr().err
    assert "another sweep" in err and "store" in err and "\n" not in err.strip()
    assert sorted(p.name for p in (tmp_path / "store" / "runs").iterdir()) == kept   # nothing stale served or added


def test_ctrl_c_on_a_sweep_prints_one_line_and_no_worker_tracebacks(tmp_path, private_fmu_cache, fmu_paths):
    sweep = tmp_path / "long.toml"
    # 12 runs of the whole 0.45 s drop: far longer than the 2 s after which Ctrl-C comes
    sweep.write_text(SWEEP.replace("t_end = 0.056", "t_end = 0.45")
                     .replace('"contact_friction.mu" = [0.0, 0.1]', '"contact_friction.mu" = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]'))
    store = tmp_path / "store"
    env = {**os.environ, "ROTORDROP_CACHE": str(private_fmu_cache)}
    process = subprocess.Popen([sys.executable, "-m", "rotordrop.cli", "sweep", str(sweep), "--store", str(store)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                               start_new_session=True,   # its own process group, as a terminal's job
                               # and SIGINT handled as in a terminal: a shell's background job
                               # (a CI runner's, say) hands its children SIGINT ignored
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while not (store / "store.json").exists() and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.2)
    time.sleep(2.0)                                      # the workers are busy with runs now
    os.killpg(process.pid, signal.SIGINT)                # what Ctrl-C in a terminal does
    out, err = process.communicate(timeout=120)
    assert process.returncode == 130, err
    assert "interrupted" in out
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
