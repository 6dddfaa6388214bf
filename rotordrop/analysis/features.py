"""Features of a drop that practitioners compare between a measurement and a model
(docs/compare.md).

Per bearing plane, from the denoised journal centre: time of first contact, first-impact
radial velocity, first rebound height, number of impacts, whirl direction and frequency
(full spectrum); for the rotor: the spin-down rate; and the severity indicators D_val,a
and V_val,a (`severity.severity_indicators`).

Units: s, m, m/s, Hz, rad/s^2; D_val,a dimensionless, V_val,a 1/s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..planes import PLANES
from ..records import without_impossible_positions
from .denoise import DenoisedPlane, denoise_plane
from .phases import CONTACT_LEVEL, first_crossing
from .impacts import detect_impacts
from .severity import DEFAULT_WINDOW, analyse, indicators_of

WHIRL_MIN_FREQUENCY = 2.0    # Hz: slower orbit components are drift, not whirl
WHIRL_DIRECTIONALITY = 0.2   # |(P+ - P-)/(P+ + P-)| below this: planar motion, no whirl sense
IMPACT_FIT_SPAN = 0.002     # s before the first contact fitted by a parabola for the impact speed
PREDICTABLE_SPAN = 0.050    # s after t_fail over which planes A and B are predictable one by one
                            # (docs/spec/physics.md section 7); D_val_early covers it


@dataclass
class PlaneFeatures:
    """Features of one bearing plane (None where the drop does not show the feature)."""
    t_contact: float | None            # s, first time |r| reaches the clearance
    impact_velocity: float | None      # m/s, outward radial speed at the first contact
    rebound_height: float | None       # m, first rebound's largest distance back from the circle
    n_impacts: int                     # impacts after t_fail (impacts.detect_impacts)
    whirl_direction: str               # "forward", "backward" or "none"
    whirl_frequency: float | None      # Hz, signed: > 0 forward (with the spin), < 0 backward
    whirl_directionality: float        # (P+ - P-)/(P+ + P-) of the full spectrum, in [-1, 1]
    D_val_a: float                     # -, severity indicator
    V_val_a: float                     # 1/s
    D_val_early: float                 # -, D_val over the first PREDICTABLE_SPAN after t_fail

    def as_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class DropFeatures:
    planes: dict[str, PlaneFeatures]
    spin_down_rate: float              # rad/s^2, slope of the speed after t_fail (< 0: slowing)
    spin_down_rate_std: float          # rad/s^2, standard error of that slope
    severity: dict = field(repr=False, default_factory=dict)   # full severity_indicators output

    def as_dict(self) -> dict:
        return {"planes": {p: f.as_dict() for p, f in self.planes.items()},
                "spin_down_rate": self.spin_down_rate, "spin_down_rate_std": self.spin_down_rate_std}


def full_spectrum(t: np.ndarray, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Full spectrum of the orbit: amplitude of the FFT of z = x + i y (mean removed, Hann
    window) against frequency in Hz, sorted from negative to positive.  A component at
    f > 0 turns counter-clockwise (from +x towards +y), at f < 0 clockwise."""
    z = (np.asarray(x) - np.mean(x)) + 1j * (np.asarray(y) - np.mean(y))
    n = z.size
    if n < 4:
        return np.zeros(0), np.zeros(0)
    dt = float(np.median(np.diff(t)))
    spectrum = np.fft.fftshift(np.fft.fft(z * np.hanning(n))) / n
    freq = np.fft.fftshift(np.fft.fftfreq(n, dt))
    return freq, np.abs(spectrum)


def whirl_from_spectrum(freq: np.ndarray, amplitude: np.ndarray, spin_sign: float = 1.0) -> tuple[str, float | None, float]:
    """(direction, signed frequency in Hz, directionality) of an orbit's full spectrum.
    Direction is relative to the spin: the frequency is multiplied by ``spin_sign`` so that
    positive means forward.  The dominant component above WHIRL_MIN_FREQUENCY sets the
    frequency; directionality compares the power on the two sides over the whole band."""
    band = np.abs(freq) >= WHIRL_MIN_FREQUENCY
    if not band.any() or amplitude[band].max() == 0:
        return "none", None, 0.0
    f = freq * spin_sign
    power = amplitude ** 2
    p_forward = float(power[band & (f > 0)].sum())
    p_backward = float(power[band & (f < 0)].sum())
    directionality = (p_forward - p_backward) / (p_forward + p_backward)
    k = np.flatnonzero(band)[int(np.argmax(amplitude[band]))]
    peak = float(f[k])
    if abs(directionality) < WHIRL_DIRECTIONALITY:
        return "none", peak, directionality
    return ("forward" if peak > 0 else "backward"), peak, directionality


