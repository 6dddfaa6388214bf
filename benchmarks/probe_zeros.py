"""What fitting the probes' zeros costs where a static force is missing (docs/records.md,
"Zeros and drifts"): the independent D07 (friction 0.15 and a side load of -15 N) compared
with the baseline, the friction alone and the truth, its zeros and drifts fitted under the
rig's defaults (20 um, 2 um over the record: a rig engineer's tolerances, docs/rigs.md)
and, beside it, known (the record stating 0, as 0.6.0-0.15.0 took them by default).  Prints each model's metric error and the zero fitted on x_A; then
the side load alone and on top of the friction over a range of Fx, the landscape a
diagnosis searches.

    python benchmarks/probe_zeros.py [--record PATH]
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main(argv=None) -> int:
    from rotordrop.analysis.compare import default_model
    from rotordrop.analysis.comparator import Comparator
    from rotordrop.chain.resolved import resolve
    from rotordrop.records import read_record
    from rotordrop.simulation import scenario_for, simulate_record
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--record", default=str(ROOT / "rotordrop" / "data" / "independent" / "D07.toml"))
    args = parser.parse_args(argv)
    record = read_record(args.record)
    known = replace(record, measurement={**(record.measurement or {}), "zero_tolerance": 0.0, "drift_tolerance": 0.0})
    cases = {"known (stated 0)": resolve(known), "fitted (the defaults)": resolve(record)}
    comparators = {name: Comparator(case) for name, case in cases.items()}
    base = cases["known (stated 0)"].bind(default_model(record))
    friction = base.with_effect("contact_friction", {"mu": 0.15})

    def row(label, model):
        simulated = simulate_record(model, scenario_for(model, record.speed0, record.t_fail, record.t_end),
                                    noise=False, rate=record.rate, chain=cases["known (stated 0)"].chain)
        cells = []
        for comparator in comparators.values():
            error = float(np.sqrt(np.mean(comparator.residuals(simulated) ** 2)))
            zero = comparator.zeros.zeros["x_A"] * 1e6 if comparator.zeros else 0.0
            cells.append(f"{error:.4f} ({zero:+.1f} um)")
        print(f"| {label} | " + " | ".join(cells) + " |", flush=True)

    print(f"{record.name}: metric error (zero fitted on x_A) with the zeros " + " / ".join(comparators))
    print("| model | " + " | ".join(comparators) + " |\n|---|---|---|")
    row("baseline", base)
    row("friction 0.15", friction)
    row("friction 0.15 + side load Fx -15 N (truth)", friction.with_effect("side_load", {"Fx": -15.0, "Fy": 0.0}))
    for fx in (-5.0, -10.0, -15.0, -20.0):
        row(f"side load Fx {fx:g} N alone", base.with_effect("side_load", {"Fx": fx, "Fy": 0.0}))
    for fx in (-5.0, -10.0, -20.0):
        row(f"friction 0.15 + side load Fx {fx:g} N", friction.with_effect("side_load", {"Fx": fx, "Fy": 0.0}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
