"""Native (C) against Python FMUs, side by side in one run (issue 11):

* the backup bearing's cost per communication step, on an open-loop replay of a journal
  falling into a whirling rub (1200 steps of 5-60 us, friction on): the fmi2DoStep call
  alone, and the host's whole set-inputs/step/get-outputs cycle through fmpy;
* the default drop's wall time all-Python, with native bearings and AMBs (Python rotor),
  and all-native, with D_val,a and the peak mount forces of each.

    python benchmarks/native_benchmark.py [--repeat N]
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))   # the tests' fixtures, run from anywhere

from fmus.native.build import build_native_fmus  # noqa: E402
from rotordrop.model_file import ModelSpec  # noqa: E402
from rotordrop.rig import load_rig  # noqa: E402
from rotordrop.simulation import simulate  # noqa: E402
from rotordrop.simulation.fmu_cache import ensure_fmus  # noqa: E402
from tests.native_fixtures import LoggedFmu  # noqa: E402
from tests.test_native_closed_loop import summary  # noqa: E402
from tests.test_native_fmus import BEARING_OUTPUTS, journal_sequence  # noqa: E402


def bearing_cost(path, repeat: int) -> dict:
    """Best of ``repeat`` replays: us per fmi2DoStep, and per set/step/get cycle."""
    steps, inputs = journal_sequence()
    rows = [{port: values[k] for port, values in inputs.items()} for k in range(len(steps))]
    best_step = best_cycle = float("inf")
    for attempt in range(repeat):
        fmu = LoggedFmu(path, f"bench_{attempt}", {"friction_coefficient": 0.15}, logging=False)
        refs = [fmu.refs[n] for n in BEARING_OUTPUTS]
        in_step = 0.0
        started = time.perf_counter()
        for k, h in enumerate(steps):
            fmu.set(rows[k])
            before = time.perf_counter()
            fmu.step(h)
            in_step += time.perf_counter() - before
            fmu.fmu.getReal(refs)
        cycle = time.perf_counter() - started
        fmu.close()
        best_step, best_cycle = min(best_step, in_step), min(best_cycle, cycle)
    return {"step_us": 1e6 * best_step / len(steps), "cycle_us": 1e6 * best_cycle / len(steps)}


def drop_time(fmu_paths, repeat: int):
    best, result = float("inf"), None
    for _ in range(repeat):
        started = time.perf_counter()
        result = simulate(ModelSpec(), fmu_paths=fmu_paths)
        best = min(best, time.perf_counter() - started)
    return best, result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs of each measurement; the best is shown")
    args = parser.parse_args()
    python = ensure_fmus()
    with tempfile.TemporaryDirectory(prefix="rotordrop_native_bench_") as tmp:
        native = build_native_fmus(tmp)
        mixed = {**native, "rotor": python["rotor"]}
        costs = {label: bearing_cost(paths["backup_bearing"], args.repeat)
                 for label, paths in (("python", python), ("native", native))}
        print("backup bearing, open-loop rub replay (1200 steps, friction 0.15), best of", args.repeat)
        print(f"{'':10} {'fmi2DoStep (us)':>16} {'set+step+get (us)':>18}")
        for label, cost in costs.items():
            print(f"{label:10} {cost['step_us']:16.1f} {cost['cycle_us']:18.1f}")
        print(f"{'ratio':10} {costs['python']['step_us'] / costs['native']['step_us']:15.1f}x "
              f"{costs['python']['cycle_us'] / costs['native']['cycle_us']:17.1f}x")
        rig = load_rig("reference")
        times = {label: drop_time(paths, args.repeat)
                 for label, paths in (("all-Python", python), ("mixed", mixed), ("all-native", native))}
        print("\ndefault drop (0.45 s, adaptive master), wall time, best of", args.repeat)
        for label, (wall, result) in times.items():
            figures = summary(result, rig)
            print(f"{label:12} {wall:6.2f} s  " + "  ".join(f"{k} {v:.6g}" for k, v in figures.items())
                  + f"  ({result.statistics.get('accepted', '?')} steps)")
        for label in ("mixed", "all-native"):
            print(f"{'ratio ' + label:18} {times['all-Python'][0] / times[label][0]:6.2f}x (all-Python / {label})")
        print(f"{'ratio rotor':18} {times['mixed'][0] / times['all-native'][0]:6.2f}x (mixed / all-native)")


if __name__ == "__main__":
    main()
