"""What the forms tier reports of a proposed law (docs/forms.md, "What the verdict says"):
the law as a curve with its 95 % band over the range the drop visited, the
coefficients with their intervals, the error before and after in floor units, and the
phase of the drop where it mattered."""
from __future__ import annotations

import numpy as np

from ...analysis.residuals import residual_groups
from fmus.amb.model import RESIDUAL_TIME
from ...confidence import INTERVAL_Z
from ...simulation import scenario_for, simulate
from .catalog import Form, coefficients_of

CURVE_POINTS = 25
LAW_STEP = 1e-4          # z step of the law's gradient (the law is a cheap function of z)
PHASES = (("trajectory", "first impact and bouncing"), ("windows", "first half", "bouncing and rolling"),
          ("windows", "second half", "rolling or whirl"), ("spin_down_rate", "coast-down"),
          ("features", "the drop's features (impacts, rest, whirl)"))


def visited_range(form: Form, model, record) -> list[float]:
    """[low, high, pivot] of the form's variable over the drop's contacts, from one
    simulation of ``model``: F_n, |s| (the rolling part spin R_j - race spin R_b, the
    journal's own tangential speed being ~1 % of it), delta, |delta'| (the gap's rate over
    the master's step ends: ~25 us apart and finer at the contact onsets, where the impacts
    last ms; within 1e-4 m/s of the contact law's own rate on 99 % of a drop's contacts),
    |mount displacement| (the
    load-cell force over the mount's linear stiffness, k_mt (1 + c1) for one mount's or one
    axis's form, at the form's bearings only, along its axis only).  ``pivot`` is the
    variable's mean weighted by the normal force, where a constant friction coefficient does the same friction work as a law in
    the variable (the catalog's mu is that law's F_n-weighted mean).  The AMB's residual
    form needs no simulation: the drop visits every time since failure up to its end, and
    the form's basis lives on its first RESIDUAL_TIME (zero beyond, where the catalog's law
    holds), so that is its range."""
    if form.built_in == "residual":   # the AMBs' residual, both or one
        high = max(0.0, min(RESIDUAL_TIME, record.t_end - record.t_fail))
        return [0.0, high, 0.5 * high]
    result = simulate(model, scenario_for(model, record.speed0, record.t_fail, record.t_end), rate=record.rate)
    rig = model.load_rig()
    values, weights = [], []
    for role in form.roles:          # a bearing form's: both bearings, or one's
        normal = np.asarray(result.step_values[(role, "normal_force")])
        touching = normal > 0.0
        if form.built_in == "friction_load":           # the form's variable by its FMU parameters' prefix
            variable = normal
        elif form.built_in == "friction_slip":
            spin = np.interp(result.step_times, result.t, result.speed)
            race = np.asarray(result.step_values[(role, "race.spin")])
            radius = rig.parameter("journal_radius")
            variable = np.abs(spin * radius - race * (radius + rig.parameter("clearance")))
        elif form.built_in == "race_drag":       # the race spins free between contacts too
            variable = np.abs(np.asarray(result.step_values[(role, "race.spin")]))
            touching = np.ones_like(touching)
        elif form.built_in == "contact_form":    # both bearings' or one's
            variable = np.maximum(-np.asarray(result.step_values[(role, "gap")]), 0.0)
        elif form.built_in == "contact_rate":    # the gap is smooth through a contact's onset and end
            with np.errstate(divide="ignore", invalid="ignore"):
                variable = np.abs(np.gradient(np.asarray(result.step_values[(role, "gap")]),
                                              np.asarray(result.step_times)))
            touching &= np.isfinite(variable)
        else:
            fx, fy = (np.asarray(result.step_values[(role, f"mount_force.{a}")]) for a in "xy")
            linear = 1.0 + coefficients_of(model, form).get("c1", 0.0)     # one mount's (axis's) re-tuned spring
            force = {"mount_x_form": np.abs(fx), "mount_y_form": np.abs(fy)}.get(form.built_in, np.hypot(fx, fy))
            variable = force / (rig.parameter("mount_stiffness") * linear)
            touching = np.ones_like(touching)
        values.append(variable[touching])
        weights.append(normal[touching] if form.name.startswith("friction") else np.ones(int(np.sum(touching))))
    visited, weight = np.concatenate(values), np.concatenate(weights)
    if not visited.size:
        return [0.0, 0.0, 0.0]
    pivot = float(np.sum(weight * visited) / np.sum(weight)) if np.sum(weight) > 0 else float(np.mean(visited))
    return [0.0, float(visited.max()), pivot]


