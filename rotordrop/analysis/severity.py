"""Severity indicators of a delevitation (docs/spec/physics.md section 6; the seed paper's D_val and
V_val), plus the rotor's lateral kinetic energy, impact impulses and how well they predict
the measured mount forces.  See docs/severity.md for definitions and the method.

Units: positions m, time s, velocities m/s, energies J, impulses N s, forces N.  D_val is
a path length divided by the radial clearance (dimensionless); V_val is D_val per second.

Noise: the indicators are computed on the denoised trajectory of
``rotordrop.analysis.denoise`` (``denoise_plane``), because a path length summed over
noisy samples counts the noise too.

Indicators are a table: ``INDICATORS`` maps a key of the JSON to a function of a
`DropAnalysis` (the checked record, its rig, the span and the trajectories).  A user adds
one with ``register_indicator(name, function)``; it is then in every severity JSON.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Callable

import numpy as np

from ..planes import PLANES
from ..errors import InputError
from ..records import DropRecord, without_impossible_positions
from ..rig import Rig
from .denoise import DenoisedPlane, denoise_plane
from .impacts import detect_impacts, impact_span

DEFAULT_WINDOW = 0.005  # s, t_k of the seed paper
RESERVED_KEYS = ("record", "window", "t_fail", "t_d", "method")   # the JSON's own keys


class SeverityError(InputError):
    """Bad options or a record that does not allow the indicators (e.g. t_d too long)."""


# ----- D_val / V_val ---------------------------------------------------------------------
def step_lengths(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """|r_i - r_(i-1)| for i = 1..n-1, m."""
    return np.hypot(np.diff(x), np.diff(y))


def window_path(t: np.ndarray, steps: np.ndarray, t_fail: float, t_d: float, window: float,
                clearance: float, dt: float) -> tuple[float, list[dict]]:
    """D_val per window and in total.  ``steps[i-1]`` is the step ending at sample i and
    counts in the window holding t[i]; windows are [t_fail + k*window, t_fail +
    (k+1)*window), the last one closed at t_fail + t_d (and possibly shorter).  Returns
    (D_val_a, [{"t0", "t1", "D_val", "V_val"}]).  ``dt`` sets the tolerance (1e-6 of a
    sample) for a sample time that sits on a window boundary."""
    n_windows = max(1, int(math.ceil(t_d / window - 1e-9)))
    tol = 1e-6 * dt
    t_end_sample = np.asarray(t[1:], dtype=float)
    inside = (t_end_sample >= t_fail - tol) & (t_end_sample <= t_fail + t_d + tol)
    k = np.floor((t_end_sample[inside] - t_fail + tol) / window).astype(int)
    k = np.clip(k, 0, n_windows - 1)
    sums = np.bincount(k, weights=steps[inside], minlength=n_windows) / clearance
    windows = []
    for i, d_val in enumerate(sums):
        t0 = t_fail + i * window
        t1 = min(t0 + window, t_fail + t_d)
        windows.append({"t0": t0, "t1": t1, "D_val": float(d_val), "V_val": float(d_val / (t1 - t0))})
    return float(sums.sum()), windows


# ----- rigid-body kinetic energy ------------------------------------------------------------
@dataclass(frozen=True)
class MassProperties:
    mass: float        # kg, shaft + disks
    z_cm: float        # m, axial position of the centre of mass
    Id_cm: float       # kg m^2, diametral moment of inertia about the centre of mass
    Ip: float          # kg m^2, polar moment of inertia


def rotor_mass_properties(rig: Rig) -> MassProperties:
    """Rigid-rotor mass, centre of mass and inertias from the rig: each shaft section a
    uniform (possibly hollow) cylinder of its own material, plus the lumped disks at
    their centres of mass, parallel-axis terms about the common centre of mass."""
    parts = [(s.mass, s.z_centre, s.diametral_inertia, s.polar_inertia) for s in rig.shaft.sections]
    parts += [(d.mass, d.z_cm, d.Id, d.Ip) for d in rig.disks]
    mass = sum(p[0] for p in parts)
    z_cm = sum(p[0] * p[1] for p in parts) / mass
    id_cm = sum(own + m * (z - z_cm) ** 2 for m, z, own, _ in parts)
    return MassProperties(mass, z_cm, id_cm, sum(p[3] for p in parts))


def _plane_z(rig: Rig) -> dict[str, float]:
    """Axial positions of the position-sensor planes A and B, m."""
    return {s.name: s.z for s in rig.sensors}


def plane_mass_shares(rig: Rig) -> dict[str, float]:
    """Rotor mass attributed to each sensor plane by the lever rule (kg; sums to the rotor
    mass): the static reactions of the rigid rotor supported at the two planes."""
    props = rotor_mass_properties(rig)
    z = _plane_z(rig)
    span = z["B"] - z["A"]
    return {"A": props.mass * (z["B"] - props.z_cm) / span,
            "B": props.mass * (props.z_cm - z["A"]) / span}


def lateral_kinetic_energy(velocities: dict[str, tuple[np.ndarray, np.ndarray]], rig: Rig) -> np.ndarray:
    """Lateral kinetic energy of the rigid rotor, J, from the journal-centre velocities
    (m/s) at sensor planes A and B: translation of the centre of mass plus tilt about it,
    0.5*m*|v_cm|^2 + 0.5*Id_cm*|theta'|^2 (small angles; spin energy excluded)."""
    props = rotor_mass_properties(rig)
    z = _plane_z(rig)
    span = z["B"] - z["A"]
    energy = 0.0
    for axis in (0, 1):
        v_a, v_b = np.asarray(velocities["A"][axis]), np.asarray(velocities["B"][axis])
        tilt_rate = (v_b - v_a) / span
        v_cm = v_a + tilt_rate * (props.z_cm - z["A"])
        energy = energy + 0.5 * props.mass * v_cm ** 2 + 0.5 * props.Id_cm * tilt_rate ** 2
    return energy


