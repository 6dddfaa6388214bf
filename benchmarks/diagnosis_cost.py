"""What a hold-out diagnosis costs: wall time, simulations, CPU seconds, and what one
simulation costs (issue 22's targets: D01 <= 60 s, D07 <= 120 s on this 2-core machine).

    python benchmarks/diagnosis_cost.py                 # D01 and D07
    python benchmarks/diagnosis_cost.py D01 --workers 2
    python benchmarks/diagnosis_cost.py D01 --against DIR

``--against DIR`` (a checkout of the code before a change, e.g. ``git archive main | tar
-x -C DIR``) runs the whole process ``rotordrop diagnose RECORD --json`` with this tree and
with DIR, one after the other (``nice -n 10``), and prints their wall and CPU seconds (all
processes), the load, one evaluation's split in each, and whether the two JSONs are the
same but for ``wall_time`` (issue 33).

The machine is shared, so the wall time alone says little: the CPU seconds of the whole
diagnosis (this process and its worker processes, ``resource.getrusage``) are printed
with it, and the load average before and after.  One simulation's cost is measured
in-process: an evaluation job of the record's baseline model (co-simulation at the
diagnosis's step bound, then the residuals), split into its two parts.
"""
from __future__ import annotations

import argparse
import os
import resource
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")   # as in the workers (workers.pool)
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
DATA = ROOT / "rotordrop" / "data" / "independent"


def cpu_seconds() -> float:
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def one_simulation(record) -> dict:
    """CPU seconds of one evaluation job of the baseline model (median of 3): the
    co-simulation and the residuals."""
    from rotordrop.analysis.compare import default_model
    from rotordrop.chain.resolved import resolve
    from rotordrop.analysis.severity import DEFAULT_WINDOW
    from rotordrop.fitting.evaluator import EVALUATION_MAX_STEP, residual_function
    from rotordrop.simulation import result_to_record, scenario_for, simulate
    model = default_model(record)
    case = resolve(record)
    model, chain = case.bind(model), case.chain
    scenario = scenario_for(model, record.speed0, record.t_fail, record.t_end)
    residual = residual_function(case, DEFAULT_WINDOW)
    runs = []
    for _ in range(4):   # the first builds and loads: not counted
        started = time.process_time()
        result = simulate(model, scenario, rate=record.rate, max_step=EVALUATION_MAX_STEP)
        middle = time.process_time()
        residual(result_to_record(result, noise=False, name="model", chain=chain))
        runs.append((middle - started, time.process_time() - middle, result.statistics.get("accepted")))
    simulation, residuals, steps = sorted(runs[1:])[1]
    return {"simulation_cpu_s": simulation, "residuals_cpu_s": residuals, "accepted_steps": steps}


ONE_EVALUATION = """
import json, sys
sys.path.insert(0, {benchmarks!r})
from diagnosis_cost import one_simulation
from rotordrop.records import read_record
print(json.dumps(one_simulation(read_record({record!r}))))
"""


def whole_diagnosis(tree: Path, record: Path, out: Path) -> tuple[float, float, float, float]:
    """(wall s, CPU s of all its processes, load before, after) of ``rotordrop diagnose``
    of ``record`` with the code of ``tree``, its JSON written to ``out``."""
    import subprocess
    env = {**os.environ, "PYTHONPATH": str(tree)}
    before, load = resource.getrusage(resource.RUSAGE_CHILDREN), os.getloadavg()[0]
    started = time.perf_counter()
    subprocess.run(["nice", "-n", "10", sys.executable, "-m", "rotordrop.cli", "diagnose", str(record), "--json",
                    str(out)], cwd=tree, env=env, check=True, capture_output=True)
    wall = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    return wall, cpu, load, os.getloadavg()[0]


def against(names: list[str], other: Path) -> int:
    """This tree and ``other``, record by record (the module's docstring, ``--against``)."""
    import json
    import subprocess
    import tempfile
    trees = {"this tree": ROOT, str(other): other.resolve()}
    same_everywhere = True
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            record = DATA / f"{name}.toml"
            outputs = {}
            print(f"| {name} | wall s | CPU s (all processes) | load before / after | one evaluation: "
                  "co-simulation + residuals, CPU s |")
            print("|---|---|---|---|---|")
            for k, (label, tree) in enumerate(trees.items()):
                split = json.loads(subprocess.run(
                    [sys.executable, "-c", ONE_EVALUATION.format(benchmarks=str(tree / "benchmarks"),
                                                                 record=str(record))],
                    cwd=tree, env={**os.environ, "PYTHONPATH": str(tree)}, check=True, capture_output=True,
                    text=True).stdout.splitlines()[-1])
                outputs[label] = Path(tmp) / f"{name}_{k}.json"
                wall, cpu, before, after = whole_diagnosis(tree, record, outputs[label])
                print(f"| {label} | {wall:.1f} | {cpu:.1f} | {before:.1f} / {after:.1f} | "
                      f"{split['simulation_cpu_s']:.3f} + {split['residuals_cpu_s']:.3f} |", flush=True)
            results = [json.loads(path.read_text()) for path in outputs.values()]
            for result in results:
                result.pop("wall_time", None)
            same = results[0] == results[1]
            same_everywhere &= same
            print(f"{name}: the two JSONs {'are the same' if same else 'DIFFER'} (but for wall_time); simulations "
                  f"{' and '.join(str(result.get('simulations')) for result in results)}\n")
    return 0 if same_everywhere else 1


def main(argv=None) -> int:
    from rotordrop.fitting.diagnose import diagnose
    from rotordrop.records import read_record
    from rotordrop.workers.pool import shutdown_pools
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("records", nargs="*", default=["D01", "D07"])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--against", type=Path, default=None, metavar="DIR",
                        help="a checkout of the code before: whole-process diagnoses side by side")
    args = parser.parse_args(argv)
    if args.against:
        return against(args.records, args.against)
    print("| record | wall s | simulations | CPU s (all processes) | CPU s / simulation | one simulation: "
          "co-simulation + residuals, CPU s | load before / after | verdict |")
    print("|---|---|---|---|---|---|---|---|")
    for name in args.records:
        record = read_record(DATA / f"{name}.toml")
        single = one_simulation(record)
        load_before = os.getloadavg()[0]
        cpu, started = cpu_seconds(), time.perf_counter()
        result = diagnose(record, workers=args.workers)
        wall = time.perf_counter() - started
        shutdown_pools()   # the workers' CPU counts once they are reaped
        cpu = cpu_seconds() - cpu
        verdict = f"missing {result.missing_effects}, recalibrate {result.recalibrate}" + \
            (" (unexplained)" if result.unexplained else "")
        print(f"| {name} | {wall:.0f} | {result.simulations} | {cpu:.0f} | {cpu / result.simulations:.2f} | "
              f"{single['simulation_cpu_s']:.3f} + {single['residuals_cpu_s']:.3f} "
              f"({single['accepted_steps']} steps) | {load_before:.1f} / {os.getloadavg()[0]:.1f} | {verdict} |",
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
