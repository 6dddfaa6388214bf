"""fitting/coordinates.py, directly: physical parameters <-> the fit's dimensionless z.

Every kind of coordinate round-trips (values(to_z(v)) == v over its range), maps the
ends of its z bounds onto the parameter's physical range and never leaves it, puts its
off point where the effect is off, treats an angle as periodic, and its scan stays inside
its bounds; the catalog's parameters get the coordinate their docstring rules say."""
import math

import numpy as np
import pytest

from rotordrop.effects import get_effect
from rotordrop.fitting.coordinates import (LOG_DECADES_BELOW, OFFSET, OFFSET_STEP, LinearCoordinate,
                                           LogCoordinate, PolarCoordinate, RigCoordinate, effect_coordinates)
from rotordrop.chain.model import MAX_OFFSET


def parameter(effect: str, name: str):
    return next(p for p in get_effect(effect).parameters if p.name == name)


def friction():          # linear, one-sided: off at its lower bound
    return LinearCoordinate(parameter("contact_friction", "mu"))


def side_load():         # linear, two-sided
    return LinearCoordinate(parameter("side_load", "Fy"))


def windage():           # log, its lower bound 0 (the floor 3 decades below typical)
    return LogCoordinate(parameter("windage", "b_w"))


def decay():             # log with a real lower bound
    return LogCoordinate(parameter("amb_decay", "tau"))


def unbalance():
    return PolarCoordinate(parameter("unbalance", "u"), parameter("unbalance", "phase"))


def stiffness():
    return RigCoordinate("contact_stiffness", 2.0e8, 5.0)


SCALAR = [friction, side_load, windage, decay, stiffness, lambda: OFFSET]


def inside(c, rng, count=50) -> list[dict]:
    """Random physical values inside ``c``'s range (drawn in z, within its bounds)."""
    lo, hi = np.array(c.bounds()).T
    return [c.values(list(rng.uniform(lo, hi))) for _ in range(count)]


