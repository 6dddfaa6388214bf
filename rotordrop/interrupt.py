"""Ctrl-C for every command: one line, exit status 130 at once, nothing half-written.

The terminal sends SIGINT to the command's whole process group: the command and its
worker processes.  The workers ignore it (``rotordrop.workers.pool``, ``.cluster``):
the command owns it.  ``handling_interrupts()`` (what ``rotordrop.cli.main`` runs a
command in) installs the command's handler; on the first Ctrl-C it

1. stops the progress display (``rotordrop.progress``), so nothing is drawn after the
   command's last line;
2. runs the ``on_interrupt`` hooks: the worker pools terminate their processes, which
   fails every pending simulation at once, so no thread waits for a result that will
   not come;
3. raises KeyboardInterrupt in the main thread, which unwinds the command (an atomic
   write in progress removes its temporary file, ``rotordrop.files``); the CLI prints
   one line and returns 130.

The last resort (``_watch``, for a command run as its own process): the command must
have said its line within UNWIND_LIMIT of the KeyboardInterrupt, and have exited within
UNWIND_LIMIT of saying it; past either, a watching thread clears the progress bar, says
the line (if the command has not) and ends the process with status 130.  Why: the
unwinding waits for the command's threads, and a thread that waits for something a
Ctrl-C broke (a lock left held by an interrupted ``with``, a future no killed pool will
fail) holds it for ever; that was seen once in a CI-like run of the test suite
(``campaign calibrate``, still running 30 s after Ctrl-C, 0.12.0) and could not be
reproduced on purpose.

Inside ``uninterrupted()`` (writing a set of files that belong together, e.g. a fitted
model and its calibration) a Ctrl-C waits until the block is done.  A second Ctrl-C
while the first one unwinds ends the process at once (status 130, no traceback); once
the command has printed its line, the exiting process ignores further presses.
"""
from __future__ import annotations

import os
import signal
import sys
import threading
import time
from contextlib import contextmanager

EXIT_STATUS = 130            # 128 + SIGINT, what a shell reports for a job ended by Ctrl-C
UNWIND_LIMIT = 3.0           # s: a command unwinds in 0.06-0.2 s (25 presses of `demo`, 0.11.0); the
                             # Ctrl-C tests allow 5 s
WATCH_PERIOD = 0.2           # s between the watching thread's looks

_HOOKS: list = []
_STATE = {"pressed": 0, "deferred": 0, "pending": False, "installed": False,
          "raised_at": None, "said_at": None, "name": "rotordrop", "watched": False}


def on_interrupt(hook) -> None:
    """Call ``hook()`` on Ctrl-C, before KeyboardInterrupt is raised.  It runs in the
    main thread between two bytecodes of whatever that thread was doing: it must not
    take locks (terminating processes is fine) and must not raise."""
    if hook not in _HOOKS:
        _HOOKS.append(hook)


def interrupted() -> bool:
    """True once Ctrl-C was pressed in this command."""
    return _STATE["pressed"] > 0


def _run_hooks() -> None:
    shown = sys.modules.get("rotordrop.progress")   # no import in a signal handler: not loaded, nothing shown
    hooks = ([shown.stop_all] if shown is not None and hasattr(shown, "stop_all") else []) + list(_HOOKS)
    for hook in hooks:
        try:
            hook()
        except Exception:  # noqa: BLE001 - an interrupt must go through whatever a hook meets
            pass


def _handler(signum, frame):
    _STATE["pressed"] += 1
    if _STATE["pressed"] > 1:          # a second Ctrl-C: the user wants out now
        _run_hooks()
        os._exit(EXIT_STATUS)
    if _STATE["deferred"]:             # inside uninterrupted(): at its end
        _STATE["pending"] = True
        return
    _run_hooks()
    _STATE["raised_at"] = time.monotonic()
    raise KeyboardInterrupt


def named(name: str) -> None:
    """The command's name, for its last line ("rotordrop campaign calibrate")."""
    _STATE["name"] = name


