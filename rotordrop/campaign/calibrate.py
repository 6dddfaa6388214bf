"""The joint calibration of a campaign (``rotordrop campaign calibrate``; docs/campaigns.md).

    fit = calibrate_campaign(campaign, effects=["contact_friction", "side_load"])
    fit.model, fit.values, fit.intervals, fit.drops
    calibrate_campaign(campaign, parameters=["contact_stiffness"],
                       options=JointFitOptions(ratio=3.0, max_nfev=20, workers=2, progress=True))

The shared physical parameters and each drop's failure-instant offset are fitted together
by bounded least squares over the drops' stacked whitened residuals
(``campaign.joint``).  Each drop starts at the offset where the start model's fall lies on
its record, and is weighed by its own floor there; the intervals are taken under the
drops' floors at the fit, so each drop's evidence counts as its own floor allows.
"""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace

import numpy as np

from ..effects import get_effect

from ..fitting.calibrate import (Candidate, CalibrationError, effect_candidate, fit_candidate, joint_candidate,
                                 parameter_candidate, start_of)
from ..fitting.coordinates import DEFAULT_RATIO
from ..fitting.evaluator import EVALUATION_MAX_STEP, Evaluator
from ..fitting.uncertainty import parameter_uncertainty
from ..model_file import ModelSpec
from ..progress import progress as progress_of
from ..prediction.calibration_file import CalibrationFile, fitted_z, parts_of
from .campaign_file import Campaign
from .consistency import DropFit
from .joint import CampaignCandidate, StackedEvaluator, offset_name

MAX_EVALUATIONS = 12        # least-squares evaluations of the joint fit
DROP_FLOOR_ROUNDS = 3       # a drop-by-drop fit's refits under its own floor (converged in 1-2 on C05-C07)


@dataclass(frozen=True)
class JointFitOptions:
    """How a campaign fit runs: rig parameters within x/÷ ``ratio`` of their nominal, at
    most ``max_nfev`` least-squares evaluations; when it makes its own evaluators, on
    ``workers`` processes with ``fmu_paths`` ({FMU kind: file}, default the Python FMUs);
    ``progress``: one bar over its simulations."""
    ratio: float = DEFAULT_RATIO
    max_nfev: int = MAX_EVALUATIONS
    workers: int | None = None
    progress: bool = False
    fmu_paths: dict | None = None
    floor_rounds: int = 0         # refits under the floor at the fit, until it stops moving (converged)
    weigh_at_start: bool = False  # the first fit under the floor at its start (default: at the model's)


@dataclass
class CampaignCalibration:
    model: ModelSpec                  # the shared physical model (no drop's offset)
    candidate: CampaignCandidate
    z: np.ndarray
    covariance: np.ndarray            # of the physical z (95 % half-widths = 1.96 sqrt(diag))
    values: dict                      # part -> {parameter: value}
    intervals: dict                   # part -> {parameter: [low, high]} (95 %)
    drops: list                       # per drop: record, offset, its interval, errors before and after
    evaluations: int
    simulations: int
    whitened: float                   # the stacked error left, in floor units
    floor: object = None              # the drops' floors at the fit (joint.StackedFloor)

    def calibration_file(self) -> CalibrationFile:
        parts = parts_of(self.candidate.physical)
        return CalibrationFile(parts, fitted_z(parts, self.model, self.values),
                               self.covariance.tolist(), self.values, self.intervals, self.drops,
                               {d["record"]: parts for d, parts in zip(self.drops, self.floor.parts_per_drop())})

    def models(self) -> list[ModelSpec]:
        """Each drop's model: the shared one at that drop's fitted offset."""
        return [replace(self.model, t_fail_offset=d["t_fail_offset"]) for d in self.drops]


def physical_candidate(model: ModelSpec, effects=(), parameters=(), ratio: float = DEFAULT_RATIO) -> Candidate:
    """The shared part of a campaign fit: ``effects`` (switched on if the model lacks
    them) and rig ``parameters`` (within x/÷ ``ratio``)."""
    if not effects and not parameters:
        raise CalibrationError("nothing to calibrate: name an --effect and/or --parameter keys")
    parts = []
    for name in effects:
        effect = get_effect(name)
        if effect.kind == "structural" or not effect.parameters:
            raise CalibrationError(f"effect {name} has no parameters to fit; use 'rotordrop model add-effect'")
        if effect.kind == "measurement":
            raise CalibrationError(f"effect {name} is a measurement effect: it belongs to one drop's sensors, "
                                   "not to the machine a campaign shares")
        parts.append(effect_candidate(model, name))
    parts += [parameter_candidate(model, key, ratio) for key in parameters]
    return parts[0] if len(parts) == 1 else joint_candidate(model, parts)


