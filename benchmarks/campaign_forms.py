"""The campaign's forms tier on C05-C07 (issue 30 item 5; docs/forms.md, "Campaigns").

C05-C07 are one machine whose friction rises with the slip speed (out of the catalog),
dropped at 500, 800 and 1100 rad/s.  This runs ``campaign diagnose`` on them
(``diagnose_campaign``) and prints:

* each drop's verdict alone, and the joint fit of their common explanation;
* the consistency check: each drop's own value with its 95 % interval (is the value
  inside it?), the chi-square p-value, the flag;
* the forms tried on the flagged coordinate, the law proposed (or why none), its curve
  against the true law from answers.json over the slip range the drops visited (the
  largest relative deviation, whether the band holds the truth), the joint error before
  and after and each drop's, and the consistency check run again with the law;
* the wall time of the whole and of the forms part.

    nice -n 10 python benchmarks/campaign_forms.py [--json OUT.json] [--effects contact_friction ...]

``--effects`` restricts the catalog each drop's diagnosis considers (a quicker run; the
forms part is the same).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
DATA = ROOT / "rotordrop" / "data" / "independent" / "campaign_slip"

from rotordrop.campaign.campaign_file import campaign_from_paths  # noqa: E402
from rotordrop.campaign.diagnose import diagnose_campaign  # noqa: E402
from rotordrop.campaign.forms import campaign_form_lines  # noqa: E402


def true_law(answers: dict):
    first = next(iter(answers.values()))
    mu, slope = first["effects"]["contact_friction"]["mu"], first["generated_with_overrides"]["friction_slip_slope"]
    return lambda slip: mu + slope * np.asarray(slip)       # slip in m/s


def check_rows(checks) -> list[str]:
    lines = []
    for c in checks:
        inside = [d["interval"] is not None and d["interval"][0] <= d["value"] <= d["interval"][1]
                  for d in c.get("drops", [])]
        drops = "; ".join(f"{d['record']} {d['value']:.4g} [{d['interval'][0]:.4g}, {d['interval'][1]:.4g}]"
                          for d in c.get("drops", []) if d["interval"] is not None)
        p = "-" if c.get("p_value") is None else f"{c['p_value']:.3g}"
        lines.append(f"{c['coordinate']}: p {p}, flagged {c['flagged']}; values inside their intervals "
                     f"{sum(inside)}/{len(inside)}: {drops}")
    return lines


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--effects", nargs="*", default=None)
    args = parser.parse_args()
    answers = json.loads((DATA / "answers.json").read_text())["records"]
    campaign = campaign_from_paths([DATA / f"{name}.toml" for name in sorted(answers)])
    marks = {}

    def log(line):
        if line.startswith("beyond the catalog"):
            marks["forms"] = time.perf_counter()
        print(f"    {line}", flush=True)

    started = time.perf_counter()
    result = diagnose_campaign(campaign, log=log, effects=args.effects)
    wall = time.perf_counter() - started
    out = result.to_json()
    if args.json:           # at once: what follows only prints
        args.json.write_text(json.dumps(out, indent=1, default=str))
    print(f"{campaign.name}: {', '.join(result.missing_effects) or 'nothing claimed'}; unexplained {result.unexplained}; "
          f"{wall:.0f} s, {result.simulations} simulations")
    for row in result.drops:
        print(f"  {row['record']} alone: {', '.join(row['missing_effects'] + row['recalibrate']) or '-'}"
              f"{' (unexplained)' if row['unexplained'] else ''}; whitened {row['final_whitened']:.3g}"
              + (f"; joint model {row['joint_whitened']:.3g}" if "joint_whitened" in row else ""))
    for line in check_rows(result.consistency):
        print(f"  consistency: {line}")
    if "forms" in marks:
        out["forms_wall_s"] = wall - (marks["forms"] - started)
        print(f"  forms part: {out['forms_wall_s']:.0f} s")
    for line in campaign_form_lines(result.form):
        print(f"  {line}")
    for tried in result.form.get("tried", []):
        for line in check_rows(tried["consistency"]):
            print(f"  with {tried['form']}: {line}")
    proposed = result.form.get("proposed")
    if proposed:
        law = true_law(answers)
        x, fitted = np.asarray(proposed["curve"]["x"]), np.asarray(proposed["curve"]["law"])
        truth = law(x)
        deviation = float(np.max(np.abs(fitted - truth) / np.abs(truth)))
        holds = bool(np.all((np.asarray(proposed["curve"]["low"]) <= truth) & (truth <= np.asarray(proposed["curve"]["high"]))))
        out["max_relative_deviation"], out["band_holds_truth"] = deviation, holds
        print(f"  law vs truth over |s| 0 .. {x[-1]:.3g} m/s: max deviation {deviation:.1%}, band holds the truth: {holds}; "
              f"drops whitened with the law {', '.join(f'{w:.3g}' for w in proposed['drops_whitened'])}")
    if args.json:
        args.json.write_text(json.dumps(out, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