def law_curve(form: Form, candidate, z, covariance, x) -> dict:
    """The whole law at ``x`` with its 95 % band (the delta method through z's
    covariance: the law is linear in the coefficients), and the catalog's law of the
    same fit."""
    z = np.asarray(z, float)
    centre = form.law(candidate.model(z), x)
    gradient = np.empty((len(x), z.size))
    for k in range(z.size):
        moved = z.copy()
        moved[k] += LAW_STEP
        gradient[:, k] = (form.law(candidate.model(moved), x) - centre) / LAW_STEP
    # z's covariance is scaled so that 1.96 sqrt(diagonal) is each coordinate's half-width
    spread = INTERVAL_Z * np.sqrt(np.clip(np.einsum("ik,kl,il->i", gradient, covariance, gradient), 0.0, None))
    return {"x": list(map(float, x)), "law": list(map(float, centre)),
            "low": list(map(float, centre - spread)), "high": list(map(float, centre + spread)),
            "catalog": list(map(float, np.broadcast_to(form.catalog_value(candidate.model(z), x), np.shape(x)))),
            "band": f"95 % (the delta method, {INTERVAL_Z} sigma of the fit's covariance)"}


def widened(curve: dict, other: dict) -> dict:
    """``curve``'s band widened to hold ``other``'s (the envelope), its law unchanged."""
    out = dict(curve)
    out["low"] = list(map(float, np.minimum(curve["low"], other["low"])))
    out["high"] = list(map(float, np.maximum(curve["high"], other["high"])))
    return out


def phase_of_gain(chosen, base, evaluator) -> dict:
    """Where the form lowered the squared whitened residual most (under the form's floor):
    the residual's groups mapped to the drop's phases."""
    floor = chosen.floor
    after = evaluator.objective(evaluator.evaluate(chosen.model), floor) ** 2
    before = evaluator.objective(evaluator.evaluate(base.model), floor) ** 2
    gains = {}
    for label, index in residual_groups(floor.blocks).items():
        phase = next(p[-1] for p in PHASES if label.startswith(p[0]) and all(w in label for w in p[1:-1]))
        gains[phase] = gains.get(phase, 0.0) + float(np.sum(before[index] - after[index]))
    total = sum(max(g, 0.0) for g in gains.values()) or 1.0
    shares = {phase: max(g, 0.0) / total for phase, g in gains.items()}
    return {"phase": max(shares, key=shares.get), "shares": shares}


def law_report(proposal: dict, base, evaluator) -> dict:
    """The verdict's ``form``: port, variable, law curve and band over the visited range
    (``proposal["visited"]``, the tier's), coefficients with intervals, errors before and
    after (floor units), phase."""
    form, chosen = proposal["form"], proposal["chosen"]
    visited = list(proposal["visited"])[:2]
    x = np.linspace(visited[0], visited[1], CURVE_POINTS)
    own = chosen.candidate.parts[-1].name
    nested = proposal["nested"]
    curve = law_curve(form, chosen.candidate, chosen.z, proposal["covariance"], x)
    shape = proposal.get("next_order")
    if shape is not None:       # the record cannot tell the next order's shape: the band holds it too (forms.shape)
        curve = widened(curve, law_curve(form, shape["candidate"], shape["z"], shape["covariance"], x))
    # the catalog's law as the catalog's own best fit left it (what the form is compared with)
    curve["catalog_best"] = list(map(float, np.broadcast_to(form.catalog_value(base.model, x), x.shape)))
    return {"form": form.name, "effect": own, "port": form.port, "variable": form.variable,
            "law_quantity": form.law_quantity, "basis": form.basis, "catalog_law": form.catalog_law,
            "coefficients": chosen.parameters[own], "intervals": proposal["intervals"],
            "fitted_with": {k: v for k, v in chosen.parameters.items() if k != own},
            "t_fail_offset": chosen.candidate.offset(chosen.z),
            "visited_range": visited, "outside_visited_range": outside_of(form),
            "curve": curve,
            "band_holds_order": None if shape is None else {"order": shape["order"], "whitened": shape["whitened"]},
            "whitened_before": nested["base_whitened"], "whitened_after": chosen.whitened,
            "base": base.name, "nested_test": nested, "mattered_in": proposal["gain_phase"],
            "model": chosen.model.describe(), "model_effects": chosen.model.effects,
            "model_parameters": chosen.model.parameters, "sentence": sentence(form, chosen, proposal, curve)}


def outside_of(form: Form) -> str:
    """What the law is beyond the range reported: unconstrained by the record, or, for the
    AMB's residual (whose basis ends RESIDUAL_TIME after the failure), the catalog's law."""
    if form.built_in == "residual":   # the AMBs' residual, both or one
        return f"the form ends {RESIDUAL_TIME * 1e3:g} ms after the failure: the catalog's law"
    return "not constrained"


def sentence(form: Form, chosen, proposal, curve) -> str:
    """One sentence for the text summary; the trend is the law's over the visited range."""
    law = curve["law"]
    trend = "growing" if law[-1] > law[0] else "falling"
    shape = "" if len(chosen.parameters[chosen.candidate.parts[-1].name]) == 1 else " (not monotone: see its curve)" \
        if np.any(np.diff(np.sign(np.diff(law))) != 0) else ""
    return (f"a {form.law_quantity.split(' (')[0]} {trend} with {form.variable.split(' (')[0]}{shape} at the "
            f"{form.port} explains the rest: whitened error {proposal['nested']['base_whitened']:.3g} -> "
            f"{chosen.whitened:.3g} floor units, mattering most in {proposal['gain_phase']['phase']}")
