"""Co-simulation benchmark: accuracy and wall time of every master against the
monolithic reference, the coupling table, and libcosim on the same FMUs.  Run on
purpose (minutes), not in the test suite:

    python benchmarks/cosim_benchmark.py [--quick] [--no-libcosim] [--json OUT.json]

Everything is measured in this one run, side by side, on this machine.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))   # this tree's package, not whichever is installed (a snapshot measures itself)

from rotordrop.analysis.severity import severity_indicators  # noqa: E402
from rotordrop.model_file import ModelSpec  # noqa: E402
from rotordrop.rig import Scenario, load_rig  # noqa: E402
from rotordrop.simulation import DropAssembly, simulate  # noqa: E402
from rotordrop.simulation.assembly import drop_system  # noqa: E402
from rotordrop.simulation.fmu_cache import ensure_fmus  # noqa: E402
from rotordrop.chain.instruments import Instruments, TrueMotion, measure  # noqa: E402
from rotordrop.simulation.monolithic import MonolithicOptions, simulate_monolithic  # noqa: E402

CLEARANCE = 0.25e-3
EARLY = 0.030   # s after t_fail: the window of sample-by-sample agreement


def deviation(result_positions, reference, t, t_fail) -> float:
    window = (t >= t_fail) & (t <= t_fail + EARLY)
    return max(np.max(np.abs(result_positions[p][i][window] - reference.positions[p][i][window]))
               for p in "AB" for i in (0, 1))


def path_indicators(t, positions, speed, scenario, rig) -> dict:
    record = measure(TrueMotion(t, positions, speed, np.zeros_like(t)),
                     Instruments("reference", scenario.speed0, scenario.t_fail, 1.0 / (t[1] - t[0])))
    s = severity_indicators(record, rig, denoise=False)
    return {p: s["planes"][p]["D_val_a"] for p in "AB"}


def coupling_table(fmu_paths, quick: bool) -> list[dict]:
    """Worst journal error over the first 30 ms after failure for each way of coupling
    the bearing and the rotor, per fixed communication step (issue 3's table)."""
    scenario = Scenario(1047.2, 0.005, 0.005 + EARLY)
    reference = simulate_monolithic(scenario=scenario, options=MonolithicOptions(rtol=1e-10))
    rows = []
    steps = (5e-6, 1e-5, 2e-5, 5e-5) if quick else (1e-6, 5e-6, 1e-5, 2e-5, 5e-5)
    variants = (("zero-order hold of the contact force (Jacobi)", "instantaneous", "jacobi"),
                ("step-mean force, journal extrapolated linearly (GS)", "linear", "gauss-seidel"),
                ("step-mean force, journal predicted with its acceleration (GS)", "quadratic", "gauss-seidel"),
                ("step-mean force, prediction + effective mass (GS, default)", "predictive", "gauss-seidel"))
    for label, coupling, master in variants:
        row = {"coupling": label}
        for h in steps:
            if h < 5e-6 and coupling not in ("instantaneous", "linear"):
                continue
            result = simulate(scenario=scenario, master=master, step_size=h, fmu_paths=fmu_paths,
                              assembly=DropAssembly(coupling=coupling))
            row[f"{h * 1e6:g} us"] = 100 * deviation(result.positions, reference, result.t, scenario.t_fail) / CLEARANCE
        rows.append(row)
        print("  ", row, flush=True)
    return rows


def master_table(fmu_paths, quick: bool) -> tuple[list[dict], object]:
    rig = load_rig()
    scenario = Scenario.of_rig(rig)
    started = time.perf_counter()
    reference = simulate_monolithic(scenario=scenario, options=MonolithicOptions(rtol=1e-10))
    reference_wall = time.perf_counter() - started
    ref_paths = path_indicators(reference.t, reference.positions, reference.speed, scenario, rig)
    rows = [{"master": "monolithic LSODA rtol 1e-10 (reference)", "wall_s": reference_wall,
             "dev_30ms_pct": 0.0, "Dval_A_pct": 0.0, "Dval_B_pct": 0.0}]
    started = time.perf_counter()
    loose = simulate_monolithic(scenario=scenario, options=MonolithicOptions(rtol=1e-8))
    rows.append(_row("monolithic LSODA rtol 1e-8", time.perf_counter() - started, loose, reference, ref_paths,
                     scenario, rig))
    runs = [("adaptive, tolerance 1e-7 m (default)", {}),
            ("adaptive, tolerance 2.5e-8 m", {"tolerance": 2.5e-8}),
            ("gauss-seidel, h = 40 us", {"master": "gauss-seidel", "step_size": 4e-5}),
            ("gauss-seidel, h = 20 us", {"master": "gauss-seidel", "step_size": 2e-5})]
    if not quick:
        runs.append(("jacobi, h = 10 us", {"master": "jacobi", "step_size": 1e-5}))
    for label, options in runs:
        result = simulate(scenario=scenario, fmu_paths=fmu_paths, **options)
        row = _row(label, result.wall_time, result, reference, ref_paths, scenario, rig)
        row.update({k: result.statistics[k] for k in ("accepted", "rejected")})
        rows.append(row)
        print("  ", row, flush=True)
    return rows, reference


def _row(label, wall, result, reference, ref_paths, scenario, rig) -> dict:
    paths = path_indicators(result.t, result.positions, result.speed, scenario, rig)
    return {"master": label, "wall_s": wall,
            "dev_30ms_pct": 100 * deviation(result.positions, reference, result.t, scenario.t_fail) / CLEARANCE,
            "Dval_A_pct": 100 * (paths["A"] / ref_paths["A"] - 1), "Dval_B_pct": 100 * (paths["B"] / ref_paths["B"] - 1)}


LIBCOSIM_RUNNER = r"""
import sys, time, json
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimLogging import log_output_level, CosimLogLevel
log_output_level(CosimLogLevel.ERROR)
path, step_ns, t_end, out = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
started = time.perf_counter()
execution = CosimExecution.from_ssp_file(path, step_size=step_ns)
observer = CosimObserver.create_time_series(buffer_size=int(t_end * 1e9 / step_ns) + 10)
execution.add_observer(observer)
rotor = execution.slave_index_from_instance_name("rotor")
refs = {v.name.decode(): v.reference for v in execution.slave_variables(rotor)}
names = ["sensor_A.x", "sensor_A.y", "sensor_B.x", "sensor_B.y"]
for n in names:
    observer.start_time_series(rotor, refs[n], CosimVariableType.REAL)
n_steps = int(round(t_end * 1e9 / step_ns))
ok = execution.step(n_steps)
wall = time.perf_counter() - started
series = {}
for n in names:
    times, steps, values = observer.time_series_real_samples(rotor, refs[n], from_step=0, sample_count=n_steps + 2)
    series[n] = values
series["t"] = [t * 1e-9 for t in times]
json.dump({"ok": bool(ok), "wall": wall, "series": series}, open(out, "w"))
"""


def libcosim_run(fmu_paths, step: float, scenario: Scenario, folder: Path) -> dict:
    from orchestrator.ssp import write_ssp
    ssp = write_ssp(drop_system(ModelSpec(), fmu_paths, scenario), folder / f"drop_{step:g}.ssp", step_size=step)
    runner = folder / "libcosim_runner.py"
    runner.write_text(LIBCOSIM_RUNNER)
    out = folder / f"libcosim_{step:g}.json"
    started = time.perf_counter()
    subprocess.run([sys.executable, str(runner), str(ssp), str(int(round(step * 1e9))), str(scenario.t_end), str(out)],
                   check=True, cwd=folder, timeout=3600)
    data = json.loads(out.read_text())
    data["process_wall"] = time.perf_counter() - started
    return data


def libcosim_table(fmu_paths, reference, default_dev_pct: float, quick: bool) -> list[dict]:
    """libcosim (fixed step) on the same FMUs and SSP: the step that reaches the default
    master's accuracy, and its wall time."""
    scenario = Scenario.of_rig(load_rig())
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for step in ((1e-5, 5e-6) if quick else (1e-5, 5e-6, 2.5e-6)):
            data = libcosim_run(fmu_paths, step, scenario, Path(tmp))
            s = data["series"]
            t = np.array(s["t"])
            positions = {p: (np.interp(reference.t, t, s[f"sensor_{p}.x"]), np.interp(reference.t, t, s[f"sensor_{p}.y"]))
                         for p in "AB"}
            dev = 100 * deviation(positions, reference, reference.t, scenario.t_fail) / CLEARANCE
            rows.append({"libcosim step": f"{step * 1e6:g} us", "wall_s": data["wall"], "dev_30ms_pct": dev})
            print("  ", rows[-1], flush=True)
            if dev <= default_dev_pct:
                break
    return rows


def markdown(rows: list[dict]) -> str:
    keys = list(dict.fromkeys(k for r in rows for k in r))
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for r in rows:
        lines.append("| " + " | ".join(_fmt(r.get(k, "")) for k in keys) + " |")
    return "\n".join(lines)


def _fmt(value) -> str:
    return f"{value:.3g}" if isinstance(value, float) else str(value)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer runs")
    parser.add_argument("--no-libcosim", action="store_true")
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    fmu_paths = ensure_fmus()
    print(f"machine: {os.cpu_count()} cores; FMUs: {fmu_paths['rotor'].parent}")
    print("\n== masters on the default drop (0.45 s record) vs the monolithic reference ==")
    masters, reference = master_table(fmu_paths, args.quick)
    print(markdown(masters))
    print("\n== coupling: worst journal error over 30 ms after t_fail, % of clearance ==")
    couplings = coupling_table(fmu_paths, args.quick)
    print(markdown(couplings))
    results = {"masters": masters, "couplings": couplings}
    if not args.no_libcosim:
        print("\n== libcosim, fixed step, same FMUs and SSP ==")
        default = next(r for r in masters if "default" in r["master"])
        cosim = libcosim_table(fmu_paths, reference, default["dev_30ms_pct"], args.quick)
        print(markdown(cosim))
        best = cosim[-1]
        print(f"\nlibcosim at {best['libcosim step']}: {best['wall_s']:.1f} s, dev {best['dev_30ms_pct']:.3g} %; "
              f"default master: {default['wall_s']:.2f} s, dev {default['dev_30ms_pct']:.3g} % "
              f"-> speed ratio {best['wall_s'] / default['wall_s']:.1f}x")
        results["libcosim"] = cosim
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2, default=float))


if __name__ == "__main__":
    main()
