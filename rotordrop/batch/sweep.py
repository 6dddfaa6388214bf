"""Batch runs: many drops (speed sweeps, Monte Carlo over uncertain parameters, effect
settings) on a distributed engine, into a result store that a re-run resumes.

A sweep file (TOML)::

    format = "rotordrop-sweep/1"
    model = "my_model.toml"        # optional, relative to this file; default: the baseline
    t_end = 0.15                   # optional scenario settings shared by every run
    noise = true                   # apply the rig's measurement noise (seeded per run)
    seed = 1
    [grid]                         # every combination of these values
    speed0 = [600.0, 800.0, 1047.2]
    "contact_friction.mu" = [0.05, 0.1]     # effect.parameter
    [monte_carlo]                  # optional: samples drawn on top of each grid point
    samples = 10
    [monte_carlo.normal]           # rig key or effect.parameter: [mean, std]
    contact_stiffness = [2.0e7, 2.0e6]

The store is a folder: ``runs/<run id>.toml/.csv`` (one drop record per run),
``summary.csv`` (one row per finished run: its settings, severity indicators, status)
and ``store.json`` (the sweep's hash and whether it completed).

A run id hashes everything that determines the run: its own settings, noise flag and
seed, and what every run of the sweep shares (``shared_digest``): the base model's
content (its rig file's values, effects and parameters), the shared scenario values, the
sources of the effects it may use (built-in catalog, plugin files and the physics files
they pack into the FMUs) and the FMUs' build hash.  A re-run of the same sweep skips every run already in the store; a sweep
whose runs differ in any of these (another ``t_end``, a calibrated model, rebuilt FMUs)
is refused by a store that another one made.
"""
from __future__ import annotations

import concurrent.futures
import csv
import hashlib
import inspect
import io
import itertools
import json
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..analysis.severity import severity_indicators
from ..effects import CATALOG
from ..errors import InputError
from ..files import atomic_output, check_keys, read_toml
from ..progress import progress as progress_of
from ..model_file import ModelSpec, model_to_dict, read_model
from ..records import write_record
from ..simulation import scenario_for, simulate_record
from ..simulation.fmu_cache import source_hash
from ..workers.plugins import loaded_plugins

FORMAT = "rotordrop-sweep/1"
SCENARIO_KEYS = ("speed0", "t_fail", "t_end")
TOP_KEYS = ("format", "model", *SCENARIO_KEYS, "noise", "seed", "grid", "monte_carlo")
MONTE_CARLO_KEYS = ("samples", "normal")


class SweepError(InputError):
    pass


@dataclass(frozen=True)
class RunSpec:
    """One drop of a sweep: scenario values and model changes, all plain numbers."""
    settings: tuple          # sorted (key, value) pairs: scenario keys, rig keys, effect.parameter
    noise: bool
    seed: int | None
    shared: str = ""         # shared_digest() of the sweep: what every run has in common

    @property
    def run_id(self) -> str:
        text = json.dumps([list(self.settings), self.noise, self.seed, self.shared], sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:12]

    def as_dict(self) -> dict:
        return dict(self.settings)


@dataclass
class SweepSpec:
    base_model: ModelSpec
    runs: list[RunSpec]
    source: str
    shared: dict = field(default_factory=dict)

    def model_for(self, run: RunSpec) -> ModelSpec:
        model = self.base_model
        rig_changes = {}
        for key, value in run.settings:
            if key in SCENARIO_KEYS:
                continue
            if "." in key and key.split(".", 1)[0] in CATALOG:
                effect, parameter = key.split(".", 1)
                current = dict(model.effects.get(effect, {}))
                current[parameter] = value
                model = model.with_effect(effect, current)
            else:
                rig_changes[key] = value
        return model.with_parameters(rig_changes) if rig_changes else model

    def scenario_values(self, run: RunSpec) -> dict:
        values = {k: self.shared[k] for k in SCENARIO_KEYS if k in self.shared}
        values.update({k: v for k, v in run.settings if k in SCENARIO_KEYS})
        return values

    def digest(self) -> str:
        return hashlib.sha256(json.dumps(sorted(r.run_id for r in self.runs)).encode()).hexdigest()[:16]


