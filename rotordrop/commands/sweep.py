"""rotordrop sweep SWEEP.toml --store DIR: many drops on dask, resumable."""
from __future__ import annotations

from ..batch.sweep import ResultStore, read_sweep, run_sweep
from ..workers.cluster import cluster


def add_parser(sub):
    p = sub.add_parser("sweep", help="run many drops (grid / Monte Carlo) on dask into a resumable store")
    p.add_argument("sweep", help="sweep TOML (see docs/sweeps.md)")
    p.add_argument("--store", required=True, help="result store folder (re-runs resume it)")
    p.add_argument("--scheduler", default=None, help="address of an existing dask scheduler (default: a local cluster)")
    p.add_argument("--workers", type=int, default=None, help="local cluster workers (default: one per core, at most 2)")
    p.add_argument("--retries", type=int, default=2, help="retries of a run whose worker died")
    p.set_defaults(run=run)


def run(args) -> int:
    spec = read_sweep(args.sweep)
    store = ResultStore(args.store)
    store.check(spec)   # a store of other settings is refused before a cluster is started
    with cluster(args.scheduler, args.workers) as client:
        try:
            counts = run_sweep(spec, store, client, retries=args.retries)
        except KeyboardInterrupt:
            print(f"interrupted: finished runs are kept in {store.folder}; the store is marked incomplete")
            return 130
    print(f"sweep: {counts['ok']} ok, {counts['failed']} failed, {counts['skipped']} already in the store "
          f"(of {counts['total']}); summary: {store.folder / 'summary.csv'}")
    return 0 if counts["failed"] == 0 else 1