def _power_law_fit(energy: np.ndarray, force: np.ndarray) -> dict | None:
    """Least-squares fit of log F = log a + b log E, and correlations."""
    keep = (energy > 0) & (force > 0)
    if keep.sum() < 3:
        return None
    log_e, log_f = np.log(energy[keep]), np.log(force[keep])
    if np.ptp(log_e) == 0 or np.ptp(log_f) == 0:
        return None
    b, log_a = np.polyfit(log_e, log_f, 1)
    predicted = log_a + b * log_e
    r2 = 1.0 - np.sum((log_f - predicted) ** 2) / np.sum((log_f - log_f.mean()) ** 2)
    return {"a": float(math.exp(log_a)), "b": float(b), "r2_log": float(r2),
            "n": int(keep.sum()),
            "pearson_energy_force": float(np.corrcoef(energy[keep], force[keep])[0, 1])}


# ----- the indicators ----------------------------------------------------------------------
@dataclass
class DropAnalysis:
    """What every severity indicator is computed from: the record (positions set aside
    where they cannot be motion), its rig, the analysed span [t_fail, t_fail + t_d] cut
    into windows of ``window`` s, and the (denoised) trajectory per plane.  The rotor's
    lateral kinetic energy and the impacts are computed once, when first asked for."""
    record: DropRecord
    rig: Rig
    window: float                          # s, t_k
    t_d: float                             # s, analysed duration after t_fail
    denoise: bool
    trajectories: dict[str, DenoisedPlane]

    @property
    def t(self) -> np.ndarray:
        return np.asarray(self.record.t, dtype=float)

    @property
    def t_fail(self) -> float:
        return float(self.record.t_fail)

    @property
    def clearance(self) -> float:
        return self.rig.backup_bearing_model.clearance

    def path(self, x, y) -> tuple[float, list[dict]]:
        """(D_val_a, windows) of the path (x, y) over the analysed span."""
        return window_path(self.t, step_lengths(x, y), self.t_fail, self.t_d, self.window, self.clearance,
                           self.record.dt)

    @cached_property
    def energy(self) -> np.ndarray:
        """Lateral kinetic energy of the rigid rotor per sample, J."""
        rate = self.record.rate
        velocities = {p: (np.gradient(self.trajectories[p].x) * rate, np.gradient(self.trajectories[p].y) * rate)
                      for p in PLANES}
        return lateral_kinetic_energy(velocities, self.rig)

    @cached_property
    def plane_impacts(self) -> dict[str, list[dict]]:
        """{plane: ``detect_impacts`` over the analysed span}, detected once: the severity
        indicators and a drop's features (``features.drop_features``) both count them."""
        return {plane: detect_impacts(self.t, est.x, est.y, self.clearance, self.record.rate, self.t_fail,
                                      self.t_fail + self.t_d) for plane, est in self.trajectories.items()}

    @cached_property
    def impacts(self) -> tuple[list[dict], list[tuple[float, float, float]]]:
        """(impacts in time order, (energy_in J, v_in m/s, F_peak N) of those with a force)."""
        return _impacts(self)


