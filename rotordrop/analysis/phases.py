"""Phases of a drop, detected from the journal positions alone (docs/compare.md).

A drop goes through: ``levitated`` (held by the AMBs), ``free_fall`` (released, not yet in
contact), ``first_impact`` (the first contact, until the journal first separates again),
``bouncing`` (separations from the clearance circle deeper than BOUNCE_DEPTH, with the
short contacts between them), ``forward_whirl`` / ``backward_whirl`` (the orbit turns
round the clearance circle in / against the spin direction, at least half a revolution in
one sense) and ``rest`` (in contact without bouncing or whirling: resting, rocking at the
bottom, rolling down).

Every rule works on the normalised radius rho = |(x, y)| / clearance of the (denoised)
journal centre and on the orbit's angle; the clearance circle is assumed centred on the
sensor axis (a ``bb_offset`` of a few percent of the clearance shifts contact times by
well under a millisecond; a large one is not handled).

Units: t in s, positions in m, angular velocities in rad/s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import uniform_filter1d

from ..records import without_impossible_positions
from .denoise import denoise_plane

OVERALL = "overall"

LEVITATED = "levitated"
FREE_FALL = "free_fall"
FIRST_IMPACT = "first_impact"
BOUNCING = "bouncing"
FORWARD_WHIRL = "forward_whirl"
BACKWARD_WHIRL = "backward_whirl"
REST = "rest"
PHASE_NAMES = (LEVITATED, FREE_FALL, FIRST_IMPACT, BOUNCING, FORWARD_WHIRL, BACKWARD_WHIRL, REST)

# When planes disagree, the overall phase of a sample is the most "active" one.
_ACTIVITY = {LEVITATED: 0, FREE_FALL: 1, REST: 2, BOUNCING: 3, BACKWARD_WHIRL: 4,
             FORWARD_WHIRL: 5, FIRST_IMPACT: 6}

CONTACT_LEVEL = 0.99        # rho below this is a separation (resting rho is 1.00-1.02:
                            # penetration plus race and mount deflection)
BOUNCE_DEPTH = 0.05         # a separation counts as a bounce when rho dips below 1 - this
                            # (12.5 um on the reference rig, >10 noise stds after denoising)
BOUNCE_GAP = 0.010          # s: contacts shorter than this between bounces stay "bouncing"
FIRST_IMPACT_MAX = 0.010    # s: the first impact ends at the first separation, or after this
                            # (the reference rig stays in contact ~6 ms: race and mount ring)
ONSET_LEVEL = 0.002         # departure from the levitated position that marks a fall, in c
                            # (0.5 um; raised automatically above the noise)
WHIRL_SMOOTHING = 0.005     # s: running mean of the orbit's angular velocity
WHIRL_MIN_RATE = 2 * math.pi * 3.0   # rad/s: slower turning is not a whirl
WHIRL_MIN_SWEEP = math.pi   # rad: a whirl turns at least half a revolution in one sense
                            # (rocking at the bottom sweeps ~1 rad back and forth)
WHIRL_MIN_RADIUS = 0.8      # median rho of a whirl run (an orbit near the centre is a bounce)
ANGLE_MIN_RADIUS = 0.5      # the orbit angle is used only where rho >= this
MIN_SEGMENT = 0.002         # s: shorter segments are absorbed by their neighbours


@dataclass(frozen=True)
class Phase:
    """One phase segment: ``name`` in PHASE_NAMES, from ``t0`` to ``t1`` (s), at bearing
    ``plane`` ("A", "B") or "overall" (both planes combined)."""
    name: str
    t0: float
    t1: float
    plane: str

    @property
    def duration(self) -> float:
        return self.t1 - self.t0

    def as_dict(self) -> dict:
        return {"name": self.name, "t0": self.t0, "t1": self.t1, "plane": self.plane}


@dataclass
class PlaneEvents:
    """Key instants of one plane found on the way (s; None when not found)."""
    t_onset: float | None          # release: end of levitation
    t_contact: float | None        # first time rho reaches 1
    t_first_impact_end: float | None
    labels: np.ndarray             # per-sample index into PHASE_NAMES


def first_crossing(t: np.ndarray, values: np.ndarray, level: float, start: int = 0) -> float | None:
    """First time at or after sample ``start`` where ``values`` rises to ``level``, linearly
    interpolated between samples (s); None if it never does."""
    above = np.flatnonzero(values[start:] >= level)
    if not above.size:
        return None
    i = start + int(above[0])
    if i == 0 or values[i - 1] >= level:
        return float(t[i])
    frac = (level - values[i - 1]) / (values[i] - values[i - 1])
    return float(t[i - 1] + frac * (t[i] - t[i - 1]))


def _release_time(t: np.ndarray, x: np.ndarray, y: np.ndarray, clearance: float, i_contact: int) -> float | None:
    """End of levitation (s).  The journal is "departed" once its distance d from the
    levitated position (median of the quiet start) exceeds a threshold: ONSET_LEVEL of
    the clearance, or 5 times the scatter of d over the quiet start when that is larger
    (noise).  The release is earlier than the departure: for a fall from rest with a
    constant acceleration sqrt(d) is linear in time, so a straight-line fit of sqrt(d)
    over the first part of the fall (d up to 4 thresholds, before the overhung journal's
    acceleration changes as the shaft unbends) is extrapolated back to d = 0.
    Returns None if the record starts already falling."""
    if i_contact < 10:
        return None
    quiet_span = max(5, i_contact // 4)
    x0, y0 = np.median(x[:quiet_span]), np.median(y[:quiet_span])
    d = np.hypot(x[:i_contact] - x0, y[:i_contact] - y0) / clearance
    if d[:quiet_span].max() > 0.5:   # no quiet start: the record begins mid-fall
        return None
    threshold = max(ONSET_LEVEL, 5.0 * float(np.std(d[:quiet_span])))
    quiet = np.flatnonzero(d < threshold)
    if not quiet.size:
        return None
    i_depart = int(quiet[-1]) + 1     # the fall never comes back below the threshold
    fall = np.flatnonzero((np.arange(d.size) >= i_depart) & (d <= 4.0 * threshold))
    if fall.size < 3:
        return float(t[min(i_depart, len(t) - 1)])
    slope, intercept = np.polyfit(t[fall], np.sqrt(d[fall]), 1)
    if slope <= 0:
        return float(t[i_depart])
    # The fit cannot put the release after the departure, nor before the record.
    return float(min(max(-intercept / slope, t[0]), t[i_depart]))


def plane_phase_labels(t: np.ndarray, x: np.ndarray, y: np.ndarray, clearance: float,
                       spin_sign: float = 1.0) -> PlaneEvents:
    """Per-sample phase labels of one plane (denoised positions x, y in m; ``spin_sign``
    +1 when the rotor spins counter-clockwise about +z, i.e. from +x towards +y)."""
    n = t.size
    rate = 1.0 / float(np.median(np.diff(t))) if n > 1 else 1.0
    rho = np.hypot(x, y) / clearance
    labels = np.full(n, PHASE_NAMES.index(LEVITATED), dtype=int)

    t_contact = first_crossing(t, rho, 1.0)
    if t_contact is None:
        # Never reaches the clearance: levitated, unless it clearly left its rest position.
        t_onset = _release_time(t, x, y, clearance, n) if n >= 10 else None
        if t_onset is not None and np.ptp(rho) > ONSET_LEVEL:
            labels[t >= t_onset] = PHASE_NAMES.index(FREE_FALL)
        return PlaneEvents(t_onset, None, None, labels)
    i_contact = int(np.searchsorted(t, t_contact))
    t_onset = _release_time(t, x, y, clearance, i_contact)
    if t_onset is None:
        labels[:] = PHASE_NAMES.index(FREE_FALL)
    else:
        labels[t >= t_onset] = PHASE_NAMES.index(FREE_FALL)

    # After the first contact: rest by default, then bounces, first impact and whirls on top.
    after = np.arange(n) >= i_contact
    labels[after] = PHASE_NAMES.index(REST)
    separated = rho < CONTACT_LEVEL
    sep_after = np.flatnonzero(separated & after)
    i_impact_end = int(sep_after[0]) if sep_after.size else n
    i_impact_end = min(i_impact_end, i_contact + max(1, int(round(FIRST_IMPACT_MAX * rate))))

    bounce = _bounce_mask(rho, separated, i_impact_end, int(round(BOUNCE_GAP * rate)))
    labels[bounce] = PHASE_NAMES.index(BOUNCING)
    forward, backward = _whirl_masks(t, x, y, rho, i_impact_end, spin_sign, rate)
    labels[forward] = PHASE_NAMES.index(FORWARD_WHIRL)
    labels[backward] = PHASE_NAMES.index(BACKWARD_WHIRL)
    labels[i_contact:i_impact_end] = PHASE_NAMES.index(FIRST_IMPACT)
    t_impact_end = float(t[i_impact_end]) if i_impact_end < n else float(t[-1])
    return PlaneEvents(t_onset, t_contact, t_impact_end, labels)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) index pairs of the True runs of ``mask``."""
    padded = np.concatenate(([False], mask, [False]))
    edges = np.flatnonzero(np.diff(padded.astype(int)))
    return list(zip(edges[::2], edges[1::2]))


