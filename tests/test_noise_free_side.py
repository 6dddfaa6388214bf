"""A noise-free simulation is its own trajectory (issue 33): the comparison takes its
samples as they are (``analysis.prepared.denoised_planes``) instead of running the
noise-robust local fits over them, and this changes the residual vector by far less
than the record's noise does.

On co-simulated drops of D01's scenario (the baseline and a friction model), the full
denoiser moves a noise-free record by less than 5 % of the rig's position noise, and
the residual vector through the full denoiser differs from the one through the raw
samples, block by block, by less than 5 % of what one re-measurement with the rig's
noise changes it by (the floor is built from such re-measurements, fitting/noise.py)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rotordrop.analysis.comparator import Comparator
from rotordrop.analysis.compare import default_model
from rotordrop.analysis.denoise import denoise_plane
from rotordrop.analysis.features import drop_features
from rotordrop.analysis.prepared import SimulatedSide, is_noise_free, simulated_side
from rotordrop.chain.resolved import resolve
from rotordrop.records import read_record
from rotordrop.simulation import result_to_record, scenario_for, simulate

DATA = Path(__file__).resolve().parents[1] / "rotordrop" / "data" / "independent"
SHARE_OF_NOISE = 0.05


def _rms(values) -> float:
    return float(np.sqrt(np.mean(np.square(values))))


@pytest.mark.parametrize("friction", [None, 0.2])
def test_the_raw_noise_free_side_changes_the_residuals_far_less_than_noise(friction):
    record = read_record(DATA / "D01.toml")
    case = resolve(record)
    comparator, rig = Comparator(case), case.rig
    model = default_model(record)
    if friction is not None:
        model = model.with_effect("contact_friction", {"mu": friction})
    result = simulate(model, scenario_for(model, record.speed0, record.t_fail, record.t_end), rate=record.rate,
                      max_step=1e-4)
    clean = result_to_record(result, noise=False, name="model", chain=case.chain)
    noisy = result_to_record(result, noise=True, seed=3, name="noisy", chain=case.chain)
    assert is_noise_free(clean) and not is_noise_free(noisy)
    raw = simulated_side(clean, rig, comparator.window)
    for plane, kept in raw.planes.items():   # the samples, as they are
        x, y = clean.plane_xy(plane)
        assert np.array_equal(kept.x, x) and np.array_equal(kept.y, y)
    denoised = {p: denoise_plane(*clean.plane_xy(p), clean.rate) for p in raw.planes}
    moved = max(float(np.max(np.abs(np.concatenate([d.x - raw.planes[p].x, d.y - raw.planes[p].y]))))
                for p, d in denoised.items())
    assert 0.0 < moved < SHARE_OF_NOISE * rig.measurement.position_noise
    full = SimulatedSide(clean, rig, comparator.window, denoised, drop_features(clean, rig, denoised, comparator.window))
    through_raw = comparator.residuals(clean, raw)
    through_full = comparator.residuals(clean, full)
    through_noise = comparator.residuals(noisy)
    for block in comparator.blocks:
        part = slice(block.start, block.stop)
        noise_change = _rms(through_noise[part] - through_raw[part])
        assert noise_change > 0.0
        assert _rms(through_full[part] - through_raw[part]) <= SHARE_OF_NOISE * noise_change, block.name


def test_noise_added_by_hand_to_a_noise_free_record_is_still_noise():
    """The note "noise: none" survives noise added to a simulated record by hand; such a
    record is denoised as any measured one (its noise estimate is the rig's)."""
    from dataclasses import replace
    from rotordrop.model_file import ModelSpec
    from rotordrop.simulation import scenario_for, simulate_record
    clean = simulate_record(ModelSpec(), scenario_for(ModelSpec(), t_end=0.06), noise=False, name="clean")
    rng = np.random.default_rng(1)
    noisy = replace(clean, x={p: v + rng.normal(0.0, 1e-6, v.size) for p, v in clean.x.items()})
    assert is_noise_free(clean) and clean.notes.get("noise") == noisy.notes.get("noise") == "none"
    assert not is_noise_free(noisy)