def analyse(record: DropRecord, rig: Rig, window: float = DEFAULT_WINDOW, t_d: float | None = None,
            denoise: bool = True, trajectories: dict | None = None) -> DropAnalysis:
    """Check the options against ``record`` and build what the indicators start from.
    ``trajectories``: the record's planes already denoised (`denoise.denoise_plane`, the
    same as denoising here: a comparison denoises each simulation once, not three times)."""
    if not (isinstance(window, (int, float)) and math.isfinite(window) and window > 0):
        raise SeverityError(f"record {record.name!r}: --window must be a positive number of seconds, got {window!r}")
    record = without_impossible_positions(record)
    t = np.asarray(record.t, dtype=float)
    dt = record.dt
    t_fail = float(record.t_fail)
    if not (t[0] - 1e-6 * dt <= t_fail < t[-1]):
        raise SeverityError(f"{record.path or record.name}: scenario.t_fail = {t_fail} s is outside "
                            f"the samples ({t[0]} .. {t[-1]} s)")
    if t_d is None:
        t_d = float(t[-1]) - t_fail
    if not (isinstance(t_d, (int, float)) and math.isfinite(t_d) and t_d > 0):
        raise SeverityError(f"record {record.name!r}: --t-d must be a positive number of seconds, got {t_d!r}")
    if t_fail + t_d > t[-1] + 1e-6 * dt:
        raise SeverityError(f"{record.path or record.name}: t_fail + t_d = {t_fail + t_d} s is past "
                            f"the record's end ({t[-1]} s)")
    if trajectories is None or not denoise:
        trajectories = {}
        for plane in PLANES:
            x, y = record.plane_xy(plane)
            trajectories[plane] = denoise_plane(x, y, record.rate) if denoise else \
                DenoisedPlane(np.asarray(x, float), np.asarray(y, float), 0.0, 0.0, np.zeros(len(x)))
    return DropAnalysis(record, rig, float(window), float(t_d), bool(denoise), trajectories)


# ----- the indicators: name in the JSON -> function of a DropAnalysis ---------------------
def path_indicators(drop: DropAnalysis) -> dict:
    """Per plane: D_val_a (path / clearance over the span), V_val_a (per second) and the
    windows' D_val and V_val."""
    planes = {}
    for plane, est in drop.trajectories.items():
        d_val_a, windows = drop.path(est.x, est.y)
        planes[plane] = {"D_val_a": d_val_a, "V_val_a": d_val_a / drop.t_d, "windows": windows}
    return planes


def kinetic_energy_indicator(drop: DropAnalysis) -> dict:
    """The lateral kinetic energy's maximum (J) and its mean and maximum per window."""
    return _energy_summary(drop.t, drop.energy, drop.t_fail, drop.t_d, drop.window, drop.record.dt)


def impacts_indicator(drop: DropAnalysis) -> list[dict]:
    """Every impact: plane, time, velocities in and out, impulse, energies, peak force."""
    return drop.impacts[0]


def force_prediction_indicator(drop: DropAnalysis) -> dict | None:
    """How well impact energy and velocity predict the peak mount force (None without
    force channels)."""
    force_pairs = drop.impacts[1]
    if not force_pairs:
        return None
    e_in, v_in, f_peak = (np.array(c) for c in zip(*force_pairs))
    prediction = {"n_impacts": len(force_pairs), "energy_power_law": _power_law_fit(e_in, f_peak)}
    if len(force_pairs) >= 3 and np.ptp(v_in) > 0 and np.ptp(f_peak) > 0:
        prediction["pearson_velocity_force"] = float(np.corrcoef(v_in, f_peak)[0, 1])
    return prediction


def mount_force_peak_indicator(drop: DropAnalysis) -> dict | None:
    """Per plane, the largest mount-force magnitude (N) after t_fail (None without forces)."""
    span = (drop.t >= drop.t_fail) & (drop.t <= drop.t_fail + drop.t_d)
    return {p: float(np.hypot(fx[span], fy[span]).max()) for p, (fx, fy) in drop.record.mount_forces.items()
            if span.any()} or None


def mass_properties_indicator(drop: DropAnalysis) -> dict:
    """The rigid rotor's mass (kg), centre of mass (m), inertias (kg m^2), plane masses."""
    props = rotor_mass_properties(drop.rig)
    return {"mass": props.mass, "z_cm": props.z_cm, "Id_cm": props.Id_cm, "Ip": props.Ip,
            "plane_mass": plane_mass_shares(drop.rig)}


INDICATORS: dict[str, Callable[[DropAnalysis], object]] = {
    "planes": path_indicators,
    "kinetic_energy": kinetic_energy_indicator,
    "impacts": impacts_indicator,
    "force_prediction": force_prediction_indicator,
    "mount_force_peak": mount_force_peak_indicator,
    "mass_properties": mass_properties_indicator,
}


def register_indicator(name: str, indicator: Callable[[DropAnalysis], object]) -> None:
    """Add a severity indicator: ``indicator(drop)`` (a `DropAnalysis`) returns a
    JSON-serialisable value, written under ``name`` in the severity JSON."""
    if name in RESERVED_KEYS or (name in INDICATORS and INDICATORS[name] is not indicator):
        raise SeverityError(f"a severity indicator named {name!r} already exists")
    INDICATORS[name] = indicator


