"""What a fit needs of a candidate and of an evaluator, as Protocols: the single record's
``calibrate.Candidate`` and ``evaluator.Evaluator`` implement them, and so do a
campaign's stacked versions (``campaign.joint.CampaignCandidate``,
``StackedEvaluator``), which is why ``fit_candidate`` and ``parameter_uncertainty`` serve
both (tests/test_policy.py checks the four classes against them)."""
from __future__ import annotations

from concurrent.futures import Future
from typing import Protocol, runtime_checkable

import numpy as np

from .policy import DiagnosisPolicy


@runtime_checkable
class FitCandidate(Protocol):
    """An explanation with fit coordinates z (dimensionless, of order one)."""

    @property
    def size(self) -> int: ...                       # coordinates, the failure instant's included

    @property
    def physical_size(self) -> int: ...              # coordinates of the physics alone

    def bounds(self) -> tuple[np.ndarray, np.ndarray]: ...

    def off_z(self) -> np.ndarray: ...               # the explanation switched off

    def model(self, z): ...                          # what the evaluator evaluates at z

    def values(self, z) -> dict: ...                 # the physical parameters at z

    def groups(self) -> list: ...                    # (name, coordinates) in the order of z

    def pinned(self, z, share: float) -> list[str]: ...   # parameters at a bound of their range


@runtime_checkable
class FitEvaluator(Protocol):
    """Evaluates a candidate's models against a record (or a campaign's records)."""

    policy: DiagnosisPolicy                          # the numbers every fit on it reads

    @property
    def simulations(self) -> int: ...

    @property
    def inline(self) -> bool: ...                    # simulations run one at a time in this thread

    def submit(self, model, keep: bool = False) -> Future: ...

    def evaluate(self, model, keep: bool = False): ...

    def objective(self, evaluation, weights=None) -> np.ndarray: ...   # residuals whitened by weights

    def score(self, evaluation, weights=None) -> float: ...

    def floor_of(self, model): ...
