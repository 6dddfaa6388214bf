"""Ctrl-C in a terminal, as a user presses it, for every long-running command.

Each command runs in a pseudo-terminal as its controlling terminal (tests/helpers/
terminal.py); once it is working (its progress bar is drawn and a moment has passed)
``\\x03`` goes through the pty, so the terminal driver sends SIGINT to the whole
foreground process group: the command and its workers.  Required: exit status 130
within 2 s (asserted <= 5 s for a loaded CI machine; the measured figure is printed),
exactly one line after the press, no traceback, no process of the command left, and no
output file created (nor a temporary one left beside it).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.helpers.terminal import alive, start_in_terminal

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "rotordrop" / "data" / "independent"
DROPS = [DATA / "campaign" / "C01.toml", DATA / "campaign" / "C02.toml"]
LATENCY_LIMIT = 5.0          # s; required 2 s, slack for a loaded machine
SWEEP = """format = "rotordrop-sweep/1"
t_end = 0.45
[grid]
speed0 = [600.0, 1047.2]
"contact_friction.mu" = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]
"""


@pytest.fixture(scope="module")
def inputs(tmp_path_factory, fmu_paths):
    """A baseline model, a fitted one with its calibration file and a sweep (small)."""
    from rotordrop.prediction.calibration_file import CalibrationFile, fitted_z, write_calibration
    from rotordrop.model_file import ModelSpec, write_model
    folder = tmp_path_factory.mktemp("ctrl_c_inputs")
    write_model(ModelSpec(name="baseline"), folder / "baseline.toml")
    fitted = ModelSpec(name="fitted").with_effect("contact_friction", {"mu": 0.1})
    write_model(fitted, folder / "fitted.toml")
    parts, values = [{"kind": "effect", "name": "contact_friction"}], {"contact_friction": {"mu": 0.1}}
    z = fitted_z(parts, fitted, values)
    covariance = [[1e-4 if i == j else 0.0 for j in range(len(z))] for i in range(len(z))]
    write_calibration(CalibrationFile(parts, z, covariance, values), folder / "fitted.toml")
    (folder / "sweep.toml").write_text(SWEEP)
    return folder


# command id -> (argv after `rotordrop`, the outputs, what its progress shows once it works)
def commands(inputs: Path, out: Path) -> dict:
    drops = [str(p) for p in DROPS]
    return {
        "diagnose": (["diagnose", str(DATA / "D01.toml"), "--json", str(out / "d.json")], ["d.json"],
                     r"diagnosis of D01 .*[1-9]\d*/"),
        "diagnose --workers 1": (["diagnose", str(DATA / "D01.toml"), "--workers", "1", "--json",
                                  str(out / "d.json")], ["d.json"], r"diagnosis of D01 .*[1-9]\d*/"),
        "diagnose --scheduler local": (["diagnose", str(DATA / "D01.toml"), "--scheduler", "local", "--json",
                                        str(out / "d.json")], ["d.json"], r"diagnosis of D01 .*[1-9]\d*/"),
        "campaign diagnose": (["campaign", "diagnose", *drops, "--json", str(out / "cd.json")], ["cd.json"],
                              r"campaign diagnose .*[1-9]\d*/"),
        # the bar counts its simulations (it showed 0sim for the whole of a calibration)
        "campaign calibrate": (["campaign", "calibrate", str(inputs / "baseline.toml"), *drops, "--effect",
                                "contact_friction", "--out", str(out / "fit.toml"), "--json", str(out / "fit.json")],
                               ["fit.toml", "fit.json", "fit.calibration.json", "fit.history.json"],
                               r"campaign calibrate .*[1-9]\d*/"),
        "campaign validate": (["campaign", "validate", str(inputs / "fitted.toml"), *drops, "--json",
                               str(out / "cv.json"), "--report", str(out / "page")], ["cv.json", "page"],
                              r"campaign validate .*[1-9]\d*/"),
        "predict": (["predict", str(inputs / "fitted.toml"), "--speed0", "800", "--json", str(out / "p.json"),
                     "--report", str(out / "page")], ["p.json", "page"], r"prediction: .*[1-9]\d*/"),
        "sweep": (["sweep", str(inputs / "sweep.toml"), "--store", str(out / "store")], [], r"sweep: "),
        "demo": (["demo", "--out", str(out / "demo")], ["demo"], r"demo \[step 2/4.*[1-9]\d*/"),
        "simulate": (["simulate", "--t-end", "30", "--out", str(out / "drop.toml")], ["drop.toml", "drop.csv"],
                     r"co-simulation: .*[1-9]\d*/"),
    }


@pytest.mark.parametrize("name", ["diagnose", "diagnose --workers 1", "diagnose --scheduler local",
                                  "campaign diagnose", "campaign calibrate", "campaign validate", "predict", "sweep",
                                  "demo", "simulate"])
def test_one_ctrl_c_stops_the_command_at_once_and_cleanly(name, inputs, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    argv, outputs, working = commands(inputs, out)[name]
    calibration_before = (inputs / "fitted.calibration.json").read_bytes()
    env = {**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": "160"}
    run = start_in_terminal([sys.executable, "-m", "rotordrop.cli", *argv], env=env, cwd=tmp_path)
    try:
        assert run.wait_for(working, timeout=120), run.text()[-2000:]
        time.sleep(1.0)                       # busy: simulations running in the workers
        assert run.process.poll() is None, run.text()[-2000:]
        run.press_ctrl_c(timeout=30)
        assert run.latency is not None, f"still running 30 s after Ctrl-C:\n{run.text()[-3000:]}"
        print(f"\n{name}: exit {run.process.returncode} {run.latency:.2f} s after Ctrl-C")
        assert run.process.returncode == 130, run.text()[-3000:]
        assert run.latency <= LATENCY_LIMIT
        after = run.lines_after_press()
        assert len(after) == 1 and "interrupted" in after[0], after
        assert "Traceback" not in run.text() and "Exception in thread" not in run.text(), run.text()[-3000:]
        assert alive(run.children) == [], "processes of the command left running"
    finally:
        run.stop()
    assert [p for p in outputs if (out / p).exists()] == []
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == [], "a temporary file left behind"
    assert (inputs / "fitted.calibration.json").read_bytes() == calibration_before
    if name == "sweep":   # a resumable store: the finished runs kept, marked incomplete
        state = json.loads((out / "store" / "store.json").read_text())
        assert state["complete"] is False and state["interrupted"] is True
        assert [p.name for p in (out / "store").rglob(".*")] == [], "a temporary file left in the store"


def test_a_second_ctrl_c_while_the_first_is_handled_ends_it_at_once(inputs, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    argv, outputs, working = commands(inputs, out)["diagnose"]
    env = {**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": "160"}
    run = start_in_terminal([sys.executable, "-m", "rotordrop.cli", *argv], env=env, cwd=tmp_path)
    try:
        assert run.wait_for(working, timeout=120), run.text()[-2000:]
        time.sleep(1.0)
        run.press_ctrl_c(timeout=30, times=2)
        assert run.latency is not None, f"still running 30 s after Ctrl-C:\n{run.text()[-3000:]}"
        print(f"\ndiagnose, Ctrl-C twice: exit {run.process.returncode} {run.latency:.2f} s after the first")
        assert run.process.returncode == 130 and run.latency <= LATENCY_LIMIT
        assert len(run.lines_after_press()) <= 1
        assert "Traceback" not in run.text() and "Exception in thread" not in run.text(), run.text()[-3000:]
        assert alive(run.children) == []
    finally:
        run.stop()
    assert not (out / "d.json").exists() and [p.name for p in out.iterdir()] == []


STUCK = '''
import os, signal, sys, threading, time
from rotordrop.interrupt import handling_interrupts, named, say_interrupted
try:
    with handling_interrupts(exiting=True):
        named("rotordrop stuck")
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(10)
except KeyboardInterrupt:
    if sys.argv[1] == "before":
        threading.Event().wait()          # an unwinding that waits for ever: the line never said
    say_interrupted()
    threading.Event().wait()              # the line said, the exit stuck
'''


@pytest.mark.parametrize("where", ["before", "after"])
def test_a_command_stuck_after_ctrl_c_is_ended_by_its_last_resort(where, tmp_path):
    """The last resort (rotordrop.interrupt._watch): a command whose unwinding waits for
    ever after a Ctrl-C (before its line, or after it) still ends with status 130 and
    one line, within the unwind limit and a margin."""
    from rotordrop.interrupt import UNWIND_LIMIT
    script = tmp_path / "stuck.py"
    script.write_text(STUCK)
    started = time.monotonic()
    done = subprocess.run([sys.executable, str(script), where], capture_output=True, text=True, timeout=30,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    took = time.monotonic() - started
    assert done.returncode == 130, done.stderr
    assert done.stderr.count("rotordrop stuck: interrupted") == 1, done.stderr
    assert UNWIND_LIMIT <= took <= UNWIND_LIMIT + 5.0, took
