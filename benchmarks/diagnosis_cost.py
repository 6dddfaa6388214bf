"""What a hold-out diagnosis costs: wall time, simulations, CPU seconds, and what one
simulation costs (issue 22's targets: D01 <= 60 s, D07 <= 120 s on this 2-core machine).

    python benchmarks/diagnosis_cost.py                 # D01 and D07
    python benchmarks/diagnosis_cost.py D01 --workers 2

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


def main(argv=None) -> int:
    from rotordrop.fitting.diagnose import diagnose
    from rotordrop.records import read_record
    from rotordrop.workers.pool import shutdown_pools
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("records", nargs="*", default=["D01", "D07"])
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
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
