"""A user's model: a rig, the catalog effects switched on with their parameters, and
overridden rig parameters.  Stored as a small TOML file (docs/models.md)::

    format = "rotordrop-model/1"
    rig = "reference"           # a rig name, or a rig TOML path relative to this file
    rotor = "flexible"          # or "rigid" (then rotor_flexibility is missing)
    without = []                # other baseline effects switched off (optional)
    [effects.contact_friction]
    mu = 0.15
    [parameters]                # rig parameter keys (see rotordrop.rig)
    contact_stiffness = 6.0e7
    [allowance]                 # model-form allowance per residual block (docs/diagnosis.md)
    windows = 5e-3

The baseline model of a rig is the flexible rotor with every parametric effect off.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field, replace
from pathlib import Path

import tomli_w

from .effects import CATALOG, Effect, get_effect
from .errors import InputError
from .files import atomic_output, check_keys, read_toml
from .parameter_units import with_unit
from .rig import Rig, RigError, load_rig, parameter_range, rig_path
from fmus.ranges import out_of_range

FORMAT = "rotordrop-model/1"
ROTOR_EFFECT = "rotor_flexibility"   # the file's ``rotor`` key: "flexible" (on) or "rigid" (off)
# The model-form allowance of the floor (fitting/floor.py): one std per block of the
# comparison's residual vector, in the block's dimensionless units (trajectory and window
# positions: fractions of the clearance; features: relative).  Measured: the true-parameter
# models of the seven independent records (rotordrop/data/independent) need at most
# 3.8e-4 (trajectory), 9.4e-3 (windows; a two-effect record, the others <= 3e-3) and
# 8.7e-2 (features) beyond noise, numerical error and predictability
# (benchmarks/independent_records.py --floor).
DEFAULT_ALLOWANCE = {"trajectory": 5e-4, "windows": 3e-3, "features": 0.05}
TOP_KEYS = ("format", "name", "rig", "rotor", "without", "effects", "parameters", "allowance")


class ModelError(InputError):
    pass


@dataclass(frozen=True)
class ModelSpec:
    """A model: a rig, the effects switched on beyond its baseline (``effects``), the
    baseline effects switched off (``without``, names of ``Effect.in_baseline`` effects)
    and the rig parameters changed (``parameters``)."""
    rig: str = "reference"
    effects: dict = field(default_factory=dict)      # name -> {parameter: value}
    parameters: dict = field(default_factory=dict)   # rig key -> value
    without: tuple = ()                              # baseline effects switched off, sorted
    name: str = "baseline"
    base_dir: str | None = None                      # where a relative rig path is resolved
    allowance: dict = field(default_factory=dict)    # residual block -> model-form allowance (std)
    # s: the physical failure instant minus the record's logged t_fail (a trigger).  A
    # nuisance of one record, not physics: never written to a model file (docs/diagnosis.md,
    # "The failure instant")
    t_fail_offset: float = 0.0
    # the rig ``rig`` names, loaded once where a record is resolved (``chain.resolved``,
    # ``ResolvedRecord.bind``): ``load_rig`` then reads no file.  Not part of the model's
    # identity (equality, hash, the file)
    loaded_rig: object = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        """A rig parameter outside its physical range (rig.PARAMETER_RANGES) is refused
        here, where every model is made (``with_parameters``, a model file, --set, a
        sweep's grid): a ``ModelError``, which is a ``ValueError``."""
        for key, value in self.parameters.items():
            reason = parameter_problem(key, value)
            if reason:
                raise ModelError(f"model {self.name!r}: parameter {reason}")
        if not math.isfinite(self.t_fail_offset):
            raise ModelError(f"model {self.name!r}: t_fail_offset = {self.t_fail_offset!r}: must be finite")

    @property
    def rigid(self) -> bool:
        """The rotor is rigid: rotor_flexibility is off (the file's ``rotor = "rigid"``)."""
        return ROTOR_EFFECT in self.without

    def load_rig(self) -> Rig:
        """The model's rig with its parameters (the rig bound at resolution, else read)."""
        rig = self.loaded_rig or self.base_rig()
        return rig.with_parameters(self.parameters) if self.parameters else rig

    def base_rig(self) -> Rig:
        """The rig file ``rig`` names, read (without the model's parameters)."""
        return load_rig(self.rig, relative_to=Path(self.base_dir) if self.base_dir else None)

    def rig_file(self) -> Path:
        """The file ``rig`` names (not read)."""
        return rig_path(self.rig, relative_to=Path(self.base_dir) if self.base_dir else None)

    def has_effect(self, name: str) -> bool:
        effect = CATALOG.get(name)
        if effect is not None and effect.in_baseline:
            return name not in self.without
        return name in self.effects

    def with_effect(self, name: str, values: dict | None = None) -> "ModelSpec":
        effect = get_effect(name)
        completed = effect.complete(values or {})
        without = tuple(n for n in self.without if n != name)
        if effect.in_baseline and not effect.parameters:
            return replace(self, without=without)
        return replace(self, effects={**self.effects, name: completed}, without=without)

    def with_effects(self, effects: dict) -> "ModelSpec":
        """``with_effect`` for each of ``effects`` (effect name -> parameter values), in order."""
        model = self
        for name, values in effects.items():
            model = model.with_effect(name, values)
        return model

    def without_effect(self, name: str) -> "ModelSpec":
        effect = get_effect(name)
        effects = {k: v for k, v in self.effects.items() if k != name}
        if effect.in_baseline and name not in self.without:
            return replace(self, effects=effects, without=tuple(sorted(self.without + (name,))))
        return replace(self, effects=effects)

    def effects_on(self) -> list[tuple[Effect, dict]]:
        """Every effect that is on, with its values: the baseline effects not switched
        off (catalog order), then the model's own."""
        on = [(e, self.effects.get(e.name, e.complete({}))) for e in CATALOG.values()
              if e.in_baseline and e.name not in self.without]
        baseline = {e.name for e, _ in on}
        return on + [(get_effect(n), v) for n, v in self.effects.items() if n not in baseline]

    def physics_files(self) -> tuple[str, ...]:
        """The physics plugin files of the effects that are on (docs/effects.md), each once,
        sorted: what the FMUs must carry to run this model."""
        return tuple(sorted({f for effect, _ in self.effects_on() for f in effect.physics}))

    def with_parameters(self, overrides: dict) -> "ModelSpec":
        merged = dict(self.parameters)
        merged.update({k: float(v) for k, v in overrides.items()})
        return replace(self, parameters=merged)

    def describe(self) -> str:
        parts = [f"rig {self.rig}", "rigid rotor" if self.rigid else "flexible rotor"]
        parts += [f"without {n}" for n in self.without if n != ROTOR_EFFECT]
        parts += [f"{n}({', '.join(with_unit(n, k, v) for k, v in p.items())})" for n, p in self.effects.items()]
        parts += [with_unit(k, k, v) for k, v in self.parameters.items()]
        return ", ".join(parts)


def parameter_problem(key: str, value) -> str | None:
    """Why ``value`` cannot be rig parameter ``key`` (its physical range), or None."""
    allowed = parameter_range(key)
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        return f"{key} = {value!r}: must be a finite number"
    return out_of_range(key, value, allowed) if allowed is not None else None


def model_from_dict(raw: dict, source: str, base_dir: str | None = None) -> ModelSpec:
    if raw.get("format") != FORMAT:
        raise ModelError(f"{source}: key 'format' must be {FORMAT!r}, got {raw.get('format')!r}")
    check_keys(raw, TOP_KEYS, source, ModelError)
    rig = raw.get("rig", "reference")
    if not isinstance(rig, str):
        raise ModelError(f"{source}: key 'rig' must be a string")
    rotor = raw.get("rotor", "flexible")
    if rotor not in ("flexible", "rigid"):
        raise ModelError(f"{source}: key 'rotor' must be 'flexible' or 'rigid', got {rotor!r}")
    spec = ModelSpec(rig=rig, without=(ROTOR_EFFECT,) if rotor == "rigid" else (),
                     name=str(raw.get("name", Path(source).stem)), base_dir=base_dir)
    without = raw.get("without", [])
    if not isinstance(without, list) or not all(isinstance(n, str) for n in without):
        raise ModelError(f"{source}: key 'without' must be a list of baseline effect names")
    effects = raw.get("effects", {})
    if not isinstance(effects, dict):
        raise ModelError(f"{source}: [effects] must be a table of effect tables")
    try:
        for name in without:
            if not get_effect(name).in_baseline:
                raise ModelError(f"{source}: 'without': {name} is not on in the baseline; leave it out of [effects]")
            spec = spec.without_effect(name)
        for name, values in effects.items():
            if not isinstance(values, dict):
                raise ModelError(f"{source}: [effects.{name}] must be a table of parameter values")
            _check_numbers(values, f"{source}: [effects.{name}]")
            spec = spec.with_effect(name, values)
        parameters = raw.get("parameters", {})
        if not isinstance(parameters, dict):
            raise ModelError(f"{source}: [parameters] must be a table")
        _check_numbers(parameters, f"{source}: [parameters]")
        for key, value in parameters.items():
            reason = parameter_problem(key, value)
            if reason:
                raise ModelError(f"{source}: [parameters].{reason}")
        spec = spec.with_parameters(parameters)
        spec = replace(spec, allowance=_allowance(raw.get("allowance", {}), source))
        spec.load_rig()   # unknown rig or rig parameter: fail now, naming the file
    except ModelError:
        raise
    except (InputError, RigError) as err:
        raise ModelError(f"{source}: {err}") from None
    return spec


def _allowance(values, source: str) -> dict:
    """The [allowance] table: block name -> a std >= 0 (DEFAULT_ALLOWANCE's keys)."""
    if not isinstance(values, dict):
        raise ModelError(f"{source}: [allowance] must be a table")
    check_keys(values, tuple(DEFAULT_ALLOWANCE), source, ModelError, "allowance.")   # residual blocks
    _check_numbers(values, f"{source}: [allowance]")
    for key, value in values.items():
        if value < 0:
            raise ModelError(f"{source}: [allowance].{key} must be >= 0, got {value!r}")
    return {k: float(v) for k, v in values.items()}


def _check_numbers(values: dict, where: str):
    for key, value in values.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ModelError(f"{where}.{key} must be a finite number, got {value!r}")


def read_model(path: str | Path) -> ModelSpec:
    path = Path(path)
    return model_from_dict(read_toml(path, ModelError, "model"), str(path), base_dir=str(path.parent))


def model_to_dict(spec: ModelSpec) -> dict:
    raw = {"format": FORMAT, "name": spec.name, "rig": spec.rig,
           "rotor": "rigid" if spec.rigid else "flexible"}
    others = [n for n in spec.without if n != ROTOR_EFFECT]
    if others:
        raw["without"] = others
    if spec.effects:
        raw["effects"] = {n: dict(v) for n, v in spec.effects.items()}
    if spec.parameters:
        raw["parameters"] = dict(spec.parameters)
    if spec.allowance:
        raw["allowance"] = dict(spec.allowance)
    return raw


def write_model(spec: ModelSpec, path: str | Path) -> Path:
    """Write the model TOML atomically (temporary file, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_output(path, "wb") as handle:
        tomli_w.dump(model_to_dict(spec), handle)
    return path


def baseline_model(rig: str = "reference") -> ModelSpec:
    return ModelSpec(rig=rig)