def severity_indicators(record: DropRecord, rig: Rig, window: float = DEFAULT_WINDOW,
                        t_d: float | None = None, denoise: bool = True, trajectories: dict | None = None) -> dict:
    """The CLI contract's severity JSON for ``record`` (see docs/severity.md):
    {"record", "window", "t_fail", "t_d", "planes": {"A": {"D_val_a", "V_val_a",
    "windows": [{"t0", "D_val", "V_val", ...}]}, "B": ...}} plus "kinetic_energy",
    "impacts", "force_prediction", "mount_force_peak", "mass_properties", any registered
    indicator (``INDICATORS``) and "method".

    ``window`` is t_k (s); ``t_d`` the analysed duration after t_fail (s, default: to the
    record's end); ``denoise=False`` sums the raw samples (for noise-free simulations);
    ``trajectories``: the planes already denoised (``analyse``)."""
    return indicators_of(analyse(record, rig, window, t_d, denoise, trajectories))


def indicators_of(drop: DropAnalysis) -> dict:
    """``severity_indicators`` of an analysed drop (``analyse``)."""
    result = {"record": drop.record.name, "window": drop.window, "t_fail": drop.t_fail, "t_d": drop.t_d}
    result.update({name: indicator(drop) for name, indicator in INDICATORS.items()})
    result["method"] = _method(drop)
    return result


def _impacts(drop: DropAnalysis) -> tuple[list[dict], list[tuple[float, float, float]]]:
    t, t_fail, rate = drop.t, drop.t_fail, drop.record.rate
    shares = plane_mass_shares(drop.rig)
    impacts, force_pairs = [], []
    for plane, est in drop.trajectories.items():
        force = drop.record.plane_force(plane)
        baseline = None
        if force is not None:
            before = t < t_fail
            chosen = before if before.sum() >= 10 else np.ones_like(before)
            baseline = (float(np.mean(force[0][chosen])), float(np.mean(force[1][chosen])))
        for event in drop.plane_impacts[plane]:
            m = shares[plane]
            entry = {"plane": plane, "t": event["t"], "r": event["r"],
                     "v_in": event["v_in"], "v_out": event["v_out"],
                     "delta_v": event["v_in"] - event["v_out"],
                     "impulse": m * (event["v_in"] - event["v_out"]),
                     "energy_in": 0.5 * m * event["v_in"] ** 2,
                     "rotor_energy": float(drop.energy[event["i_in"]])}
            if force is not None:
                lo, hi = event["i_in"], min(len(t), event["i_out"] + impact_span(rate) + 1)
                magnitude = np.hypot(force[0][lo:hi] - baseline[0], force[1][lo:hi] - baseline[1])
                entry["F_peak"] = float(magnitude.max())
                force_pairs.append((entry["energy_in"], entry["v_in"], entry["F_peak"]))
            impacts.append(entry)
    impacts.sort(key=lambda e: e["t"])
    return impacts, force_pairs


def _method(drop: DropAnalysis) -> dict:
    raw_totals = {p: drop.path(*drop.record.plane_xy(p))[0] for p in PLANES}
    return {
        "denoised": drop.denoise,
        "description": ("local quadratic fits, scale per sample by intersection of "
                        "confidence intervals, noise std from the MAD of 4th differences, "
                        "sub-noise oscillations recovered from the short-time spectrum"
                        if drop.denoise else "raw samples"),
        "noise_sigma": {f"{axis}_{p}": getattr(drop.trajectories[p], f"sigma_{axis}")
                        for p in PLANES for axis in ("x", "y")},
        "raw_D_val_a": raw_totals,
        "clearance": drop.clearance,
        "units": {"D_val": "1", "V_val": "1/s", "energy": "J", "impulse": "N s", "force": "N"},
    }


def _energy_summary(t, energy, t_fail, t_d, window, dt) -> dict:
    tol = 1e-6 * dt
    inside = (t >= t_fail - tol) & (t <= t_fail + t_d + tol)
    n_windows = max(1, int(math.ceil(t_d / window - 1e-9)))
    k = np.clip(np.floor((t[inside] - t_fail + tol) / window).astype(int), 0, n_windows - 1)
    values = energy[inside]
    counts = np.bincount(k, minlength=n_windows)
    sums = np.bincount(k, weights=values, minlength=n_windows)
    maxima = np.full(n_windows, 0.0)
    np.maximum.at(maxima, k, values)
    i_max = int(np.argmax(values))
    return {
        "max": float(values[i_max]), "t_max": float(t[inside][i_max]),
        "windows": [{"t0": t_fail + i * window,
                     "E_mean": float(sums[i] / counts[i]) if counts[i] else 0.0,
                     "E_max": float(maxima[i])} for i in range(n_windows)],
    }
