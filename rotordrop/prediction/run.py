"""The simulations of a prediction, run (docs/predictions.md): every run of every
scenario submitted at once to one worker pool (``rotordrop.workers.pool``), one progress
bar over them all, the outcomes handed back in plan order."""
from __future__ import annotations

from concurrent.futures import as_completed

from ..fitting.simulation_job import indicator_job
from ..progress import progress as progress_of
from ..workers.pool import simulation_pool
from .plan import Run


def run_all(grouped: list[list[Run]], workers=None, progress: bool = False,
            label: str = "prediction") -> list[list[tuple]]:
    """Submit every run of every scenario (``grouped``: per scenario, its runs); per
    scenario the (run, severity JSON, kept SimulationResult or None) triples in plan
    order.  ``label``: the progress bar's."""
    pool = simulation_pool(workers)
    futures, owners = [], []
    for i, group in enumerate(grouped):
        for run in group:
            futures.append(pool.submit(indicator_job, run.job))
            owners.append((i, run))
    with progress_of(label, total=len(futures), enabled=progress) as shown:
        for future in as_completed(futures):
            future.result()
            shown.done(1)
    out = [[] for _ in grouped]
    for future, (i, run) in zip(futures, owners):
        severity, result = future.result()
        out[i].append((run, severity, result))
    return out
