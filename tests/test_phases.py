"""Phase detection: hand-made drops with known phases, and co-simulated drops whose
release and first contact are known from the scenario and the trajectory itself."""
from __future__ import annotations

import math

import numpy as np
import pytest

from rotordrop.analysis.phases import (FIRST_IMPACT, FREE_FALL, LEVITATED, OVERALL, PHASE_NAMES, detect_phases,
                              phase_at, record_phases)
from tests.test_compare import C, G, RATE, T_FAIL, bounce_trajectory, drops, with_noise


def overall(phases):
    return [p for p in phases if p.plane == OVERALL]


def names(phases):
    return [p.name for p in overall(phases)]


def test_hand_made_bounce_sequence():
    t, x, y, events = bounce_trajectory(t_fail=0.02)
    phases = detect_phases(t, {"A": (x, y), "B": (x, y)}, C, denoise=False)
    t_contact = 0.02 + math.sqrt(2 * C / G)
    seq = names(phases)
    assert seq[:4] == ["levitated", "free_fall", "first_impact", "bouncing"]
    assert seq[-1] == "rest"
    lev, fall, impact = overall(phases)[:3]
    assert lev.t1 == pytest.approx(0.02, abs=2e-4)
    assert fall.t1 == pytest.approx(t_contact, abs=1e-4)
    assert impact.t0 == fall.t1
    # bouncing lasts until the last separation deeper than 5 % of the clearance (12.5 um)
    # lands: the rebounds at 35 and 20 mm/s go 60 and 18 um back from the circle, the one
    # at 12 mm/s only 5 um, so bouncing ends just before the third reversal
    bouncing = overall(phases)[3]
    assert bouncing.name == "bouncing"
    assert events[2][0] - 1e-3 <= bouncing.t1 <= events[3][0]
    # every segment is a known phase, segments tile the record
    segs = overall(phases)
    assert all(p.name in PHASE_NAMES for p in segs)
    assert segs[0].t0 == t[0] and segs[-1].t1 == t[-1]
    assert all(a.t1 == b.t0 for a, b in zip(segs, segs[1:]))


@pytest.mark.parametrize("sense,expected", [(1.0, "forward_whirl"), (-1.0, "backward_whirl")])
def test_whirl_after_a_landing(sense, expected):
    """Free fall onto the bottom, then the journal rolls round the circle at 40 Hz."""
    t = np.arange(int(0.3 * RATE)) / RATE
    t_contact = 0.02 + math.sqrt(2 * C / G)
    y = np.where(t < 0.02, 0.0, -0.5 * G * (t - 0.02) ** 2)
    x = np.zeros_like(t)
    on = t >= t_contact
    angle = -np.pi / 2 + sense * 2 * np.pi * 40.0 * (t[on] - t_contact)
    x[on], y[on] = 1.01 * C * np.cos(angle), 1.01 * C * np.sin(angle)
    phases = detect_phases(t, {"A": (x, y), "B": (x, y)}, C, denoise=False)
    assert phase_at(phases, 0.2) == expected
    assert phase_at(phases, 0.01) == LEVITATED
    whirl = [p for p in overall(phases) if p.name == expected]
    assert sum(p.duration for p in whirl) > 0.25


def test_rocking_at_the_bottom_is_rest_not_whirl():
    t = np.arange(8000) / RATE
    a = -np.pi / 2 + 0.5 * np.sin(2 * np.pi * 30 * t)     # +-0.5 rad, 30 Hz
    x, y = 1.01 * C * np.cos(a), 1.01 * C * np.sin(a)
    phases = detect_phases(t, {"A": (x, y), "B": (x, y)}, C, denoise=False)
    assert not any("whirl" in p.name for p in phases)


@pytest.mark.parametrize("noisy", [False, True])
def test_simulated_drop_phases(noisy):
    record = drops()["baseline"]
    if noisy:
        record = with_noise(record, seed=3)
    clean = drops()["baseline"]
    phases = record_phases(record, C)
    seq = overall(phases)
    assert [p.name for p in seq[:4]] == [LEVITATED, FREE_FALL, FIRST_IMPACT, "bouncing"]
    assert seq[0].t1 == pytest.approx(T_FAIL, abs=5e-4)   # levitated until t_fail
    # free fall ends when the (true) journal first reaches the clearance, in both planes
    for plane in "AB":
        x, y = clean.plane_xy(plane)
        t_reach = clean.t[np.argmax(np.hypot(x, y) >= C)]
        plane_phases = [p for p in phases if p.plane == plane]
        assert plane_phases[1].name == FREE_FALL
        assert plane_phases[1].t1 == pytest.approx(t_reach, abs=2.5e-4)
        assert plane_phases[2].name == FIRST_IMPACT and plane_phases[2].t0 == plane_phases[1].t1
    # the fall through 0.25 mm takes about 7 ms
    assert 0.005 < seq[1].duration < 0.009
