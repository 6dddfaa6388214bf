"""One answer per question: a model measured against a record (docs/compare.md, "One
answer per question").

Every command that says how well a model explains a record (``compare``, ``diagnose``,
``model calibrate``, the demo and its report) asks the same three questions of it, and
answers them here, by one code path:

1. when did the AMBs fail, given this model?  The failure-instant offset, laid on the
   fall and then fitted by least squares in the offset alone, weighted by the floor
   (``failure_instant.fit_failure_instant``), with its 95 % interval with the model's
   physics as given;
2. what would a correct model still leave?  The floor of the model laid on the fall
   (``fitting.floor``), the one the offset fit was weighed by (a few microseconds from
   the fitted offset change it by far less than its own spread);
3. how far off is it?  The metric's error of its simulation at the evaluator's step
   bound, and the whitened error: each residual divided by its own floor standard
   deviation, then the RMS (about 1 for a correct model; not error / floor band).

    assessment = assess(record, model, new_evaluator(record))
    assessment.error, assessment.whitened, assessment.t_fail_offset, assessment.comparison

A diagnosis or calibration that fitted the model asks the same questions of its result on
a sibling evaluator (``Evaluator.sibling``: the record's chain as estimated, no floor, no
channel gains taken yet), so that ``compare`` of the same model on the same record prints
the same figures.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

from ..analysis.compare import Comparison, attach_floor, compare
from ..analysis.severity import DEFAULT_WINDOW
from ..model_file import ModelSpec
from ..records import DropRecord
from ..simulation import result_to_record
from .calibrate import Fit
from .evaluator import EVALUATION_MAX_STEP, Evaluation, Evaluator
from .failure_instant import fit_failure_instant, offset_interval, offset_report
from .floor import Floor

__all__ = ["Assessment", "assess", "error_phrase", "new_evaluator", "WHITENED_DEFINITION"]

WHITENED_DEFINITION = ("whitened error: each residual over its own floor standard deviation, then the RMS; "
                       "a correct model shows about 1")


@dataclass
class Assessment:
    """A model against a record, as every command reports it.  ``model``: at its failure
    instant (fitted, or as given); ``floor``: what a correct model would still leave;
    ``whitened``: the whitened error (dimensionless); ``evaluation``: the residuals behind
    both (its error is the metric's); ``t_fail_offset``: the offset's report
    (``failure_instant.offset_report``); ``fit``: the offset's fit (None when the offset
    was given).  ``comparison``, the record compared window by window with the model's
    kept simulation (what ``compare`` writes), is made when first asked for."""
    record: DropRecord
    model: ModelSpec
    evaluator: Evaluator
    floor: Floor
    whitened: float
    evaluation: Evaluation
    t_fail_offset: dict
    fit: Fit | None = None
    _comparison: Comparison | None = field(default=None, repr=False)

    @property
    def error(self) -> float:
        """The metric's error (drop-residual/1, dimensionless)."""
        return self.evaluation.error

    @property
    def comparison(self) -> Comparison:
        """The record compared with the model's kept simulation, carrying the offset's
        report, the whitened error and the floor per window."""
        if self._comparison is None:
            comparison = compare_with(self.record, self.model, self.evaluator, window=self.evaluator.window,
                                      weights=self.floor)
            # the figures every command prints: the metric's error of the evaluation (the chain
            # as estimated) and the whitened error judged under the floor, the chain profiled out
            comparison.t_fail_offset, comparison.whitened = self.t_fail_offset, self.whitened
            comparison.error = self.error
            self._comparison = attach_floor(comparison, self.floor)
        return self._comparison

    def compared(self) -> "Assessment":
        """This assessment with its comparison made now (before a block that must not
        simulate: the comparison re-uses the kept simulation, or simulates again)."""
        _ = self.comparison
        return self

    def measurement_chain(self) -> dict:
        """The chain seen through, apart from the physics (``Evaluator.measurement_chain``)."""
        return self.evaluator.measurement_chain(self.model, self.floor)

    def line(self) -> str:
        return error_phrase(self.error, self.whitened, self.floor.band())


