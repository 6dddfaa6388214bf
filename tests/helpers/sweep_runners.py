"""Runners for the sweep tests, importable by dask workers (module-level functions)."""
import os
from pathlib import Path

from rotordrop.batch.sweep import run_job


def die_once_then_simulate(spec, run):
    """Kill the worker process the first time it is asked for a run (a crashed worker)."""
    marker = Path(os.environ["ROTORDROP_TEST_MARKERS"]) / f"{run.run_id}.died"
    if not marker.exists():
        marker.write_text("died")
        os._exit(1)
    return run_job(spec, run)


def fail_on_high_speed(spec, run):
    if dict(run.settings).get("speed0", 0) > 1000:
        raise RuntimeError("bearing_A: fmi2DoStep failed at t = 0.0571 s: injected fault")
    return run_job(spec, run)
