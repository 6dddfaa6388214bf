"""A bearing's life tracked drop by drop (docs/life.md; the API behind ``rotordrop life
diagnose``)::

    from rotordrop.life.track import track_history
    tracking = track_history(read_history("BB-0042.toml"))
    tracking.to_json()

The bearing's set (the effects and rig parameters that describe its state) is what the
drops' diagnoses claim.  Drop by drop, in order:

1. the set is calibrated on the drop alone (``campaign.calibrate``: a campaign of one, the
   failure instant its own nuisance), starting from the previous drop's model;
2. where that does not explain the drop (whitened error above the diagnosis policy's ``explained``,
   or a parameter pinned at a bound), or the set is empty, the drop is diagnosed alone
   from the new bearing's model (``fitting.diagnose``), what it claims joins the set, and
   the drop is calibrated again;
3. drops calibrated while the set was smaller are calibrated again with the whole set.

Then, per parameter of the set (``life.parameters``), the consistency check's chi-square
test of one value for all drops (``campaign.consistency``, 1 % false flags) says whether
it drifts; the weighted line against drop number gives the slope's 95 % interval
(``life.trend``; a change point where one slope does not fit).  A drop's conditions, its
speed and its failure instant, are reported apart: the model is simulated at each drop's
own speed and failure instant, so what is left to drift is the bearing's.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..analysis.severity import DEFAULT_WINDOW
from ..campaign.calibrate import calibrate_campaign
from ..campaign.campaign_file import Campaign
from ..campaign.consistency import DropFit, consistency
from ..effects import get_effect
from ..errors import InputError
from ..fitting.evaluator import EVALUATION_MAX_STEP, Evaluator
from ..fitting.policy import DEFAULT_POLICY
from ..model_file import ModelSpec
from ..parameter_units import unit_of
from ..progress import progress as progress_of
from . import parameters as trend_parameters
from .history_file import History
from .indicators import indicator_table
from .trend import change_point, weighted_line


FORMAT = "rotordrop-life/1"


@dataclass
class DropState:
    """One drop's calibration of the bearing's set: physical values, covariance, intervals."""
    number: int
    record: str
    path: str | None
    speed0: float                 # rad/s: a condition of the drop
    t_fail: float                 # s, logged: a condition
    t_end: float                  # s, the record's end
    model: ModelSpec
    names: list
    values: np.ndarray
    covariance: np.ndarray
    intervals: dict
    whitened: float
    t_fail_offset: float          # s: fitted, a condition
    t_fail_offset_interval: list | None
    diagnosis: dict | None = None
    set_size: int = 0
    pinned: list = field(default_factory=list)    # parameters at a bound: the set cannot give what the drop asks

    def to_json(self) -> dict:
        return {"drop": self.number, "record": self.record, "path": self.path,
                "conditions": {"speed0": self.speed0, "t_fail": self.t_fail, "t_fail_offset": self.t_fail_offset,
                               "t_fail_offset_interval": self.t_fail_offset_interval},
                "values": {n: float(v) for n, v in zip(self.names, self.values)},
                "covariance": np.asarray(self.covariance, float).tolist(), "t_end": self.t_end,
                "intervals": self.intervals, "whitened_error": self.whitened, "pinned": self.pinned, "diagnosis": self.diagnosis,
                "model": self.model.describe()}


@dataclass
class Tracking:
    history: History
    effects: list
    parameters: list
    drops: list                   # DropState, in order
    drift: list = field(default_factory=list)
    indicators: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)
    simulations: int = 0
    wall_time: float = 0.0
    window: float = DEFAULT_WINDOW
    explained: float = DEFAULT_POLICY.explained   # the evaluators' policy's: a drop explained by the bearing's set

    @property
    def drifting(self) -> list[str]:
        return [d["parameter"] for d in self.drift if d["drifting"]]

    def to_json(self) -> dict:
        return {"format": FORMAT, "history": self.history.name, "source": self.history.source,
                "bearing_pair": self.history.bearing_pair, "ordered_by": self.history.ordered_by,
                "model": self.history.model.describe(),
                "bearing_set": {"effects": self.effects, "parameters": self.parameters},
                "drifting": self.drifting, "drift": self.drift, "drops": [d.to_json() for d in self.drops],
                "indicators": self.indicators, "notes": self.notes, "explained_below": self.explained, "window": self.window,
                "simulations": self.simulations, "wall_time": self.wall_time}


def claims_of(diagnosis) -> tuple[list, list, list]:
    """(effects, rig parameters) a drop's diagnosis adds to the bearing's set, and what it
    claims that belongs to the drop alone (a measurement effect, an effect without
    parameters)."""
    effects, own = [], []
    for name in diagnosis.missing_effects:
        effect = get_effect(name)
        (own if effect.kind in ("measurement", "structural") or not effect.parameters else effects).append(name)
    return effects, list(diagnosis.recalibrate), own


def fit_drop(drop, model: ModelSpec, effects, parameters, evaluator) -> DropState:
    """The bearing's set calibrated on one drop, from ``model``'s values."""
    fit = calibrate_campaign(Campaign(drop.record.name, [drop.record], model), effects, parameters,
                             evaluators=[evaluator])
    physical = fit.candidate.physical
    z = fit.z[:physical.physical_size]
    row = fit.drops[0]
    return DropState(drop.number, drop.record.name, str(drop.record.path) if drop.record.path else None,
                     drop.speed0, float(drop.record.t_fail), float(drop.record.t_end), fit.model, trend_parameters.names_of(physical),
                     trend_parameters.physical_vector(physical, z),
                     trend_parameters.physical_covariance(physical, z, fit.covariance), fit.intervals,
                     float(row["whitened"]), float(row["t_fail_offset"]), row.get("t_fail_offset_interval"),
                     set_size=len(effects) + len(parameters), pinned=physical.pinned(z))


def track_history(history: History, workers=None, progress: bool = False, log=None, diagnose=None,
                  evaluators: list | None = None, window: float = DEFAULT_WINDOW,
                  candidates: dict | None = None) -> Tracking:
    """The module doc's steps over ``history``.  ``diagnose``: the single-drop diagnosis
    (default ``fitting.diagnose.diagnose``; a test passes its own); ``evaluators``: one per
    drop (default: co-simulations of each record); ``candidates``: the diagnoses' keyword
    arguments ``effects`` and ``parameters`` (default: the whole catalog, the default rig
    parameters)."""
    started = time.perf_counter()
    if diagnose is None:
        from ..fitting.diagnose import diagnose   # here: a test's stand-in needs none of it
    evaluators = evaluators or [Evaluator(d.record, workers=workers, max_step=EVALUATION_MAX_STEP)
                                for d in history.drops]
    tracker = _Tracker(history, diagnose, dict(candidates or {}, progress=progress, limits=False),
                       log or (lambda text: None))
    model, states = history.model, []
    with progress_of(f"life of {history.name} ({len(history.drops)} drops)", enabled=progress):
        for drop, evaluator in zip(history.drops, evaluators):   # every simulation counts in the bar
            state = tracker.drop(drop, model, evaluator, [s for s in states if s is not None])
            states.append(state)
            model = state.model if state is not None else model
        states = _complete(history, states, tracker.effects, tracker.parameters, evaluators, tracker.log)
    explained = evaluators[0].policy.explained
    for state in states:
        if state.whitened > explained:
            tracker.notes.append(f"drop {state.number} ({state.record}): the bearing's set leaves "
                                 f"{state.whitened:.3g} floor units; its diagnosis found nothing more to claim")
    tracking = Tracking(history, tracker.effects, tracker.parameters, states, drift_of(states), notes=tracker.notes,
                        window=window, explained=explained)
    tracking.indicators = indicator_table(history, window)
    tracking.simulations = sum(getattr(e, "simulations", 0) for e in evaluators)
    tracking.wall_time = time.perf_counter() - started
    return tracking


@dataclass
class _Tracker:
    """The bearing's set as it grows over the drops, and the notes on the way."""
    history: History
    diagnose: object
    options: dict                 # the diagnoses' keyword arguments
    log: object
    effects: list = field(default_factory=list)
    parameters: list = field(default_factory=list)
    notes: list = field(default_factory=list)

    def drop(self, drop, model: ModelSpec, evaluator, before: list) -> DropState | None:
        """Steps 1 and 2 of the module doc on one drop (None: nothing to calibrate yet);
        ``before``: the earlier drops' states."""
        state = fit_drop(drop, model, self.effects, self.parameters, evaluator) if self.effects or self.parameters \
            else None
        explained = evaluator.policy.explained
        if state is not None and (state.whitened > explained or state.pinned):
            state = self._from_the_trend(drop, state, evaluator, before)
        if state is None or state.whitened > explained or state.pinned:
            self.log(f"drop {drop.number} ({drop.record.name}): " + ("diagnosed" if state is None else
                     f"the set leaves {state.whitened:.3g} floor units; diagnosed"))
            found = self.diagnose(drop.record, self.history.model, evaluator=evaluator, **self.options)
            self._claim(drop, found)
            if not (self.effects or self.parameters):
                self.notes.append(f"drop {drop.number} ({drop.record.name}): diagnosed, nothing to calibrate")
                return None
            state = fit_drop(drop, _merged(model, found.final_model), self.effects, self.parameters, evaluator)
            state.diagnosis = {"missing_effects": list(found.missing_effects), "recalibrate": list(found.recalibrate),
                               "unexplained": found.unexplained, "whitened_error": found.final_whitened}
        self.log(f"drop {drop.number} ({drop.record.name}): " +
                 ", ".join(f"{n} {v:.4g}" for n, v in zip(state.names, state.values)) +
                 f" (whitened {state.whitened:.3g})")
        return state

    def _from_the_trend(self, drop, state: DropState, evaluator, before: list) -> DropState:
        """A drop the set's fit from the previous drop's values does not explain, fitted
        again from the last two drops' values carried on to this one: a drop is chaotic
        enough that a start one drop's wear away can end in another minimum (W06 from
        W05's values: 19.8 floor units; from the diagnosis's: 0.78).  The better fit."""
        size = len(self.effects) + len(self.parameters)
        last = [s for s in before if s.set_size == size][-2:]
        if len(last) < 2 or last[1].number == last[0].number:
            return state
        step = (last[1].values - last[0].values) * (drop.number - last[1].number) / (last[1].number - last[0].number)
        try:
            start = trend_parameters.model_with(last[1].model, self.effects, self.parameters, last[1].values + step)
        except InputError:          # carried on, a value leaves its range: no second start
            return state
        self.log(f"drop {drop.number} ({drop.record.name}): {state.whitened:.3g} floor units from the previous "
                 "drop's values; fitted again from the last two drops' trend")
        again = fit_drop(drop, start, self.effects, self.parameters, evaluator)
        return again if again.whitened < state.whitened else state

    def _claim(self, drop, found) -> None:
        new_effects, new_parameters, own = claims_of(found)
        self.effects += [e for e in new_effects if e not in self.effects]
        self.parameters += [p for p in new_parameters if p not in self.parameters]
        if own:
            self.notes.append(f"drop {drop.number} ({drop.record.name}): {', '.join(own)} claimed by its diagnosis "
                              "belong to that drop alone (its sensors), not to the bearing")