def start_values(candidate: Candidate, model: ModelSpec, start: dict | None = None) -> dict:
    """Where the fit starts: ``start`` (part -> values), else the model's, else typical."""
    out = {part.name: start_of(part, model, (start or {}).get(part.name)) for part in candidate.parts or [candidate]}
    return out if candidate.parts else out[candidate.name]


def evaluators_for(campaign: Campaign, workers=None, progress=None, fmu_paths=None) -> list[Evaluator]:
    return [Evaluator(r, progress=progress, workers=workers, fmu_paths=fmu_paths, max_step=EVALUATION_MAX_STEP)
            for r in campaign.records]


def calibrate_campaign(campaign: Campaign, effects=(), parameters=(), start: dict | None = None,
                       evaluators: list | None = None, options: JointFitOptions | None = None) -> CampaignCalibration:
    """Fit the shared ``effects`` and rig ``parameters`` (default: the campaign's
    ``[shared]``) of ``campaign.model`` to all its drops at once, each drop with its own
    failure-instant offset.  ``start``: part -> parameter values to start from (default:
    the model's, else typical); ``evaluators``: one per record, to share simulations with
    an earlier or later fit of the same records; ``options``: the ratio, the evaluation
    budget, the workers, the progress bar."""
    options = options or JointFitOptions()
    model = campaign.model
    if not effects and not parameters:      # nothing named: what the campaign file shares
        effects, parameters = campaign.effects, campaign.parameters
    effects, parameters = list(effects), list(parameters)
    physical = physical_candidate(model, effects, parameters, options.ratio)
    evaluators = evaluators or evaluators_for(campaign, options.workers, fmu_paths=options.fmu_paths)
    stacked = StackedEvaluator(evaluators)
    # every simulation of the evaluators counts in it, the given evaluators' too
    with progress_of(f"joint fit to {len(evaluators)} drops", enabled=options.progress):
        before = stacked.submit(tuple(model for _ in evaluators), keep=True)
        aligned = _aligned(evaluators, model)
        if stacked.weights is None:
            stacked.use_floors_of(aligned)
        candidate = CampaignCandidate(physical, campaign.names)
        z0 = candidate.to_z(start_values(physical, model, start), [m.t_fail_offset for m in aligned])
        if candidate.angles:
            z0 = phase_start(candidate, stacked, z0)
        z0 = np.clip(z0, *candidate.bounds())
        weights = stacked.floor_of(candidate.model(z0)) if options.weigh_at_start else None
        fit = fit_candidate(candidate, stacked, z0, max_nfev=options.max_nfev, weights=weights)
        fit, floor = converged(candidate, stacked, fit, options)
        intervals, covariance = parameter_uncertainty(candidate, fit.z, stacked, floor)
        after = stacked.evaluate(fit.model)
        start_eval = stacked.evaluate(tuple(aligned))
        before.result()
    drops = _drop_rows(campaign, candidate, fit.z, intervals, floor, start_eval, after)
    values = fit.values if physical.parts else {physical.name: fit.values}
    n = physical.physical_size
    name = model.name if model.name.endswith("calibrated") else f"{model.name}-calibrated"
    shared = [k for k in intervals if not k.startswith("t_fail_offset")]
    return CampaignCalibration(replace(candidate.shared_model(fit.z), name=name), candidate, np.asarray(fit.z),
                               covariance[:n, :n], values, {k: intervals[k] for k in shared}, drops,
                               fit.evaluations, stacked.simulations, floor.whitened(after.residuals),
                               floor)


CONVERGED_STEP = 1e-3       # z: the fit's own xtol; a refit moving less has converged


def converged(candidate, stacked, fit, options: JointFitOptions):
    """(the fit, the floor at it), refitted up to ``options.floor_rounds`` times under the
    floor at its own point until it moves less than CONVERGED_STEP in z.  A fit weighed by
    the start's floor (the baseline's, or the joint fit's) stops where that floor's
    minimum is, not the drop's own: its interval, taken under the floor at the fit, then
    has the value at one end (the objective there still falls towards the other).  Each
    refit starts at the last point, so it never ends worse under its floor."""
    floor = stacked.floor_of(fit.model)
    for _ in range(options.floor_rounds):
        again = fit_candidate(candidate, stacked, fit.z, max_nfev=options.max_nfev, weights=floor)
        moved = float(np.max(np.abs(np.asarray(again.z) - np.asarray(fit.z)))) if np.size(fit.z) else 0.0
        fit = again
        floor = stacked.floor_of(fit.model)
        if moved < CONVERGED_STEP:
            break
    return fit, floor


