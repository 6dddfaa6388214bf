"""The forms tier on the out-of-catalog development records (issue 30; docs/forms.md).

For D14 (friction rising with the normal load) and D13 (a contact stiffening with the
penetration) this diagnoses the record from the baseline, runs the forms tier on the
unexplained verdict (timed on its own), and prints:

* the form proposed (port, variable) or why none was, and the detection limits;
* the proposed law against the true one (from answers.json's generating overrides) over
  the range the drop visited: the largest relative deviation, and whether the 95 % band
  holds the truth;
* the drafted plugin (``--draft``) calibrated to the record (``model calibrate``'s
  ``calibrate``): its whitened error in floor units;
* the tier's wall time (the target: <= 3 minutes on this 2-core machine) and its simulations.

    nice -n 10 python benchmarks/forms.py              # D14 and D13
    nice -n 10 python benchmarks/forms.py D14 --json OUT.json
    nice -n 10 python benchmarks/forms.py D14 --calibrated-base

``--calibrated-base`` runs the tier on the catalog's best candidate calibrated afresh from
the baseline (``calibrate``, 10 evaluations) instead of the diagnosis's own fit of it: a
different local optimum of the same catalog explanation, to see how much the tier's
outcome depends on where the catalog's fit ended.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
DATA = ROOT / "rotordrop" / "data" / "independent"

from rotordrop.fitting.calibrate import calibrate  # noqa: E402
from rotordrop.fitting.diagnose import diagnose  # noqa: E402
from rotordrop.fitting.evaluator import EVALUATION_MAX_STEP, Evaluator  # noqa: E402
from rotordrop.fitting.ranking import Ranked  # noqa: E402
from rotordrop.fitting.forms.draft import write_draft  # noqa: E402
from rotordrop.fitting.forms.text import form_lines  # noqa: E402
from rotordrop.fitting.forms.tier import propose_form  # noqa: E402
from rotordrop.model_file import read_model  # noqa: E402
from rotordrop.records import read_record  # noqa: E402
from rotordrop.workers.plugins import load_plugin  # noqa: E402
from rotordrop.workers.pool import shutdown_pools  # noqa: E402

TRUE_FORMS = {"friction_load_scale": "friction_vs_load", "contact_exponent": "contact_vs_penetration"}


def true_law(answer: dict, rig):
    """The generating law at the form's variable, from the record's overrides."""
    overrides = answer["generated_with_overrides"]
    if "friction_load_scale" in overrides:
        mu = answer["effects"]["contact_friction"]["mu"]
        return lambda load: mu * (1.0 + np.asarray(load) / overrides["friction_load_scale"])
    if "contact_exponent" in overrides:
        k_c, reference, exponent = rig.parameter("contact_stiffness"), overrides["contact_reference"], \
            overrides["contact_exponent"]
        return lambda delta: k_c * np.asarray(delta) * (np.asarray(delta) / reference) ** (exponent - 1.0)
    return None


def calibrated_base(diagnosis, record, evaluator):
    """The diagnosis with its best single refitted from the baseline (see the module doc)."""
    best = next(r for r in diagnosis.ranking if r.fitted and r.kind != "joint" and r.candidate.physical_size)
    kind = {"effect": {"effect": best.name}, "parameter": {"parameters": [best.name]}}[best.kind]
    fit = calibrate(record, diagnosis.final_model, evaluator=evaluator, max_nfev=10, **kind)
    refit = Ranked(fit.candidate, fit.z, fit.error, fit.model, True, whitened=fit.whitened)
    refit.floor = evaluator.floor_of(fit.model)
    return SimpleNamespace(ranking=[refit], final_model=diagnosis.final_model, final_error=fit.error,
                           model=diagnosis.model, unexplained=True)


def run(name: str, answers: dict, log, refit_base: bool = False) -> dict:
    record = read_record(DATA / f"{name}.toml")
    answer = answers[name]
    evaluator = Evaluator(record, max_step=EVALUATION_MAX_STEP)
    started = time.perf_counter()
    diagnosis = diagnose(record, evaluator=evaluator, forms=False, log=log)
    catalog_time = time.perf_counter() - started
    out = {"record": name, "unexplained": diagnosis.unexplained, "catalog_wall_s": catalog_time,
           "catalog_best_whitened": diagnosis.ranking[0].whitened if diagnosis.ranking else None}
    if not diagnosis.unexplained:
        return out
    if refit_base:
        diagnosis = calibrated_base(diagnosis, record, evaluator)
        out["catalog_best_whitened"] = diagnosis.ranking[0].whitened
    started, simulations = time.perf_counter(), evaluator.simulations
    report = propose_form(diagnosis, evaluator,
                          lambda line: log(f"[{evaluator.simulations - simulations} sims] {line}"))
    out["tier_wall_s"] = time.perf_counter() - started
    out["tier_simulations"] = evaluator.simulations - simulations
    out["lines"] = form_lines(report)
    out["tier"] = {k: v for k, v in report.items() if k != "proposed"}
    proposed = report["proposed"]
    expected = next((form for key, form in TRUE_FORMS.items() if key in answer["generated_with_overrides"]), None)
    out["expected_form"] = expected
    if proposed is None:
        return out
    out["proposed_form"] = proposed["form"]
    law = true_law(answer, diagnosis.model.load_rig())
    curve = proposed["curve"]
    x, fitted = np.asarray(curve["x"]), np.asarray(curve["law"])
    if law is not None and proposed["form"] == expected:
        truth = law(x)
        scale = np.maximum(np.abs(truth), 1e-12)
        out["max_relative_deviation"] = float(np.max(np.abs(fitted - truth)[1:] / scale[1:]))
        out["band_holds_truth"] = bool(np.all((np.asarray(curve["low"]) <= truth) & (truth <= np.asarray(curve["high"]))))
    out["proposed"] = {k: proposed[k] for k in ("port", "variable", "coefficients", "intervals", "visited_range",
                                                "whitened_before", "whitened_after", "mattered_in", "sentence")}
    out["draft"] = calibrate_draft(proposed, diagnosis, record, evaluator)
    return out


def calibrate_draft(proposed, diagnosis, record, evaluator) -> dict:
    """The drafted plugin added and calibrated to the record: its whitened error."""
    folder = Path(tempfile.mkdtemp(prefix="forms_draft_")) / "draft"
    _, plugin, model_file, _ = write_draft(proposed, diagnosis.model, record.name, folder)
    shutdown_pools()          # new workers load the drafted plugin, as a command's would
    load_plugin(plugin)
    model = read_model(model_file)
    started = time.perf_counter()
    fit = calibrate(record, model, effect=plugin.stem)
    return {"folder": str(folder), "whitened_after_calibration": fit.whitened, "values": fit.values,
            "intervals": fit.intervals, "wall_s": time.perf_counter() - started}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("records", nargs="*", default=["D14", "D13"])
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--calibrated-base", action="store_true",
                        help="the tier on the catalog's best calibrated afresh from the baseline")
    args = parser.parse_args()
    answers = json.loads((DATA / "answers.json").read_text())["records"]
    results = []
    for name in args.records:
        result = run(name, answers, lambda line: print(f"    {line}", flush=True), args.calibrated_base)
        results.append(result)
        print(f"{name}: catalog unexplained {result['unexplained']} (best whitened "
              f"{result['catalog_best_whitened']:.3g}, {result['catalog_wall_s']:.0f} s)")
        for line in result.get("lines", []):
            print(f"  {line}")
        if "tier_wall_s" in result:
            print(f"  expected form {result['expected_form']}; proposed {result.get('proposed_form')}; "
                  f"tier {result['tier_wall_s']:.0f} s, {result['tier_simulations']} simulations")
        if "max_relative_deviation" in result:
            print(f"  law vs truth over the visited range: max deviation {result['max_relative_deviation']:.1%}, "
                  f"band holds the truth: {result['band_holds_truth']}")
        if "draft" in result:
            print(f"  drafted plugin calibrated: whitened {result['draft']['whitened_after_calibration']:.3g} "
                  f"floor units ({result['draft']['wall_s']:.0f} s)")
    if args.json:
        args.json.write_text(json.dumps(results, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
