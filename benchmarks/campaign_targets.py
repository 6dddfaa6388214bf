"""Issue 23's targets on the independent campaign C01-C04 (rotordrop/data/independent/campaign),
printed as figures (run on purpose; minutes):

1. the four-drop joint calibration: its wall time, its parameters and intervals against the truth;
2. predicting C04's speed (1047.2 rad/s) from C01-C03: the D_val_a band against C04's
   noise-free D_val_a (answers.json), and the band from each single drop's calibration;
3. the leave-one-out validation: each drop's measured D_val_a inside its band.

    python benchmarks/campaign_targets.py [--skip-loo] [--json OUT]
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))   # this tree's package, not whichever is installed (a snapshot measures itself)

from rotordrop.campaign.calibrate import calibrate_campaign  # noqa: E402
from rotordrop.campaign.campaign_file import campaign_from_paths  # noqa: E402
from rotordrop.prediction.predict import predict  # noqa: E402
from rotordrop.campaign.validate import validate_campaign  # noqa: E402
from rotordrop.rig import Scenario  # noqa: E402

DATA = Path(__file__).resolve().parent.parent / "rotordrop" / "data" / "independent" / "campaign"
EFFECTS = ["contact_friction", "side_load"]


def campaign(names):
    return campaign_from_paths([DATA / f"{n}.toml" for n in names])


def timed(label, work):
    started = time.perf_counter()
    out = work()
    print(f"{label}: {time.perf_counter() - started:.1f} s (load {os.getloadavg()[0]:.1f})", flush=True)
    return out


def band_of(fit, scenario):
    prediction = predict(fit.model, fit.calibration_file(), scenario)
    return {p: prediction.bands[f"D_val_a.{p}"] for p in ("A", "B")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-loo", action="store_true")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    truth = json.loads((DATA / "answers.json").read_text())["records"]
    out = {}
    four = campaign(["C01", "C02", "C03", "C04"])
    fit4 = timed("four-drop joint calibration", lambda: calibrate_campaign(four, EFFECTS))
    print(f"  {fit4.values}\n  95 %: {fit4.intervals}\n  {fit4.simulations} simulations")
    out["four_drops"] = {"values": fit4.values, "intervals": fit4.intervals, "simulations": fit4.simulations}
    c04 = truth["C04"]
    scenario = Scenario(c04["scenario"]["speed0"], c04["scenario"]["t_fail"], c04["scenario"]["t_end"])
    fits = {"C01-C03": timed("C01-C03 calibration", lambda: calibrate_campaign(campaign(["C01", "C02", "C03"]), EFFECTS))}
    for name in ("C01", "C02", "C03"):
        fits[name] = timed(f"{name} alone", lambda n=name: calibrate_campaign(campaign([n]), EFFECTS))
    print("prediction of C04 (1047.2 rad/s), D_val_a, 95 % band; truth (noise-free) from answers.json")
    out["prediction_C04"] = {}
    for label, fit in fits.items():
        bands = timed(f"  predict from {label}", lambda f=fit: band_of(f, scenario))
        for plane, band in bands.items():
            true = c04["severity"]["planes"][plane]["D_val_a"]
            low, high = band.value - band.half_width, band.value + band.half_width
            print(f"  from {label:8s} plane {plane}: {band.value:.3f} [{low:.3f}, {high:.3f}] half-width "
                  f"{band.half_width:.3f} (input {band.input:.3f}, numerical {band.numerical:.3f}, predictability "
                  f"{band.predictability:.3f}); truth {true:.3f} {'inside' if low <= true <= high else 'OUTSIDE'}")
            out["prediction_C04"][f"{label}.{plane}"] = {"value": band.value, "low": low, "high": high,
                                                         "parts": band.parts(), "truth": true}
    if not args.skip_loo:
        validation = timed("leave-one-out validation", lambda: validate_campaign(
            replace(four, model=fit4.model), fit4.calibration_file()))
        for row in validation.rows:
            for plane in ("A", "B"):
                e = row["indicators"][f"D_val_a.{plane}"]
                print(f"  {row['record']} D_val_a.{plane}: S {e['S']:.3f} D {e['D']:.3f} E {e['E']:+.3f} "
                      f"band [{e['band'][0]:.3f}, {e['band'][1]:.3f}] {'in' if e['D_in_band'] else 'OUT'}")
        print(f"  coverage: {validation.coverage}")
        out["validation"] = validation.to_json()
    if args.json:
        args.json.write_text(json.dumps(out, indent=1, default=float))


if __name__ == "__main__":
    main()
