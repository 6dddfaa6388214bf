"""Noise robustness of D_val,a: error of the denoised estimate against the noise-free value
at the reference rig's noise (1 um, 20 kHz), on synthetic drops of known shape and on
co-simulated drops, with the spectral recovery of sub-noise oscillations on and off, side
by side on the same noisy records.  Run on purpose (about 2 minutes):

    python benchmarks/severity_noise.py [--seeds 10]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from rotordrop.analysis import denoise, severity
from rotordrop.model_file import ModelSpec
from rotordrop.records import DropRecord
from rotordrop.rig import Scenario, load_rig
from rotordrop.simulation import result_to_record, simulate

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))   # the synthetic drops of the tests
from tests.test_severity import VARIANTS, noisy, record_from, tilted_drop  # noqa: E402

SIMULATED = {
    "frictionless, 1047 rad/s, 0.2 s": (ModelSpec(), Scenario(1047.2, 0.05, 0.2)),
    "frictionless, 600 rad/s, 0.2 s": (ModelSpec(), Scenario(600.0, 0.05, 0.2)),
    "frictionless, 1047 rad/s, 0.45 s": (ModelSpec(), Scenario(1047.2, 0.05, 0.45)),
    "mu 0.05, 1047 rad/s, 0.3 s": (ModelSpec().with_effect("contact_friction", {"mu": 0.05}),
                                   Scenario(1047.2, 0.05, 0.3)),
    "mu 0.15, 1047 rad/s, 0.2 s": (ModelSpec().with_effect("contact_friction", {"mu": 0.15}),
                                   Scenario(1047.2, 0.05, 0.2)),
    "unbalance 3e-5 m, 1047 rad/s, 0.2 s": (ModelSpec().with_effect("unbalance", {"u": 3e-5, "phase": 0.0}),
                                            Scenario(1047.2, 0.05, 0.2)),
}


def errors_percent(clean: DropRecord, noisy_records: list[DropRecord], rig) -> dict[str, list[float]]:
    """D_val,a error (%) per noisy record and plane, with the recovery on and off."""
    truth = severity.severity_indicators(clean, rig, denoise=False)["planes"]
    threshold = denoise.RECOVERY_THRESHOLD
    out = {"on": [], "off": []}
    try:
        for label, value in (("on", threshold), ("off", np.inf)):
            denoise.RECOVERY_THRESHOLD = value
            for record in noisy_records:
                planes = severity.severity_indicators(record, rig)["planes"]
                out[label] += [100.0 * (planes[p]["D_val_a"] / truth[p]["D_val_a"] - 1.0) for p in "AB"]
    finally:
        denoise.RECOVERY_THRESHOLD = threshold
    return out


def row(name: str, true_path: float, errors: dict[str, list[float]]) -> str:
    def stats(values):
        return f"{np.mean(values):+.2f} % | {min(values):+.2f} % | {max(values):+.2f} %"
    return f"| {name} | {true_path:.2f} | {stats(errors['on'])} | {stats(errors['off'])} |"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    args = parser.parse_args(argv)
    rig = load_rig("reference")
    header = ("| drop | true D_val,a (A) | recovery on: mean | min | max | off: mean | min | max |\n"
              "|---|---|---|---|---|---|---|---|")
    print(f"Synthetic drops ({args.seeds} seeds x 2 planes)\n{header}")
    for ending, hz, e in VARIANTS:
        t, planes = tilted_drop(ending, hz, e)
        clean = record_from(t, planes, 0.02)
        records = []
        for seed in range(args.seeds):
            rng = np.random.default_rng(1000 + seed)
            records.append(record_from(t, {p: (noisy(x, rng), noisy(y, rng)) for p, (x, y) in planes.items()}, 0.02))
        truth = severity.severity_indicators(clean, rig, denoise=False)["planes"]["A"]["D_val_a"]
        print(row(f"{ending} {hz:g} Hz, e={e}", truth, errors_percent(clean, records, rig)), flush=True)
    print(f"\nCo-simulated drops, t_fail 0.05 s ({args.seeds} seeds x 2 planes)\n{header}")
    for name, (model, scenario) in SIMULATED.items():
        result = simulate(model, scenario)
        clean = result_to_record(result)
        records = [result_to_record(result, noise=True, seed=seed) for seed in range(1, args.seeds + 1)]
        truth = severity.severity_indicators(clean, rig, denoise=False)["planes"]["A"]["D_val_a"]
        print(row(name, truth, errors_percent(clean, records, rig)), flush=True)
    print(f"\nOther noise levels, frictionless drop at 1047 rad/s, 0.2 s ({args.seeds} seeds x 2 planes)"
          f"\n{header}")
    model, scenario = SIMULATED["frictionless, 1047 rad/s, 0.2 s"]
    result = simulate(model, scenario)
    clean = result_to_record(result)
    truth = severity.severity_indicators(clean, rig, denoise=False)["planes"]["A"]["D_val_a"]
    for sigma in (0.3e-6, 1e-6, 2e-6, 3e-6):
        records = [result_to_record(result, noise=True, seed=seed, position_noise=sigma)
                   for seed in range(1, args.seeds + 1)]
        print(row(f"noise {sigma * 1e6:g} um", truth, errors_percent(clean, records, rig)), flush=True)
    record = records[0]
    started = time.perf_counter()
    severity.severity_indicators(record, rig)
    print(f"\nseverity_indicators on a {len(record.t)}-sample two-plane record: "
          f"{time.perf_counter() - started:.3f} s")


if __name__ == "__main__":
    main()