PHASE_STARTS = 8           # angles tried for each drop's phase of a rotating load


def phase_start(candidate: CampaignCandidate, stacked: StackedEvaluator, z0) -> np.ndarray:
    """Each drop's phase of each rotating load, started at the best of PHASE_STARTS angles.

    The misfit is periodic in a phase, with as many minima as maxima: a local fit
    started on the wrong side converges to a wrong phase.  With every shift at zero, drop
    k's phase is the shared one, and its residual depends on no other drop's: so one sweep
    of the shared angle over PHASE_STARTS values gives every drop its own best angle, the
    first drop's becomes the shared phase and the others' their shifts from it."""
    values, offsets = candidate.values(z0), candidate.offsets(z0)
    angles = 2 * np.pi * np.arange(PHASE_STARTS) / PHASE_STARTS - np.pi
    shifts = np.zeros((len(offsets), len(candidate.angles)))
    for index, (part, angle) in enumerate(candidate.angles):
        trials = []
        for a in angles:
            tried = _with_value(values, part, angle, float(a), candidate.physical.parts)
            trials.append((tried, stacked.submit(candidate.model(candidate.to_z(tried, offsets)))))
        scores = np.array([[float(np.sum(e.objective(p) ** 2)) for e, p in zip(stacked.evaluators, f.result().parts)]
                           for _, f in trials])          # (angle, drop)
        best = angles[np.argmin(scores, axis=0)]
        values = _with_value(values, part, angle, float(best[0]), candidate.physical.parts)
        shifts[:, index] = np.remainder(best - best[0] + np.pi, 2 * np.pi) - np.pi
        z0 = candidate.to_z(values, offsets, shifts)
    return z0


def _with_value(values: dict, part: str, name: str, value: float, joint: bool) -> dict:
    if not joint:
        return {**values, name: value}
    return {**values, part: {**values[part], name: value}}


def _aligned(evaluators: list, model: ModelSpec) -> list[ModelSpec]:
    """``model`` at each drop's fall (``Evaluator.aligned``), the drops side by side."""
    with ThreadPoolExecutor(len(evaluators)) as threads:
        return list(threads.map(lambda e: e.aligned(model), evaluators))


def _drop_rows(campaign, candidate, z, intervals, floor, start_eval, after) -> list[dict]:
    rows = []
    for record, offset, member, first, last in zip(campaign.records, candidate.offsets(z), floor.members,
                                                    start_eval.parts, after.parts):
        interval = intervals.get(offset_name(record.name), {}).get("t_fail_offset")
        rows.append({"record": record.name, "path": str(record.path) if record.path else None,
                     "speed0": float(record.speed0), "t_fail": float(record.t_fail), "t_end": float(record.t_end),
                     "t_fail_offset": float(offset), "t_fail_offset_interval": interval,
                     "error_before": first.error, "whitened_before": member.whitened(first.residuals),
                     "error": last.error, "whitened": member.whitened(last.residuals)})
    for k, row in enumerate(rows):      # each drop's own phase of every rotating load
        model = candidate.drop_model(candidate.shared_model(z), z, k)
        row["phases"] = {f"{part}.{angle}": model.effects[part][angle] for part, angle in candidate.angles}
    return rows


def drop_by_drop(campaign: Campaign, effects=(), parameters=(), evaluators: list | None = None,
                 start: dict | None = None, options: JointFitOptions | None = None) -> list[CampaignCalibration]:
    """Each drop fitted alone (a campaign of one, its evaluator shared with the joint
    fit's): the consistency check's input (``campaign.consistency``).  Each is refitted
    under the floor at its own fit until converged (``converged``): the check compares
    the drops' values by their intervals, so each must be a minimum of its own drop."""
    options = options or JointFitOptions()
    evaluators = evaluators or evaluators_for(campaign, options.workers)
    # as before, the drops' fits draw no bars of their own
    alone = replace(options, progress=False, floor_rounds=max(options.floor_rounds, DROP_FLOOR_ROUNDS),
                    weigh_at_start=True)
    with ThreadPoolExecutor(len(evaluators)) as threads:
        return list(threads.map(
            lambda re: calibrate_campaign(replace(campaign, records=[re[0]]), effects, parameters, start,
                                          evaluators=[re[1]], options=alone),
            zip(campaign.records, evaluators)))


def drop_fit(fit: CampaignCalibration):
    """A one-drop calibration as the consistency check's ``DropFit``."""
    n = fit.candidate.physical_size
    return DropFit(fit.drops[0]["record"], fit.drops[0]["speed0"], np.asarray(fit.z[:n]), fit.covariance,
                   fit.values, fit.intervals)
