"""The failure instant as a nuisance of every evaluation (docs/diagnosis.md, "The failure
instant").

A record's ``t_fail`` is a trigger; the AMBs let go some latency later, which no user
knows to 0.05 ms.  So the offset of the physical failure from the logged one is measured:
first from the data, by laying the model's own fall onto the record's
(``analysis.onset``: a time shift, no new co-simulation), then refined by least squares
in the offset alone through the co-simulation (the baseline), or jointly with a
candidate's parameters (every fit takes it as its last coordinate,
``calibrate.Candidate.timed``).  An AMB decay is a shape, not a delay: the offset is fitted
beside it, so a decay is claimed only where its shape, not a shift, is what the record
shows.

    model, fit = fit_failure_instant(model, evaluator)      # model.t_fail_offset set
    report = offset_report(interval, model.t_fail_offset)
"""
from __future__ import annotations

from ..model_file import ModelSpec
from .calibrate import Fit, fit_candidate, offset_candidate
from ..chain.estimate import widen_for_probe_delay
from .evaluator import Evaluator
from .gains import GainFit, gains_profiled
from .uncertainty import parameter_intervals


def fit_failure_instant(model: ModelSpec, evaluator: Evaluator, weigh: bool = True) -> tuple[ModelSpec, Fit]:
    """The model's failure-instant offset fitted to the record: aligned on the fall, the
    floor taken there (``weigh``: the evaluator weighs by it from then on), then least
    squares in the offset alone.  Returns the model at the fitted offset and the fit."""
    model = evaluator.aligned(model)
    if weigh:
        evaluator.use_floor_of(model)
    candidate = offset_candidate(model)
    fit = fit_candidate(candidate, evaluator, candidate.off_z(), max_nfev=evaluator.policy.baseline_evaluations)
    if weigh:
        measure_gains(fit.model, evaluator)
    return fit.model, fit


def measure_gains(model: ModelSpec, evaluator: Evaluator) -> GainFit | None:
    """The channel gains the record shows against ``model`` (``gains.fit_gains``, by
    re-measuring under the evaluator's floor), taken into the evaluator's chain where their
    interval excludes 1 and, with them, ``model`` explains the record (whitened error <=
    the policy's ``explained``): then no physics is missing and the gains are the record's, so no
    candidate stands in for a probe's calibration.  Where the model does not explain the
    record, physics is looked for first: a gain never takes what a physical effect could
    explain (on D06, a soft mount, the baseline's y gains came out at 1.017 and would
    have stood in for the mount).  The floor is then taken again through that chain."""
    if gains_profiled(evaluator):      # every comparison fits them already (chain.zeros)
        return None
    found = evaluator.fit_gains(model, evaluator.weights)
    if found is not None and found.significant() and found.whitened_after <= evaluator.policy.explained:
        evaluator.use_gains(found.significant())
        evaluator.use_floor_of(model)
    return found


def offset_interval(candidate, z, evaluator, floor) -> list[float]:
    """The 95 % interval (s) of a timed candidate's failure-instant offset at its fit z."""
    return parameter_intervals(candidate, z, evaluator, floor)["t_fail_offset"]["t_fail_offset"]


def offset_report(value: float, interval: list[float] | None, logged_t_fail: float,
                  probe_delay: dict | None = None) -> dict:
    """The JSON's ``t_fail_offset``: the fitted offset (s), its 95 % interval, the logged
    and the physical failure instants, and whether the logged one is off by more than the
    interval (zero outside it).  ``probe_delay``: the delay uncertainty of an estimated
    probe filter (``Evaluator.delay_uncertainty``), which the offset cannot be told from:
    the interval carries it (``chain.spectrum.widen_for_probe_delay``), and the fit's own
    interval is kept as ``fit_interval``."""
    widened = widen_for_probe_delay(interval, value, probe_delay)
    off = widened is not None and not widened[0] <= 0.0 <= widened[1]
    return {"value": value, "interval": widened, "logged_t_fail": logged_t_fail,
            "physical_t_fail": logged_t_fail + value, "logged_is_off": bool(off),
            **({"fit_interval": interval, "probe_delay": probe_delay} if widened is not interval else {})}


def with_joint_interval(report: dict, joint: list[float] | None, probe_delay: dict | None = None) -> dict:
    """``report`` (``offset_report``, the offset with the model's physics as given) with
    the 95 % interval of a joint fit beside it (``joint_interval``, s: the offset fitted
    with the claimed parameters free, so wider), widened for the probe delay alike.  The
    claim that the logged t_fail is off is then the joint interval's: the physical
    failure instant is uncertain by the parameters' uncertainty too (on D02, a side load,
    the offset given the fitted load was -0.011 ms [-0.020, -0.001], with the load free
    [-0.030, +0.008]); the model-given verdict is kept as ``logged_is_off_given_the_model``."""
    if joint is None:
        return report
    widened = widen_for_probe_delay(joint, report["value"], probe_delay)
    return {**report, "joint_interval": widened, "logged_is_off": bool(not widened[0] <= 0.0 <= widened[1]),
            "logged_is_off_given_the_model": report["logged_is_off"]}


def offset_line(report: dict) -> str:
    """One line for the text output."""
    value, interval = report["value"], report["interval"]
    span = f" (95 % {interval[0] * 1e3:+.3f} .. {interval[1] * 1e3:+.3f} ms)" if interval else ""
    joint = report.get("joint_interval")
    if joint and interval and [f"{v * 1e3:+.3f}" for v in joint] != [f"{v * 1e3:+.3f}" for v in interval]:
        span = (f" (95 % {interval[0] * 1e3:+.3f} .. {interval[1] * 1e3:+.3f} ms with the model's parameters as "
                f"fitted, {joint[0] * 1e3:+.3f} .. {joint[1] * 1e3:+.3f} ms with them free)")
    # without a joint fit the interval holds the model's parameters as given: so does the verdict
    given = "" if joint else "with this model, "
    verdict = (f"{given}the record's t_fail is off by more than that: the AMBs failed at "
               f"{report['physical_t_fail']:.6g} s, not {report['logged_t_fail']:.6g} s"
               if report["logged_is_off"] else f"{given}the record's t_fail is consistent with the data")
    carried = (f", carrying the estimated probe filter's delay ({report['probe_delay']['delay'] * 1e6:.0f} us, "
               f"not known better than its bandwidth and its realisation)" if report.get("probe_delay") else "")
    return f"failure instant: t_fail {value * 1e3:+.3f} ms{span}{carried}; {verdict}"