def _bounce_mask(rho, separated, start: int, gap: int) -> np.ndarray:
    """Samples from ``start`` on that belong to a bounce sequence: separations whose depth
    exceeds BOUNCE_DEPTH, joined across contacts shorter than ``gap`` samples."""
    mask = np.zeros(rho.size, dtype=bool)
    deep = [(a, b) for a, b in _runs(separated) if b > start and rho[max(a, start):b].min() < 1.0 - BOUNCE_DEPTH]
    for k, (a, b) in enumerate(deep):
        mask[max(a, start):b] = True
        if k + 1 < len(deep) and deep[k + 1][0] - b <= gap:
            mask[b:deep[k + 1][0]] = True   # the impact between two bounces
    return mask


def _whirl_masks(t, x, y, rho, start: int, spin_sign: float, rate: float) -> tuple[np.ndarray, np.ndarray]:
    """Forward and backward whirl samples: runs of one sign of the smoothed angular velocity
    of the orbit (rad/s, above WHIRL_MIN_RATE) that sweep at least WHIRL_MIN_SWEEP near the
    clearance circle.  The angle is undefined near the centre, so its rate counts only
    where rho >= ANGLE_MIN_RADIUS."""
    n = t.size
    forward = np.zeros(n, dtype=bool)
    backward = np.zeros(n, dtype=bool)
    if n - start < 5:
        return forward, backward
    angle = np.unwrap(np.arctan2(y, x))
    omega = np.gradient(angle) * rate * (rho >= ANGLE_MIN_RADIUS)
    omega = uniform_filter1d(omega, max(1, int(round(WHIRL_SMOOTHING * rate))), mode="nearest") * spin_sign
    omega[:start] = 0.0
    for sense, mask in ((1.0, forward), (-1.0, backward)):
        for a, b in _runs(sense * omega > WHIRL_MIN_RATE):
            sweep = abs(float(np.sum(omega[a:b]))) / rate
            if sweep >= WHIRL_MIN_SWEEP and np.median(rho[a:b]) >= WHIRL_MIN_RADIUS:
                mask[a:b] = True
    return forward, backward