@pytest.mark.parametrize("make", SCALAR + [unbalance])
def test_values_round_trip_through_z(make):
    c, rng = make(), np.random.default_rng(3)
    for values in inside(c, rng):
        again = c.values(c.to_z(values))
        for name in c.names:
            assert again[name] == pytest.approx(values[name], rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("make", SCALAR + [unbalance])
def test_z_round_trips_through_values_inside_the_bounds(make):
    c, rng = make(), np.random.default_rng(4)
    lo, hi = np.array(c.bounds()).T
    for _ in range(50):
        z = rng.uniform(lo, hi)
        if isinstance(c, PolarCoordinate) and math.hypot(*z) > hi[0]:
            continue              # the disc inside the square: past the magnitude's upper bound it clips
        assert np.allclose(c.to_z(c.values(list(z))), z, rtol=1e-12, atol=1e-12)


def test_linear_coordinates_map_their_bounds_onto_the_range_and_clip_beyond():
    for c in (friction(), side_load()):
        (lo, hi), = c.bounds()
        assert c.values([lo])[c.names[0]] == pytest.approx(c.p.lower)
        assert c.values([hi])[c.names[0]] == pytest.approx(c.p.upper)
        assert c.values([lo - 10.0])[c.names[0]] == c.p.lower
        assert c.values([hi + 10.0])[c.names[0]] == c.p.upper
        assert c.values(c.off_z())[c.names[0]] == c.p.off
    # one unit of z is the step from off to typical: mu 0 -> 0.1; a side load (typical 0): a 20th of its range
    assert friction().values([1.0])["mu"] == pytest.approx(0.1)
    assert side_load().values([1.0])["Fy"] == pytest.approx(400.0 / 20)


def test_log_coordinates_span_decades_and_stop_at_their_floor():
    c = windage()
    p = c.p
    (lo, hi), = c.bounds()
    assert lo == pytest.approx(-LOG_DECADES_BELOW) and hi == pytest.approx(math.log10(p.upper / p.typical))
    assert c.values([0.0])["b_w"] == pytest.approx(p.typical)
    assert c.values([1.0])["b_w"] == pytest.approx(10 * p.typical)
    assert c.values([lo - 5])["b_w"] == pytest.approx(p.typical * 10 ** -LOG_DECADES_BELOW)
    assert c.values([hi + 5])["b_w"] == pytest.approx(p.upper)
    assert c.to_z({"b_w": 0.0}) == [pytest.approx(lo)]        # below the floor: the floor
    assert c.off_z() == [lo]
    tau = decay()
    assert tau.values(tau.bounds()[0][:1])["tau"] == pytest.approx(tau.p.lower)   # a real lower bound


def test_a_rig_coordinate_spans_its_nominal_times_or_over_the_ratio():
    c = stiffness()
    assert c.bounds() == [(-1.0, 1.0)]
    assert c.values([0.0])["contact_stiffness"] == pytest.approx(2.0e8)
    assert c.values([1.0])["contact_stiffness"] == pytest.approx(1.0e9)
    assert c.values([-1.0])["contact_stiffness"] == pytest.approx(4.0e7)
    assert c.values([3.0])["contact_stiffness"] == pytest.approx(1.0e9)        # clipped
    assert c.to_z({"contact_stiffness": 2.0e8 * 5 ** 0.5}) == [pytest.approx(0.5)]
    with pytest.raises(Exception, match="log scale"):
        RigCoordinate("contact_stiffness", 0.0)


def test_the_offset_coordinate_is_seconds_within_the_onsets_reach():
    assert OFFSET.values([1.0])["t_fail_offset"] == pytest.approx(OFFSET_STEP)
    (lo, hi), = OFFSET.bounds()
    assert OFFSET.values([hi * 3])["t_fail_offset"] == pytest.approx(MAX_OFFSET)
    assert OFFSET.values([lo * 3])["t_fail_offset"] == pytest.approx(-MAX_OFFSET)
    assert OFFSET.pinned([hi]) == [True] and OFFSET.pinned([0.0]) == [False]


def test_a_magnitude_and_angle_are_periodic_in_the_angle():
    c = unbalance()
    u = 3e-5
    for phase in (-3.0, -1.0, 0.0, 0.5, 2.9):
        z = c.to_z({"u": u, "phase": phase})
        for turns in (-2, -1, 1, 3):
            assert np.allclose(c.to_z({"u": u, "phase": phase + 2 * math.pi * turns}), z, atol=1e-12)
        back = c.values(z)
        assert back["u"] == pytest.approx(u) and back["phase"] == pytest.approx(phase)
    # an angle comes back in (-pi, pi], whatever turn it was given in
    assert c.values(c.to_z({"u": u, "phase": 0.5 + 4 * math.pi}))["phase"] == pytest.approx(0.5)
    # the magnitude never passes its upper bound, and at zero the angle is the effect's off angle
    far = c.bounds()[0][1] * 2
    assert c.values([far, far])["u"] == pytest.approx(c.m.upper)
    assert c.values([0.0, 0.0]) == {"u": c.m.lower, "phase": c.a.off}
    assert c.pinned([far, 0.0]) == [True, False] and c.pinned([1.0, 1.0]) == [False, False]


def test_pinned_means_at_a_bound_that_is_not_the_off_value():
    mu = friction()
    (lo, hi), = mu.bounds()
    assert mu.pinned([hi]) == [True]
    assert mu.pinned([lo]) == [False]         # mu = 0: friction simply off, not pinned
    assert mu.pinned([0.5 * hi]) == [False]
    fy = side_load()
    (lo, hi), = fy.bounds()
    assert fy.pinned([lo]) == [True] and fy.pinned([hi]) == [True] and fy.pinned([0.0]) == [False]
    b_w = windage()
    assert b_w.pinned([b_w.bounds()[0][0]]) == [False]   # its floor is artificial: off, not pinned
    assert b_w.pinned([b_w.bounds()[0][1]]) == [True]


@pytest.mark.parametrize("make", SCALAR[:-1] + [unbalance])
def test_scan_points_lie_inside_the_bounds(make):
    c = make()
    lo, hi = np.array(c.bounds()).T
    points = np.array(c.scan_z())
    assert len(points) >= 4
    assert np.all(points >= lo - 1e-12) and np.all(points <= hi + 1e-12)
    assert not any(np.allclose(p, c.off_z()) for p in points)     # the off point is evaluated anyway


def test_a_linear_scan_is_the_documented_factor_two_progression():
    # "a parameter off at 0 with a range of 0.6 scans 0.05, 0.1, 0.2, 0.4"
    c = friction()
    assert [c.values(z)["mu"] for z in c.scan_z()] == pytest.approx([0.05, 0.1, 0.2, 0.4])


def test_the_catalog_gets_the_coordinates_its_rules_give():
    kinds = {name: [type(c).__name__ for c in effect_coordinates(get_effect(name))]
             for name in ("contact_friction", "side_load", "windage", "amb_decay", "unbalance")}
    assert kinds == {"contact_friction": ["LinearCoordinate"], "side_load": ["LinearCoordinate"] * 2,
                     "windage": ["LogCoordinate"], "amb_decay": ["LogCoordinate"],
                     "unbalance": ["PolarCoordinate"]}
