"""Where the forms tier's fits start (rotordrop/fitting/forms/bases.py ``reach``,
shape.py ``_Law.start``): the coefficient's starts reach from its typical value into its
whole range, and a next order's start keeps the law the record saw."""
import numpy as np
import pytest

from rotordrop.fitting.calibrate import effect_candidate, joint_candidate
from rotordrop.fitting.forms import physics
from rotordrop.fitting.forms.bases import INSIDE_BOUND, LADDER_RATIO, TILTS, reach
from rotordrop.fitting.forms.catalog import FORM_BY_NAME, FORMS
from rotordrop.fitting.forms.catalog import registered as registered_forms
from rotordrop.fitting.forms.shape import _Law
from rotordrop.model_file import ModelSpec
from rotordrop.rig import load_rig


@pytest.mark.parametrize("coefficient", [c for f in FORMS for c in f.coefficients], ids=lambda c: c.name)
def test_a_coefficients_starts_reach_from_its_tilts_to_inside_each_bound(coefficient):
    values = reach(coefficient)
    assert values[:len(TILTS)] == [t * coefficient.typical for t in TILTS]
    ladder = values[len(TILTS):]
    for bound in (coefficient.upper, coefficient.lower):
        side = sorted((v for v in values if v * bound > 0), key=abs)
        if bound * coefficient.typical != 0 and side:
            assert abs(side[-1]) >= INSIDE_BOUND * abs(bound) - 1e-12       # reaches it
            steps = [b / a for a, b in zip(side, side[1:])]
            assert max(steps) <= LADDER_RATIO + 1e-12            # no gap wider than the ladder's
    assert all(abs(v) <= INSIDE_BOUND * max(abs(coefficient.lower), abs(coefficient.upper)) + 1e-12 for v in ladder)


def test_a_next_orders_start_keeps_the_proposals_law_over_the_visited_range():
    """A mount stiffening at bearing B started at c3 = 1 on top of the secant c1 = 0.69:
    c1 re-solved to the least-squares line under the cube, which is
    c1' = c1 - F0 c3 sum(u (u/s)^3) / (k_mt sum(u^2)) on the visited points."""
    form = FORM_BY_NAME["mount_B_vs_displacement"]
    rig = load_rig("reference")
    model = ModelSpec(name="m")
    with registered_forms():
        own = effect_candidate(model, form.effect_name(2))
        joint = joint_candidate(model, [own], with_offset=True)
        values = {form.effect_name(2): {"c1": 0.69, "c3": 0.0}}
        z0 = joint.to_z(values, 0.0)
        u = np.linspace(0.0, 5.5e-6, 25)
        law = _Law(form, joint, u)
        z = law.start(z0, form.coefficients[1], 1.0)
        started = joint.values(z)[form.effect_name(2)]
        k_mt = rig.parameter("mount_stiffness")
        cube = physics.MOUNT_FORCE_SCALE * (u / physics.MOUNT_SCALE) ** 3
        expected = 0.69 - np.sum(u * cube) / (k_mt * np.sum(u ** 2))
        assert started["c3"] == pytest.approx(1.0)
        assert started["c1"] == pytest.approx(expected, rel=1e-6)
        secant = law.at(joint.values(z0), 0.0)
        deviation = lambda c1: np.sqrt(np.mean((law.at({form.effect_name(2): {"c1": c1, "c3": 1.0}}, 0.0)  # noqa: E731
                                                - secant) ** 2))
        kept = deviation(started["c1"])
        assert kept < deviation(started["c1"] - 0.05) and kept < deviation(started["c1"] + 0.05)
        assert kept < 0.5 * deviation(0.69)         # the cube on top of the secant, not re-solved
