"""One measured record compared with many simulations (docs/compare.md): the metric of
``analysis.residuals`` with the measured side prepared once, and the measurement chain's
linear nuisances, the mains hum and the probes' zeros and drifts (``chain.hum``,
``chain.zeros``), profiled out of every comparison.

    from rotordrop.analysis.comparator import Comparator, residual_vector
    comparator = Comparator(resolve(record))     # or Comparator(record)
    comparator.residuals(simulated)              # == residual_vector(record, simulated)

Units: s, m; every residual is dimensionless.
"""
from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import numpy as np

from ..chain.hum import HumFit, HumLines, fit_hum_lines, hum_columns, with_hum
from ..chain.long_run import noise_inflation
from ..chain.zeros import (ZeroFit, ZeroPriors, ZeroRows, fit_zeros, levitated_window, spin_columns,
                           widened_for_gains, with_zeros)
from ..chain.resolved import ResolvedRecord, resolve
from ..chain.spectrum import levitated_until, settling_columns
from ..levitation import settling_of
from ..planes import POSITION_COLUMNS
from ..records import DropRecord
from ..rig import Rig
from .features import DropFeatures, drop_features
from .prepared import Prepared, SimulatedSide, prepare, simulated_side
from .residuals import Block, ResidualParts, check_pair, check_window, early_range, residual_parts
from .severity import DEFAULT_WINDOW


class Sides(NamedTuple):
    """One comparison's two sides: the simulation with the record's hum added
    (``simulated``), the record in the bearing frame (``measured``) and its features, the
    simulation on the record's grid (``modelled``) and its features."""
    simulated: DropRecord
    measured: Prepared
    measured_features: DropFeatures
    modelled: Prepared
    model_features: DropFeatures


