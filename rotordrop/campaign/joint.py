"""One model fitted to many drops at once (docs/campaigns.md, "The joint fit").

The physical parameters are shared by every drop of a campaign; each drop keeps its own
nuisance, its failure-instant offset (the trigger latency of that drop).  The joint fit is
the single-record fit (``fitting.calibrate.fit_candidate``) and interval
(``fitting.uncertainty.parameter_intervals``) over a stacked problem:

- ``CampaignCandidate``: z = (the shared physical coordinates, each drop's nuisances: its
  offset, and its phase of a rotating load); ``model(z)`` is the tuple of the drops' models;
- ``StackedEvaluator``: submits each drop's model to that drop's own ``Evaluator`` (their
  simulations share one worker pool) and stacks their residuals.  A Jacobian column of one
  drop's offset changes only that drop's model: the others come from the evaluators'
  caches, so the column costs one simulation, not one per drop;
- ``stacked_floor``: the drops' floors side by side; each residual keeps its own drop's
  floor, and the evidence (``Floor.effective_count``) adds up over the drops.

A campaign of one drop is the single-record calibration; the per-drop fits of the
consistency check (``campaign.consistency``) are exactly that.
"""
from __future__ import annotations

import math
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field, replace

import numpy as np

from ..fitting.calibrate import Candidate
from ..fitting.coordinates import OFFSET, PINNED, Coordinate, PolarCoordinate
from ..fitting.chain_profile import stacked_profile
from ..fitting.floor import Floor
from ..model_file import ModelSpec


# ----- the stacked candidate ----------------------------------------------------------------
class PhaseShiftCoordinate(Coordinate):
    """A drop's own turn of a rotating load's angle against the first drop's (rad): the
    rotor angle at a record's t = 0 is wherever the DAQ started, so each drop sees the
    machine's unbalance at its own phase."""

    def __init__(self, angle: str):
        self.names = (f"{angle}_shift",)

    def bounds(self):
        return [(-2 * math.pi, 2 * math.pi)]    # a start at +-pi can still move either way

    def values(self, z):
        return {self.names[0]: float(z[0])}

    def to_z(self, values):
        return [values[self.names[0]]]

    def off_z(self):
        return [0.0]

    def pinned(self, z, share=PINNED):
        return [False]


@dataclass
class CampaignCandidate:
    """The shared ``physical`` candidate (untimed) and each drop's nuisances (``drops``:
    their names): its failure-instant offset and, for each rotating load (a
    magnitude-angle pair of the physical candidate) from the second drop on, its phase
    shift.  z = (physical, first drop's nuisances, second drop's, ...)."""
    physical: Candidate
    drops: tuple
    kind: str = "campaign"

    @property
    def name(self) -> str:
        return self.physical.name

    @property
    def physical_size(self) -> int:
        return self.physical.physical_size

    @property
    def angles(self) -> list[tuple[str, str]]:
        """(part, angle parameter) of every magnitude-angle pair: a rotating load."""
        return [(name, c.names[1]) for name, coords in self.physical.groups() for c in coords
                if isinstance(c, PolarCoordinate)]

    def nuisances(self, k: int) -> list[tuple[str, Coordinate]]:
        """(group name, coordinate) of drop k's nuisances, in z's order."""
        drop = self.drops[k]
        out = [(offset_name(drop), OFFSET)]
        if k > 0:
            out += [(f"{part}[{drop}]", PhaseShiftCoordinate(angle)) for part, angle in self.angles]
        return out

    @property
    def size(self) -> int:
        return self.physical_size + sum(len(self.nuisances(k)) for k in range(len(self.drops)))

    measurement_only = False          # a new failure instant is a new co-simulation

    @property
    def parts(self) -> list:
        return self.physical.parts

    def groups(self) -> list[tuple[str, list]]:
        return self.physical.groups() + [(name, [c]) for k in range(len(self.drops)) for name, c in self.nuisances(k)]

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = self.physical.bounds()
        ends = [c.bounds()[0] for k in range(len(self.drops)) for _, c in self.nuisances(k)]
        return np.append(lo, [e[0] for e in ends]), np.append(hi, [e[1] for e in ends])

    def physical_z(self, z) -> np.ndarray:
        return np.asarray(z, float)[:self.physical_size]

    def drop_z(self, z, k: int) -> np.ndarray:
        """Drop k's nuisance coordinates."""
        start = self.physical_size + sum(len(self.nuisances(j)) for j in range(k))
        return np.asarray(z, float)[start:start + len(self.nuisances(k))]

    def offsets(self, z) -> list[float]:
        """Each drop's failure-instant offset (s) at z."""
        return [OFFSET.values([float(self.drop_z(z, k)[0])])["t_fail_offset"] for k in range(len(self.drops))]

    def phase_shifts(self, z, k: int) -> list[float]:
        """Drop k's phase shift (rad) of each rotating load (``angles``; the first drop's: 0)."""
        return list(map(float, self.drop_z(z, k)[1:])) or [0.0] * len(self.angles)

    def values(self, z) -> dict:
        return self.physical.values(self.physical_z(z))

    def pinned(self, z, share: float = PINNED) -> list[str]:
        return self.physical.pinned(self.physical_z(z), share)

    def shared_model(self, z) -> ModelSpec:
        """The physical model at z (no drop's offset: what a calibration writes)."""
        return replace(self.physical.model(self.physical_z(z)), t_fail_offset=0.0)

    def drop_model(self, shared: ModelSpec, z, k: int) -> ModelSpec:
        model = replace(shared, t_fail_offset=self.offsets(z)[k])
        for (part, angle), shift in zip(self.angles, self.phase_shifts(z, k)):
            values = dict(model.effects[part])
            values[angle] = math.remainder(values[angle] + shift, 2 * math.pi)
            model = model.with_effect(part, values)
        return model

    def model(self, z) -> tuple:
        shared = self.shared_model(z)
        return tuple(self.drop_model(shared, z, k) for k in range(len(self.drops)))

    def to_z(self, values: dict, offsets, shifts=None) -> np.ndarray:
        """z of physical ``values``, each drop's ``offsets`` (s) and, from the second drop
        on, its phase ``shifts`` (rad, one per rotating load; default 0)."""
        z = list(self.physical.to_z(values)) if self.physical_size else []
        for k, offset in enumerate(offsets):
            turn = list(shifts[k]) if shifts is not None and k > 0 else [0.0] * (len(self.nuisances(k)) - 1)
            z += OFFSET.to_z({"t_fail_offset": offset}) + turn
        return np.asarray(z, float)

    def off_z(self) -> np.ndarray:
        z = self.physical.off_z() if self.physical_size else np.zeros(0)
        return np.append(z, np.zeros(self.size - self.physical_size))


