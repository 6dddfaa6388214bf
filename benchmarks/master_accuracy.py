"""Accuracy of the default master on the path-length indicators (issue 14, item 5).

Each development record of the independent simulator (rotordrop/data/independent/) comes
with its noise-free severity in answers.json.  Here each record's *true* model (its
effects and mis-set parameters, see independent_records.py) is co-simulated with the
adaptive master at several bounds on its step, side by side in one run, and D_val,a of
each plane (noise-free, no denoising) is compared with the independent figure.  The
error per third of the record shows where it comes from; ``--dense`` also runs with the
rotor read at every sample instant (``output_interval``).

    python benchmarks/master_accuracy.py                      # D04 (the default drop), D01
    python benchmarks/master_accuracy.py D01 D02 --max-steps 1e-3 1e-4 2.5e-5 --dense
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from independent_records import DATA, true_model  # noqa: E402  (the benchmark's sibling)

from rotordrop.analysis.severity import severity_indicators  # noqa: E402
from rotordrop.model_file import ModelSpec  # noqa: E402
from rotordrop.simulation import scenario_for, simulate  # noqa: E402
from rotordrop.chain.instruments import result_to_record


def thirds(ours: list[dict], truth: list[dict]) -> list[float]:
    """Per cent error of the summed window D_val in each third of the record."""
    n = len(truth) // 3
    spans = [slice(0, n), slice(n, 2 * n), slice(2 * n, None)]
    return [100 * (sum(w["D_val"] for w in ours[s]) / sum(w["D_val"] for w in truth[s]) - 1) for s in spans]


def run(name: str, answer: dict, options: dict, dense: bool = False) -> str:
    model = true_model(ModelSpec(), answer)
    scenario = scenario_for(model, **answer["scenario"])
    if dense:
        options = {**options, "output_interval": 1.0 / model.load_rig().measurement.rate}
    started = time.perf_counter()
    result = simulate(model, scenario, **options)
    wall = time.perf_counter() - started
    severity = severity_indicators(result_to_record(result, noise=False), model.load_rig(), denoise=False)
    truth = answer["severity"]["planes"]
    errors = [100 * (severity["planes"][p]["D_val_a"] / truth[p]["D_val_a"] - 1) for p in "AB"]
    by_third = thirds(severity["planes"]["A"]["windows"], truth["A"]["windows"])
    label = ", ".join(f"{k}={v:g}" for k, v in options.items())
    return (f"| {name} | {label} | {wall:.2f} | {result.statistics['accepted']} | {errors[0]:+.2f} | "
            f"{errors[1]:+.2f} | " + " / ".join(f"{e:+.1f}" for e in by_third) + " |")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("records", nargs="*", default=["D04", "D01"])
    # the drop's default bound (CONTACT_MAX_STEP), the diagnosis's evaluations', the orchestrator's
    parser.add_argument("--max-steps", nargs="+", type=float, default=[2.5e-5, 1e-4, 1e-3])
    parser.add_argument("--dense", action="store_true", help="also read the rotor at every sample instant")
    args = parser.parse_args(argv)
    answers = json.loads((DATA / "answers.json").read_text())["records"]
    print("| record | master options | wall s | steps | D_val,a A % | D_val,a B % | A by thirds % |")
    print("|---|---|---|---|---|---|---|")
    for name in args.records:
        for max_step in args.max_steps:
            print(run(name, answers[name], {"max_step": max_step}), flush=True)
            if args.dense:
                print(run(name, answers[name], {"max_step": max_step}, dense=True), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
