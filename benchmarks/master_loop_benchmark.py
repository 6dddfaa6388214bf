"""The compiled master loop against the Python master, side by side in one run (issue 22):

* the whole process ``rotordrop simulate --no-noise`` of the default drop (median of N),
  with the compiled loop and with ``ROTORDROP_MASTER_LOOP=python``;
* the default drop in-process (``simulate(ModelSpec())``, FMUs built and cached before):
  median of N with each loop, and the time spent inside the FMUs' own FMI calls
  (``ROTORDROP_MASTER_LOOP_TIMING=1``) per component;
* ``rotordrop --help`` (median of N);
* the import share of the whole process (``python -c "import ..."`` of what simulate
  imports, median of N).

    python benchmarks/master_loop_benchmark.py [--repeat 5]

Run it on a quiet machine: print ``uptime`` with the figures.
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rotordrop.model_file import ModelSpec  # noqa: E402
from rotordrop.simulation import simulate  # noqa: E402

SIMULATE_IMPORTS = "import rotordrop.commands.simulate"


def median_wall(command: list[str], repeat: int, env: dict | None = None) -> float:
    times = []
    for _ in range(repeat):
        started = time.perf_counter()
        subprocess.run(command, cwd=ROOT, env=env, check=True, capture_output=True)
        times.append(time.perf_counter() - started)
    return statistics.median(times)


def environment(**changes) -> dict:
    env = {**os.environ, "PYTHONPATH": str(ROOT), **changes}
    return {k: v for k, v in env.items() if v is not None}


def in_process(repeat: int, loop: str) -> tuple[float, float, dict]:
    """(median wall s, median CPU s of this process, statistics): the CPU time is what a
    shared machine's load does not inflate (much)."""
    os.environ["ROTORDROP_MASTER_LOOP"] = loop
    try:
        simulate(ModelSpec())   # FMUs built and cached, the loop compiled
        times, cpu, result = [], [], None
        for _ in range(repeat):
            started, started_cpu = time.perf_counter(), time.process_time()
            result = simulate(ModelSpec())
            times.append(time.perf_counter() - started)
            cpu.append(time.process_time() - started_cpu)
        return statistics.median(times), statistics.median(cpu), result.statistics
    finally:
        os.environ.pop("ROTORDROP_MASTER_LOOP")


def fmu_share() -> dict:
    os.environ["ROTORDROP_MASTER_LOOP_TIMING"] = "1"
    try:
        started = time.perf_counter()
        stats = simulate(ModelSpec()).statistics
        return {"wall": time.perf_counter() - started, **stats["fmi_seconds"]}
    finally:
        os.environ.pop("ROTORDROP_MASTER_LOOP_TIMING")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    n = args.repeat
    compiled_s, compiled_cpu, compiled_stats = in_process(n, "compiled")
    python_s, python_cpu, python_stats = in_process(max(1, n // 2), "python")
    share = fmu_share()
    with tempfile.TemporaryDirectory() as tmp:
        simulate_command = [sys.executable, "-m", "rotordrop.cli", "simulate", "--no-noise", "--out", f"{tmp}/d.toml"]
        whole = median_wall(simulate_command, n, environment())
        whole_python = median_wall(simulate_command, max(1, n // 2), environment(ROTORDROP_MASTER_LOOP="python"))
    help_s = median_wall([sys.executable, "-m", "rotordrop.cli", "--help"], n, environment())
    bare_s = median_wall([sys.executable, "-c", "pass"], n, environment())
    imports_s = median_wall([sys.executable, "-c", SIMULATE_IMPORTS], n, environment())
    inside = sum(v for k, v in share.items() if k != "wall")
    print(f"default drop: {compiled_stats['accepted']} accepted steps, {compiled_stats['rejected']} rejected, "
          f"{compiled_stats['fmu_steps']} FMU steps (Python master: {python_stats['accepted']}, "
          f"{python_stats['rejected']}, {python_stats['fmu_steps']})")
    print(f"{'figure':<52}{'compiled loop':>15}{'Python master':>15}")
    print(f"{'rotordrop simulate --no-noise, whole process (s)':<52}{whole:>15.2f}{whole_python:>15.2f}")
    print(f"{'simulate(ModelSpec()) in-process (s)':<52}{compiled_s:>15.3f}{python_s:>15.3f}")
    print(f"{'  its CPU time (s)':<52}{compiled_cpu:>15.3f}{python_cpu:>15.3f}")
    print(f"{'  inside the FMUs own FMI calls (s)':<52}{inside:>15.3f}")
    for name, seconds in share.items():
        if name != "wall":
            print(f"{'    ' + name:<52}{seconds:>15.3f}")
    print(f"{'rotordrop --help (s)':<52}{help_s:>15.2f}")
    print(f"{'python -c pass (s)':<52}{bare_s:>15.2f}")
    label = f"python -c {SIMULATE_IMPORTS!r} (s)"
    print(f"{label:<52}{imports_s:>15.2f}")
    print(f"load: {os.getloadavg()[0]:.2f} (1 min), {os.cpu_count()} cores")
    return 0


if __name__ == "__main__":
    sys.exit(main())
