"""``rotordrop demo``: the whole validation story on a shipped record of the reference
rig that our simulator did not make (rotordrop/data/independent/D01.toml, a drop written
by an independent implementation of docs/spec/physics.md, with one effect the baseline model
lacks; the record does not say which).

1. compare the baseline model with the record and show where it fails (worst phases and
   windows);
2. diagnose: rank every catalog effect and plausible mis-set rig parameter;
3. add the top explanation to the model, then calibrate it through the co-simulation;
4. compare again; print the error (overall and per phase) falling across the model
   versions and write the HTML report with the history into the output folder.

The story is written into a temporary folder beside the output folder and moved into it
at the end (model, history and report together): an interrupted demo leaves nothing.
"""
from __future__ import annotations

import os
import shutil
import tempfile
import time
from dataclasses import replace
from importlib import resources
from pathlib import Path

from .analysis.compare import default_model
from .errors import InputError
from .fitting.assessment import assess
from .fitting.calibrate import calibrate
from .fitting.diagnose import diagnose, summary_lines
from .fitting.evaluator import EVALUATION_MAX_STEP, Evaluator
from .fitting.failure_instant import offset_line
from .interrupt import uninterrupted
from .model_file import write_model
from .output.history import add_entry, latest_per_version, read_history, table_lines
from .parameter_units import fitted_line
from .output.report import write_report
from .progress import progress, stage
from .records import read_record

DEMO_RECORD = "independent/D01.toml"
DEFAULT_OUT = "rotordrop-demo"


def demo_record_path() -> Path:
    path = Path(str(resources.files("rotordrop") / "data" / DEMO_RECORD))
    if not path.is_file():
        raise InputError(f"{path}: the demo record is not installed with the package")
    return path


def _worst(comparison, count: int = 3) -> tuple[list, list]:
    phases = sorted(comparison.phase_errors.items(), key=lambda kv: -kv[1])[:count]
    windows = sorted(comparison.windows, key=lambda w: -w["error"])[:count]
    return phases, windows


def _show_assessment(assessment, say) -> None:
    phases, windows = _worst(assessment.comparison)
    say(f"  {assessment.line()}")
    say(f"  {offset_line(assessment.t_fail_offset)}")
    say("  worst phases:  " + ", ".join(f"{name} {error:.3g}" for name, error in phases))
    say("  worst windows: " + ", ".join(f"{w['t0']:.3f}-{w['t1']:.3f} s ({w['phase']}) {w['error']:.3g}"
                                        for w in windows))


def run_demo(out: str | Path = DEFAULT_OUT, workers: int | None = None, say=print) -> dict:
    """Run the story, writing model files, history and report into ``out``; returns a
    summary {"errors": [...], "diagnosis": {...}, "report": path, "seconds": ...}."""
    started = time.perf_counter()
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: --out must be a folder, this is a file")
    if not out.parent.exists():
        raise InputError(f"{out}: the parent folder {out.parent} does not exist")
    staging = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.tmp-"))
    try:
        with progress("demo"):
            summary = _story(out, staging, workers, say)
        with uninterrupted():   # the model, its history and the report: all of them or none
            _publish(staging, out)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    seconds = time.perf_counter() - started
    say(f"\nreport: {out / summary['report']}\nmodel:  {out / summary['model']}\n"
        f"({summary.pop('simulations')} simulations, {seconds:.0f} s)")
    return {**summary, "report": str(out / summary["report"]), "model": str(out / summary["model"]),
            "seconds": seconds}


def _publish(staging: Path, out: Path) -> None:
    """Move the story's files from ``staging`` into ``out`` (created if needed)."""
    out.mkdir(exist_ok=True)
    for item in sorted(staging.iterdir()):
        os.replace(item, out / item.name)


def _story(out: Path, staging: Path, workers, say) -> dict:
    """The story, its files written into ``staging`` (the models' own folder is ``out``)."""
    model_path = staging / "model.toml"
    record = read_record(demo_record_path())
    say(f"record {record.name}: {record.n_samples} samples, t_fail {record.t_fail} s, "
        f"speed0 {record.speed0:g} rad/s, rig {record.rig}")
    if record.notes.get("source"):
        say(f"source: {record.notes['source']}")
    evaluator = Evaluator(record, workers=workers, max_step=EVALUATION_MAX_STEP)
    baseline = replace(default_model(record), name="baseline", base_dir=str(out))
    write_model(baseline, model_path)
    say("\n[1/4] baseline model against the record")
    stage("step 1/4: baseline")
    first = assess(record, baseline, evaluator)     # the diagnosis starts from the same
    _show_assessment(first, say)
    add_entry(model_path, first.comparison, source="demo: baseline", model=baseline)

    say("\n[2/4] diagnosis (scanning every candidate's range, then fitting the best)")
    stage("step 2/4")
    diagnosis = diagnose(record, baseline, evaluator=evaluator, progress=True, log=lambda s: say(f"  {s}"))
    for line in summary_lines(diagnosis):
        say(f"  {line}")
    if not diagnosis.ranking:
        raise RuntimeError("the diagnosis produced no candidates")
    top = diagnosis.ranking[0]

    say(f"\n[3/4] add {top.kind} {top.name} and calibrate it")
    stage(f"step 3/4: calibrating {top.name}")
    added = replace(top.model, name=f"baseline+{top.name}")
    write_model(added, model_path)
    add_entry(model_path, assess(record, added, evaluator.sibling()).comparison, source="demo: added",
              model=added)
    effect = top.name if top.kind == "effect" and top.candidate.size else None
    parameters = [top.name] if top.kind == "parameter" else []
    if effect or parameters:
        fit = calibrate(record, added, effect=effect, parameters=parameters, max_nfev=6, evaluator=evaluator)
        fitted = replace(fit.model, name="calibrated", base_dir=str(out))
        for name, values in fit.values.items():
            say(f"  {fitted_line(name, values, fit.intervals.get(name))}")
    else:
        fitted = replace(added, name="calibrated")
    write_model(fitted, model_path)

    say("\n[4/4] calibrated model against the record")
    stage("step 4/4: calibrated model")
    assessed = assess(record, fitted, evaluator.sibling())   # as `rotordrop compare` of it says
    last = assessed.comparison
    _show_assessment(assessed, say)
    add_entry(model_path, last, source="demo: calibrated", model=fitted,
              intervals=fit.intervals if effect or parameters else None)
    entries = latest_per_version(read_history(model_path))
    say("\nerror across model versions:")
    for line in table_lines(entries):
        say(f"  {line}")
    page = write_report(last, staging, history=entries)
    return {"errors": [e["error"] for e in entries], "diagnosis": diagnosis.to_json(), "report": page.name,
            "model": model_path.name, "simulations": evaluator.simulations}
