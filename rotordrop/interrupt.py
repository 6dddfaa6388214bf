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
from contextlib import contextmanager

EXIT_STATUS = 130            # 128 + SIGINT, what a shell reports for a job ended by Ctrl-C

_HOOKS: list = []
_STATE = {"pressed": 0, "deferred": 0, "pending": False, "installed": False}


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
    raise KeyboardInterrupt


@contextmanager
def handling_interrupts():
    """Run a command with the Ctrl-C handling above (main thread only; a process that
    was started with SIGINT ignored, e.g. a shell's background job, keeps ignoring it)."""
    main = threading.current_thread() is threading.main_thread()
    if not main or signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield
        return
    _STATE.update(pressed=0, deferred=0, pending=False, installed=True)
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
    if not exiting:
        pools = sys.modules.get("rotordrop.workers.pool")   # loaded: it may hold killed pools
        if pools is not None:
            pools.shutdown_pools()
        _STATE.update(pressed=0, pending=False)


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
            raise KeyboardInterrupt