def new_evaluator(record: DropRecord, **options) -> Evaluator:
    """The evaluator a command assesses with when it has none: the evaluation step bound
    (``EVALUATION_MAX_STEP``, whose numerical error the floor counts), as a diagnosis or a
    calibration simulates; ``options`` go to ``Evaluator`` (workers, fmu_paths, progress)."""
    return Evaluator(record, max_step=EVALUATION_MAX_STEP, **options)


def assess(record: DropRecord, model: ModelSpec, evaluator: Evaluator, offset: float | None = None) -> Assessment:
    """``model`` against ``record`` on ``evaluator`` (a fresh one, or a sibling: the
    offset fit weighs it by the floor and may take channel gains into its chain).
    ``offset``: the failure-instant offset to trust (s), else (None) it is fitted."""
    if offset is None:
        # from the logged instant, whatever offset the model was fitted at: the answer
        # must not depend on where an earlier fit left it (a model file keeps none)
        model, fit = fit_failure_instant(replace(model, t_fail_offset=0.0), evaluator)
        floor = evaluator.weights   # the floor the fit was weighed by: the aligned model's
        interval = offset_interval(fit.candidate, fit.z, evaluator, floor)
    else:
        model, interval, fit = replace(model, t_fail_offset=offset), None, None
        floor = evaluator.use_floor_of(model)
    evaluation = evaluator.evaluate(model, keep=True)
    report = offset_report(model.t_fail_offset, interval, record.t_fail,
                           evaluator.delay_uncertainty if offset is None else None)
    return Assessment(record, model, evaluator, floor, floor.whitened(evaluation.residuals), evaluation, report, fit)


def error_phrase(error: float, whitened: float, band: float) -> str:
    """The one way an error is printed: the metric with its unit, the whitened error
    named and defined, and the floor band named as what it is."""
    return (f"error {error:.4g} (drop-residual/1, dimensionless); whitened {whitened:.3g} "
            f"(each residual over its floor, RMS: ~1 for a correct model); "
            f"floor band {band:.3g} (the error a correct model would show)")


def compare_with(record: DropRecord, model: ModelSpec, evaluator: Evaluator | None = None,
                 window: float = DEFAULT_WINDOW, weights: Floor | None = None) -> Comparison:
    """compare(record, model), re-using the evaluator's kept simulation when it has one
    (else simulating with the evaluator's FMUs); with an evaluator, the comparison's
    ``measurement_chain`` is the evaluator's (its chain, the hum and the channel gains
    fitted under ``weights``, default its floor: ``Evaluator.measurement_chain``), and the
    simulation is read through the gains that floor's profile finds (``chain_profile``):
    the comparison shown is the one judged."""
    result = evaluator.kept_result(model) if evaluator is not None else None
    if result is None:
        return compare(evaluator.case if evaluator else record, model, window=window,
                       fmu_paths=evaluator.fmu_paths if evaluator else None)
    chain = profiled_chain(evaluator, model, weights if weights is not None else evaluator.weights)
    simulated = result_to_record(replace(result, model=model), noise=False, name=f"{record.name}-model",
                                 chain=chain)
    comparison = compare(evaluator.case, model, simulated=simulated, window=window)
    comparison.measurement_chain = evaluator.measurement_chain(model, weights)
    return comparison


def profiled_chain(evaluator: Evaluator, model: ModelSpec, weights: Floor | None):
    """The evaluator's chain with the gains ``weights``' profile finds against ``model``
    (the chain as it is without a profile)."""
    profile = weights.profile if weights is not None else None
    if profile is None:
        return evaluator.chain
    gains = dict(evaluator.chain.gains)
    for c, value in zip(profile.channels, profile.step(evaluator.evaluate(model).residuals)):
        gains[c] = gains.get(c, 1.0) + float(value)      # the profile steps the chain's gain
    return replace(evaluator.chain, gains=gains)
