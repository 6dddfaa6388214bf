"""Evaluating models against one drop record: the cache of evaluations and kept
simulation results (docs/diagnosis.md; the residual of one simulation and the job a
worker runs are ``fitting.simulation_job``'s).  Simulations go to a worker pool (``rotordrop.workers.pool``) so
that independent evaluations run side by side.  Measurement effects (sensor_runout) do
not need a new co-simulation: the record is re-measured from a kept simulation of the
same physical model.
"""
from __future__ import annotations

import json
import threading
from collections import OrderedDict
from concurrent.futures import BrokenExecutor, CancelledError, Future
from dataclasses import dataclass, replace

import numpy as np

from ..analysis.onset import onset_shift
from ..analysis.severity import DEFAULT_WINDOW
from ..chain.model import MeasurementChain
from ..chain.report import chain_summary
from ..chain.resolved import ResolvedRecord, resolve
from ..chain.zeros import ZeroPriors
from ..errors import InputError
from ..model_file import ModelSpec
from ..progress import active
from ..records import DropRecord
from ..rig import Scenario, ScenarioError
from ..simulation import result_to_record
from ..workers.pool import InlineExecutor, simulation_pool
from .chain_profile import measured_profile
from .floor import Floor, build_floor, floor_variants
from .gains import fit_gains, gains_read_through, reported_gains
from .noise import noise_variance
from .policy import DEFAULT_POLICY, DiagnosisPolicy
from .simulation_job import EvaluationJob, evaluation_job, model_key, physical_part, residual_function

KEPT_RESULTS = 48            # recent simulation results kept in memory (~0.3 MB each)
FAILED_RESIDUAL = 10.0       # residual of a simulation that failed (far worse than any fit)


# ----- evaluating models against one record ---------------------------------------------
@dataclass
class Evaluation:
    model: ModelSpec
    residuals: np.ndarray
    error: float
    failed: str | None = None
    onset_shift: float = 0.0    # s: the shift that laid its fall onto the record's (aligned runs only)
    onset_sigma: float = 0.0    # s: its standard error (analysis.onset.OnsetShift)


# s: the step bound of the simulations of a diagnosis or a calibration (hundreds per
# record), 4x the drop's default CONTACT_MAX_STEP and 3.2x cheaper.  What it costs in
# accuracy is measured on every record, not assumed: the floor's numerical part is the
# change at the drop's default bound and a tighter tolerance (floor.VARIANTS["tight"]).
EVALUATION_MAX_STEP = 1e-4
ALIGN_ONSET = {"align_onset": True}   # a variant: the simulation shifted to fall with the record