def say_interrupted() -> None:
    """The command's last line after a Ctrl-C (stderr)."""
    _STATE["said_at"] = time.monotonic()
    print(f"{_STATE['name']}: interrupted", file=sys.stderr, flush=True)


def _watch() -> None:
    """The last resort of a command run as its own process (see the module docstring).
    Takes no lock a stuck thread could hold: the bar is cleared by ``Progress.close``,
    which waits at most 1 s for its lock after a Ctrl-C, and the line is written to the
    file descriptor."""
    while True:
        time.sleep(WATCH_PERIOD)
        raised, said = _STATE["raised_at"], _STATE["said_at"]
        if raised is None or _STATE["deferred"]:
            continue
        if said is not None and "distributed" in sys.modules:   # dask's clusters close in the usual exit
            return
        if time.monotonic() - (said if said is not None else raised) < UNWIND_LIMIT:
            continue
        try:
            if said is None:
                shown = sys.modules.get("rotordrop.progress")
                if shown is not None:
                    shown.clear_all()
                os.write(2, f"{_STATE['name']}: interrupted\n".encode())
        finally:
            os._exit(EXIT_STATUS)


@contextmanager
def handling_interrupts(exiting: bool = False):
    """Run a command with the Ctrl-C handling above (main thread only; a process that
    was started with SIGINT ignored, e.g. a shell's background job, keeps ignoring it).
    ``exiting``: the command is the process's own, which ends when it returns: its last
    resort is watched (``_watch``); a program calling ``cli.main`` is never ended."""
    main = threading.current_thread() is threading.main_thread()
    if not main or signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield
        return
    _STATE.update(pressed=0, deferred=0, pending=False, installed=True, raised_at=None, said_at=None,
                  name="rotordrop")
    if exiting and not _STATE["watched"]:
        _STATE["watched"] = True
        threading.Thread(target=_watch, name="rotordrop-ctrl-c-watch", daemon=True).start()
    signal.signal(signal.SIGINT, _handler)
    try:
        yield
    finally:
        if not interrupted():   # interrupted: a second Ctrl-C still exits at once (``after_interrupt``)
            signal.signal(signal.SIGINT, signal.default_int_handler)
            _STATE["installed"] = False


def after_interrupt(exiting: bool) -> None:
    """Once the interrupted command has said so: the process is ``exiting`` (Ctrl-C is
    ignored from now on, so that one more cannot kill it or print a traceback while the
    interpreter shuts down, which takes a moment), or it goes on (``cli.main`` called in
    a program): Python's own handling back, the killed pools closed (new ones are
    started when next needed) and the press forgotten."""
    if not _STATE["installed"] or threading.current_thread() is not threading.main_thread():
        return
    signal.signal(signal.SIGINT, signal.SIG_IGN if exiting else signal.default_int_handler)
    _STATE["installed"] = False
    if exiting:
        threading.excepthook = _quiet_thread
    else:
        pools = sys.modules.get("rotordrop.workers.pool")   # loaded: it may hold killed pools
        if pools is not None:
            pools.shutdown_pools()
        _STATE.update(pressed=0, pending=False)


def _quiet_thread(args) -> None:
    """A thread's exception while an interrupted command exits: nothing printed.  The
    killed workers' pools break as they go, and a pool's manager thread (concurrent.futures'
    unnamed "Thread-1") printed its traceback under the "interrupted" line, where it reads
    as a crash (tests/test_ctrl_c.py, campaign diagnose, now and then)."""


@contextmanager
def uninterrupted():
    """A block a Ctrl-C does not cut short: pressed inside it, it takes effect when the
    block ends.  For short work only (writing outputs that belong together)."""
    _STATE["deferred"] += 1
    try:
        yield
    finally:
        _STATE["deferred"] -= 1
        if not _STATE["deferred"] and _STATE["pending"]:
            _STATE["pending"] = False
            _run_hooks()
            _STATE["raised_at"] = time.monotonic()
            raise KeyboardInterrupt