def labels_to_phases(t: np.ndarray, labels: np.ndarray, plane: str, min_duration: float = MIN_SEGMENT) -> list[Phase]:
    """Merge per-sample labels into segments; a segment shorter than ``min_duration`` (s)
    joins the longer neighbour, except the first impact (short by nature).  A segment
    runs from its first sample to the next segment's first sample (the last one to the
    record's end)."""
    segments = []
    start = 0
    for i in range(1, labels.size + 1):
        if i == labels.size or labels[i] != labels[start]:
            segments.append([int(labels[start]), start, i])
            start = i
    keep_short = PHASE_NAMES.index(FIRST_IMPACT)
    changed = True
    while changed and len(segments) > 1:
        changed = False
        for k, (label, a, b) in enumerate(segments):
            if label == keep_short or t[min(b, t.size - 1)] - t[a] >= min_duration:
                continue
            left = segments[k - 1] if k > 0 else None
            right = segments[k + 1] if k + 1 < len(segments) else None
            candidates = [s for s in (left, right) if s is not None and s[0] != keep_short]
            if not candidates:
                continue
            target = max(candidates, key=lambda s: s[2] - s[1])
            target[1], target[2] = min(target[1], a), max(target[2], b)
            del segments[k]
            changed = True
            break
        # neighbours with the same label after a merge become one
        merged = []
        for seg in segments:
            if merged and merged[-1][0] == seg[0]:
                merged[-1][2] = seg[2]
            else:
                merged.append(seg)
        segments = merged
    phases = []
    for k, (label, a, b) in enumerate(segments):
        t1 = float(t[b]) if b < t.size else float(t[-1])
        phases.append(Phase(PHASE_NAMES[label], float(t[a]), t1, plane))
    return phases


