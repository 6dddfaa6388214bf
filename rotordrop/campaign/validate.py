"""Validation for the intended use (``rotordrop campaign validate``; docs/campaigns.md,
"Validation for the intended use").

Each drop is held out in turn: the model is calibrated on the others (the same parts as
the campaign's calibration, started from its values) and predicts the held-out drop as
its record measures it (``prediction.predict``, with the record: its chain, the rig's noise,
denoised as ``severity`` does).  Per drop and indicator this gives, as ASME V&V 20
tabulates them:

- E = S - D, the comparison error (S the prediction as measured, D the record's value);
- u_val = sqrt(u_num^2 + u_input^2 + u_D^2), the validation uncertainty, and u_pred, the
  spread of twins the prediction cannot tell apart (predictability);
- the model-form part: V&V 20's delta_model lies in E +- u_val, so the drops' spread of
  model-form error beyond what the uncertainties explain is
  s_form^2 = max(0, mean(E^2 - u_val^2 - u_pred^2)).  For the held-out drop it is taken from
  the *other* drops only (a drop never widens its own band);
- the band: 1.96 sqrt(u_val^2 + u_pred^2 + s_form^2) around S, and whether D falls in it.

The coverage over the campaign is the share of (drop, indicator) pairs inside their band.
``s_form`` over all drops is the model-form allowance a prediction adds
(``CalibrationFile.model_form``): the command writes it into the calibration file.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..confidence import INTERVAL_Z
from ..rig import Scenario
from .calibrate import JointFitOptions, calibrate_campaign, evaluators_for
from ..prediction.calibration_file import CalibrationFile
from .campaign_file import Campaign
from ..prediction.predict import predict

REFIT_EVALUATIONS = 6       # least-squares evaluations of a held-out refit (started at the campaign's fit)
HEADLINE = ("D_val_a.A", "D_val_a.B", "V_val_a.A", "V_val_a.B", "impact_velocity_max", "impulse_max",
            "kinetic_energy_max", "F_peak_max")


@dataclass
class Validation:
    campaign: str
    rows: list                        # per drop: record, speed0, its held-out fit and per-indicator entries
    model_form: dict                  # indicator -> s_form over all drops (the allowance predictions add)
    coverage: dict                    # indicator family -> share inside; "all" -> over everything
    simulations: int = 0
    wall_time: float = 0.0
    notes: list = field(default_factory=list)

    def to_json(self) -> dict:
        return {"campaign": self.campaign, "drops": self.rows, "model_form": self.model_form,
                "coverage": self.coverage, "confidence": 0.95, "simulations": self.simulations,
                "wall_time": self.wall_time, "notes": self.notes}


def validate_campaign(campaign: Campaign, calibration: CalibrationFile, workers=None,
                      progress: bool = False, log=None, fmu_paths: dict | None = None) -> Validation:
    """Leave each drop out, refit on the others (from ``campaign.model``, the fitted model,
    at ``calibration``'s values), predict it; V&V 20's table and coverage."""
    if len(campaign.records) < 2:
        raise ValueError("a leave-one-out validation needs at least two drops")
    started = time.perf_counter()
    log = log or (lambda text: None)
    effects = [p["name"] for p in calibration.parts if p["kind"] == "effect"]
    parameters = [p["name"] for p in calibration.parts if p["kind"] == "parameter"]
    evaluators = evaluators_for(campaign, workers, fmu_paths=fmu_paths)
    offsets = {d["record"]: d.get("t_fail_offset", 0.0) for d in calibration.drops}
    held_out, simulations = [], 0
    for k, record in enumerate(campaign.records):
        others = [j for j in range(len(campaign.records)) if j != k]
        log(f"{record.name}: calibrating on {', '.join(campaign.records[j].name for j in others)}")
        fit = calibrate_campaign(replace(campaign, records=[campaign.records[j] for j in others]), effects,
                                 parameters, start=calibration.values, evaluators=[evaluators[j] for j in others],
                                 options=JointFitOptions(ratio=_ratio(calibration), max_nfev=REFIT_EVALUATIONS))
        # the held-out drop's trigger latency is a nuisance of its measurement, not a
        # prediction: it is where the campaign's fit laid that drop's fall.  The physics
        # fails then; the simulated record logs the record's own t_fail (scenario_for's rule)
        offset = float(offsets.get(record.name, 0.0))
        scenario = Scenario(float(record.speed0), float(record.t_fail) + offset, float(record.t_end))
        model = replace(fit.model, base_dir=campaign.model.base_dir, t_fail_offset=offset)
        log(f"{record.name}: predicting {record.speed0:g} rad/s from the others")
        prediction = predict(model, fit.calibration_file(), scenario, record=record, workers=workers,
                             progress=progress)
        simulations += prediction.simulations
        held_out.append((record, fit, prediction))
    rows, model_form, coverage = _table(held_out)
    simulations += sum(e.simulations for e in evaluators)
    return Validation(campaign.name, rows, model_form, coverage, simulations, time.perf_counter() - started)


def _ratio(calibration: CalibrationFile) -> float:
    ratios = [p["ratio"] for p in calibration.parts if p["kind"] == "parameter" and "ratio" in p]
    return float(ratios[0]) if ratios else 5.0


def _table(held_out) -> tuple[list, dict, dict]:
    """The V&V 20 table: per drop and indicator E, u_val, u_pred, s_form (from the other
    drops), the band and whether D is in it; the campaign's s_form; the coverage."""
    names = [n for n in held_out[0][2].bands if all(n in p.bands and p.bands[n].measured is not None
                                                    for _, _, p in held_out)]
    excess = {n: np.array([_excess(p.bands[n]) for _, _, p in held_out]) for n in names}
    rows, inside = [], {}
    for k, (record, fit, prediction) in enumerate(held_out):
        entries = {}
        for name in names:
            band = prediction.bands[name]
            others = np.delete(excess[name], k)
            s_form = math.sqrt(max(0.0, float(np.mean(others)))) if others.size else 0.0
            u_pred = band.predictability
            half = INTERVAL_Z * math.sqrt(band.u_val ** 2 + u_pred ** 2 + s_form ** 2)
            hit = abs(band.error) <= half
            inside.setdefault(_family(name), []).append(hit)
            entries[name] = {"S": band.comparable, "D": band.measured, "E": band.error, "u_val": band.u_val,
                             "u_num": band.numerical, "u_input": band.input, "u_D": band.data, "u_pred": u_pred,
                             "s_form_others": s_form, "band": [band.comparable - half, band.comparable + half],
                             "D_in_band": bool(hit)}
        rows.append({"record": record.name, "speed0": float(record.speed0), "calibrated_on": fit.candidate.drops,
                     "parameters": fit.values, "intervals": fit.intervals, "indicators": entries})
    model_form = {n: math.sqrt(max(0.0, float(np.mean(excess[n])))) for n in names}
    flat = [h for hits in inside.values() for h in hits]
    coverage = {family: float(np.mean(hits)) for family, hits in inside.items()}
    coverage["all"] = float(np.mean(flat)) if flat else float("nan")
    return rows, model_form, coverage


def _excess(band) -> float:
    """E^2 - u_val^2 - u_pred^2: what the uncertainties leave of this drop's error."""
    return band.error ** 2 - band.u_val ** 2 - band.predictability ** 2


def _family(name: str) -> str:
    """'D_val_a.A' -> 'D_val_a'; 'D_val.A.w03' -> 'D_val' (the windows counted together)."""
    return name.split(".")[0]


def headline_rows(validation: Validation) -> list[str]:
    """The text table: per drop, the headline indicators' E, u_val and whether D is in band."""
    lines = []
    for row in validation.rows:
        for name in HEADLINE:
            entry = row["indicators"].get(name)
            if entry is None:
                continue
            lines.append(f"  {row['record']} {name:<20} E = {entry['E']:+.4g}  u_val = {entry['u_val']:.3g}  "
                         f"u_pred = {entry['u_pred']:.3g}  s_form = {entry['s_form_others']:.3g}  "
                         f"{'in band' if entry['D_in_band'] else 'OUTSIDE the band'}")
    return lines
