"""Issue 31's targets on the shipped history W01-W06 (rotordrop/data/independent/history,
examples/life/history.toml), printed as figures (run on purpose, with nice; minutes):

1. W06 alone: `rotordrop diagnose` names friction + clearance, both intervals holding the
   truth (--skip-single to leave it out);
2. `rotordrop life diagnose` of W01-W06: its wall time (target <= 10 min on 2 cores), the
   drifting quantities (target: contact_friction.mu and clearance, nothing else), each
   drop's values inside their 95 % intervals, each slope's interval holding the truth;
3. `rotordrop life diagnose --first 5`, then `rotordrop life forecast --first 5` from it: the
   band at drop 6 of D_val_a and of the peak mount force against W06's noise-free values
   (answers.json), and when the limits D_val_a = 45 and F_peak = 400 N are first crossed.

    nice -n 10 python benchmarks/life_targets.py [--skip-single] [--skip-tracking] [--tracked5 LIFE5.json] [--out DIR]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "rotordrop" / "data" / "independent" / "history"
HISTORY = ROOT / "examples" / "life" / "history.toml"
SLOPES = {"contact_friction.mu": 0.02, "clearance.clearance": 2e-6}   # the truth per drop (answers.json)


def run(label, *arguments) -> float:
    started = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "rotordrop.cli", *arguments], capture_output=True, text=True,
                         cwd=ROOT)
    wall = time.perf_counter() - started
    print(f"{label}: {wall:.0f} s (exit {out.returncode}, load {os.getloadavg()[0]:.1f})", flush=True)
    if out.returncode != 0:
        print(out.stdout[-3000:], out.stderr[-3000:])
        raise SystemExit(1)
    print("\n".join("    " + line for line in out.stdout.splitlines()[-20:]))
    return wall


def truth_of(answers: dict, record: str) -> dict:
    entry = answers["records"][record]
    return {"contact_friction.mu": entry["effects"]["contact_friction"]["mu"],
            "clearance.clearance": entry["generated_with_overrides"]["clearance"]}


def single(folder: Path, answers: dict) -> None:
    out = folder / "W06.json"
    run("1. diagnose W06 alone", "diagnose", str(DATA / "W06.toml"), "--json", str(out))
    data = json.loads(out.read_text())
    truth = truth_of(answers, "W06")
    print(f"   verdict: missing {data['verdict']['missing_effects']}, recalibrate {data['verdict']['recalibrate']}")
    for part, values in data["intervals"].items():
        for name, (lo, hi) in values.items():
            key = f"{part}.{name}"
            print(f"   {key}: [{lo:.5g}, {hi:.5g}] truth {truth.get(key)} "
                  f"{'holds' if key in truth and lo <= truth[key] <= hi else 'MISSES'}")


def tracked(folder: Path, answers: dict) -> None:
    out = folder / "life.json"
    wall = run("2. life diagnose W01-W06", "life", "diagnose", str(HISTORY), "--json", str(out))
    data = json.loads(out.read_text())
    print(f"   wall {wall / 60:.1f} min (target <= 10), {data['simulations']} simulations")
    print(f"   drifting: {data['drifting']} (target {sorted(SLOPES)})")
    held = total = 0
    for drop in data["drops"]:
        truth = truth_of(answers, drop["record"])
        for part, values in drop["intervals"].items():
            for name, (lo, hi) in values.items():
                key = f"{part}.{name}"
                ok = lo <= truth[key] <= hi
                held, total = held + ok, total + 1
                print(f"   {drop['record']} {key}: [{lo:.5g}, {hi:.5g}] truth {truth[key]:.5g} "
                      f"{'holds' if ok else 'MISSES'}")
    print(f"   per-drop intervals holding the truth: {held}/{total}")
    for entry in data["drift"]:
        trend = entry.get("trend") or {}
        lo, hi = trend.get("slope_interval", [float("nan")] * 2)
        truth = SLOPES.get(entry["parameter"], 0.0)
        print(f"   slope {entry['parameter']}: {trend.get('slope', float('nan')):.4g} [{lo:.4g}, {hi:.4g}] truth "
              f"{truth:g} {'holds' if lo <= truth <= hi else 'MISSES'} (Birge {trend.get('birge_ratio', 1):.2f})")


def forecast(folder: Path, answers: dict, tracked5: Path | None) -> None:
    out = folder / "forecast.json"
    if tracked5 is None:
        tracked5 = folder / "life5.json"
        run("3a. life diagnose W01-W05", "life", "diagnose", str(HISTORY), "--first", "5", "--json", str(tracked5))
    run("3b. life forecast from W01-W05", "life", "forecast", str(HISTORY), "--first", "5", "--diagnosis",
        str(tracked5), "--limit", "D_val_a=45", "--limit", "F_peak=400", "--json", str(out), "--page",
        str(folder / "page"))
    data = json.loads(out.read_text())
    point = next(p for p in data["points"] if p["drop"] == 6)
    w06 = answers["records"]["W06"]
    truth = {f"D_val_a.{p}": w06["severity"]["planes"][p]["D_val_a"] for p in ("A", "B")}
    truth.update({f"F_peak.{p}": w06["summary"][f"max_abs_mount_force_{p}"] for p in ("A", "B")})
    for name, value in truth.items():
        band = point["indicators"][name]
        print(f"   drop 6 {name}: band [{band['low']:.4g}, {band['high']:.4g}] (value {band['value']:.4g}, parts "
              + ", ".join(f"{k} {v:.3g}" for k, v in band["parts"].items() if v) +
              f"); W06 noise-free {value:.4g} {'inside' if band['low'] <= value <= band['high'] else 'OUTSIDE'}")
    for name, answer in data["limits"].items():
        print(f"   {name} >= {answer['limit']:g}: {answer['answer']}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-single", action="store_true")
    parser.add_argument("--skip-tracking", action="store_true", help="leave out step 2")
    parser.add_argument("--tracked5", type=Path, default=None,
                        help="a `life diagnose --first 5` JSON to forecast from (default: track W01-W05 again)")
    parser.add_argument("--out", type=Path, default=None, help="folder for the JSON and the page (default: a temp)")
    args = parser.parse_args()
    answers = json.loads((DATA / "answers.json").read_text())
    folder = args.out or Path(tempfile.mkdtemp(prefix="life-targets-"))
    folder.mkdir(parents=True, exist_ok=True)
    print(f"rotordrop life targets, {time.strftime('%Y-%m-%d %H:%M')}, {os.cpu_count()} cores; output in {folder}")
    if not args.skip_single:
        single(folder, answers)
    if not args.skip_tracking:
        tracked(folder, answers)
    forecast(folder, answers, args.tracked5)


if __name__ == "__main__":
    main()
