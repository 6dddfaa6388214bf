"""The scan's short span (issue 33; docs/diagnosis.md, "Screening on the first impacts"):
the global scan of the candidates (``fitting.scan``) simulates and compares only the
first ``scan_span`` seconds after the failure (the policy's), the record cut there, and
whitens by the floor of that span, made for it (``Evaluator.floor_of`` on the cut
record: its noise re-measurements, numerical reruns and predictability over the span
it compares).  Only the candidates still in the race are then simulated over the whole
record (``fitting.scan.screen``).

    short = short_span_evaluator(evaluator, base_model)   # None: the scan takes the whole record

The error model (stated, and held by tests/test_short_span.py on co-simulated drops):
the scan point a candidate's short-span scan finds best scores, over the whole record,
within ``SCAN_SPAN_DISCREPANCY`` of the whole record's best scan point (floor units,
plus that share of the score), and the best candidate on the short span is the whole
record's.  What ranks, fits and decides then reads whole-record scores only: each
candidate's local prediction, and the best short-span scan point of those still in the
race (``RACE_MARGIN``), are simulated over the whole record.

Units: s.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..model_file import ModelSpec
from ..records import DropRecord

# floor units (absolute, relative): how far over the whole record a candidate's best
# short-span scan point may score above its best whole-record scan point.  Measured at a
# 0.1 s span on the candidates of D01, D05 and D07 (0.8.0, 2026-12-24): at most 0.04 units
# on single-coordinate candidates (on those that move the score by less than 0.1), 0.68
# units (1.2 %) on D05's two-coordinate bearing offset, whose four-magnitude scan is a
# multi-start for its fit; tests/test_short_span.py holds it on co-simulated drops
SCAN_SPAN_DISCREPANCY = (0.1, 0.02)
# a candidate is still in the race, and its best short-span scan point is simulated over
# the whole record, when its short-span score removed at least (1 - RACE_MARGIN) of what
# the best candidate's removed from the baseline's, or it is among the fits' top: the
# short span's score is not the whole record's, and a candidate that removed half of what
# the best one removed may still win the fits (D07: side load beside friction)
RACE_MARGIN = 0.75


def until(record: DropRecord, t_end: float) -> DropRecord:
    """``record``'s samples up to ``t_end`` (s), the last included."""
    last = int(np.searchsorted(record.t, t_end + 0.5 / record.rate))
    if last >= record.n_samples:
        return record
    return replace(record, t=record.t[:last], x={p: v[:last] for p, v in record.x.items()},
                   y={p: v[:last] for p, v in record.y.items()}, speed=record.speed[:last],
                   forces={c: v[:last] for c, v in record.forces.items()})


def short_span_evaluator(evaluator, base: ModelSpec):
    """An evaluator of ``evaluator``'s record cut at the policy's ``scan_span`` after the
    failure, on the same pool, chain (gains taken included), step bound, FMUs and
    progress, its simulations counted in ``evaluator``'s, weighing by ``base``'s floor over
    that span.  None when the record ends within twice the span of the failure (little
    to save) or for an evaluator of no record."""
    from .evaluator import Evaluator     # here: a linear-world test's evaluator has no record
    span = evaluator.policy.scan_span
    case = getattr(evaluator, "case", None)
    if case is None or not isinstance(evaluator, Evaluator):
        return None
    record = case.record
    if record.t_end - record.t_fail < 2.0 * span:
        return None
    twin = Evaluator(replace(case, record=until(record, record.t_fail + span)), pool=evaluator.pool,
                     window=evaluator.window, progress=evaluator.progress, max_step=evaluator.max_step,
                     policy=evaluator.policy)
    twin.fmu_paths = evaluator.fmu_paths
    twin._parent = evaluator        # its simulations count in the diagnosis's
    twin.use_floor_of(base)
    return twin
