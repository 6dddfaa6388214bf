"""Progress of a command, fitted to where it goes (one facility for every command).

    with progress("diagnosis") as shown:          # a total that grows as work is added
        shown.submitted(1); ...; shown.done(1)
    with progress("predict", total=30):           # a known total
        ...
    stage("screening 14 candidates")               # what the command does now

On a terminal (stderr is a tty) the command shows ONE tqdm bar: with a known total the
usual bar; with a growing total ``n/≥N`` (N: the work submitted so far, the final total
is at least that) and no percentage.  A ``progress()`` opened while another is open
(the diagnosis inside ``rotordrop demo``, a prediction inside a validation) is a stage
of the open one, not a second bar; ``stage()`` names what is done now in the bar's
description.  Redirected to a file or a pipe there is no bar (no carriage returns):
one plain line per stage, and for a known total at most one line per 10 % of it.

Simulations count themselves: ``Evaluator`` (``rotordrop.fitting.evaluator``) reports
each one it submits and each one that finishes to the open progress (``active()``), so
whatever opens a progress around evaluations counts them.

``say(line)`` prints a line of the command's output (stdout) without garbling the bar;
``stop_all()`` (Ctrl-C, ``rotordrop.interrupt``) clears the bar and draws nothing more.
"""
from __future__ import annotations

import sys
import threading
import time
from functools import cache

_OPEN: list = []            # the open progress (root first), then its open stages
_LOCK = threading.RLock()   # RLock: a method here may be running when Ctrl-C unwinds the main thread
_UNWIND_WAIT = 1.0          # s a Ctrl-C's unwinding waits for _LOCK before it leaves the bar as it is


@cache
def _bar_class():
    """tqdm's bar, imported when a terminal shows one (its import is a twentieth of a
    whole ``rotordrop simulate``, whose output is often redirected)."""
    from tqdm import tqdm   # here: only a terminal shows a bar

    class _Bar(tqdm):
        monitor_interval = 0     # no monitor thread: nothing may draw after the command's last line
    return _Bar


