"""What a simulation costs beside its co-simulation (issue 33), cut without changing a
result: each cheaper path is held here to the one it replaced.

- the FMU cache's key: the sources are listed again only when a folder changed, and the
  key still follows an added source file, not only an edited one;
- a drop's features count each plane's impacts from the severity indicators' detection
  (one detection per plane, not two), the same count as detecting them again;
- the impact detection's candidates screened by arrays give the impacts of the loop over
  every reversal, to the bit;
- a window's statistics by direct reductions are ``segment_stats``'s, to the bit.
"""
from __future__ import annotations

import shutil
import time

import numpy as np
import pytest


def test_the_fmu_cache_key_follows_an_added_source_file(tmp_path, monkeypatch):
    from fmus.loader import SOURCE
    import rotordrop.simulation.fmu_cache as cache
    copy = tmp_path / "fmus"
    shutil.copytree(SOURCE.parent.parent, copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(cache, "PACKAGE_DIR", copy)
    before = cache.source_hash()
    assert cache.source_hash() == before                 # listed once, then only stated
    time.sleep(0.05)                                     # past the file system's timestamp tick
    (copy / "rotor" / "new_term.py").write_text("X = 1\n")
    assert cache.source_hash() != before                 # a new source in an existing folder
    after = cache.source_hash()
    time.sleep(0.05)
    (copy / "native" / "c" / "extra.h").write_text("/* new */\n")
    assert cache.source_hash() != after
    after = cache.source_hash()
    shutil.rmtree(copy / "amb")                          # a folder gone: its sources with it
    assert cache.source_hash() != after


# ----- the impacts: detected once, their candidates screened by arrays ------------------
from pathlib import Path   # noqa: E402

from rotordrop.analysis.denoise import denoise_plane   # noqa: E402
from rotordrop.analysis.impacts import IMPACT_NEAR_CLEARANCE, detect_impacts, radial_motion   # noqa: E402

DATA = Path(__file__).resolve().parents[1] / "rotordrop" / "data" / "independent"


def impacts_by_the_loop(t, x, y, clearance, rate, t_start, t_stop):
    """``detect_impacts`` as 0.9.0 wrote it: every reversal of the radial velocity in turn."""
    r, v_r, span, min_speed = radial_motion(t, x, y, rate, t_start, t_stop)   # the loop is what differs
    found = []
    for i in np.flatnonzero((v_r[:-1] > 0) & (v_r[1:] <= 0)) + 1:
        if not (t_start <= t[i] <= t_stop) or r[i] < IMPACT_NEAR_CLEARANCE * clearance:
            continue
        lo, hi = max(0, i - span), min(r.size, i + span + 1)
        i_in, i_out = lo + int(np.argmax(v_r[lo:i + 1])), i + int(np.argmin(v_r[i:hi]))
        v_in, v_out = float(v_r[i_in]), float(v_r[i_out])
        if v_in < min_speed or -v_out < min_speed:
            continue
        event = {"t": float(t[i]), "i": int(i), "i_in": i_in, "i_out": i_out, "r": float(r[i]), "v_in": v_in,
                 "v_out": v_out}
        if found and i - found[-1]["i"] <= span:
            if v_in - v_out > found[-1]["v_in"] - found[-1]["v_out"]:
                found[-1] = event
            continue
        found.append(event)
    return found


@pytest.fixture(scope="module")
def records():
    from rotordrop.records import read_record
    return [read_record(DATA / f"{name}.toml") for name in ("D01", "D07", "D11")]


def test_the_impacts_screened_by_arrays_are_the_loops_to_the_bit(records):
    from rotordrop.chain.resolved import resolve
    seen = 0
    for record in records:
        clearance = resolve(record).rig.backup_bearing_model.clearance
        t = np.asarray(record.t, float)
        for plane in "AB":
            x, y = record.plane_xy(plane)
            denoised = denoise_plane(x, y, record.rate)
            # the denoised drop, the raw samples (noisy: many weak reversals) and spans cut at either end
            for xs, ys in ((denoised.x, denoised.y), (np.asarray(x, float), np.asarray(y, float))):
                for t_start, t_stop in ((record.t_fail, t[-1]), (t[0], t[-1]), (t[3], t[len(t) // 2])):
                    expected = impacts_by_the_loop(t, xs, ys, clearance, record.rate, t_start, t_stop)
                    assert detect_impacts(t, xs, ys, clearance, record.rate, t_start, t_stop) == expected
                    seen += len(expected)
    assert seen > 100    # real impacts were compared, not empty lists


def test_a_drops_features_count_the_impacts_the_detection_finds(records):
    from rotordrop.analysis.features import drop_features
    from rotordrop.chain.resolved import resolve
    for record in records:
        rig = resolve(record).rig
        features = drop_features(record, rig)
        t = np.asarray(record.t, float)
        for plane in "AB":
            trajectory = denoise_plane(*record.plane_xy(plane), record.rate)
            count = len(impacts_by_the_loop(t, trajectory.x, trajectory.y, rig.backup_bearing_model.clearance,
                                            record.rate, record.t_fail, float(t[-1])))
            assert features.planes[plane].n_impacts == count > 0


def test_a_windows_statistics_by_direct_sums_are_numpys_to_the_bit():
    from rotordrop.analysis.residuals import _mean, _std
    rng = np.random.default_rng(1)
    for n in (1, 2, 7, 8, 9, 16, 17, 50, 127, 128, 129, 1000):
        for _ in range(10):
            values = rng.normal(size=n + 3) * 10.0 ** rng.uniform(-8, 3) + rng.normal() * 1e-3
            for part in (values, values[3:], values[::2]):
                assert _mean(part) == part.mean() and _std(part) == part.std()
