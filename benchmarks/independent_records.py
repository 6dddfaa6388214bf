"""Diagnosis on drops that our simulator did not make (issue 14).

The twelve development records D01-D12 of an independent simulator of docs/spec/physics.md (D08-D12
through real measurement chains: trigger latency, mains hum, another DAQ, a tachometer,
probe bandwidth)
(rotordrop/data/independent/, truth in answers.json) are diagnosed from the baseline model;
per record this prints the verdict (right or wrong), each fitted parameter's error, whether
the truth lies inside its 95 % interval, and the wall time.

    python benchmarks/independent_records.py            # all twelve
    python benchmarks/independent_records.py D01 D04    # some
    python benchmarks/independent_records.py --floor    # the true models in floor units

``--floor`` simulates each record's *true* model (its effects and mis-set parameters) and
prints its whitened error under the noise alone and under the whole floor, with the
model-form allowance each residual block would need beyond noise, numerical error and
predictability (how floor.DEFAULT_ALLOWANCE was chosen).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
DATA = ROOT / "rotordrop" / "data" / "independent"


def true_model(base, answer):
    model = replace(base, t_fail_offset=answer.get("measurement_chain", {}).get("latency", 0.0)).with_effects(
        answer["effects"])
    if answer["mis_set_parameters"]:
        model = model.with_parameters({k: v["value"] for k, v in answer["mis_set_parameters"].items()})
    return model


def verdict_right(diagnosis: dict, expected: dict) -> bool:
    got = diagnosis["verdict"]
    return (sorted(got["missing_effects"]) == sorted(expected["missing_effects"])
            and sorted(got["recalibrate"]) == sorted(expected["recalibrate"])
            and bool(got["unexplained"]) == bool(expected["unexplained"]))


def parameter_rows(diagnosis: dict, answer: dict) -> list[str]:
    """One line per true parameter: fitted value, error, and whether the truth is inside."""
    rows = []
    effects = diagnosis["final_parameters"]["effects"]
    fitted_parameters = diagnosis["final_parameters"]["parameters"]
    intervals = diagnosis.get("intervals", {})
    truths = [(name, key, value) for name, values in answer["effects"].items() for key, value in values.items()]
    truths += [(key, key, v["value"]) for key, v in answer["mis_set_parameters"].items()]
    for name, key, truth in truths:
        fitted = effects.get(name, {}).get(key, fitted_parameters.get(key))
        if fitted is None:
            rows.append(f"    {name}.{key}: truth {truth:.4g}, not fitted")
            continue
        interval = intervals.get(name, {}).get(key)
        if key.startswith("phase"):
            error = f"{math.remainder(fitted - truth, 2 * math.pi):+.3g} rad"
        elif truth:
            error = f"{(fitted - truth) / abs(truth):+.1%}"
        else:
            error = f"{fitted - truth:+.3g} (absolute: the truth is 0)"
        inside = "" if interval is None else \
            f", 95 % [{interval[0]:.4g}, {interval[1]:.4g}] {'holds' if interval[0] <= truth <= interval[1] else 'MISSES'} the truth"
        rows.append(f"    {name}.{key}: fitted {fitted:.4g}, truth {truth:.4g}, error {error}{inside}")
    return rows


def run_diagnoses(names, answers, workers, verbose=False, json_dir=None):
    from rotordrop.fitting.diagnose import diagnose
    from rotordrop.records import read_record
    right = 0
    for name in names:
        started = time.perf_counter()
        log = (lambda line, t0=started: print(f"    | {time.perf_counter() - t0:6.1f} s  {line}", flush=True)) \
            if verbose else None
        result = diagnose(read_record(DATA / f"{name}.toml"), workers=workers, log=log).to_json()
        if json_dir is not None:
            json_dir.mkdir(parents=True, exist_ok=True)
            (json_dir / f"{name}.json").write_text(json.dumps(result, indent=1, default=str))
        wall = time.perf_counter() - started
        ok = verdict_right(result, answers[name]["expected_verdict"])
        right += ok
        v = result["verdict"]
        print(f"{name}: {'RIGHT' if ok else 'WRONG'}  missing={v['missing_effects']} recalibrate={v['recalibrate']} "
              f"unexplained={v['unexplained']}  (expected {answers[name]['expected_verdict']})  "
              f"baseline {result['baseline_whitened_error']:.3g} -> {result['final_whitened_error']:.3g} floor units, "
              f"{result['simulations']} simulations, {wall:.0f} s", flush=True)
        for row in parameter_rows(result, answers[name]) + [offset_row(result, answers[name])]:
            print(row, flush=True)
    print(f"verdicts right: {right}/{len(names)}")


def offset_row(diagnosis: dict, answer: dict) -> str:
    """The fitted failure-instant offset against the trigger latency the record hides."""
    truth = answer.get("measurement_chain", {}).get("latency", 0.0)
    offset = diagnosis.get("t_fail_offset") or {}
    if not offset:
        return f"    t_fail_offset: not reported, truth {truth * 1e3:+.3f} ms"
    inside = ""
    # the interval with the model's parameters as fitted, and the joint fit's (them free)
    for label, key in (("", "interval"), (" joint", "joint_interval")):
        interval = offset.get(key)
        if interval:
            inside += (f",{label} 95 % [{interval[0] * 1e3:+.3f}, {interval[1] * 1e3:+.3f}] ms "
                       f"{'holds' if interval[0] <= truth <= interval[1] else 'MISSES'} the truth")
    return f"    t_fail_offset: fitted {offset['value'] * 1e3:+.3f} ms, truth {truth * 1e3:+.3f} ms{inside}"


def run_floor(names, answers, workers):
    from rotordrop.analysis.compare import default_model
    from rotordrop.fitting.evaluator import Evaluator
    from rotordrop.model_file import DEFAULT_ALLOWANCE
    from rotordrop.records import read_record
    for name in names:
        record = read_record(DATA / f"{name}.toml")
        evaluator = Evaluator(record, workers=workers)
        model = true_model(default_model(record), answers[name])
        floor = evaluator.floor_of(model, allowance={k: 0.0 for k in DEFAULT_ALLOWANCE})
        r = evaluator.evaluate(model).residuals
        needed = []
        for b in floor.blocks:
            sl = slice(b.start, b.stop)
            var = floor.variance[sl]

            def excess(a, rr=r[sl], v=var, scale=b.scale):
                return float(np.mean(rr ** 2 / (v + (a * scale) ** 2))) - 1.0
            needed.append(f"{b.name} {brentq(excess, 0.0, 10.0):.2e}" if excess(0.0) > 0 else f"{b.name} 0")
        with_allowance = evaluator.floor_of(model)
        print(f"{name}: true model {floor.noise_stds(r):.3g} noise stds, {floor.whitened(r):.3g} floor units "
              f"without allowance, {with_allowance.whitened(r):.3g} with the default; allowance needed: "
              f"{', '.join(needed)}", flush=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("records", nargs="*")
    parser.add_argument("--floor", action="store_true", help="the true models in floor units")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--verbose", action="store_true", help="print the diagnosis's progress lines")
    parser.add_argument("--json-dir", type=Path, default=None, help="write each diagnosis's JSON here")
    args = parser.parse_args()
    answers = json.loads((DATA / "answers.json").read_text())["records"]
    # default: the catalog's records D01-D12 (D13, D14 are out of the catalog: name them to run them)
    names = args.records or sorted(n for n, a in answers.items() if not a.get("out_of_catalog"))
    if args.floor:
        run_floor(names, answers, args.workers)
    else:
        run_diagnoses(names, answers, args.workers, args.verbose, args.json_dir)


if __name__ == "__main__":
    main()