def _merged(previous: ModelSpec, diagnosed: ModelSpec) -> ModelSpec:
    """The previous drop's model with the diagnosis's effects and rig values on top."""
    model = previous.with_effects(diagnosed.effects)
    return replace(model.with_parameters(diagnosed.parameters), t_fail_offset=diagnosed.t_fail_offset)


def _complete(history, states, effects, parameters, evaluators, log) -> list[DropState]:
    """``states`` (per drop, None where nothing was calibrated) with every drop calibrated
    with a smaller set than the final one, or not at all, calibrated again with the whole
    set, going back from the first drop that had it, each from its later neighbour's model."""
    size = len(effects) + len(parameters)
    first_full = next((k for k, s in enumerate(states) if s is not None and s.set_size == size), None)
    if first_full is None:
        return [s for s in states if s is not None]
    out = list(states)
    model = states[first_full].model
    for k in range(first_full - 1, -1, -1):
        drop = history.drops[k]
        log(f"drop {drop.number} ({drop.record.name}): calibrated again with the whole set")
        out[k] = fit_drop(drop, model, effects, parameters, evaluators[k])
        out[k].diagnosis = states[k].diagnosis if states[k] is not None else None
        model = out[k].model
    return out


def drift_of(states: list[DropState]) -> list[dict]:
    """Per parameter of the set: the drops' values, the chi-square test of one value, the
    weighted line against drop number and, where one slope does not fit, the change point."""
    if not states:
        return []
    names = states[0].names
    numbers = np.array([s.number for s in states], float)
    fits = [DropFit(s.record, s.speed0, s.values, s.covariance, {}, {}) for s in states]
    checks = consistency(fits, names) if len(states) >= 2 else [{"flagged": False, "p_value": None, "chi2": None}
                                                                   for _ in names]
    out = []
    for k, (name, check) in enumerate(zip(names, checks)):
        values = np.array([s.values[k] for s in states])
        sigma = np.sqrt(np.maximum([s.covariance[k, k] for s in states], 0.0))
        entry = {"parameter": name, "unit": _unit(name), "drifting": bool(check["flagged"]),
                 "one_value": {"chi2": check.get("chi2"), "dof": check.get("dof", 0), "p_value": check.get("p_value"),
                               "weighted_mean": _mean(values, sigma)},
                 "drops": [{"drop": int(n), "value": float(v), "std": float(s)}
                           for n, v, s in zip(numbers, values, sigma)]}
        if len(states) >= 3 and np.all(sigma > 0):
            line = weighted_line(numbers, values, sigma)
            entry["trend"] = scaled(line).to_json(entry["unit"])
            entry["trend"]["birge_ratio"] = birge_ratio(line)
            if not line.fits:
                entry["change_point"] = change_point(numbers, values, sigma)
        out.append(entry)
    return out


def birge_ratio(line) -> float:
    """sqrt(chi^2 / dof) of a line, at least 1: how much wider the drops scatter about it
    than their intervals say."""
    return float(max(1.0, np.sqrt(line.chi2 / line.dof))) if line.dof > 0 else 1.0


def scaled(line):
    """The line with its covariance widened by the Birge ratio squared: a scatter the
    drops' intervals do not hold (the model's form, not the noise) widens the slope's
    interval as it widens the drops' spread."""
    return replace(line, covariance=line.covariance * birge_ratio(line) ** 2)


def _mean(values, sigma) -> float | None:
    if not np.all(sigma > 0):
        return None
    w = 1.0 / sigma ** 2
    return float(np.sum(w * values) / np.sum(w))


def _unit(name: str) -> str:
    part, parameter = name.split(".", 1)
    return unit_of(part, parameter)
