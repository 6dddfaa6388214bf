"""Run a command in a pseudo-terminal and press Ctrl-C as a user does.

The command is started as the leader of a new session whose controlling terminal is the
pty's slave side; ``\\x03`` written to the master side makes the terminal driver send
SIGINT to the foreground process group: the command and every worker it started.
"""
from __future__ import annotations

import fcntl
import os
import re
import signal
import struct
import subprocess
import termios
import threading
import time
from dataclasses import dataclass, field

ESCAPES = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]")


def _become_terminal_job():
    """In the child: a new session, the pty (its stdin) as its controlling terminal, and
    SIGINT handled as in a terminal (a CI runner's background job may hand it ignored)."""
    os.setsid()
    fcntl.ioctl(0, termios.TIOCSCTTY, 0)
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})   # nor blocked by the test process's state


@dataclass
class TerminalRun:
    process: subprocess.Popen
    master: int
    output: bytearray = field(default_factory=bytearray)
    pressed_at: int | None = None       # offset into output when Ctrl-C was pressed
    latency: float | None = None        # s from the press to the command's exit
    children: list = field(default_factory=list)   # pids below the command when pressed

    def text(self, start: int = 0) -> str:
        return self.output[start:].decode("utf-8", "replace")

    def wait_for(self, pattern: str, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and self.process.poll() is None:
            if re.search(pattern, self.text()):
                return True
            time.sleep(0.05)
        return bool(re.search(pattern, self.text()))

    def press_ctrl_c(self, timeout: float = 30.0, times: int = 1) -> None:
        """Press Ctrl-C (``times`` times, 50 ms apart); wait (up to ``timeout``) for the
        command to end."""
        self.children = descendants(self.process.pid)
        self.pressed_at = len(self.output)
        pressed = time.monotonic()
        for press in range(times):
            if press:
                time.sleep(0.05)
            os.write(self.master, b"\x03")
        try:
            self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            pass
        self.latency = time.monotonic() - pressed if self.process.returncode is not None else None

    def lines_after_press(self) -> list[str]:
        """What the terminal shows after the press, line by line: the echoed ^C dropped,
        a line overwritten after a carriage return counted as what is left of it."""
        time.sleep(0.2)   # the reader thread drains the last output
        text = ESCAPES.sub("", self.text(self.pressed_at or 0)).replace("^C", "")
        lines = [line.replace("\r\n", "").split("\r")[-1] for line in text.replace("\r\n", "\n").split("\n")]
        return [line.strip() for line in lines if line.strip()]

    def stop(self) -> None:
        if self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait(10)
        os.close(self.master)


def start_in_terminal(argv, env=None, cwd=None, columns: int = 120) -> TerminalRun:
    master, slave = os.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, columns, 0, 0))
    process = subprocess.Popen(argv, stdin=slave, stdout=slave, stderr=slave, env=env, cwd=cwd,
                               preexec_fn=_become_terminal_job, close_fds=True)
    os.close(slave)
    run = TerminalRun(process, master)
    threading.Thread(target=_drain, args=(run,), daemon=True).start()
    return run


def _drain(run: TerminalRun) -> None:
    while True:
        try:
            chunk = os.read(run.master, 65536)
        except OSError:          # EIO: every holder of the slave side has closed it
            return
        if not chunk:
            return
        run.output += chunk


def descendants(pid: int) -> list[int]:
    """The pids of every process below ``pid`` (psutil when installed, else /proc)."""
    try:
        import psutil   # optional: not a dependency of rotordrop
        try:
            return [p.pid for p in psutil.Process(pid).children(recursive=True)]
        except psutil.NoSuchProcess:
            return []
    except ImportError:
        pass
    parents = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as handle:
                    parents[int(entry)] = int(handle.read().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                pass
    found, frontier = [], [pid]
    while frontier:
        below = [child for child, parent in parents.items() if parent in frontier]
        found += below
        frontier = below
    return found


def alive(pids, grace: float = 3.0) -> list[int]:
    """Those of ``pids`` still running (zombies count as gone) after up to ``grace`` s."""
    deadline = time.monotonic() + grace
    while True:
        left = [pid for pid in pids if _running(pid)]
        if not left or time.monotonic() > deadline:
            return left
        time.sleep(0.1)


def _running(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as handle:
            return handle.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False
