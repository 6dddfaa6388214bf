"""A prediction assembled from its simulations (docs/predictions.md, "The band, part by
part"): the value run's indicators, and per indicator the input, numerical,
predictability, model-form and data parts of its 95 % band (``bands.Band``)."""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..chain.estimate import effective_chain
from ..analysis.severity import severity_indicators
from ..model_file import ModelSpec
from ..records import DropRecord
from ..chain.model import rig_chain
from ..rig import Scenario
from ..simulation import result_to_record
from ..chain.instruments import logged_t_fail
from . import bands
from .calibration_file import CalibrationFile, model_form_std
from .indicators import indicator_values, unit_of, vector
from .plan import InputPlan, PredictionOptions, numerical_options

FORMAT = "rotordrop-prediction/1"
ROLES = ("input", "numerical", "predictability")


@dataclass
class Prediction:
    scenario: Scenario
    model: ModelSpec
    bands: dict                       # indicator -> bands.Band
    method: dict
    notes: list
    severity: dict                    # the value run's severity JSON
    calibration: dict | None = None
    simulations: int = 0
    wall_time: float = 0.0
    input_values: np.ndarray | None = None   # the input runs' indicators (rows: runs, columns: bands' order)

    def to_json(self) -> dict:
        return {"format": FORMAT, "model": self.model.describe(),
                "scenario": {"speed0": self.scenario.speed0, "t_fail": self.scenario.t_fail,
                             "t_end": self.scenario.t_end},
                "calibration": self.calibration, "method": self.method, "notes": self.notes,
                "indicators": {name: band.to_json(unit_of(name)) for name, band in self.bands.items()},
                "simulations": self.simulations, "wall_time": self.wall_time}


@dataclass
class Request:
    """What every prediction of one ``predict_many`` call shares."""
    model: ModelSpec                 # with the --set values
    calibration: CalibrationFile | None
    plan: InputPlan
    options: PredictionOptions


def assemble(request: Request, scenario: Scenario, record: DropRecord | None, outcomes: list,
             wall: float) -> Prediction:
    """The prediction of ``scenario`` from its ``outcomes`` (``run.run_all``'s triples),
    compared with ``record`` (or None); ``wall``: s the whole request took."""
    value_severity, value_result = next((s, r) for run, s, r in outcomes if run.role == "value")
    values = indicator_values(value_severity)
    names = list(values)
    f0 = vector(values, names)
    of = {role: np.array([vector(indicator_values(s), names) for run, s, _ in outcomes if run.role == role])
          .reshape(-1, len(names)) for role in ROLES}
    options = request.options
    notes = list(request.plan.notes)
    u_input, input_mean = input_part(options.method, f0, of["input"], names, notes)
    quantiles = np.percentile(of["input"], [2.5, 97.5], axis=0) if options.method == "monte_carlo" else None
    u_num = np.abs(of["numerical"][0] - f0)
    u_pred, _ = bands.sample_spread(of["predictability"])
    model_form = (request.calibration.model_form if request.calibration is not None else {}) or {}
    if not model_form:
        notes.append("no model-form allowance in the calibration (no campaign validation has run): that part is 0")
    data = data_part(replace(value_result, model=request.model), record, scenario, names, options)
    result = {}
    for k, name in enumerate(names):
        band = bands.Band(float(f0[k]), float(u_input[k]), float(u_num[k]), float(u_pred[k]),
                          float(model_form_std(model_form, name, float(f0[k])) or 0.0),
                          input_mean=float(input_mean[k]) if request.plan.points.size else None,
                          as_measured=(float(data[1][k]), float(data[0][k])),
                          input_interval=None if quantiles is None else (float(quantiles[0, k]), float(quantiles[1, k])))
        if record is not None:
            band.data, band.comparable, band.measured = (float(v[k]) for v in data)
        result[name] = band
    return Prediction(scenario, request.model, result, method_summary(request, record), notes, value_severity,
                      calibration_summary(request), len(outcomes), wall, of["input"])


def input_part(method: str, f0, f_input, names: list[str], notes: list) -> tuple[np.ndarray, np.ndarray]:
    """(u_input, the input propagation's mean of f); a note names the summary indicators
    whose central-difference spread is mostly curvature."""
    if method != "central":
        return bands.sample_spread(f_input)
    u_input, shift = bands.central_spread(f0, f_input)
    rough = [n for n, flag in zip(names, bands.curvature_dominated(f0, f_input))
             if flag and not n.startswith(("D_val.", "V_val."))]     # the windows are too many to list
    if rough:
        notes.append(f"{', '.join(rough)}: over a quarter of the input variance is curvature (far from linear, "
                     "or not smooth, over one standard deviation): the central-difference input part is "
                     "rough there; --method monte_carlo is the reference")
    return u_input, f0 + shift


def method_summary(request: Request, record) -> dict:
    """The JSON's ``method``: how each part was made."""
    measurement = request.model.load_rig().measurement
    options = request.options
    return {"input": options.method if request.plan.points.size else "none",
            "input_points": int(len(request.plan.points)), "numerical": numerical_options(),
            "predictability": {"members": options.members, "speed0_std": measurement.speed_noise,
                               "t_fail_within": 1.0 / measurement.rate,
                               "unbalance_phase": request.model.has_effect("unbalance")},
            "data_seeds": options.data_seeds, "data_chain": "the record's" if record is not None else "the rig's",
            "window": options.window, "seed": options.seed, "confidence": 0.95, "coverage_factor": bands.INTERVAL_Z}


def calibration_summary(request: Request) -> dict | None:
    """The JSON's ``calibration``: the parts, z and what --set held fixed."""
    calibration, plan = request.calibration, request.plan
    if calibration is None:
        return None
    return {"parts": calibration.parts, "z": [float(v) for v in plan.full_z0],
            "fixed": [f"{n}.{p}={v:g}" for (n, p), v in request.options.settings.items()],
            "fixed_coordinates": plan.fixed, "drops": [d.get("record") for d in calibration.drops]}


def data_part(result, record: DropRecord | None, scenario: Scenario, names: list[str],
              options: PredictionOptions) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(u_D, S, D): the simulation ``result`` (of ``result.model``) measured as ``record``
    was (its chain, the rig's noise; without a record, the rig's own chain) with
    ``options.data_seeds`` noise draws, denoised as severity does; D from the record (None
    without one)."""
    rig = result.model.load_rig()
    window = options.window
    chain = effective_chain(record, rig)[0] if record is not None else rig_chain(rig)
    t_d = scenario.t_end - logged_t_fail(result)
    measured = None
    if record is not None:
        t_d = min(scenario.t_end, float(record.t[-1])) - float(record.t_fail)
        measured = vector(indicator_values(severity_indicators(record, rig, window=window, t_d=t_d)), names)
    draws = []
    for k in range(options.data_seeds):
        noisy = result_to_record(result, noise=True, seed=options.seed + 1000 + k, name="predicted-measured",
                                 chain=chain)
        draws.append(vector(indicator_values(severity_indicators(noisy, rig, window=window, t_d=t_d)), names))
    u_data, comparable = bands.sample_spread(np.array(draws))
    return u_data, comparable, measured