def spin_down(t: np.ndarray, speed: np.ndarray, t_fail: float) -> tuple[float, float]:
    """Least-squares slope of the speed channel after t_fail (rad/s^2) and its standard
    error (from the fit residuals; covers speed-channel noise)."""
    after = t >= t_fail
    ta, wa = t[after], speed[after]
    if ta.size < 3 or np.ptp(ta) == 0:
        return 0.0, 0.0
    slope, intercept = np.polyfit(ta, wa, 1)
    residual = wa - (slope * ta + intercept)
    spread = float(np.sqrt(np.sum(residual ** 2) / max(1, ta.size - 2)))
    return float(slope), spread / float(np.sqrt(np.sum((ta - ta.mean()) ** 2)))


def plane_features(t: np.ndarray, est: DenoisedPlane, clearance: float, rate: float, t_fail: float,
                   spin_sign: float = 1.0, indicators: dict | None = None,
                   impacts: list[dict] | None = None) -> PlaneFeatures:
    """Features of one plane from its denoised trajectory ``est`` (m); ``impacts``: its
    ``detect_impacts`` from t_fail to the last sample, where detected already."""
    x, y = est.x, est.y
    r = np.hypot(x, y)
    rho = r / clearance
    start = int(np.searchsorted(t, t_fail - 0.5 / rate))
    t_contact = first_crossing(t, rho, 1.0, start)
    if impacts is None:
        impacts = detect_impacts(t, x, y, clearance, rate, t_fail, float(t[-1]))
    impact_velocity = rebound = None
    whirl = ("none", None, 0.0)
    if t_contact is not None:
        i_c = int(np.searchsorted(t, t_contact))
        impact_velocity = _impact_velocity(t, r, t_contact, i_c, rate)
        # First rebound: from the first separation to the next return to the circle.
        separated = np.flatnonzero(rho[i_c:] < CONTACT_LEVEL)
        if separated.size:
            i_sep = i_c + int(separated[0])
            back = np.flatnonzero(rho[i_sep:] >= 1.0)
            i_back = i_sep + int(back[0]) if back.size else r.size
            rebound = float(clearance - r[i_sep:i_back].min())
        whirl = whirl_from_spectrum(*full_spectrum(t[i_c:], x[i_c:], y[i_c:]), spin_sign=spin_sign)
    d_val_a = indicators["D_val_a"] if indicators else math.nan
    v_val_a = indicators["V_val_a"] if indicators else math.nan
    d_val_early = math.nan
    if indicators:
        d_val_early = float(sum(w["D_val"] for w in indicators["windows"]
                                if w["t0"] < t_fail + PREDICTABLE_SPAN - 0.5 / rate))
    return PlaneFeatures(t_contact, impact_velocity, rebound, len(impacts), whirl[0], whirl[1], whirl[2],
                         d_val_a, v_val_a, d_val_early)


def _impact_velocity(t, r, t_contact: float, i_contact: int, rate: float) -> float:
    """Outward radial speed at the first contact (m/s): slope at t_contact of a parabola
    fitted to the radius over the last IMPACT_FIT_SPAN of the fall.  A fit, not a
    difference quotient, so that measurement noise averages out."""
    span = max(3, int(round(IMPACT_FIT_SPAN * rate)))
    lo = max(0, i_contact - span)
    if i_contact - lo < 3:
        return float((r[i_contact] - r[max(0, i_contact - 1)]) * rate)
    tt = t[lo:i_contact] - t_contact
    c2, c1, _ = np.polyfit(tt, r[lo:i_contact], 2)
    return float(c1)   # derivative of c2 tt^2 + c1 tt + c0 at tt = 0


def drop_features(record, rig, trajectories: dict[str, DenoisedPlane] | None = None,
                  window: float = DEFAULT_WINDOW) -> DropFeatures:
    """All features of a `DropRecord` on its rig.  ``trajectories`` (denoised planes) are
    computed with `denoise.denoise_plane` unless given; the indicators always come from
    `severity.severity_indicators` with denoising, so a measurement and a noise-free model
    are treated alike."""
    record = without_impossible_positions(record)
    clearance = rig.backup_bearing_model.clearance
    t = np.asarray(record.t, dtype=float)
    if trajectories is None:
        trajectories = {p: denoise_plane(*record.plane_xy(p), record.rate) for p in PLANES}
    drop = analyse(record, rig, window, trajectories=trajectories)
    severity = indicators_of(drop)
    after = t >= record.t_fail
    spin_sign = -1.0 if np.median(record.speed[after] if after.any() else record.speed) < 0 else 1.0
    # the indicators' impacts are the features' where their span ends at the last sample, as it
    # does to the bit unless t_fail + (t_end - t_fail) rounds off t_end: then detected again
    same_span = drop.t_fail + drop.t_d == float(t[-1])
    planes = {p: plane_features(t, trajectories[p], clearance, record.rate, record.t_fail, spin_sign,
                                severity["planes"][p], drop.plane_impacts[p] if same_span else None)
              for p in PLANES}
    rate, rate_std = spin_down(t, np.asarray(record.speed, float), record.t_fail)
    return DropFeatures(planes, rate, rate_std, severity)
