"""The forms tier on drops of the project's simulator with a known law at each port
(issue 30; docs/forms.md, "The forms matrix"): does the tier ever propose a confident
wrong law?

Each case lays one law on the reference rig (a form's coefficients set on the FMUs'
built-in parameters: both bearings' or AMBs', or one's), co-simulates a
noisy drop, diagnoses it from the baseline with the catalog alone, and runs the forms
tier where the catalog leaves it unexplained.  Each row is classed:

* ``right``: the law proposed at the true port and variable, its 95 % band holding the
  true law over the range the drop visited;
* ``cannot tell``: no law proposed (none passed, or the proposal is conditional on a
  spring in series, or its shape untold, or ambiguous), or the catalog explains the
  record under its floor (a recalibrated linear law the record cannot tell from the true
  one); where the true form has a detection limit, whether it holds the true coefficient
  is printed;
* ``WRONG``: a law proposed at another port, or at the true port with a band that misses
  the truth: the outcome the issue forbids.

    nice -n 10 python benchmarks/forms_matrix.py                 # every case
    nice -n 10 python benchmarks/forms_matrix.py --cases mount amb --t-end 0.2 --json OUT.json

The truth's form is registered only while the record is made, so the catalog's diagnosis
never sees it (the tier registers the forms itself).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rotordrop.fitting.diagnose import diagnose  # noqa: E402
from rotordrop.fitting.evaluator import EVALUATION_MAX_STEP, Evaluator  # noqa: E402
from rotordrop.fitting.forms.catalog import FORM_BY_NAME, registered  # noqa: E402
from rotordrop.fitting.forms.text import form_lines  # noqa: E402
from rotordrop.fitting.forms.tier import propose_form  # noqa: E402
from rotordrop.model_file import ModelSpec  # noqa: E402
from rotordrop.simulation import scenario_for, simulate_record  # noqa: E402
from rotordrop.workers.pool import shutdown_pools  # noqa: E402

@dataclass(frozen=True)
class Case:
    name: str
    effects: dict                 # the truth: effect name -> values (forms' effects by f"{form}_{order}")
    form: str                     # the true form (its port and variable)


CASES = (
    Case("mount stiffening (both) c3=0.5", {"mount_vs_displacement_1": {"c3": 0.5}}, "mount_vs_displacement"),
    Case("contact stiffening c2=1", {"contact_vs_penetration_1": {"c2": 1.0}}, "contact_vs_penetration"),
    Case("AMB residual c1=0.3", {"amb_residual_vs_time_1": {"c1": 0.3}}, "amb_residual_vs_time"),
    Case("friction vs slip 0.06+0.04", {"contact_friction": {"mu": 0.06}, "friction_vs_slip_1": {"c1": 0.04}},
         "friction_vs_slip"),
    Case("friction vs load 0.10+0.033", {"contact_friction": {"mu": 0.10}, "friction_vs_load_1": {"c1": 0.033}},
         "friction_vs_load"),
    Case("mount soft at B only c1=-0.6", {"mount_B_vs_displacement_1": {"c1": -0.6}}, "mount_B_vs_displacement"),
    Case("mount stiffening at B only c3=1", {"mount_B_vs_displacement_2": {"c1": 0.0, "c3": 1.0}},
         "mount_B_vs_displacement"),
    Case("AMB residual at A only c1=0.3", {"amb_A_residual_vs_time_1": {"c1": 0.3}}, "amb_A_residual_vs_time"),
    Case("contact stiffening at A only c2=1", {"contact_A_vs_penetration_2": {"c1": 0.0, "c2": 1.0}},
         "contact_A_vs_penetration"),
    Case("mount stiffer vertically c1=0.6", {"mount_y_vs_displacement_1": {"c1": 0.6}}, "mount_y_vs_displacement"),
    Case("contact damping growing with speed c2=1", {"contact_vs_rate_1": {"c2": 1.0}}, "contact_vs_rate"),
)


def truth_model(case: Case) -> ModelSpec:
    return ModelSpec().with_effects(case.effects)


def make_record(case: Case, t_end: float, seed: int):
    with registered():
        truth = truth_model(case)
        return simulate_record(truth, scenario_for(truth, t_end=t_end), noise=True, seed=seed,
                               name=case.name.split(" c")[0].replace(" ", "_"))


def true_law(case: Case, x: np.ndarray) -> np.ndarray:
    """The true law at the case's form's variable."""
    with registered():
        return FORM_BY_NAME[case.form].law(truth_model(case), x)


def true_coefficients(case: Case) -> dict:
    return next((v for k, v in case.effects.items() if k.startswith(case.form)), {})


def classify(case: Case, report: dict | None) -> tuple[str, dict]:
    """(class, details) of one case's tier report (None: the catalog explained it)."""
    if report is None:
        return "cannot tell", {"why": "the catalog explains the record"}
    proposed = report["proposed"]
    truth = true_coefficients(case)
    limits = next((v for k, v in report.get("detection_limits", {}).items() if k.startswith(case.form)), None)
    details = {"limits_of_true_form": limits, "true_coefficients": truth, "on_top_of": report["base"]["name"]}
    if limits is not None:
        details["limits_hold_truth"] = all(abs(value) <= _bound(limits.get(name, np.inf))
                                           for name, value in truth.items())
    if proposed is None:
        why = next((k for k in ("conditional", "shape_untold", "ambiguous") if report.get(k)), "none passed")
        return "cannot tell", {**details, "why": why}
    details.update(proposed_form=proposed["form"], coefficients=proposed["coefficients"],
                   intervals=proposed["intervals"], visited=proposed["visited_range"])
    if proposed["form"] != case.form:
        return "WRONG", {**details, "why": "another port or variable"}
    truth = true_law(case, np.asarray(proposed["curve"]["x"]))
    curve = proposed["curve"]
    low, high, law = (np.asarray(curve[k]) for k in ("low", "high", "law"))
    holds = bool(np.all((low <= truth) & (truth <= high)))
    scale = np.maximum(np.abs(truth), 1e-12)
    details.update(band_holds_truth=holds, max_relative_deviation=float(np.max(np.abs(law - truth)[1:] / scale[1:])))
    return ("right" if holds else "WRONG"), details