def offset_name(drop: str) -> str:
    return f"t_fail_offset[{drop}]"


# ----- the stacked evaluator ----------------------------------------------------------------
@dataclass
class StackedEvaluation:
    """The drops' evaluations side by side (what ``fit_candidate`` sees as one)."""
    parts: list

    @property
    def model(self) -> tuple:
        return tuple(e.model for e in self.parts)

    @property
    def residuals(self) -> np.ndarray:
        return np.concatenate([e.residuals for e in self.parts])

    @property
    def error(self) -> float:
        r = self.residuals
        return float(np.sqrt(np.mean(r ** 2))) if r.size else 0.0

    @property
    def failed(self) -> str | None:
        return next((f"{i}: {e.failed}" for i, e in enumerate(self.parts) if e.failed), None)


@dataclass
class StackedFloor(Floor):
    """The drops' floors side by side (``members``, in the campaign's order)."""
    members: list = field(default_factory=list)

    def parts_per_drop(self) -> list[dict]:
        return [f.parts() for f in self.members]


def stacked_floor(floors: list[Floor]) -> StackedFloor:
    """The drops' floors side by side, each block moved to its place in the stack."""
    blocks, start = [], 0
    for floor in floors:
        blocks += [replace(b, start=b.start + start, stop=b.stop + start) for b in floor.blocks]
        start += floor.variance.size
    join = lambda name: np.concatenate([getattr(f, name) for f in floors])   # noqa: E731
    return StackedFloor(join("noise"), join("numerical"), join("predictability"), join("allowance"), blocks,
                        floors[0].coherent_spans, sum(f.nuisances for f in floors), stacked_profile(floors),
                        members=list(floors))


class StackedEvaluator:
    """The drops' evaluators as one: a model is a tuple, one per drop (``evaluators``, in
    the campaign's order)."""

    def __init__(self, evaluators: list):
        self.evaluators = list(evaluators)

    @property
    def simulations(self) -> int:
        return sum(e.simulations for e in self.evaluators)

    @property
    def policy(self):
        """The drops' evaluators' policy (one for the campaign: the first's)."""
        return self.evaluators[0].policy

    @property
    def inline(self) -> bool:
        return all(getattr(e, "inline", False) for e in self.evaluators)

    @property
    def weights(self) -> Floor | None:
        floors = [e.weights for e in self.evaluators]
        return None if any(f is None for f in floors) else stacked_floor(floors)

    def floors(self, weights: StackedFloor | None) -> list:
        """Per drop, the floor to whiten by (None: each evaluator's own)."""
        return [None] * len(self.evaluators) if weights is None else weights.members

    def floor_of(self, models) -> StackedFloor:
        """The drops' floors at ``models`` (one per drop), estimated side by side."""
        with ThreadPoolExecutor(len(self.evaluators)) as threads:
            return stacked_floor(list(threads.map(lambda em: em[0].floor_of(em[1]), zip(self.evaluators, models))))

    def use_floors_of(self, models) -> StackedFloor:
        """Weigh each drop by its floor at ``models`` from now on."""
        floor = self.floor_of(models)
        for e, member in zip(self.evaluators, floor.members):
            e.weights = member
        return floor

    def submit(self, models, keep: bool = False) -> Future:
        futures = [e.submit(m, keep) for e, m in zip(self.evaluators, models)]
        return gathered(futures)

    def evaluate(self, models, keep: bool = False) -> StackedEvaluation:
        return self.submit(models, keep).result()

    def objective(self, evaluation: StackedEvaluation, weights: Floor | None = None) -> np.ndarray:
        return np.concatenate([e.objective(part, w) for e, part, w in
                               zip(self.evaluators, evaluation.parts, self.floors(weights))])

    def score(self, evaluation: StackedEvaluation, weights: Floor | None = None) -> float:
        if evaluation.failed is not None:
            return float("inf")
        return float(np.sqrt(np.mean(self.objective(evaluation, weights) ** 2)))


def gathered(futures: list[Future]) -> Future:
    """One future of the StackedEvaluation of ``futures`` (set when the last is done)."""
    out: Future = Future()
    remaining = [len(futures)]

    def one_done(_):
        remaining[0] -= 1
        if remaining[0] == 0:
            try:
                out.set_result(StackedEvaluation([f.result() for f in futures]))
            except BaseException as err:   # noqa: BLE001 - passed on through the future
                out.set_exception(err)
    for f in futures:
        f.add_done_callback(one_done)
    return out