def shared_digest(model: ModelSpec, shared: dict, effect_names) -> str:
    """Hash of what every run of a sweep has in common and that its result depends on:
    the base model's content (the rig file's values with the model's parameters applied,
    rotor, effects), the shared scenario values, the source of every effect the runs may
    use (``effect_names``), of every plugin file loaded and of the physics plugin files those
    effects pack into the FMUs, and the FMUs' build hash."""
    effects = sorted(set(effect_names) | set(model.effects))
    content = {
        "model": model_to_dict(replace(model, name="")),
        "rig": model.load_rig().raw,
        "shared": shared,
        "effect_sources": {name: _source_digest(CATALOG[name].fmu_parameters) for name in effects if name in CATALOG},
        "plugins": [hashlib.sha256(Path(p).read_bytes()).hexdigest() for p in loaded_plugins()],
        "physics": {name: [hashlib.sha256(Path(f).read_bytes()).hexdigest() for f in CATALOG[name].physics]
                    for name in effects if name in CATALOG and CATALOG[name].physics},
        "fmus": source_hash(),
    }
    return hashlib.sha256(json.dumps(content, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _source_digest(function) -> str:
    """Hash of the source of the module that defines ``function`` (an effect's mapping)."""
    module = inspect.getmodule(function)
    try:
        text = inspect.getsource(module) if module is not None else repr(function)
    except (OSError, TypeError):   # defined interactively: no source to read
        text = f"{getattr(module, '__name__', '')}.{getattr(function, '__qualname__', repr(function))}"
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _numbers(values, where: str) -> list[float]:
    if not isinstance(values, list) or not values:
        raise SweepError(f"{where} must be a non-empty list of numbers")
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise SweepError(f"{where} must hold finite numbers, got {v!r}")
    return [float(v) for v in values]


def read_sweep(path: str | Path) -> SweepSpec:
    path = Path(path)
    raw = read_toml(path, SweepError, "sweep")
    if raw.get("format") != FORMAT:
        raise SweepError(f"{path}: key 'format' must be {FORMAT!r}, got {raw.get('format')!r}")
    check_keys(raw, TOP_KEYS, str(path), SweepError)   # [grid] and [monte_carlo.normal]: checked run by run below
    for key in SCENARIO_KEYS:
        if key in raw:
            _numbers([raw[key]], f"{path}: key '{key}'")
    try:
        model = read_model(path.parent / raw["model"]) if "model" in raw else ModelSpec()
    except InputError as err:
        raise SweepError(f"{path}: key 'model': {err}") from None
    shared = {k: float(raw[k]) for k in SCENARIO_KEYS if k in raw}
    grid = raw.get("grid", {})
    if not isinstance(grid, dict):
        raise SweepError(f"{path}: [grid] must be a table of value lists")
    axes = [(key, _numbers(values, f"{path}: [grid].{key}")) for key, values in grid.items()]
    points = [tuple(zip([k for k, _ in axes], combo)) for combo in itertools.product(*[v for _, v in axes])] or [()]
    points = _monte_carlo(raw.get("monte_carlo"), points, path, int(raw.get("seed", 0)))
    noise, seed = bool(raw.get("noise", False)), raw.get("seed")
    grid_effects = {key.split(".", 1)[0] for point in points for key, _ in point if "." in key}
    common = shared_digest(model, shared, grid_effects)
    runs = [RunSpec(tuple(sorted(p)), noise, (int(seed) + i) if seed is not None else None, common)
            for i, p in enumerate(points)]
    spec = SweepSpec(model, runs, str(path), shared)
    for run in runs:   # every run must make a valid model and scenario: fail now, not mid-sweep
        try:
            model_of_run = spec.model_for(run)
            model_of_run.load_rig()
            scenario_for(model_of_run, **spec.scenario_values(run))   # speed0 > 0, 0 < t_fail < t_end
        except InputError as err:
            raise SweepError(f"{path}: run {run.as_dict()}: {err}") from None
    return spec


def _monte_carlo(table, points, path, seed):
    if not table:
        return points
    if not isinstance(table, dict):
        raise SweepError(f"{path}: [monte_carlo] must be a table")
    check_keys(table, MONTE_CARLO_KEYS, str(path), SweepError, "monte_carlo.")
    samples = int(table.get("samples", 0))
    normal = table.get("normal", {})
    if samples <= 0 or not isinstance(normal, dict) or not normal:
        raise SweepError(f"{path}: [monte_carlo] needs samples > 0 and a [monte_carlo.normal] table")
    rng = np.random.default_rng(seed)
    drawn = []
    for point in points:
        for _ in range(samples):
            extra = []
            for key, pair in normal.items():
                mean, std = _numbers(pair, f"{path}: [monte_carlo.normal].{key}")[:2]
                extra.append((key, float(rng.normal(mean, std))))
            drawn.append(point + tuple(extra))
    return drawn


# ----- the result store ----------------------------------------------------------------
SUMMARY_FIELDS = ("run_id", "status", "settings", "D_val_a_A", "D_val_a_B", "max_radius_A", "max_radius_B",
                  "wall_time", "message")


class ResultStore:
    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        self.runs_dir = self.folder / "runs"

    def check(self, spec: SweepSpec):
        """Refuse a store that another sweep, or this sweep with other settings, made."""
        state = self.state()
        if state and state.get("sweep") != spec.digest():
            raise SweepError(f"{self.folder}: holds another sweep ({state.get('sweep')}), or this one with other "
                             f"settings (model, rig, scenario, plugins or FMUs); use a new store folder")

    def open(self, spec: SweepSpec):
        self.check(spec)
        self.runs_dir.mkdir(parents=True, exist_ok=True)
        self._write_state({"sweep": spec.digest(), "source": spec.source, "complete": False,
                           "runs": len(spec.runs)})

    def state(self) -> dict:
        path = self.folder / "store.json"
        return json.loads(path.read_text()) if path.exists() else {}

    def _write_state(self, state: dict):
        with atomic_output(self.folder / "store.json") as handle:
            json.dump(state, handle, indent=1)

    def mark(self, complete: bool, **extra):
        state = self.state()
        state.update(complete=complete, **extra)
        self._write_state(state)

    def record_path(self, run: RunSpec) -> Path:
        return self.runs_dir / f"{run.run_id}.toml"

    def rows(self) -> dict[str, dict]:
        path = self.folder / "summary.csv"
        if not path.exists():
            return {}
        with open(path, newline="") as handle:
            return {row["run_id"]: row for row in csv.DictReader(handle)}

    def finished(self) -> set[str]:
        """Run ids that are done: a summary row and, for successes, their record."""
        done = set()
        for run_id, row in self.rows().items():
            if row["status"] == "ok" and (self.runs_dir / f"{run_id}.toml").exists():
                done.add(run_id)
        return done

    def add_row(self, row: dict):
        rows = self.rows()
        rows[row["run_id"]] = {k: row.get(k, "") for k in SUMMARY_FIELDS}
        text = io.StringIO()
        writer = csv.DictWriter(text, fieldnames=SUMMARY_FIELDS)
        writer.writeheader()
        writer.writerows(rows.values())
        with atomic_output(self.folder / "summary.csv") as handle:
            handle.write(text.getvalue())


# ----- running ---------------------------------------------------------------------------
def run_job(spec: SweepSpec, run: RunSpec):
    """One run, executed on a worker: returns (record, seconds).  Module-level so that
    any executor (a local pool, a dask cluster) can ship it."""
    started = time.perf_counter()
    model = spec.model_for(run)
    scenario = scenario_for(model, **spec.scenario_values(run))
    record = simulate_record(model, scenario, noise=run.noise, seed=run.seed, name=run.run_id)
    return record, time.perf_counter() - started


def summarise(record, rig) -> dict:
    indicators = severity_indicators(record, rig, denoise=False)
    row = {f"D_val_a_{p}": indicators["planes"][p]["D_val_a"] for p in "AB"}
    for p in "AB":
        row[f"max_radius_{p}"] = float(np.max(np.hypot(record.x[p], record.y[p])))
    return row


def run_sweep(spec: SweepSpec, store: ResultStore, executor, retries: int = 2, progress: bool = True,
              runner=None, on_result=None) -> dict:
    """Run every run not yet in the store; return counts.  Ctrl-C keeps what finished and
    leaves the store marked incomplete.  ``runner(spec, run) -> (record, seconds)``
    (default ``run_job``) must be a module-level function; ``on_result(row)`` is
    called after each run is stored."""
    runner = runner or run_job
    store.open(spec)
    done = store.finished()
    todo = [r for r in spec.runs if r.run_id not in done]
    counts = {"total": len(spec.runs), "skipped": len(done), "ok": 0, "failed": 0}
    bar = _bar(len(todo), progress)
    futures = {}
    try:
        futures = {_submit(executor, runner, spec, run, retries): run for run in todo}
        for future in _as_completed(futures):
            run = futures[future]
            row = {"run_id": run.run_id, "settings": json.dumps(run.as_dict())}
            try:
                record, wall = future.result()
                write_record(record, store.record_path(run))
                row.update(status="ok", wall_time=f"{wall:.3f}", **summarise(record, spec.model_for(run).load_rig()))
                counts["ok"] += 1
            except Exception as err:   # one failed run must not stop the sweep
                row.update(status="failed", message=" ".join(f"{type(err).__name__}: {err}".split()))
                counts["failed"] += 1
            store.add_row(row)
            bar.done(1)
            if on_result is not None:
                on_result(row)
    except KeyboardInterrupt:
        for future in futures:
            future.cancel()
        store.mark(False, interrupted=True, **counts)
        raise
    finally:
        bar.close()
    store.mark(counts["failed"] == 0, interrupted=False, **counts)
    return counts


def _submit(executor, function, spec, run, retries):
    try:   # a dask client retries a task whose worker died; a local pool has no retries
        return executor.submit(function, spec, run, retries=retries, pure=False)
    except TypeError:
        return executor.submit(function, spec, run)


def _as_completed(futures):
    first = next(iter(futures), None)
    if first is not None and type(first).__module__.startswith("distributed"):
        from distributed import as_completed   # heavy (dask): only for a dask executor's futures
        return as_completed(list(futures))
    return concurrent.futures.as_completed(futures)


def _bar(total, enabled):
    return progress_of("sweep", total=total, unit="run", enabled=enabled and total > 0)
