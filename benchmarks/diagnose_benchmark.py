"""Time one diagnosis with 1 and with 2 worker processes.

    python benchmarks/diagnose_benchmark.py [--record PATH.toml] [--workers 1 2]

Default record: the shipped demo record (0.2 s, reference rig).  Also reports the cost
of starting the worker pool (spawn + importing the FMU host) and of one simulation.
"""
from __future__ import annotations

import argparse
import time


def main(argv=None) -> int:
    from rotordrop.analysis.compare import default_model
    from rotordrop.demo import demo_record_path
    from rotordrop.fitting.diagnose import diagnose
    from rotordrop.fitting.simulation_job import EvaluationJob, evaluation_job
    from rotordrop.records import read_record
    from rotordrop.workers.pool import shutdown_pools, simulation_pool
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--record", default=None)
    parser.add_argument("--workers", type=int, nargs="*", default=[2, 1])
    args = parser.parse_args(argv)
    record = read_record(args.record or demo_record_path())
    model = default_model(record)
    from rotordrop.chain.resolved import resolve
    case = resolve(record)
    started = time.perf_counter()
    pool = simulation_pool(2)
    pool.submit(sum, [1]).result()
    pool.submit(sum, [1]).result()
    print(f"pool of 2 spawned workers ready in {time.perf_counter() - started:.1f} s")
    started = time.perf_counter()
    pool.submit(evaluation_job, EvaluationJob(model, case, 0.005)).result()
    print(f"one simulation + residuals in a worker: {time.perf_counter() - started:.1f} s")
    started = time.perf_counter()
    list(f.result() for f in [pool.submit(evaluation_job, EvaluationJob(model.with_effect("windage", {"b_w": b}), case, 0.005))
                              for b in (1e-6, 2e-6, 3e-6, 4e-6)])
    print(f"four simulations on 2 workers: {time.perf_counter() - started:.1f} s")
    for workers in args.workers:
        started = time.perf_counter()
        d = diagnose(record, model, workers=workers)
        print(f"workers={workers}: diagnosis {time.perf_counter() - started:.0f} s, {d.simulations} simulations, "
              f"top {d.ranking[0].name} {d.ranking[0].parameters}, verdict {d.missing_effects} {d.recalibrate} "
              f"unexplained={d.unexplained}", flush=True)
    shutdown_pools()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
