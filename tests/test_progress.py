"""Progress fitted to where it goes (rotordrop/progress.py), the worker pool's SIGINT
handling and the deferred Ctrl-C of a block of writes (rotordrop/interrupt.py)."""
from __future__ import annotations

import io
import os
import re
import signal
from concurrent.futures import Future, ThreadPoolExecutor

import pytest

from rotordrop import interrupt
from rotordrop.model_file import ModelSpec
from rotordrop.progress import Progress, active, progress, stage


class Terminal(io.StringIO):
    encoding = "utf-8"

    def isatty(self):
        return True


def test_redirected_a_known_total_gives_at_most_one_line_per_tenth():
    stream = io.StringIO()
    with progress("prediction", total=30, stream=stream) as shown:
        for _ in range(30):
            shown.done(1)
    lines = stream.getvalue().splitlines()
    assert "\r" not in stream.getvalue()
    assert 1 <= len(lines) <= 10 and lines[-1] == "prediction: 30/30 sim (100 %)", lines


def test_redirected_a_growing_total_gives_a_line_per_stage_and_none_per_simulation():
    stream = io.StringIO()
    with progress("diagnosis", stream=stream) as shown:
        stage("baseline")
        for _ in range(200):
            shown.submitted(1)
            shown.done(1)
        stage("screening")
    lines = stream.getvalue().splitlines()
    assert "\r" not in stream.getvalue()
    assert lines[:2] == ["diagnosis: baseline (0 sim done)", "diagnosis: screening (200 sim done)"]
    assert len(lines) == 3 and lines[2].startswith("diagnosis: 200 sim in "), lines


def test_on_a_terminal_a_growing_total_says_so_and_a_nested_progress_is_a_stage_of_the_one_bar():
    stream = Terminal()
    with progress("demo", stream=stream) as root:
        with progress("diagnosis of D01") as inner:    # not a second bar: a stage of the first
            assert active() is root and inner is not root
            stage("screening")
            for _ in range(3):
                root.submitted(1)
            root.done(1)
        assert root.bar is not None and root.label == ""
    shown = stream.getvalue()
    assert re.search(r"\d+/≥[1-3] sim", shown) and "%" not in shown     # n/≥N, no percentage
    assert "demo [diagnosis of D01: screening]" in shown
    assert active() is None


def test_a_bar_prints_greater_or_equal_only_where_the_stream_can():
    class Ascii(Terminal):
        encoding = "ascii"
    stream = Ascii()
    with Progress("diagnosis", stream=stream) as shown:
        shown.submitted(2)
        shown.done(1)
    assert re.search(r"\d+/>=[0-2] sim", stream.getvalue()) and "≥" not in stream.getvalue()


def test_the_evaluator_counts_every_simulation_into_the_open_progress():
    """What `campaign calibrate` lacked: evaluators made without a bar still count."""
    from rotordrop.fitting.evaluator import Evaluator

    class Failing:   # a pool whose every simulation fails at once
        def submit(self, *args, **kwargs):
            future = Future()
            future.set_exception(RuntimeError("no simulation here"))
            return future

    evaluator = object.__new__(Evaluator)
    evaluator.__dict__.update(pool=Failing(), progress=None, max_step=None, record=None, case=None, window=0.1,
                              fmu_paths=None, simulations=0, _futures={})
    stream = io.StringIO()
    with progress("campaign calibrate", stream=stream) as shown:
        for _ in range(4):
            assert evaluator._simulate(ModelSpec(), False).result().failed
    assert (shown.total, shown.n) == (4, 4)


def test_a_done_callback_passes_a_broken_pool_on_and_raises_nothing():
    from concurrent.futures.process import BrokenProcessPool
    from rotordrop.fitting.evaluator import Evaluator

    class Broken:
        def submit(self, *args, **kwargs):
            future = Future()
            future.set_exception(BrokenProcessPool("killed"))
            return future

    evaluator = object.__new__(Evaluator)
    evaluator.__dict__.update(pool=Broken(), progress=None, max_step=None, record=None, case=None, window=0.1,
                              fmu_paths=None, simulations=0, _futures={})
    with pytest.raises(BrokenProcessPool):
        evaluator._simulate(ModelSpec(), False).result()


