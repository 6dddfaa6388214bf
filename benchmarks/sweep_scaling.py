"""Batch-path scaling: runs per second with 1 and 2 dask workers on this machine, and the
per-run overhead of the batch path against a direct call.  Run on purpose:

    python benchmarks/sweep_scaling.py [--runs 8] [--t-end 0.08]
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))   # this tree's package, not whichever is installed (a snapshot measures itself)

from rotordrop.batch.sweep import ResultStore, read_sweep, run_job, run_sweep  # noqa: E402
from rotordrop.simulation.fmu_cache import ensure_fmus  # noqa: E402
from rotordrop.workers.cluster import cluster  # noqa: E402


def sweep_file(folder: Path, runs: int, t_end: float) -> Path:
    speeds = ", ".join(f"{600.0 + 50.0 * k:.1f}" for k in range(runs))
    path = folder / "scaling.toml"
    path.write_text(f'format = "rotordrop-sweep/1"\nt_end = {t_end}\n[grid]\nspeed0 = [{speeds}]\n')
    return path


def timed_sweep(path: Path, store: Path, workers: int) -> float:
    spec = read_sweep(path)
    with cluster(workers=workers) as client:
        client.submit(ensure_fmus).result()   # workers import and load once, outside the timing
        started = time.perf_counter()
        counts = run_sweep(spec, ResultStore(store), client, progress=False)
        elapsed = time.perf_counter() - started
    assert counts["ok"] == len(spec.runs), counts
    return elapsed


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=8)
    parser.add_argument("--t-end", type=float, default=0.08)
    args = parser.parse_args(argv)
    ensure_fmus()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        path = sweep_file(folder, args.runs, args.t_end)
        spec = read_sweep(path)
        run_job(spec, spec.runs[0])                         # warm this process
        started = time.perf_counter()
        for run in spec.runs[:3]:
            run_job(spec, run)
        direct = (time.perf_counter() - started) / 3
        one = timed_sweep(path, folder / "store1", 1)
        two = timed_sweep(path, folder / "store2", 2)
    print(f"{args.runs} runs of a {args.t_end:g} s drop")
    print("| path | runs/s | s/run |\n|---|---|---|")
    print(f"| direct call, this process | {1 / direct:.3f} | {direct:.3f} |")
    print(f"| dask, 1 worker | {args.runs / one:.3f} | {one / args.runs:.3f} |")
    print(f"| dask, 2 workers | {args.runs / two:.3f} | {two / args.runs:.3f} |")
    print(f"speed-up with 2 workers: {one / two:.2f}x; batch-path overhead per run: "
          f"{one / args.runs - direct:+.3f} s ({100 * (one / args.runs / direct - 1):+.0f} %)")


if __name__ == "__main__":
    main()
