"""The unbalance grid (issue 32): drops of the reference rig with an unbalance of 1, 3 and
5e-5 kg m at five phases each, made by our own simulator with the rig's noise, each
diagnosed against the baseline model.  An unbalance's phase and the failure-instant
offset move the fall alike (Omega times the offset is a phase), so this is where a fit
from a poor start ends in a wrong local minimum.  Prints one row per drop: the verdict,
the fitted magnitude and phase with their 95 % intervals, whether each holds the truth.

    python benchmarks/unbalance_grid.py [--magnitudes 1e-5 3e-5 5e-5] [--phases 5] [--workers 2]
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))   # this tree's package, not whichever is installed (a snapshot measures itself)

from rotordrop.fitting.diagnose import diagnose  # noqa: E402
from rotordrop.model_file import ModelSpec  # noqa: E402
from rotordrop.simulation import scenario_for, simulate_record  # noqa: E402


def holds(interval, truth, periodic=False) -> bool:
    low, high = interval
    if periodic:      # the interval's centre within its half-width of the truth, modulo 2 pi
        centre, half = 0.5 * (low + high), 0.5 * (high - low)
        return abs(math.remainder(truth - centre, 2 * math.pi)) <= half
    return low <= truth <= high


def run_case(u: float, phase: float, seed: int, workers: int) -> dict:
    truth = ModelSpec().with_effect("unbalance", {"u": u, "phase": phase})
    record = simulate_record(truth, scenario_for(truth), noise=True, seed=seed, name=f"unbalance_{u:g}_{phase:+.2f}")
    started = time.perf_counter()
    found = diagnose(record, workers=workers, limits=False)
    seconds = time.perf_counter() - started
    fitted = found.final_model.effects.get("unbalance", {})
    intervals = found.intervals.get("unbalance", {})
    right = found.missing_effects == ["unbalance"] and not found.recalibrate and not found.unexplained
    u_holds = "u" in intervals and holds(intervals["u"], u)
    phase_holds = "phase" in intervals and holds(intervals["phase"], phase, periodic=True)
    return {"u": u, "phase": phase, "right": right, "u_fit": fitted.get("u", float("nan")),
            "phase_fit": fitted.get("phase", float("nan")), "u_holds": u_holds, "phase_holds": phase_holds,
            "intervals": intervals, "verdict": f"missing={found.missing_effects} recal={found.recalibrate} "
                                               f"unexpl={found.unexplained}", "seconds": seconds}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--magnitudes", type=float, nargs="*", default=[1e-5, 3e-5, 5e-5])
    parser.add_argument("--phases", type=int, default=5, help="phases per magnitude, evenly over (-pi, pi]")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=11)
    args = parser.parse_args(argv)
    phases = [math.remainder(-math.pi + 2 * math.pi * (k + 0.5) / args.phases, 2 * math.pi)
              for k in range(args.phases)]
    print(f"{'u kg m':>8} {'phase':>6} {'verdict right':>13} {'u fit':>10} {'holds':>5} {'phase fit':>9} "
          f"{'holds':>5} {'s':>4}  verdict", flush=True)
    rows = []
    for i, u in enumerate(args.magnitudes):
        for j, phase in enumerate(phases):
            row = run_case(u, phase, args.seed + 10 * i + j, args.workers)
            rows.append(row)
            print(f"{u:>8.0e} {phase:>+6.2f} {str(row['right']):>13} {row['u_fit']:>10.4g} {str(row['u_holds']):>5} "
                  f"{row['phase_fit']:>+9.3f} {str(row['phase_holds']):>5} {row['seconds']:>4.0f}  {row['verdict']}"
                  f"  {row['intervals']}", flush=True)
    good = sum(r["right"] and r["u_holds"] and r["phase_holds"] for r in rows)
    print(f"\n{sum(r['right'] for r in rows)}/{len(rows)} verdicts right, {good}/{len(rows)} with both intervals "
          f"holding the truth; {np.sum([r['seconds'] for r in rows]) / 60:.1f} min")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