class Comparator:
    """The metric against one measured record, its measured side (denoised planes,
    features) prepared once: a fit scores many simulations against the same record.

        comparator = Comparator(record)
        comparator.residuals(simulated)      # == residual_vector(record, simulated)

    Mains hum (``hum.detect_hum``, on the record, once) is a linear nuisance profiled out
    of every evaluation: when the record has it, the hum fitted to (record - simulation)
    on the levitated samples (``hum.fit_hum_lines``, up to ``chain.spectrum.levitated_until``:
    after the failure a wrong model's mismatch would leak into the lines; on D09 friction
    0.2 fitted over 30 ms more gave 16 um of "hum" for 2 um) is added to the simulation
    before it is compared; ``hum`` holds the last fit (None without hum).  ``source``: the
    record, or the record resolved (``chain.resolved.resolve``: its rig, chain and hum
    test, made once; a plain record is resolved here).
    """

    def __init__(self, source: DropRecord | ResolvedRecord, window: float = DEFAULT_WINDOW):
        self.case = resolve(source)
        record = self.record = self.case.record
        self.rig = self.case.rig
        self.window = check_window(window)
        self.measured = prepare(record)
        self.features = drop_features(record, self.rig, self.measured.planes, self.window)
        self.hum_lines: HumLines | None = self.case.hum_lines
        self.hum: HumFit | None = None
        self.zeros: ZeroFit | None = None
        stated = ZeroPriors.of(record, self.rig)
        # the gains are profiled out of the metric, not of the comparison (fitting.chain_profile)
        self.priors = replace(stated, gain=0.0)
        # the samples the zeros are fitted on; the gains' priors say how much of the fall is theirs
        self._rows = self._zero_rows(stated) if self.priors.profiled else None
        self._frames: dict = {}      # the measured side in the bearing frame, by rounded zeros and drifts
        self._measured_windows = None   # the measured side's window_table in its own frame, once
        self._blocks = None

    def _zero_rows(self, stated: ZeroPriors) -> ZeroRows:
        """The levitated samples and the fall, with the levitated fit's nuisance columns:
        the hum's lines, the spin, the free modes (``chain.zeros``), and the stds of the
        gains ``stated`` leaves open (their share of the fall is not a misfit)."""
        record = self.record
        modes, settled_after = settling_of(record, self.rig)
        levitated = levitated_window(record, settled_after, levitated_until(record))
        t = record.t[levitated]
        fall = np.zeros(record.t.size, dtype=bool)
        fall[slice(*early_range(record.t, record.t_fail))] = True
        hum = hum_columns(t, self.hum_lines) if self.hum_lines else np.zeros((t.size, 0))
        free = settling_columns(t, modes, record.t[0], settled_after, self.case.policy.mode_visible)
        chain = self.case.chain
        return ZeroRows(levitated, fall, np.column_stack([hum, spin_columns(t, record.speed0), free]),
                        hum.shape[1], self.case.policy.fall_batches,
                        noise_inflation(record.rate, chain.probe_bandwidth, chain.probe_order),
                        {c: stated.gain_sd for c in stated.gain_channels})

    def with_chain(self, simulated: DropRecord) -> tuple[DropRecord, Prepared, DropFeatures]:
        """The comparison's two sides for ``simulated``: (``simulated`` with the record's
        hum added, the record prepared in the bearing frame, its features there).  The
        probes' zeros and drifts and the hum are fitted against ``simulated`` on the
        levitated samples and the fall (``chain.zeros``); the record's denoised planes less the zeros
        and drifts (the denoiser's local quadratics carry a linear trend unchanged) are the
        record as a probe zeroed on the bearing centre would have read it, so that the
        features, which look for the clearance, see it where it is.  Sets ``zeros`` and ``hum``."""
        if self._rows is None or not self._rows.usable:   # nothing unknown, or nothing to tell it from
            self.zeros = None
            return self._with_hum(simulated), self.measured, self.features
        hum_of = (lambda t, c: hum_columns(t, self.hum_lines) @ c) if self.hum_lines is not None else None
        self.zeros, rest = fit_zeros(self.record, simulated, self._rows, self.priors, hum_of)
        if self.hum_lines is not None:
            lines = slice(0, self._rows.hum_columns)
            self.hum = HumFit(self.hum_lines, {c: r[0][lines] for c, r in rest.items()},
                              {c: r[1][lines, lines] for c, r in rest.items()})
            simulated = with_hum(simulated, self.hum)
        return (simulated, *self._in_bearing_frame(self.zeros))

    def _with_hum(self, simulated: DropRecord) -> DropRecord:
        """``simulated`` with the record's hum, fitted to (record - simulation) on the levitated samples."""
        if self.hum_lines is None:
            return simulated
        self.hum = fit_hum_lines(self.record, simulated, self.hum_lines, levitated_until(self.record))
        return with_hum(simulated, self.hum)

    def _in_bearing_frame(self, fit: ZeroFit) -> tuple[Prepared, DropFeatures]:
        """The measured side less ``fit``'s zeros and drifts (the last few kept by their values)."""
        # exact values: a key rounded to 0.1 um handed a fit the frame of the first fit near it,
        # so a comparison hung on what the process had compared before (compare and diagnose
        # disagreed by 0.2-3 % on the same model, tests/test_one_answer.py)
        key = tuple(fit.zeros[c] for c in POSITION_COLUMNS) + tuple(fit.drifts[c] for c in POSITION_COLUMNS)
        if key not in self._frames:
            if len(self._frames) > 16:
                self._frames.clear()
            shifted = with_zeros(self.record, _negated(fit))
            added = fit.added(self.measured.t)
            planes = {p: replace(d, x=d.x - added[f"x_{p}"], y=d.y - added[f"y_{p}"])
                      for p, d in self.measured.planes.items()}
            prepared = replace(self.measured, record=shifted, planes=planes, _smooth=None, _common=None, _segments={})
            self._frames[key] = (prepared, drop_features(shifted, self.rig, planes, self.window))
        return self._frames[key]

    def chain_report(self, simulated: DropRecord, gains: dict | None = None, gain_sds: dict | None = None) -> dict:
        """What the comparison profiled out against ``simulated``: ``hum`` (amplitudes and
        phases per channel and line, ``HumFit.as_dict``; None without hum) and
        ``zeros`` (the probes' zeros and drifts, ``ZeroFit.as_dict``; None where they are
        known).  ``gains``/``gain_sds``: the channel gains ``simulated`` was read through
        and their stds, whose uncertainty the zeros' intervals then carry
        (``chain.zeros.widened_for_gains``)."""
        self.with_chain(simulated)
        if self.zeros is not None and gain_sds:
            widened_for_gains(self.zeros, self.record.t[self._rows.fall], simulated, gains or {}, gain_sds)
        return {"hum": self.hum.as_dict() if self.hum_lines is not None and self.hum else None,
                "zeros": self.zeros.as_dict() if self.zeros else None}

    def sides(self, simulated: DropRecord, side: SimulatedSide | None = None) -> Sides:
        """The comparison's two sides for ``simulated`` (``Sides``): the chain profiled out
        (``with_chain``), the simulation denoised once for its trajectories and features.
        ``side``: ``simulated_side(simulated, ...)`` made before, used where it is what this
        comparator would make (the same record, rig and window, and no hum added to it)."""
        check_pair(self.record, simulated)
        compared, measured, features = self.with_chain(simulated)
        if side is None or not (side.record is simulated is compared and side.rig is self.rig
                                and side.window == self.window):
            side = simulated_side(compared, self.rig, self.window)
        return Sides(compared, measured, features, prepare(compared, measured.t, side.planes), side.features)

    def parts(self, simulated: DropRecord, side: SimulatedSide | None = None) -> ResidualParts:
        """The metric's blocks of ``simulated`` against the record (``side`` as in ``sides``)."""
        return self.parts_of(self.sides(simulated, side))

    def parts_of(self, sides: Sides) -> ResidualParts:
        """The metric's blocks of two ``sides`` this comparator made."""
        as_is = sides.measured is self.measured      # the record's own frame (no zeros fitted): its windows kept
        parts = residual_parts(sides.measured, sides.modelled, sides.measured_features, sides.model_features,
                               self.rig, self.window, self._measured_windows if as_is else None)
        if as_is:
            self._measured_windows = parts.window_measured
        return parts

    def residuals(self, simulated: DropRecord, side: SimulatedSide | None = None) -> np.ndarray:
        """The residual vector of ``simulated`` (see ``residual_vector``; ``side`` as in ``parts``)."""
        return self.parts(simulated, side).vector()

    @property
    def blocks(self) -> list[Block]:
        """The layout of the residual vector (the same for every simulation of the record)."""
        if self._blocks is None:
            self._blocks = residual_parts(self.measured, self.measured, self.features, self.features, self.rig,
                                          self.window).blocks()
        return self._blocks


def _negated(fit: ZeroFit) -> ZeroFit:
    return replace(fit, zeros={c: -v for c, v in fit.zeros.items()}, drifts={c: -v for c, v in fit.drifts.items()})


def residual_vector(record: DropRecord, simulated: DropRecord, window: float = DEFAULT_WINDOW,
                    rig: Rig | None = None) -> np.ndarray:
    """Dimensionless residuals of ``simulated`` against ``record`` (see the module doc);
    RMS(residual_vector) is the comparison's ``error``.  Its length depends only on the
    record and the window, so it can be handed to scipy.optimize.least_squares."""
    window = check_window(window)
    check_pair(record, simulated)
    return Comparator(resolve(record, rig), window).residuals(simulated)