@pytest.fixture
def fresh_interrupt_state():
    """The test presses Ctrl-C in this process: what follows must not see it pressed; and
    it starts with Python's own SIGINT handling, whatever an earlier test left."""
    before = dict(interrupt._STATE)
    handler = signal.signal(signal.SIGINT, signal.default_int_handler)
    mask = signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    yield
    interrupt._STATE.update(before)
    signal.signal(signal.SIGINT, handler)
    signal.pthread_sigmask(signal.SIG_SETMASK, mask)


def test_a_ctrl_c_inside_uninterrupted_takes_effect_at_its_end(fresh_interrupt_state, monkeypatch):
    from rotordrop.workers import pool
    monkeypatch.setattr(pool, "_POOLS", {})   # the session's pools are not this test's to kill
    written = []
    with interrupt.handling_interrupts():
        with pytest.raises(KeyboardInterrupt):
            with interrupt.uninterrupted():
                os.kill(os.getpid(), signal.SIGINT)
                written.append("model")
                written.append("calibration")
        assert interrupt.interrupted()
    assert written == ["model", "calibration"]
    interrupt.after_interrupt(exiting=False)   # what cli.main does when it does not exit
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler and not interrupt.interrupted()


def test_the_pools_workers_ignore_sigint(fmu_paths):
    """The terminal's Ctrl-C reaches the workers too: they ignore it (the command owns
    it), from their start on, whichever thread spawned them."""
    from rotordrop.workers.pool import simulation_pool
    pool = simulation_pool(2)
    with ThreadPoolExecutor(1) as threads:   # spawned from a thread other than the main one
        pids = threads.submit(lambda: {pool.submit(os.getpid).result() for _ in range(4)}).result()
    for pid in pids:
        status = dict(line.split(":\t", 1) for line in open(f"/proc/{pid}/status").read().splitlines() if ":\t" in line)
        assert int(status["SigIgn"], 16) & (1 << (signal.SIGINT - 1)), f"worker {pid} does not ignore SIGINT"
        assert not int(status["SigBlk"], 16) & (1 << (signal.SIGINT - 1))


def test_stages_open_side_by_side_in_threads_each_name_their_own_step():
    """A campaign diagnoses two drops at once, each in a thread under the campaign's bar:
    a drop's ``stage()`` names its own stage, not the one opened last."""
    import threading
    stream = io.StringIO()
    opened, named = threading.Barrier(2), threading.Barrier(2)
    with progress("campaign diagnose", stream=stream):
        def drop(name):
            with progress(f"diagnosis of {name}") as shown:
                opened.wait()                  # both stages open before either names a step
                stage(f"screening {name}")
                named.wait()
                return shown.sub
        with ThreadPoolExecutor(2) as threads:
            subs = list(threads.map(drop, ["C01", "C02"]))
    assert subs == ["screening C01", "screening C02"]


def test_the_ctrl_c_hook_takes_no_lock_and_the_bar_is_cleared_as_the_command_unwinds():
    """The deadlock a demo met in CI: the signal handler ran in the main thread while a
    simulation's callback thread held the progress lock (waiting for tqdm's write lock,
    which the main thread held in ``say``).  ``stop_all`` must return at once; the bar is
    cleared when the ``with`` closes, with no line after it."""
    import threading
    import time

    from rotordrop import progress as progress_module
    stream = Terminal()
    held, release = threading.Event(), threading.Event()

    def callback_thread():
        with progress_module._LOCK:
            held.set()
            release.wait(5.0)

    with progress("demo", stream=stream) as shown:
        shown.submitted(2)
        holder = threading.Thread(target=callback_thread)
        holder.start()
        held.wait(5.0)
        started = time.monotonic()
        progress_module.stop_all()          # what the Ctrl-C handler runs
        waited = time.monotonic() - started
        release.set()
        holder.join()
        drawn = len(stream.getvalue())
        shown.done(1)                        # a late callback draws nothing
        assert len(stream.getvalue()) == drawn
    assert waited < 0.5, f"stop_all waited {waited:.2f} s for a lock"
    assert shown.stopped and shown.bar.disable    # closed (cleared) on the way out
    assert active() is None