def detect_phases(t: np.ndarray, positions: dict[str, tuple[np.ndarray, np.ndarray]], clearance: float,
                  spin_sign: float = 1.0, denoise: bool = True) -> list[Phase]:
    """Phases per plane and overall (plane "overall") from positions {plane: (x, y)} in m.

    ``denoise``: positions are first passed through `denoise.denoise_plane` (needed for
    noisy measurements; harmless on noise-free ones).  The overall phase of each sample is
    the most active of the planes' (first impact > whirl > bouncing > rest > free fall >
    levitated), then merged the same way."""
    t = np.asarray(t, dtype=float)
    per_plane = {}
    rate = 1.0 / float(np.median(np.diff(t))) if t.size > 1 else 1.0
    for plane, (x, y) in positions.items():
        if denoise:
            est = denoise_plane(x, y, rate)
            x, y = est.x, est.y
        per_plane[plane] = plane_phase_labels(t, np.asarray(x, float), np.asarray(y, float), clearance, spin_sign)
    return phases_from_events(t, per_plane)


def phases_from_events(t: np.ndarray, per_plane: dict[str, PlaneEvents]) -> list[Phase]:
    phases: list[Phase] = []
    rank_of = np.array([_ACTIVITY[name] for name in PHASE_NAMES])
    by_rank = {rank: PHASE_NAMES.index(name) for name, rank in _ACTIVITY.items()}
    overall_rank = None
    for plane, events in per_plane.items():
        phases += labels_to_phases(t, events.labels, plane)
        ranks = rank_of[events.labels]
        overall_rank = ranks if overall_rank is None else np.maximum(overall_rank, ranks)
    if overall_rank is not None:
        overall = np.array([by_rank[int(r)] for r in overall_rank], dtype=int)
        phases += labels_to_phases(t, overall, OVERALL)
    return phases


def record_phases(record, clearance: float, denoise: bool = True) -> list[Phase]:
    """`detect_phases` of a `DropRecord`; the spin sense is taken from its speed channel."""
    record = without_impossible_positions(record)
    after = record.t >= record.t_fail
    speed = record.speed[after] if after.any() else record.speed
    spin_sign = -1.0 if np.median(speed) < 0 else 1.0
    return detect_phases(record.t, record.positions, clearance, spin_sign, denoise)


def phase_at(phases: list[Phase], t: float, plane: str = OVERALL) -> str | None:
    """Name of the phase of ``plane`` holding time ``t`` (s)."""
    chosen = [p for p in phases if p.plane == plane]
    for p in chosen:
        if p.t0 <= t < p.t1:
            return p.name
    return chosen[-1].name if chosen and t >= chosen[-1].t1 else None


def phase_labels_at(phases: list[Phase], t: np.ndarray, plane: str = OVERALL) -> np.ndarray:
    """Phase name per sample time (object array; None outside every segment)."""
    out = np.full(t.size, None, dtype=object)
    chosen = [p for p in phases if p.plane == plane]
    for k, p in enumerate(chosen):
        last = k == len(chosen) - 1
        inside = (t >= p.t0) & ((t <= p.t1) if last else (t < p.t1))
        out[inside] = p.name
    return out