class Evaluator:
    """Evaluates models against one record: simulations go to a worker pool, results are
    cached by model, and models differing only in measurement effects re-use a kept
    simulation.  ``progress``: a ``rotordrop.progress`` counter of its simulations
    (default: the progress open when one is submitted, ``progress.active()``).  ``fmu_paths``: {FMU
    kind: file} every simulation uses (e.g. ``simulation.system_fmus``'s, the native
    bearings and AMBs of an SSP; default: the Python FMUs built from the sources); the
    files must stay in place while the evaluator simulates.  ``max_step``: the step bound
    of its simulations (s; default the drop's, ``simulation.cosim.CONTACT_MAX_STEP``); a
    diagnosis or a calibration, hundreds of simulations, uses EVALUATION_MAX_STEP.
    ``policy``: the numbers every fit and floor on it reads (``fitting.policy``)."""

    _parent: "Evaluator | None" = None     # a sibling's parent (``sibling``): its simulations count there too

    def __init__(self, record: DropRecord | ResolvedRecord, pool=None, window: float = DEFAULT_WINDOW, progress=None,
                 workers: int | None = None, fmu_paths: dict | None = None, max_step: float | None = None,
                 policy: DiagnosisPolicy = DEFAULT_POLICY):
        plain = record.record if isinstance(record, ResolvedRecord) else record
        try:      # a record no drop can be made of: refused naming the file, before any simulation
            Scenario(plain.speed0, plain.t_fail, plain.t_end)
        except ScenarioError as err:
            raise InputError(f"{plain.path or plain.name}: {err}") from None
        # the record resolved once (its rig read, its chain estimated, its hum tested):
        # every job, comparison and remeasuring below uses it, nothing reads them again
        self.case = resolve(record, policy=policy)
        self.record, self.window, self.policy = plain, window, policy
        self.max_step = max_step   # s; None: the drop's default (a model explains its own simulation exactly)
        # plain strings: they travel to the worker processes with every job
        self.fmu_paths = {kind: str(path) for kind, path in fmu_paths.items()} if fmu_paths else None
        self.pool = pool if pool is not None else simulation_pool(workers)
        self.progress = progress
        self._futures: dict[str, Future] = {}
        self._results: OrderedDict = OrderedDict()   # physical model key -> SimulationResult (recent)
        self._floors: dict = {}      # floor_of's: (model, allowance) -> (the case, the policy, the Floor)
        self._lock = threading.Lock()
        self.simulations = 0
        self._residual = residual_function(self.case, window)
        self.weights: Floor | None = None         # set: fits and scores use residuals whitened by this floor
        self._estimated = self.case          # as resolved: a sibling starts from it (no gains taken)

    # what the record's resolution holds (``chain.resolved.ResolvedRecord``), under the names fits read
    @property
    def rig(self):
        """The record's rig, read once."""
        return self.case.rig

    @property
    def chain(self) -> MeasurementChain:
        """The record's measurement chain (what it leaves unknown measured from its noise and
        speed channel, ``chain.estimate``; channel gains once taken): every simulation passes
        through it."""
        return self.case.chain

    @property
    def chain_notes(self) -> dict:
        """What of the chain was estimated from the record (key -> sentence)."""
        return self.case.notes

    @property
    def delay_uncertainty(self) -> dict | None:
        """s: the delay of an estimated probe filter, not known better than this (the failure
        instant's interval carries it; ``chain.estimate.probe_delay_uncertainty``)."""
        return self.case.delay_uncertainty

    def sibling(self) -> "Evaluator":
        """A new evaluator of the same record on the same pool, step bound, FMUs and
        progress bar, with the record's chain as estimated (no channel gains taken, no
        floor): what a fresh ``compare`` of a model would see (``fitting.assessment``).
        The chain is not estimated again; its simulations count in this one's too."""
        twin = object.__new__(Evaluator)
        twin.__dict__.update(self.__dict__)
        twin.case = self._estimated
        twin._residual = residual_function(twin.case, self.window)
        twin._parent = self
        return twin

    def objective(self, evaluation: Evaluation, weights=None) -> np.ndarray:
        """The residuals a fit minimises: whitened by ``weights`` (a Floor;
        default the evaluator's own) when there is one (weighted least squares: each
        residual counts by how far above the floor it is), the channel gains profiled out
        (``Floor.profiled``)."""
        weights = self.weights if weights is None else weights
        if weights is None or evaluation.residuals.size != weights.variance.size:
            return evaluation.residuals
        return weights.profiled(evaluation.residuals) / np.sqrt(weights.variance)

    def score(self, evaluation: Evaluation, weights=None) -> float:
        """Whitened error with a floor or noise model, else the metric's error."""
        return _rms(self.objective(evaluation, weights)) if evaluation.failed is None else float("inf")

    def floor_of(self, model: ModelSpec, allowance: dict | None = None) -> Floor:
        """The floor of ``model`` on this record (floor.py): its noise model, its rerun at a
        tighter tolerance and its nudged twin (simulated side by side); ``allowance``
        overrides the model's own.  Taken once per model, chain and policy: a campaign
        asks again for the floor of each drop's aligned start in every fit it runs (the
        joint fit, each nested test's, each drop's own), and its noise re-measurements
        (``noise.noise_variance``: ``noise_seeds`` comparisons) cost as much as three
        simulations.  The floor is a function of these alone (its seeds are fixed)."""
        key = json.dumps([model_key(self.case.bind(model)), allowance], sort_keys=True, default=repr)
        with self._lock:
            kept = self._floors.get(key)
        if kept is not None and kept[0] is self.case and kept[1] == self.policy:
            return kept[2]
        floor = self._new_floor(model, allowance)
        with self._lock:
            self._floors[key] = (self.case, self.policy, floor)
        return floor

    def _new_floor(self, model: ModelSpec, allowance: dict | None) -> Floor:
        futures = {name: self.submit(model, keep=name == "default", variant=variant)
                   for name, variant in (("default", None), *floor_variants(self.policy).items())}
        runs = {name: f.result() for name, f in futures.items()}
        if runs["default"].failed:
            raise InputError(f"{self.record.path or self.record.name}: the model cannot simulate this record "
                             f"({runs['default'].failed})")
        noise = noise_variance(self.record, self.result_of(model), self.window, self.rig, self.pool, self.chain,
                               self.policy.noise_seeds)
        reruns = {name: (None if e.failed else e.residuals) for name, e in runs.items()}
        floor = build_floor(noise, runs["default"].residuals, reruns["tight"], reruns["nudged"],
                            self._residual.blocks, allowance if allowance is not None else model.allowance,
                            self.policy)
        floor = replace(floor, nuisances=self.chain_priors.fall_parameters)
        return replace(floor, profile=measured_profile(self, model, floor))

    @property
    def chain_priors(self) -> ZeroPriors:
        """The data sheet's tolerances of the record's probes (``chain.zeros.ZeroPriors``):
        the gains they leave open are profiled out of every residual vector a floor judges
        (``chain_profile``), the zeros and drifts out of every comparison (``chain.zeros``)."""
        return ZeroPriors.of(self.record, self.rig)

    def onset_of(self, model: ModelSpec):
        """The shift (``analysis.onset.OnsetShift``, s) that lays ``model``'s fall onto the
        record's, measured on its kept simulation (simulated once if there is none); None
        when the model cannot simulate the record."""
        if self.submit(model, keep=True).result().failed:
            return None
        result = self.result_of(model)
        simulated = result_to_record(replace(result, model=model), noise=False, name="aligned", chain=self.chain)
        return onset_shift(self.record, simulated)

    def aligned(self, model: ModelSpec) -> ModelSpec:
        """``model`` with its failure instant moved by ``onset_of`` it."""
        found = self.onset_of(model)
        return model if found is None else replace(model, t_fail_offset=model.t_fail_offset + found.value)

    def measurement_chain(self, model: ModelSpec | None = None, weights: Floor | None = None) -> dict:
        """What the comparison sees through of the record's measurement chain (the JSON's
        ``measurement_chain``, apart from the physics, ``chain.report.chain_summary``):
        the chain the simulations pass through, what of it was measured from the record,
        the mains hum and the zeros and drifts (unless known) fitted against ``model``'s
        simulation (``chain.zeros``), and its channel gains under ``weights`` (default the
        evaluator's floor; none: not fitted; ``gains.reported_gains``)."""
        profiled, gains = {}, None
        result = self.result_of(model) if model is not None else None
        if result is not None:
            gains = reported_gains(self, model, weights if weights is not None else self.weights)
            # the zeros as the probes read them: through the profiled gains, carrying their uncertainty
            read_through, sds = gains_read_through(gains)
            chain = replace(self.chain, gains={**dict(self.chain.gains), **read_through})
            simulated = result_to_record(replace(result, model=model), noise=False, name="hum", chain=chain)
            profiled = self._residual.comparator.chain_report(simulated, chain.gains, sds)
        return chain_summary(self.chain, self.chain_notes, profiled.get("hum"), gains, self.delay_uncertainty,
                             profiled.get("zeros"))

    @property
    def comparator(self):
        """The comparison against the record in this process (``analysis.comparator.Comparator``)."""
        return self._residual.comparator

    # -- measurement effects of the chain: re-measuring, no co-simulation ---------------
    def fit_gains(self, model: ModelSpec, weights: Floor):
        """The channel gains the record shows against ``model`` (``gains.fit_gains``)."""
        return fit_gains(self, model, weights)

    def remeasured(self, model: ModelSpec, gains: dict) -> Evaluation:
        """``model``'s kept simulation re-measured through the chain with channel ``gains``
        (channel -> gain) in place of the chain's (simulated first if not kept)."""
        return self._remeasure(model, self.result_of(model), replace(self.chain, gains=gains))

    def use_gains(self, gains: dict) -> None:
        """Take channel ``gains`` into the chain every later evaluation passes through.
        Evaluations made through the old chain are dropped; kept simulations stay and are
        re-measured (``submit``)."""
        chain = replace(self.chain, gains={**self.chain.gains, **gains})
        if chain == self.chain:
            return
        with self._lock:
            self.case = self.case.with_chain(chain)
            self._futures.clear()

    def use_floor_of(self, model: ModelSpec) -> Floor:
        """Estimate ``model``'s floor and weigh fits and scores by it from now on."""
        self.weights = self.floor_of(model)
        return self.weights

    @property
    def inline(self) -> bool:
        """True when simulations run one at a time in this thread (workers = 1)."""
        return isinstance(self.pool, InlineExecutor)

    # -- simulations ------------------------------------------------------------------
    def submit(self, model: ModelSpec, keep: bool = False, variant: dict | None = None) -> Future:
        """A future of the Evaluation of ``model`` (cached); ``variant``: a floor.VARIANTS
        entry (a rerun of the same model for its floor) or the scan's ``SCAN_VARIANT``."""
        model = self.case.bind(model)     # the record's rig, read once, travels with the model
        key = model_key(model, variant)
        with self._lock:
            if key in self._futures and not (keep and self._needs_result(key, model, variant)):
                return self._futures[key]
        physical = physical_part(model)
        if physical is model and variant is None and key in self._results:   # a chain changed (use_gains)
            future = Future()
            future.set_result(self._remeasure(model, self._results[key]))
        elif physical is not model and model_key(physical, variant) in self._results:
            future = Future()
            future.set_result(self._remeasure(model, self._results[model_key(physical, variant)]))
        elif physical is not model:
            future = Future()
            base = self.submit(physical, keep=True, variant=variant)
            base.add_done_callback(lambda f: self._chain(f, model, future, variant))
        else:
            future = self._simulate(model, keep, variant)
        with self._lock:
            self._futures[key] = future
        return future

    def _needs_result(self, key: str, model: ModelSpec, variant=None) -> bool:
        """True when a finished evaluation's simulation is no longer kept."""
        future = self._futures[key]
        if not future.done() or future.exception() is not None or future.result().failed:
            return False
        return model_key(physical_part(model), variant) not in self._results

    def _chain(self, base_future: Future, model: ModelSpec, future: Future, variant=None) -> None:
        try:
            base_future.result()
            future.set_result(self._remeasure(model, self.kept_result(model, variant)))
        except BaseException as err:  # noqa: BLE001 - passed on through the future
            future.set_exception(err)

    def _simulate(self, model: ModelSpec, keep: bool, variant=None) -> Future:
        # the evaluator's step bound; a variant's own (the scan's, the floor's rerun) wins
        run_as = {"max_step": self.max_step, **(variant or {})} if self.max_step is not None else variant
        job = self.pool.submit(evaluation_job, EvaluationJob(model, self.case, self.window, True, run_as,
                                                             self.fmu_paths))
        counting = self
        while counting is not None:     # a sibling's simulations count in its parent's too
            counting.simulations += 1
            counting = counting._parent
        counter = self.progress if self.progress is not None else active()
        if counter is not None:
            counter.submitted(1)
        future = Future()

        def done(job_future):   # runs in the pool's thread: it must never raise
            if counter is not None:
                counter.done(1)
            try:
                residuals, result, (shift, sigma) = job_future.result()
                evaluation = Evaluation(model, residuals, _rms(residuals), onset_shift=shift, onset_sigma=sigma)
                if result is not None:
                    self._keep(model_key(model, variant), result)
            except (InputError, BrokenExecutor, CancelledError) as err:   # bad input, or the pool is gone
                future.set_exception(err)                                # (Ctrl-C): the caller must hear of it
                return
            except Exception as err:  # noqa: BLE001 - a model the co-simulation cannot run
                evaluation = self._failed(model, f"{type(err).__name__}: {err}")
            except BaseException as err:  # noqa: BLE001 - e.g. a worker's KeyboardInterrupt: to the caller
                future.set_exception(err)
                return
            future.set_result(evaluation)
        job.add_done_callback(done)
        return future

    def _keep(self, key: str, result) -> None:
        with self._lock:
            self._results[key] = result
            while len(self._results) > KEPT_RESULTS:
                self._results.popitem(last=False)

    def kept_result(self, model: ModelSpec, variant=None):
        """The SimulationResult of ``model``'s physical part if still kept, else None."""
        with self._lock:
            return self._results.get(model_key(physical_part(model), variant))

    def _failed(self, model, reason) -> Evaluation:
        n = self._residual_length()
        return Evaluation(model, np.full(n, FAILED_RESIDUAL), FAILED_RESIDUAL, reason)

    def _residual_length(self) -> int:
        for future in self._futures.values():
            if future.done() and future.exception() is None and future.result().failed is None:
                return future.result().residuals.size
        return 1

    def _remeasure(self, model: ModelSpec, result, chain: MeasurementChain | None = None) -> Evaluation:
        if result is None:
            return self._failed(model, "its simulation failed")
        simulated = result_to_record(replace(result, model=model), noise=False, name=f"{self.record.name}-model",
                                     chain=chain or self.chain)
        residuals = self._residual(simulated)
        return Evaluation(model, residuals, _rms(residuals))

    def evaluate(self, model: ModelSpec, keep: bool = False) -> Evaluation:
        return self.submit(model, keep).result()

    def evaluate_many(self, models, keep: bool = False) -> list[Evaluation]:
        futures = [self.submit(m, keep) for m in models]
        return [f.result() for f in futures]

    def results_of(self, models) -> list:
        """``result_of`` each of ``models``, their simulations submitted together."""
        physical = [physical_part(m) for m in models]
        for future in [self.submit(p, keep=True) for p in physical]:
            future.result()
        return [self.kept_result(p) for p in physical]

    def result_of(self, model: ModelSpec):
        """The kept SimulationResult of ``model``'s physical part (simulating if needed)."""
        physical = physical_part(model)
        self.submit(physical, keep=True).result()
        return self.kept_result(physical)


def _rms(values) -> float:
    values = np.asarray(values, dtype=float)
    return float(np.sqrt(np.mean(values ** 2))) if values.size else 0.0
