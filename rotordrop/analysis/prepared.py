"""One record on the analysis time grid, as the comparison metric works on it
(analysis/residuals.py, docs/compare.md): its planes denoised (``denoise.denoise_plane``),
resampled onto the measured record's samples when a simulation's differ, and the signals
the metric sums over (the plane-common and plane-difference motion, the common motion
smoothed for the path), each computed once per record; and a simulated record's side of
a comparison made once for several comparators (``simulated_side``).

Units: s, m, rad/s.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.signal import savgol_filter

from ..chain.spectrum import estimate_noise_sigma
from ..errors import InputError
from ..planes import PLANES
from ..records import DropRecord, without_impossible_positions
from ..rig import Rig
from .denoise import DenoisedPlane, denoise_plane
from .features import DropFeatures, drop_features
from .severity import DEFAULT_WINDOW

PATH_SMOOTHING = 0.001       # s: both records' common motion is smoothed alike before the path
                             # and swept area are summed (what is left of the noise would
                             # otherwise lengthen the measured path)


class CompareError(InputError):
    """The record and the model output cannot be compared (e.g. bad window, time grids
    that do not overlap)."""


@dataclass
class Prepared:
    """One record on the analysis time grid: denoised planes and the derived signals."""
    record: DropRecord
    t: np.ndarray
    planes: dict[str, DenoisedPlane]
    speed: np.ndarray
    _smooth: tuple | None = field(default=None, repr=False)
    _common: tuple | None = field(default=None, repr=False)
    _segments: dict = field(default_factory=dict, repr=False)

    def xy(self, plane: str) -> tuple[np.ndarray, np.ndarray]:
        return self.planes[plane].x, self.planes[plane].y

    def common(self) -> tuple[np.ndarray, np.ndarray]:
        """The plane-common motion (m), computed once."""
        if self._common is None:
            (xa, ya), (xb, yb) = self.xy("A"), self.xy("B")
            self._common = (0.5 * (xa + xb), 0.5 * (ya + yb))
        return self._common

    def segment_series(self, clearance: float) -> tuple[np.ndarray, ...]:
        """What ``segment_stats`` sums over, sample by sample, for the whole record once
        (element-wise, so a window's slice of it is what the window alone would give, to
        the bit): the common radius / c, the smoothed common motion's step lengths (m) and
        swept areas x dy - y dx (m^2; entry k: the step from sample k to k + 1)."""
        if clearance not in self._segments:
            xc, yc = self.common()
            xs, ys = self.smooth_common()
            dx, dy = np.diff(xs), np.diff(ys)
            self._segments[clearance] = (np.hypot(xc, yc) / clearance, np.hypot(dx, dy), xs[:-1] * dy - ys[:-1] * dx)
        return self._segments[clearance]

    def smooth_common(self) -> tuple[np.ndarray, np.ndarray]:
        """Common motion through a PATH_SMOOTHING local-quadratic filter (m)."""
        if self._smooth is None:
            n = 2 * max(1, int(round(0.5 * PATH_SMOOTHING / (self.t[1] - self.t[0])))) + 1
            xc, yc = self.common()
            if n <= xc.size:
                xc, yc = savgol_filter(xc, n, 2, mode="interp"), savgol_filter(yc, n, 2, mode="interp")
            self._smooth = (xc, yc)
        return self._smooth

    def difference(self) -> tuple[np.ndarray, np.ndarray]:
        (xa, ya), (xb, yb) = self.xy("A"), self.xy("B")
        return 0.5 * (xa - xb), 0.5 * (ya - yb)


def denoised_planes(record: DropRecord) -> dict[str, DenoisedPlane]:
    """``record``'s planes denoised (its impossible positions set aside first): what
    ``prepare`` and ``features.drop_features`` work on.  A noise-free simulation
    (``is_noise_free``) is its own trajectory: its samples pass as they are
    (``denoise_plane`` with zero noise), because the local fits of a record whose noise
    estimate is ~1e-11 m move it by nothing the floor can see (at most 0.02 floor units
    in one residual, 0.0007 RMS, on D01's baseline; tests/test_noise_free_side.py
    bounds it on co-simulated drops) and cost half of a comparison."""
    return _denoised(without_impossible_positions(record))


def _denoised(record: DropRecord) -> dict[str, DenoisedPlane]:
    """``denoised_planes`` of a record whose impossible positions are set aside already."""
    sigma = 0.0 if is_noise_free(record) else None
    return {p: denoise_plane(*record.plane_xy(p), record.rate, sigma, sigma) for p in PLANES}


NOISE_FREE_BELOW = 1e-9   # m: a noise estimate below this is no noise (a co-simulation's is ~1e-11 m, the
                          # rig's noise 1e-6 m)


def is_noise_free(record: DropRecord) -> bool:
    """True for a record simulated without measurement noise (``chain.instruments.
    result_to_record(noise=False)`` notes it so; a hum or a time shift added later keeps
    it) whose positions indeed show none (``estimate_noise_sigma`` below
    NOISE_FREE_BELOW on every channel): nothing in it is noise for a denoiser to remove.
    The note alone is not trusted, because noise added to such a record by hand keeps
    it."""
    if (record.notes or {}).get("noise") != "none":
        return False
    return all(estimate_noise_sigma(v) < NOISE_FREE_BELOW for plane in (record.x, record.y) for v in plane.values())


@dataclass(frozen=True)
class SimulatedSide:
    """A simulated record's side of a comparison, denoised and featured once
    (``simulated_side``): the noise floor compares one noise-free record with many noisy
    re-measurements of it (fitting/noise.py), each a comparator of its own."""
    record: DropRecord
    rig: Rig
    window: float
    planes: dict[str, DenoisedPlane]
    features: DropFeatures


def simulated_side(simulated: DropRecord, rig: Rig, window: float = DEFAULT_WINDOW) -> SimulatedSide:
    """``simulated`` denoised (``denoised_planes``) and its features on ``rig`` per ``window`` s."""
    planes = denoised_planes(simulated)
    return SimulatedSide(simulated, rig, window, planes, drop_features(simulated, rig, planes, window))


def prepare(record: DropRecord, t: np.ndarray | None = None,
            planes: dict[str, DenoisedPlane] | None = None) -> Prepared:
    """Denoise ``record``'s planes (unless ``planes``, its ``denoised_planes``, are given)
    and, if ``t`` is given, resample it onto ``t`` (linear; a simulation at the record's
    rate needs none)."""
    if planes is None:
        record = without_impossible_positions(record)
        planes = _denoised(record)      # a noise-free record as sampled, either side of a comparison
    speed = np.asarray(record.speed, dtype=float)
    if t is not None and (len(t) != len(record.t) or not np.allclose(t, record.t, rtol=0, atol=1e-9)):
        if t[0] < record.t[0] - 1e-9 or t[-1] > record.t[-1] + 1e-9:
            raise CompareError(f"record {record.name!r} covers {record.t[0]:g}..{record.t[-1]:g} s, "
                               f"cannot be compared over {t[0]:g}..{t[-1]:g} s")
        planes = {p: DenoisedPlane(np.interp(t, record.t, d.x), np.interp(t, record.t, d.y),
                                   d.sigma_x, d.sigma_y, np.interp(t, record.t, d.scale))
                  for p, d in planes.items()}
        speed = np.interp(t, record.t, speed)
    return Prepared(record, np.asarray(record.t if t is None else t, dtype=float), planes, speed)
