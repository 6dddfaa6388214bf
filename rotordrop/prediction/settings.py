"""``--set effect.param=value`` (and ``rig.KEY=value``) of ``rotordrop predict``: parsed,
checked (the parameter exists, and its value lies in its physical range or the effect's
bounds) and applied to a model (docs/predictions.md, docs/decisions.md "Never silently
wrong")."""
from __future__ import annotations

import math

from ..effects import get_effect
from ..errors import InputError
from ..model_file import ModelSpec


class PredictionError(InputError):
    """A prediction request that cannot be honoured (bad --set, bad method)."""


# ----- --set effect.param=value ---------------------------------------------------------
def parse_setting(text: str) -> tuple[str, str, float]:
    """``effect.param=value`` or ``rig.KEY=value`` -> (effect or "rig", parameter, value)."""
    target, sep, value = text.partition("=")
    name, dot, parameter = target.strip().partition(".")
    if not sep or not dot or not name or not parameter:
        raise PredictionError(f"--set {text!r}: expected effect.param=value (or rig.KEY=value)")
    try:
        number = float(value)
    except ValueError:
        raise PredictionError(f"--set {text!r}: {value.strip()!r} is not a number") from None
    if not math.isfinite(number):
        raise PredictionError(f"--set {text!r}: the value must be finite")
    return name, parameter, number


def check_setting(model: ModelSpec, name: str, parameter: str, value: float | None = None) -> None:
    """Refuse a --set that names no parameter of the model's rig or of a catalog effect,
    or (``value`` given) sets it outside its physical range: the rig parameter's
    (rig.PARAMETER_RANGES, via ``ModelSpec``) or the effect's bounds (``Effect.complete``)."""
    try:
        if name == "rig":
            model.load_rig().parameter(parameter)
        else:
            get_effect(name).parameter(parameter)
        if value is not None:
            apply_settings(model, {(name, parameter): value}).load_rig()
    except InputError as err:
        raise PredictionError(f"--set {name}.{parameter}{'' if value is None else f'={value:g}'}: {err}") from None


def apply_settings(model: ModelSpec, settings: dict) -> ModelSpec:
    """``model`` with the fixed values of ``settings`` ({(effect or "rig", parameter): value})."""
    for (name, parameter), value in settings.items():
        if name == "rig":
            model = model.with_parameters({parameter: value})
        else:
            model = model.with_effect(name, {**model.effects.get(name, {}), parameter: value})
    return model


def fixed_coordinates(candidate, settings: dict) -> list[int]:
    """Indices in z of the coordinates that hold a fixed parameter (a magnitude-angle pair
    is held whole)."""
    fixed, start = [], 0
    kinds = {p.name: p.kind for p in (candidate.parts or [candidate])}
    for group, coordinates in candidate.groups():
        for c in coordinates:
            for name, parameter in settings:
                held = (name == "rig" and kinds.get(group) == "parameter" and group == parameter) or \
                       (name == group and parameter in c.names)
                if held:
                    fixed += range(start, start + c.size)
            start += c.size
    return sorted(set(fixed))
