"""What a diagnosis searches among, and the context its stages share (docs/diagnosis.md,
"Algorithm").

    considered = Considered(effects=None, parameters=DEFAULT_PARAMETERS)
    considered.candidates(model)          # every effect the model lacks + the rig parameters
"""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable

from ..effects import CATALOG, get_effect
from ..model_file import ModelSpec
from .policy import DEFAULT_POLICY

if TYPE_CHECKING:
    from .calibrate import Candidate   # annotations only: the fits load where candidates are made

# the rig parameters a diagnosis considers mis-set, by default: those a rig file states
# with the largest uncertainty (docs/rigs.md, "Measured or stated")
DEFAULT_PARAMETERS = ("contact_stiffness", "contact_damping", "clearance", "mount_stiffness", "inner_mass",
                      "amb_stiffness")


def candidates_for(model: ModelSpec, effects=None, parameters=DEFAULT_PARAMETERS,
                   ratio: float = DEFAULT_POLICY.parameter_ratio) -> list[Candidate]:
    """Every effect the model lacks (``effects``: the names to consider, default the whole
    catalog as registered now) and the rig ``parameters``, each fitted within nominal
    x/÷ ``ratio``."""
    from .calibrate import effect_candidate, parameter_candidate   # here: the command line reads
    names = sorted(CATALOG) if effects is None else list(effects)    # DEFAULT_PARAMETERS before its workers start
    out = []
    for name in names:
        get_effect(name)   # an unknown name: a clear error now
        if model.has_effect(name):
            continue
        out.append(effect_candidate(model, name))
    rig = model.load_rig()
    for key in parameters:
        rig.parameter(key)   # unknown key: a clear error now
        out.append(parameter_candidate(model, key, ratio))
    return out


@dataclass(frozen=True)
class Considered:
    """The effects (None: every registered one) and rig parameters a diagnosis considers."""
    effects: tuple | None = None
    parameters: tuple = DEFAULT_PARAMETERS

    def candidates(self, model: ModelSpec, ratio: float = DEFAULT_POLICY.parameter_ratio) -> list[Candidate]:
        return candidates_for(model, self.effects, self.parameters, ratio)


@dataclass
class Search:
    """The context a diagnosis's stages share: what is considered, the threads candidates
    are fitted on side by side, the progress log and the steps the JSON reports."""
    considered: Considered
    threads: ThreadPoolExecutor
    log: Callable[[str], None] = lambda text: None
    steps: list = field(default_factory=list)
