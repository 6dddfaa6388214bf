"""The compiled master loop against the Python master, side by side in one run (issue 22):

* the whole process ``rotordrop simulate --no-noise`` of the default drop (median of N),
  with the compiled loop and with ``ROTORDROP_MASTER_LOOP=python``;
* the default drop in-process (``simulate(ModelSpec())``, FMUs built and cached before):
  median of N with each loop, and the time spent inside the FMUs' own FMI calls
  (``ROTORDROP_MASTER_LOOP_TIMING=1``) per component;
* ``rotordrop --help`` (median of N);
* the import share of the whole process (``python -c "import ..."`` of what simulate
  imports, median of N);
* the default drop in-process through the compiled loop with the native FMUs as FMI 2.0
  and as FMI 3.0 (with early return, the default, and without), the runs interleaved
  (median of N each, wall and CPU), with their step counts and how far the trajectories
  are apart (issue 33; ``--fmi-only`` prints this table alone).

    python benchmarks/master_loop_benchmark.py [--repeat 5] [--fmi-only]
    python benchmarks/master_loop_benchmark.py --against DIR [--repeat 9]

``--against DIR`` (a checkout of the code before a change, e.g. ``git archive main | tar
-x -C DIR``) prints this tree and DIR side by side, their runs interleaved: the whole
process ``rotordrop simulate --no-noise`` (median wall and CPU), its imports as
``python -X importtime`` times them (median of the total and of the biggest top-level
modules: which ones a change stopped loading), the default drop in-process (median wall
and CPU, in a fresh interpreter per tree), and whether the two trees' records (CSV and
TOML, written under the same name) are byte-identical (issue 33).

Run it on a quiet machine: print ``uptime`` with the figures.  The child processes run
with Python's bytecode caches on (``environment``), as on a user's machine.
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
    """The child processes' environment: this one's, with the bytecode caches on.  A user's
    Python writes and reads ``__pycache__`` (pip compiles an install's modules), so a
    shell that sets PYTHONDONTWRITEBYTECODE (this machine's does) would time compiling
    every module of the package from source on every run (~0.15 s CPU), which no user
    pays; the first of the N runs writes the caches, the median is of warm ones."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "PYTHONDONTWRITEBYTECODE": None, **changes}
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


FMI_RUNS = (("FMI 2.0 native", 2, {}), ("FMI 3.0 native, early return", 3, {}),
            ("FMI 3.0 native, no early return", 3, {"early_return": False}))


def fmi_versions(repeat: int) -> list[tuple[str, float, float, dict, float]]:
    """The default drop through the compiled loop with each FMI_RUNS row's FMUs, the rows'
    runs interleaved so that a changing load weighs on all alike: (label, median wall s,
    median CPU s, statistics, largest |difference| of the rotor's sensor A x from the FMI
    2.0 run's, m, on the same steps, else NaN)."""
    from fmus.native.build import build_native_fmus
    with tempfile.TemporaryDirectory() as tmp:
        paths = {version: build_native_fmus(Path(tmp) / f"fmi{version}", fmi_version=version) for version in (2, 3)}
        runs = [lambda version=version, options=options: simulate(ModelSpec(), fmu_paths=paths[version],
                                                                  compiled=True, **options)
                for _, version, options in FMI_RUNS]
        results = [run() for run in runs]   # the loop compiled, the FMUs loaded once
        wall, cpu = [[] for _ in runs], [[] for _ in runs]
        for _ in range(repeat):
            for k, run in enumerate(runs):
                started, started_cpu = time.perf_counter(), time.process_time()
                results[k] = run()
                wall[k].append(time.perf_counter() - started)
                cpu[k].append(time.process_time() - started_cpu)
    reference = results[0]
    key = ("rotor", "sensor_A.x")

    def apart(result) -> float:
        if not (len(result.step_times) == len(reference.step_times)
                and (result.step_times == reference.step_times).all()):
            return float("nan")
        return float(abs(result.step_values[key] - reference.step_values[key]).max())
    reference_d_val = d_val_a(reference)
    return [(label, statistics.median(w), statistics.median(c), r.statistics, apart(r),
             d_val_a(r) / reference_d_val - 1.0)
            for (label, _, _), w, c, r in zip(FMI_RUNS, wall, cpu, results)]


def d_val_a(result) -> float:
    """D_val,a of plane A of a default drop (m of path, noise-free)."""
    from rotordrop.analysis.severity import severity_indicators
    from rotordrop.rig import load_rig
    from rotordrop.simulation import result_to_record
    planes = severity_indicators(result_to_record(result), load_rig("reference"), denoise=False)["planes"]
    return planes["A"]["D_val_a"]


def whole_process_fmi(repeat: int) -> dict[int, float]:
    """{FMI version: median wall s of ``rotordrop simulate --system drop.ssp --no-noise``}
    on the SSP ``rotordrop build-fmus --native --fmi N`` writes (the default drop), the
    two versions' runs interleaved."""
    with tempfile.TemporaryDirectory() as tmp:
        commands = {}
        for version in (2, 3):
            folder = Path(tmp) / f"fmi{version}"
            subprocess.run([sys.executable, "-m", "rotordrop.cli", "build-fmus", "--native", "--fmi", str(version),
                            "--out", str(folder)], cwd=ROOT, env=environment(), check=True, capture_output=True)
            commands[version] = [sys.executable, "-m", "rotordrop.cli", "simulate", "--system",
                                 str(folder / "drop.ssp"), "--no-noise", "--out", str(folder / "d.toml")]
        times = {version: [] for version in commands}
        for _ in range(repeat):
            for version, command in commands.items():
                times[version].append(median_wall(command, 1, environment()))
    return {version: statistics.median(t) for version, t in times.items()}


def print_fmi_versions(rows) -> None:
    print(f"{'default drop, compiled loop':<34}{'wall s':>8}{'CPU s':>8}{'accepted':>10}{'rejected':>10}"
          f"{'(onsets)':>10}{'early ret.':>11}{'FMU steps':>11}{'|dx_A| m':>11}{'D_val,a A':>11}")
    for label, wall, cpu, stats, apart, d_val in rows:
        print(f"{label:<34}{wall:>8.3f}{cpu:>8.3f}{stats['accepted']:>10}{stats['rejected']:>10}"
              f"{stats['rejected_at_onset']:>10}{stats['early_returns']:>11}{stats['fmu_steps']:>11}"
              f"{apart:>11.2g}{d_val:>+11.2e}")
    print("(|dx_A|: the largest difference of the rotor's sensor A x from the FMI 2.0 run's on the same "
          "steps, nan: other steps; D_val,a A: relative to the FMI 2.0 run's)")


def print_whole_process_fmi(seconds: dict[int, float]) -> None:
    print(f"{'rotordrop simulate --system drop.ssp --no-noise, whole process (s)':<70}"
          f"FMI 2.0 {seconds[2]:.2f}   FMI 3.0 {seconds[3]:.2f}")


IN_PROCESS = """
import statistics, sys, time
from rotordrop.model_file import ModelSpec
from rotordrop.simulation import simulate
simulate(ModelSpec())
wall, cpu = [], []
for _ in range({repeat}):
    started, started_cpu = time.perf_counter(), time.process_time()
    simulate(ModelSpec())
    wall.append(time.perf_counter() - started)
    cpu.append(time.process_time() - started_cpu)
print(statistics.median(wall), statistics.median(cpu))
"""


def whole_process_cpu(command: list[str], env: dict, cwd: Path) -> tuple[float, float]:
    """(wall s, CPU s of the child) of one run of ``command``."""
    import resource
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    subprocess.run(command, cwd=cwd, env=env, check=True, capture_output=True)
    wall = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime


def import_times(stderr: str) -> tuple[dict[str, float], dict[str, float]]:
    """A ``python -X importtime`` run's report as ({top-level module: cumulative s}, with
    their sum as "(total)"; {every module: its own s}): a module's cumulative time counts
    what it imported while it loaded, its own time does not."""
    top, own = {}, {}
    for line in stderr.splitlines():
        if line.startswith("import time:") and "self [us]" not in line:
            itself, cumulative, name = line[len("import time:"):].split("|")
            own[name.strip()] = int(itself) * 1e-6
            if not name.startswith("  "):   # top level: imported by the command, not by another module
                top[name.strip()] = top.get(name.strip(), 0.0) + int(cumulative) * 1e-6
    return {"(total)": sum(top.values()), **top}, own


def against(other: Path, repeat: int) -> int:
    """This tree and ``other`` side by side (the module's docstring, ``--against``)."""
    trees = {"this tree": ROOT, f"{other}": other.resolve()}
    load_before = os.getloadavg()[0]
    whole = {name: [] for name in trees}
    imports = {name: [] for name in trees}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeat):
            for k, (name, tree) in enumerate(trees.items()):
                out = Path(tmp) / f"tree{k}" / "drop.toml"   # one name: the TOML names its CSV
                out.parent.mkdir(exist_ok=True)
                command = [sys.executable, "-m", "rotordrop.cli", "simulate", "--no-noise", "--out", str(out)]
                env = {**environment(), "PYTHONPATH": str(tree)}
                whole[name].append(whole_process_cpu(command, env, tree))
                timed = subprocess.run([sys.executable, "-X", "importtime", *command[1:]], cwd=tree, env=env,
                                       check=True, capture_output=True, text=True)
                imports[name].append(import_times(timed.stderr))
        same = all((Path(tmp) / "tree0" / f"drop{suffix}").read_bytes()
                   == (Path(tmp) / "tree1" / f"drop{suffix}").read_bytes() for suffix in (".csv", ".toml"))
    inside = {name: [] for name in trees}
    for _ in range(3):
        for name, tree in trees.items():
            done = subprocess.run([sys.executable, "-c", IN_PROCESS.format(repeat=repeat)], cwd=tree, check=True,
                                  env={**environment(), "PYTHONPATH": str(tree)}, capture_output=True, text=True)
            inside[name].append(tuple(float(v) for v in done.stdout.split()))
    print(f"{'default drop':<48}" + "".join(f"{name[-24:]:>26}" for name in trees))
    rows = (("rotordrop simulate --no-noise, whole process: wall s", whole, 0),
            ("  its CPU s", whole, 1), ("simulate(ModelSpec()) in-process: wall s", inside, 0), ("  its CPU s", inside, 1))
    for label, figures, column in rows:
        print(f"{label:<48}" + "".join(f"{statistics.median(v[column] for v in figures[name]):>26.3f}"
                                       for name in trees))
    print_import_times(imports)
    print(f"records' CSV and TOML byte-identical: {same}")
    print(f"load: {load_before:.2f} before, {os.getloadavg()[0]:.2f} after (1 min), {os.cpu_count()} cores; "
          f"whole process and -X importtime: median of {repeat} runs each, interleaved; in-process: median of "
          f"3 interpreters' medians of {repeat}")
    return 0 if same else 1


def print_import_times(imports: dict[str, list[tuple[dict, dict]]], shown: int = 12) -> None:
    """The median import times (ms) of the total and of the biggest top-level modules of
    either tree (cumulative), and the own times of the modules one tree loads and the
    other does not, the biggest first, with their sum (0: not imported)."""
    def median(name, module, part):
        return statistics.median(run[part].get(module, 0.0) for run in imports[name]) * 1e3

    def biggest(modules, part):
        return sorted(modules, key=lambda module: -max(median(name, module, part) for name in imports))
    top = biggest({module for runs in imports.values() for run in runs for module in run[0]}, 0)
    loaded = [{module for run in runs for module in run[1]} for runs in imports.values()]
    apart = biggest(set.union(*loaded) - set.intersection(*loaded), 1)
    print(f"{'rotordrop simulate --no-noise, -X importtime ms':<48}" + "".join(f"{name[-24:]:>26}" for name in imports))
    for module in top[:shown]:
        print(f"{'  ' + module:<48}" + "".join(f"{median(name, module, 0):>26.1f}" for name in imports))
    print(f"  loaded by one tree only ({len(apart)} modules), own time:")
    for module in apart[:shown]:
        print(f"{'    ' + module:<48}" + "".join(f"{median(name, module, 1):>26.1f}" for name in imports))
    print(f"{'    (sum)':<48}" + "".join(f"{sum(median(name, module, 1) for module in apart):>26.1f}"
                                         for name in imports))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--fmi-only", action="store_true", help="only the FMI 2.0 against FMI 3.0 table")
    parser.add_argument("--against", type=Path, default=None, metavar="DIR",
                        help="a checkout of the code before: both side by side (whole process, in-process)")
    args = parser.parse_args(argv)
    n = args.repeat
    if args.against:
        return against(args.against, n)
    if args.fmi_only:
        print(f"load: {os.getloadavg()[0]:.2f} (1 min) before")
        print_fmi_versions(fmi_versions(n))
        print_whole_process_fmi(whole_process_fmi(n))
        print(f"load: {os.getloadavg()[0]:.2f} (1 min), {os.cpu_count()} cores")
        return 0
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
    print_fmi_versions(fmi_versions(n))
    print_whole_process_fmi(whole_process_fmi(n))
    print(f"load: {os.getloadavg()[0]:.2f} (1 min), {os.cpu_count()} cores")
    return 0


if __name__ == "__main__":
    sys.exit(main())