def _is_terminal(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


def _at_least(stream) -> str:
    """'≥' where the stream can print it, else '>='."""
    try:
        "≥".encode(getattr(stream, "encoding", None) or "ascii")
        return "≥"
    except (LookupError, UnicodeEncodeError):
        return ">="


class Progress:
    """The progress of one command (see the module's docstring).  ``total``: the work
    known in advance (None: it grows with ``submitted``)."""

    def __init__(self, desc: str, unit: str = "sim", total: float | None = None, stream=None, delay: float = 0.0):
        self.desc, self.unit, self.known = desc, unit, total is not None
        self.stream = stream if stream is not None else sys.stderr
        self.total, self.n = (total or 0), 0
        self.started, self.stopped, self.label, self.sub = time.perf_counter(), False, "", ""
        self.bar = None
        if _is_terminal(self.stream):
            grows = None if self.known else (f"{{desc}}: {{n_fmt}}/{_at_least(self.stream)}{{total_fmt}} {{unit}} "
                                              "[{elapsed}, {rate_fmt}]")
            self.bar = _bar_class()(total=self.total, desc=desc, unit=unit, leave=False, file=self.stream,
                            bar_format=grows, dynamic_ncols=True, mininterval=0.2, delay=delay)
        self.reported = 0          # tenths of a known total reported (redirected)
        self.drawn = 0.0           # when a growing total was last drawn

    # -- counting (any thread) -----------------------------------------------------------
    def submitted(self, n: float = 1) -> None:
        """``n`` more units of work were added (a growing total grows)."""
        with _LOCK:
            if self.stopped or self.known:
                return
            self.total += n
            if self.bar is not None:
                self.bar.total = self.total
                if time.perf_counter() - self.drawn >= self.bar.mininterval:   # not on every one
                    self.drawn = time.perf_counter()
                    self.bar.refresh()

    def done(self, n: float = 1) -> None:
        with _LOCK:
            if self.stopped:
                return
            self.n += n
            if self.bar is not None:
                self.bar.update(n)
            elif self.known:
                self._tenths(self.n, self.total, self.desc)

    def _tenths(self, n, total, label) -> None:
        tenths = int(10 * n / total) if total else 10
        if tenths > self.reported:
            self.reported = tenths
            self._line(f"{label}: {_number(n)}/{_number(total)} {self.unit} ({min(tenths, 10) * 10} %)")

    def _line(self, text: str) -> None:
        try:
            print(text, file=self.stream, flush=True)
        except (OSError, ValueError):   # a closed pipe: progress is not worth failing for
            pass

    # -- what is done now ----------------------------------------------------------------
    def show(self, label: str, announce: bool = True) -> None:
        """Name the current stage: in the bar's description, or (``announce``) one plain
        line (not when an inner stage ends and its outer one goes on)."""
        with _LOCK:
            if self.stopped or label == self.label:
                return
            self.label = label
            if self.bar is not None:
                self.bar.set_description_str(f"{self.desc} [{label}]" if label else self.desc)
            elif label and announce:
                so_far = f"{_number(self.n)}/{_number(self.total)}" if self.known else _number(self.n)
                self._line(f"{self.desc}: {label} ({so_far} {self.unit} done)")

    def close(self) -> None:
        """The end: the bar cleared; redirected, a growing total's closing line (none
        after ``stop``)."""
        if not _LOCK.acquire(timeout=_UNWIND_WAIT if self.stopped else -1):
            return   # stopped by a Ctrl-C and the lock not freed: leave the bar, never hang
        try:
            if self in _OPEN:
                del _OPEN[:]       # and any stage left open
            if self.bar is not None:
                self.bar.close()   # idempotent
            elif not self.stopped and not self.known:
                self._line(f"{self.desc}: {_number(self.n)} {self.unit} in {time.perf_counter() - self.started:.0f} s")
            self.stopped = True
        finally:
            _LOCK.release()

    def stop(self) -> None:
        """Draw nothing more (Ctrl-C): a flag only, no lock taken.  It runs in the signal
        handler, between two bytecodes of the main thread, which may be inside tqdm's
        write lock (``say``) while a simulation's callback thread holds ``_LOCK`` and
        waits for that write lock: taking ``_LOCK`` here would deadlock (a ``demo`` hung
        after Ctrl-C once in CI, 0.10.0).  The bar is cleared by ``close`` as the command
        unwinds, when the main thread holds no lock."""
        self.stopped = True

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class _Stage:
    """A ``progress()`` opened inside another: counted by it, shown as its stage."""

    def __init__(self, root: Progress, desc: str, total: float | None):
        self.root, self.desc, self.total, self.n, self.sub = root, desc, total, 0, ""
        self.reported = 0
        self.thread = threading.get_ident()   # whose ``stage()`` names its step (side-by-side stages)
        if total is not None:
            root.submitted(total)

    def submitted(self, n: float = 1) -> None:
        if self.total is None:
            self.root.submitted(n)

    def done(self, n: float = 1) -> None:
        self.root.done(n)
        with _LOCK:
            self.n += n
            if self.total and self.root.bar is None and not self.root.stopped:
                tenths = int(10 * self.n / self.total)
                if tenths > self.reported:
                    self.reported = tenths
                    self.root._line(f"{self.root.desc}: {_label()} {_number(self.n)}/{_number(self.total)} "
                                    f"{self.root.unit} ({min(tenths, 10) * 10} %)")

    def close(self) -> None:
        with _LOCK:
            if self in _OPEN:
                _OPEN.remove(self)
            self.root.show(_label(), announce=False)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class _Nothing:
    """What ``progress(enabled=False)`` gives: counts nothing, shows nothing."""

    def submitted(self, n=1):
        pass

    def done(self, n=1):
        pass

    def close(self):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        pass


def _number(value) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _label() -> str:
    """The stage shown: the open stages' names and the innermost one's current step."""
    parts = [_OPEN[0].sub] + [part for shown in _OPEN[1:] for part in (shown.desc, shown.sub)] if _OPEN else []
    return ": ".join(part for part in parts if part)


def progress(desc: str, total: float | None = None, unit: str = "sim", enabled: bool = True, stream=None,
             delay: float = 0.0):
    """The progress of ``desc`` (see the module's docstring): a new one (shown on
    ``stream``, default stderr; a bar only after ``delay`` s), or a stage of the one
    already open; with ``enabled`` false, one that shows nothing."""
    if not enabled:
        return _Nothing()
    with _LOCK:
        if _OPEN:
            shown = _Stage(_OPEN[0], desc, total)
            _OPEN.append(shown)
            _OPEN[0].show(_label())
            return shown
        shown = Progress(desc, unit, total, stream, delay)
        _OPEN.append(shown)
        return shown


def active() -> Progress | None:
    """The open progress (what simulations count into), or None."""
    with _LOCK:
        return _OPEN[0] if _OPEN else None


def stage(name: str) -> None:
    """Name the step the innermost open progress of this thread is at (else the innermost
    one; nothing when none is open): stages open side by side in threads (a campaign's
    drops) each name their own."""
    with _LOCK:
        if not _OPEN:
            return
        own = [shown for shown in _OPEN[1:] if getattr(shown, "thread", None) == threading.get_ident()]
        (own[-1] if own else _OPEN[-1]).sub = name
        _OPEN[0].show(_label())


def say(line: str = "") -> None:
    """Print a line of the command's output without garbling a bar on the terminal."""
    root = active()
    if root is not None and root.bar is not None and not root.stopped:
        _bar_class().write(line, file=sys.stdout)
        sys.stdout.flush()
    else:
        print(line, flush=True)


def stop_all() -> None:
    """Ctrl-C (in the signal handler): nothing is drawn any more; the bar is cleared as
    the command unwinds (``Progress.close``, ``clear_all``).  Takes no lock."""
    for shown in list(_OPEN):
        if isinstance(shown, Progress):
            shown.stop()


def clear_all() -> None:
    """After a Ctrl-C, before the command's last line: clear a bar no ``with`` closed."""
    for shown in list(_OPEN):
        if isinstance(shown, Progress):
            shown.close()