def _bound(bound) -> float:
    return max(abs(x) for x in bound) if isinstance(bound, (list, tuple)) else float(bound)


def run_case(case: Case, t_end: float, seed: int, log) -> dict:
    record = make_record(case, t_end, seed)
    evaluator = Evaluator(record, max_step=EVALUATION_MAX_STEP)
    started = time.perf_counter()
    diagnosis = diagnose(record, evaluator=evaluator, forms=False, log=log, limits=False)
    catalog_s = time.perf_counter() - started
    row = {"case": case.name, "catalog_s": catalog_s, "catalog_verdict":
           f"missing={diagnosis.missing_effects} recal={diagnosis.recalibrate} unexpl={diagnosis.unexplained}",
           "catalog_best": diagnosis.ranking[0].name if diagnosis.ranking else None}
    report = None
    if diagnosis.unexplained:
        started, simulations = time.perf_counter(), evaluator.simulations
        report = propose_form(diagnosis, evaluator, log)
        row.update(tier_s=time.perf_counter() - started, tier_simulations=evaluator.simulations - simulations,
                   lines=form_lines(report))
    row["class"], row["details"] = classify(case, report)
    shutdown_pools()
    return row


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="*", default=None, help="substrings of case names to run")
    parser.add_argument("--t-end", type=float, default=0.15, help="the drops' end, s")
    parser.add_argument("--seed", type=int, default=11)
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--verbose", action="store_true", help="the diagnosis's and tier's log")
    args = parser.parse_args()
    log = (lambda line: print(f"    {line}", flush=True)) if args.verbose else (lambda line: None)
    cases = [c for c in CASES if not args.cases or any(s in c.name for s in args.cases)]
    rows = []
    for case in cases:
        row = run_case(case, args.t_end, args.seed, log)
        rows.append(row)
        tier = f"tier {row['tier_s']:.0f} s, {row['tier_simulations']} sims" if "tier_s" in row else "no tier"
        print(f"{case.name}: {row['class']}  (catalog {row['catalog_verdict']}, best {row['catalog_best']}, "
              f"{row['catalog_s']:.0f} s; {tier})", flush=True)
        for line in row.get("lines", []):
            print(f"    {line}")
        print(f"    {json.dumps(row['details'], default=str)}", flush=True)
    wrong = sum(r["class"] == "WRONG" for r in rows)
    print(f"\n{len(rows)} cases: {sum(r['class'] == 'right' for r in rows)} right, "
          f"{sum(r['class'] == 'cannot tell' for r in rows)} cannot tell, {wrong} WRONG")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
