"""The global scan of diagnosis candidates (docs/diagnosis.md, "Algorithm", step 2):
every candidate simulated over its whole parameter range, a local prediction from the
scan, and measurement effects fitted in full.

    screened = screen(candidates, evaluator, base_evaluation, threads)
"""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import lsq_linear

from .calibrate import Candidate, Fit, fit_candidate, timed
from .coordinates import SCAN_FRACTIONS, LinearCoordinate
from .evaluator import ALIGN_ONSET, Evaluator


# The scan's simulations run at a looser master tolerance and twice the evaluations' step
# bound (evaluator.EVALUATION_MAX_STEP): ~35 % cheaper (1.44 s against 2.23 s for a 0.45 s
# friction drop with the Python rotor, side by side), and the scan only has to find each
# candidate's basin, where the candidates differ by tens of floor units.  Every score
# that ranks, fits or decides is then taken at the evaluations' fidelity: the
# prediction, the fits and ``ranking.ranked_of``.
# The scan profiles the failure instant by a time shift of each simulation
# (``analysis.onset``: its fall laid onto the record's, no new co-simulation), so a
# candidate that changes the fall's shape (an AMB decay) is scanned at its own failure
# instant, not at the baseline's; the fits then take the offset as a coordinate.
SCAN_VARIANT = {"tolerance_factor": 4.0, "max_step": 2e-4, "align_onset": True}
ALIGNED = ALIGN_ONSET               # the scan's prediction: the defaults, aligned likewise


def scan_points(candidate: Candidate) -> list[np.ndarray]:
    """The global scan (``Coordinate.scan_z``): the whole range of each coordinate, the
    others at their off values.  Candidates of several coordinates scan fewer magnitudes
    per coordinate (a multi-start for the fit), which keeps a diagnosis within minutes."""
    off = candidate.off_z()
    if candidate.size == 0:
        return [off]
    fractions = SCAN_FRACTIONS if candidate.size == 1 else SCAN_FRACTIONS[::2] if candidate.size == 2 \
        else SCAN_FRACTIONS[:1]
    points, i = [], 0
    for c in candidate.coordinates:
        scan = c.scan_z(fractions) if isinstance(c, LinearCoordinate) else c.scan_z()
        for probe in scan:
            z = off.copy()
            z[i:i + c.size] = probe
            points.append(z)
        i += c.size
    return points


def _predict(candidate: Candidate, off_residuals: np.ndarray, probes: list[tuple[np.ndarray, np.ndarray]]):
    """Predicted best z from the scan (residuals already whitened).  1-D: a quadratic per
    residual through the best scanned point and its two neighbours (the off point counts
    as scanned), minimised between those neighbours.  Otherwise a bounded linear
    least-squares step from the best scanned point."""
    lo, hi = candidate.bounds()
    off = candidate.off_z()
    if candidate.size == 1:
        points = sorted([(float(off[0]), off_residuals)] + [(float(z[0]), r) for z, r in probes], key=lambda p: p[0])
        zs = np.array([p[0] for p in points])
        rs = np.array([p[1] for p in points])
        best = int(np.argmin(np.sum(rs ** 2, axis=1)))
        a, b = max(0, min(best - 1, len(zs) - 3)), max(0, min(best - 1, len(zs) - 3)) + 3
        coefficients = np.polyfit(zs[a:b], rs[a:b], 2)                      # (3, n_residuals)
        grid = np.linspace(zs[a], zs[b - 1], 241)
        values = np.stack([grid ** 2, grid, np.ones_like(grid)], axis=1) @ coefficients
        return np.array([grid[int(np.argmin(np.sum(values ** 2, axis=1)))]])
    # linear model r = r_off + J (z - off), J by least squares over all probes (a probe on
    # either side of off averages out the curvature of that coordinate)
    steps = np.array([z - off for z, _ in probes])
    changes = np.array([r - off_residuals for _, r in probes])
    jacobian = np.linalg.lstsq(steps, changes, rcond=None)[0].T
    solution = lsq_linear(jacobian, -off_residuals, bounds=(lo - off, hi - off))
    return off + solution.x


@dataclass
class Screened:
    """A candidate's evaluated points (z, metric error, score = whitened error, onset
    shift in s; the scan's at SCAN_VARIANT, the prediction's at the defaults) and its fit
    (of ``timed``: the failure instant fitted alongside)."""
    candidate: Candidate
    points: list = field(default_factory=list)
    fit: Fit | None = None

    @property
    def timed(self) -> Candidate:
        """The candidate the fits take: timed, unless it only re-measures (a new failure
        instant would need a co-simulation)."""
        return self.candidate if self.candidate.measurement_only else timed(self.candidate)

    def best(self) -> tuple[np.ndarray, float, float]:
        """(z of ``timed``, metric error, score) of the lowest score seen, a scan point's
        offset being the base's plus its onset shift (``ranking.ranked_of`` takes the
        ranking's score at that z with the master's defaults)."""
        base_offset = self.candidate.base.t_fail_offset
        options = [(self._timed_z(z, base_offset + shift), error, score) for z, error, score, shift in self.points]
        if self.fit is not None:
            options.append((self.fit.z, self.fit.error, self.fit.score))
        return min(options, key=lambda p: p[2])

    def _timed_z(self, z, offset):
        return self.timed.timed_z(z, offset) if self.timed.timed else np.asarray(z, float)


def screen(candidates: list[Candidate], evaluator: Evaluator, base_eval, threads: ThreadPoolExecutor) -> list[Screened]:
    physical = [c for c in candidates if not c.measurement_only]
    measured = [c for c in candidates if c.measurement_only]
    waves = {id(c): [(z, evaluator.submit(c.model(z), variant=SCAN_VARIANT)) for z in scan_points(c)]
             for c in physical}
    runout_fits = {id(c): threads.submit(fit_candidate, c, evaluator, None, 10) for c in measured}
    # the unchanged model at the scan's fidelity too: the prediction compares like with like
    coarse_base = evaluator.submit(base_eval.model, variant=SCAN_VARIANT).result()
    base_objective = evaluator.objective(coarse_base if coarse_base.failed is None else base_eval)
    out, predictions = [], {}
    for c in physical:
        evaluations = [(z, f.result()) for z, f in waves[id(c)]]
        screened = Screened(c, [(z, e.error, evaluator.score(e), e.onset_shift) for z, e in evaluations])
        if c.size > 0 and all(e.failed is None for _, e in evaluations):
            z_star = _predict(c, base_objective, [(z, evaluator.objective(e)) for z, e in evaluations])
            predictions[id(c)] = (z_star, evaluator.submit(c.model(z_star), variant=ALIGNED))
        out.append(screened)
    for screened in out:
        if id(screened.candidate) in predictions:
            z_star, future = predictions[id(screened.candidate)]
            evaluation = future.result()
            screened.points.append((z_star, evaluation.error, evaluator.score(evaluation), evaluation.onset_shift))
    for c in measured:
        out.append(Screened(c, [], runout_fits[id(c)].result()))
    return out
