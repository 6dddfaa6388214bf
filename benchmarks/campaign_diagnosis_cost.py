"""What ``rotordrop campaign diagnose`` of C01-C04 costs (issue 33's target: <= 3 min on
this 2-core machine), and what it says, for this tree and, with ``--against DIR``, for
another checkout side by side (e.g. ``git archive main | tar -x -C DIR``).

    nice -n 10 python benchmarks/campaign_diagnosis_cost.py [--against DIR] [--records C01 C02 ...]

The campaign is examples/campaign/campaign.toml (C01-C04 with its baseline model), or
with ``--records`` those records of rotordrop/data/independent/campaign/ alone (the
default model).  Each tree runs the whole process ``rotordrop campaign diagnose`` once
(``nice -n 10``), one tree after the other; printed: its wall and CPU seconds (all its
processes: the command and its workers, ``resource.getrusage``), the load before and
after, and then side by side the verdict, the joint fit's values with their 95 %
intervals, each drop's whitened error with the joint model, the consistency check
(chi-square p-value, flag) and whether the two JSONs are the same but for ``wall_time``
(with the largest relative difference of any number in them when they are not).  The
machine is shared: the CPU seconds say more than the wall time when it is loaded.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "rotordrop" / "data" / "independent" / "campaign"
EXAMPLE = ROOT / "examples" / "campaign" / "campaign.toml"


def whole_campaign(tree: Path, records: list[Path], out: Path) -> tuple[float, float, float, float]:
    """(wall s, CPU s of all its processes, load before, after) of ``rotordrop campaign
    diagnose`` of ``records`` (record files, or one campaign file) with the code of
    ``tree``, its JSON written to ``out``."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    before, load = resource.getrusage(resource.RUSAGE_CHILDREN), os.getloadavg()[0]
    started = time.perf_counter()
    subprocess.run(["nice", "-n", "10", sys.executable, "-m", "rotordrop.cli", "campaign", "diagnose",
                    *map(str, records), "--json", str(out)], cwd=tree, env=env, check=True, capture_output=True)
    wall = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime, load, os.getloadavg()[0]


def figures(result: dict) -> list[tuple[str, str]]:
    """(label, value) rows of what a campaign diagnosis says."""
    verdict = result["verdict"]
    rows = [("verdict", f"missing {verdict['missing_effects']} recalibrate {verdict['recalibrate']} "
                        f"unexplained {verdict['unexplained']} inconsistent {verdict['inconsistent']}")]
    joint = result.get("joint") or {}
    for part, values in (joint.get("parameters") or {}).items():
        for name, value in (values.items() if isinstance(values, dict) else [(part, values)]):
            interval = (joint.get("intervals") or {}).get(part, {}).get(name)
            shown = f"[{interval[0]:.5g}, {interval[1]:.5g}]" if interval else ""
            rows.append((f"joint {part}.{name}", f"{value:.6g} {shown}"))
    for drop in result["drops"]:
        rows.append((f"{drop['record']} whitened alone / joint",
                     f"{drop['final_whitened']:.4g} / {drop.get('joint_whitened', float('nan')):.4g}"))
    for check in result.get("consistency", []):
        rows.append((f"consistency {check['coordinate']}", f"p {check.get('p_value', float('nan')):.3g} "
                                                          f"flagged {check['flagged']}"))
    rows.append(("simulations", str(result["simulations"])))
    return rows


def largest_difference(a, b) -> float:
    """The largest relative difference between the numbers of two JSON values of one shape
    (inf where their shapes or other values differ)."""
    if isinstance(a, dict) and isinstance(b, dict):
        if a.keys() != b.keys():
            return float("inf")
        return max((largest_difference(a[k], b[k]) for k in a), default=0.0)
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return float("inf")
        return max((largest_difference(x, y) for x, y in zip(a, b)), default=0.0)
    if isinstance(a, bool) or isinstance(b, bool) or not isinstance(a, (int, float)) or not isinstance(b, (int, float)):
        return 0.0 if a == b else float("inf")
    return 0.0 if a == b else abs(a - b) / max(abs(a), abs(b))


def differences(a, b, path: str = "") -> list[str]:
    """The paths at which two JSON values differ, with both values."""
    if isinstance(a, dict) and isinstance(b, dict):
        return [d for k in sorted(set(a) | set(b)) for d in differences(a.get(k), b.get(k), f"{path}.{k}")]
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [d for k, (x, y) in enumerate(zip(a, b)) for d in differences(x, y, f"{path}[{k}]")]
    return [] if a == b else [f"{path}: {a!r} / {b!r}"]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", type=Path, default=None, metavar="DIR", help="a checkout of the code before")
    parser.add_argument("--records", nargs="*", default=None, help="records alone (default: the example campaign)")
    args = parser.parse_args(argv)
    records = [DATA / f"{name}.toml" for name in args.records] if args.records else [EXAMPLE]
    trees = {"this tree": ROOT, **({str(args.against): args.against.resolve()} if args.against else {})}
    results = {}
    print(f"| campaign diagnose {' '.join(args.records or [str(EXAMPLE.relative_to(ROOT))])} | wall s | "
          "CPU s (all processes) | load before / after |")
    print("|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for k, (label, tree) in enumerate(trees.items()):
            out = Path(tmp) / f"campaign_{k}.json"
            wall, cpu, before, after = whole_campaign(tree, records, out)
            print(f"| {label} | {wall:.1f} | {cpu:.1f} | {before:.1f} / {after:.1f} |", flush=True)
            results[label] = json.loads(out.read_text())
    labels = list(results)
    print()
    print("| figure | " + " | ".join(labels) + " |")
    print("|---|" + "---|" * len(labels))
    rows = [dict(figures(results[label])) for label in labels]
    for name in rows[0]:
        print(f"| {name} | " + " | ".join(row.get(name, "-") for row in rows) + " |")
    if len(labels) == 2:
        for result in results.values():
            result.pop("wall_time", None)
        a, b = results.values()
        same = a == b
        print(f"\nthe two JSONs {'are the same' if same else 'DIFFER'} (but for wall_time)"
              + ("" if same else f"; largest relative difference of a number {largest_difference(a, b):.2g}; "
                                 "where:"))
        for line in differences(a, b)[:12]:
            print(f"  {line}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
