"""The forms' physics (rotordrop/fitting/forms/physics.py, docs/forms.md): each correction is the
law it says at its port, with its torque where it is a friction; zero coefficients run
the plain physics bit for bit; the step Jacobian holds the new columns (the torque's and
the race spin's)."""
import math

import numpy as np
import pytest

from fmus.backup_bearing.model import VXB, VYB, WB, XB, XJ, YB, BackupBearing, JournalPrediction
from fmus.backup_bearing.parameters import BackupBearingParameters
from fmus.physics_terms import bind, load_terms
from rotordrop.fitting.forms.catalog import FORMS, PHYSICS_FILE
from rotordrop.fitting.forms import physics
from rotordrop.rig import Scenario
from rotordrop.simulation import DropAssembly, simulate
from rotordrop.simulation.fmu_cache import ensure_fmus

TERMS = load_terms([PHYSICS_FILE])
SHORT_DROP = Scenario(speed0=1047.2, t_fail=0.005, t_end=0.025)


def bearing_with(values, **params):
    return BackupBearing(params=BackupBearingParameters(**params), terms=bind(TERMS, values))


def contact_of(bearing, delta=12e-6, rate=0.03, spin=800.0, angle=-1.2):
    """The contact at a penetration delta (m) and its rate (m/s), the journal spinning."""
    p, state = bearing.params, bearing.state
    nx, ny = math.cos(angle), math.sin(angle)
    distance = p.clearance + delta
    return bearing.contact(state, state[XB] + distance * nx, state[YB] + distance * ny,
                           state[VXB] + rate * nx, state[VYB] + rate * ny, spin)


@pytest.mark.parametrize("c1, c2", [(0.05, 0.0), (0.03, -0.01)])
def test_friction_vs_load_is_a_friction_coefficient_growing_with_the_plain_normal_force(c1, c2):
    formed = bearing_with({"form_friction_load.c1": c1, "form_friction_load.c2": c2}, friction_coefficient=0.1)
    p = formed.params
    normal = p.contact_stiffness * 12e-6 + p.contact_damping * 0.03
    x = normal / physics.LOAD_SCALE
    plain = bearing_with({}, friction_coefficient=0.1 + c1 * x + c2 * x ** 2)
    got, expected = contact_of(formed), contact_of(plain)
    assert expected.normal_force == pytest.approx(normal, rel=1e-12)
    for name in ("force_x", "force_y", "torque"):     # the torque too: the speed channel sees it
        assert getattr(got, name) == pytest.approx(getattr(expected, name), rel=1e-12, abs=1e-12)


def test_friction_vs_slip_grows_with_the_slip_speed():
    formed = bearing_with({"form_friction_slip.c1": 0.04}, friction_coefficient=0.06)
    p = formed.params
    slip = 800.0 * p.journal_radius        # the race at rest, the journal spinning (its radial motion has no slip)
    plain = bearing_with({}, friction_coefficient=0.06 + 0.04 * slip / physics.SLIP_SCALE)
    got, expected = contact_of(formed), contact_of(plain)
    assert expected.slip == pytest.approx(slip, rel=1e-12)
    for name in ("force_x", "force_y", "torque"):
        assert getattr(got, name) == pytest.approx(getattr(expected, name), rel=1e-12)


def test_the_contact_form_linear_coefficient_is_a_stiffer_contact_and_its_square_stiffens():
    formed = bearing_with({"form_contact.c1": 0.4, "form_contact.c2": 0.7})
    p = formed.params
    delta = 12e-6
    x = delta / physics.PENETRATION_SCALE
    stiffer = bearing_with({}, contact_stiffness=p.contact_stiffness * 1.4)
    got, linear = contact_of(formed, delta), contact_of(stiffer, delta)
    extra = p.contact_stiffness * physics.PENETRATION_SCALE * 0.7 * x ** 2
    nx, ny = math.cos(-1.2), math.sin(-1.2)
    assert -(got.force_x * nx + got.force_y * ny) == pytest.approx(linear.normal_force + extra, rel=1e-12)


def test_the_mount_form_is_odd_and_cubic_in_the_displacement():
    formed = bearing_with({"form_mount.c3": 0.5})
    plain = bearing_with({})
    state = plain.state.copy()
    state[4], state[5] = 4e-6, -6e-6          # mount x, y (m, anchor at 0)
    no_contact = plain.contact(state, 0.0, 0.0, 0.0, 0.0, 0.0)
    difference = np.subtract(formed.race_derivatives(state, no_contact), plain.race_derivatives(state, no_contact))
    m = plain.params.mount_mass
    for axis, u in ((6, 4e-6), (7, -6e-6)):
        assert difference[axis] * m == pytest.approx(-physics.MOUNT_FORCE_SCALE * 0.5 * (u / physics.MOUNT_SCALE) ** 3)


def test_the_step_jacobian_holds_the_friction_forms_torque_and_race_spin_columns():
    bearing = bearing_with({"form_friction_load.c1": 0.08}, friction_coefficient=0.1)
    prediction = JournalPrediction(effective_mass=2.0, spin=800.0)
    y = np.concatenate([bearing.state, np.zeros(7)])
    y[XJ], y[XJ + 1], y[XJ + 2] = y[XB] + bearing.params.clearance + 15e-6, y[YB] + 1e-6, 0.02
    y[WB] = 11.5 / bearing.params.bore_radius    # slip 0.5 m/s: tanh saturated, a smooth point
    plain = bearing_with({}, friction_coefficient=0.1)
    jac, plain_jac = bearing._step_jacobian(y, prediction), plain._step_jacobian(y, prediction)
    force_0 = (0.0, 0.0)
    for column, step in ((XJ, 1e-10), (XB, 1e-10), (WB, 1e-3)):
        moved = y.copy()
        moved[column] += step
        numeric = (bearing._step_rhs(moved, prediction, force_0) - bearing._step_rhs(y, prediction, force_0)) / step
        assert np.allclose(jac[:, column], numeric, rtol=2e-3, atol=1e-3 * np.max(np.abs(numeric)))
    assert abs(jac[WB, XJ]) > 1.2 * abs(plain_jac[WB, XJ])   # the form's torque is in the race-spin row


def test_every_form_at_zero_coefficients_runs_the_plain_drop_bit_for_bit(private_fmu_cache):
    formed_fmus, plain_fmus = ensure_fmus(physics_plugins=[PHYSICS_FILE]), ensure_fmus()
    off = {role: {f"{t.name}.{q.name}": 0.0 for t in TERMS for q in t.parameters} for role in ("bearing_A", "bearing_B")}
    with_forms = simulate(scenario=SHORT_DROP, fmu_paths=formed_fmus, assembly=DropAssembly(fmu_overrides=off))
    plain = simulate(scenario=SHORT_DROP, fmu_paths=plain_fmus)
    for p in "AB":
        assert np.array_equal(with_forms.positions[p][1], plain.positions[p][1])
        assert np.array_equal(with_forms.mount_forces[p][1], plain.mount_forces[p][1])
    assert {f.term for f in FORMS if f.term} == {t.name for t in TERMS}


# ----- the forms built into the bearing (fmus/backup_bearing/forms.py) -----------------------
BUILT_IN = {"friction_load": ("form_friction_load", {"c1": 0.05, "c2": -0.01}),
            "friction_slip": ("form_friction_slip", {"c1": 0.04, "c2": 0.01}),
            "contact_form": ("form_contact", {"c1": 0.4, "c2": 0.7})}


@pytest.mark.parametrize("prefix", sorted(BUILT_IN))
def test_a_built_in_form_is_the_same_law_as_its_physics_term(prefix):
    term, coefficients = BUILT_IN[prefix]
    built_in = bearing_with({}, friction_coefficient=0.0 if prefix == "contact_form" else 0.1,
                            **{f"{prefix}_{k}": v for k, v in coefficients.items()})
    as_term = bearing_with({f"{term}.{k}": v for k, v in coefficients.items()},
                           friction_coefficient=built_in.params.friction_coefficient)
    for delta, rate in ((12e-6, 0.03), (4e-6, -0.01), (20e-6, 0.2)):
        a, b = contact_of(built_in, delta, rate), contact_of(as_term, delta, rate)
        for name in ("force_x", "force_y", "torque"):
            assert getattr(a, name) == pytest.approx(getattr(b, name), rel=1e-12, abs=1e-12)


def test_the_step_jacobian_holds_the_built_in_forms_derivatives():
    bearing = bearing_with({}, friction_coefficient=0.1, friction_load_c1=0.05, friction_load_c2=0.02,
                           friction_slip_c1=0.03, friction_slip_c2=0.01, contact_form_c1=0.3, contact_form_c2=0.6)
    prediction = JournalPrediction(effective_mass=2.0, spin=800.0)
    y = np.concatenate([bearing.state, np.zeros(7)])
    y[XJ], y[XJ + 1], y[XJ + 2] = y[XB] + bearing.params.clearance + 15e-6, y[YB] + 1e-6, 0.02
    y[WB] = 11.5 / bearing.params.bore_radius    # slip 0.5 m/s: tanh saturated, |s| smooth
    jac = bearing._step_jacobian(y, prediction)
    force_0 = (0.0, 0.0)
    for column, step in ((XJ, 1e-10), (XB, 1e-10), (XJ + 2, 1e-7), (WB, 1e-3)):
        moved = y.copy()
        moved[column] += step
        numeric = (bearing._step_rhs(moved, prediction, force_0) - bearing._step_rhs(y, prediction, force_0)) / step
        assert np.allclose(jac[:, column], numeric, rtol=2e-3, atol=1e-3 * np.max(np.abs(numeric)))


def test_the_built_in_mount_form_moves_the_mount_as_its_term_does_and_the_load_cell_reads_it():
    built_in, as_term = bearing_with({}, mount_form_c3=0.5), bearing_with({"form_mount.c3": 0.5})
    for bearing in (built_in, as_term):
        bearing.state[4], bearing.state[5] = 4e-6, -6e-6
    no_contact = built_in.contact(built_in.state, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert built_in.race_derivatives(built_in.state, no_contact) == \
        pytest.approx(as_term.race_derivatives(as_term.state, no_contact), rel=1e-12, abs=1e-12)
    plain = bearing_with({})
    plain.state[4], plain.state[5] = 4e-6, -6e-6
    difference = np.subtract(built_in.mount_force(), plain.mount_force())
    assert difference == pytest.approx([250.0 * 0.5 * 0.8 ** 3, -250.0 * 0.5 * 1.2 ** 3], rel=1e-12)


def test_a_mounts_linear_form_is_that_mount_re_tuned_and_keeps_the_energy_balance_local():
    """mount_form_c1 on one bearing is that bearing's mount stiffness times (1 + c1): the
    race moves, the load cell reads and the mount stores energy exactly as with
    mount_stiffness = k_mt (1 + c1) set there (the per-bearing mount forms, docs/forms.md);
    the native FMU agrees with it through tests/test_native_functions.py."""
    k_mt = BackupBearingParameters().mount_stiffness
    formed, retuned = bearing_with({}, mount_form_c1=-0.6), bearing_with({}, mount_stiffness=0.4 * k_mt)
    for bearing in (formed, retuned):
        bearing.state[4], bearing.state[5] = 4e-6, -6e-6
    no_contact = formed.contact(formed.state, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert formed.race_derivatives(formed.state, no_contact) == \
        pytest.approx(retuned.race_derivatives(retuned.state, no_contact), rel=1e-12, abs=1e-12)
    assert formed.mount_force() == pytest.approx(retuned.mount_force(), rel=1e-12)
    assert formed.energy() == pytest.approx(retuned.energy(), rel=1e-12)


def test_one_bearings_mount_form_sets_its_fmu_alone_and_its_law_is_the_re_tuned_spring():
    from rotordrop.fitting.forms.catalog import FORM_BY_NAME, registered
    from rotordrop.model_file import ModelSpec
    form = FORM_BY_NAME["mount_B_vs_displacement"]
    with registered():
        effect = form.effect(2)
        assert effect.fmu_parameters({"c1": -0.6, "c3": 0.2}) == {"bearing_B": {"mount_form_c1": -0.6, "mount_form_c3": 0.2}}
        model = ModelSpec().with_effect(effect.name, {"c1": -0.6, "c3": 0.2})
        u = np.array([-5e-6, 2e-6, 5e-6])
        k_mt = model.load_rig().parameter("mount_stiffness")
        assert form.law(model, u) == pytest.approx(0.4 * k_mt * u + 250.0 * 0.2 * (u / 5e-6) ** 3, rel=1e-12)
        assert form.catalog_value(model, u) == pytest.approx(k_mt * u, rel=1e-12)


def drafted(form_name: str, values: dict, high: float, folder):
    """A two-coefficient law of ``form_name`` drafted into ``folder`` (the report a
    proposal would carry, over 0 .. ``high``) and its plugin loaded: (law file, plugin
    file, law.png, the plugin's FMU parameters for ``values``); the catalog left as found."""
    from rotordrop.effects import CATALOG
    from rotordrop.fitting.calibrate import effect_candidate
    from rotordrop.fitting.forms.catalog import FORM_BY_NAME, registered
    from rotordrop.fitting.forms.draft import write_draft
    from rotordrop.fitting.forms.law import law_curve
    from rotordrop.model_file import ModelSpec
    from rotordrop.workers.plugins import load_plugin
    form = FORM_BY_NAME[form_name]
    before = set(CATALOG)
    try:
        with registered():
            candidate = effect_candidate(ModelSpec(), form.effect_name(2))
            z = candidate.to_z(values)
            x = np.linspace(0.0, high, 7)
            report = {"form": form.name, "effect": form.effect_name(2), "port": form.port, "variable": form.variable,
                      "law_quantity": form.law_quantity, "basis": form.basis, "catalog_law": form.catalog_law,
                      "coefficients": values, "intervals": {}, "visited_range": [0.0, high],
                      "curve": law_curve(form, candidate, z, 1e-6 * np.eye(z.size), x),
                      "model_effects": {form.effect_name(2): values}, "model_parameters": {}}
        law_file, plugin, _, picture = write_draft(report, ModelSpec(), f"{form_name}_world", folder)
        load_plugin(plugin)
        return law_file, plugin, picture, CATALOG[plugin.stem].fmu_parameters(values)
    finally:
        for name in set(CATALOG) - before:
            CATALOG.pop(name)


def test_one_bearings_mount_law_is_drafted_as_a_plugin_on_that_bearing_alone(tmp_path):
    values = {"c1": -0.5, "c3": 0.2}
    law_file, plugin, picture, ports = drafted("mount_B_vs_displacement", values, 6e-6, tmp_path / "draft")
    assert "def mount_force" in law_file.read_text() and "bearing B" in plugin.read_text()
    assert picture.stat().st_size > 0
    assert ports == {"bearing_B": {"mount_form_c1": -0.5, "mount_form_c3": 0.2}}


def test_one_bearings_contact_form_sets_its_fmu_alone_and_is_that_contact_re_tuned():
    """contact_A_vs_penetration sets contact_form_c1, c2 on bearing A's FMU alone; its
    linear coefficient is that bearing's contact stiffness times (1 + c1) (the contact law
    of this test: the force along the normal), and its law is the re-tuned spring plus
    the square, never pulling."""
    from rotordrop.fitting.forms.catalog import FORM_BY_NAME, registered
    from rotordrop.model_file import ModelSpec
    form = FORM_BY_NAME["contact_A_vs_penetration"]
    with registered():
        effect = form.effect(2)
        assert effect.fmu_parameters({"c1": 0.5, "c2": 0.2}) == \
            {"bearing_A": {"contact_form_c1": 0.5, "contact_form_c2": 0.2}}
        model = ModelSpec().with_effect(effect.name, {"c1": 0.5, "c2": 0.2})
        k_c = model.load_rig().parameter("contact_stiffness")
        delta = np.array([0.0, 4e-6, 12e-6])
        x = delta / physics.PENETRATION_SCALE
        assert form.law(model, delta) == pytest.approx(
            k_c * delta + k_c * physics.PENETRATION_SCALE * (0.5 * x + 0.2 * x ** 2), rel=1e-12)
        assert form.catalog_value(model, delta) == pytest.approx(k_c * delta, rel=1e-12)
    k_c = BackupBearingParameters().contact_stiffness
    formed, retuned = bearing_with({}, contact_form_c1=0.5), bearing_with({}, contact_stiffness=1.5 * k_c)
    nx, ny = math.cos(-1.2), math.sin(-1.2)
    for delta in (4e-6, 12e-6):
        a, b = contact_of(formed, delta, rate=0.0), contact_of(retuned, delta, rate=0.0)
        assert -(a.force_x * nx + a.force_y * ny) == pytest.approx(b.normal_force, rel=1e-12)
        assert b.normal_force == pytest.approx(1.5 * k_c * delta, rel=1e-12)


def test_one_bearings_contact_law_is_drafted_as_a_plugin_on_that_bearing_alone(tmp_path):
    values = {"c1": 0.4, "c2": 0.6}
    law_file, plugin, picture, ports = drafted("contact_B_vs_penetration", values, 12e-6, tmp_path / "draft")
    namespace = {}
    exec(compile(law_file.read_text(), str(law_file), "exec"), namespace)   # the law file evaluates its law
    k_c, delta = 2.0e8, 8e-6
    assert namespace["contact_force"](delta, k_c) == pytest.approx(
        k_c * delta + k_c * 1e-5 * (0.4 * 0.8 + 0.6 * 0.8 ** 2), rel=1e-12)
    assert "bearing B" in plugin.read_text() and picture.stat().st_size > 0
    assert ports == {"bearing_B": {"contact_form_c1": 0.4, "contact_form_c2": 0.6}}


def test_one_axis_mount_form_acts_along_that_axis_alone_and_keeps_the_energy_balance():
    """mount_y_form_c1, c3 are the mount form along y only: the mount's y rate, the load
    cell's y force and the y axis's potential are those of mount_form_c1, c3 (both axes),
    its x axis the plain mount's; the static sag along y takes its linear part."""
    k_mt = BackupBearingParameters().mount_stiffness
    axis_only = bearing_with({}, mount_y_form_c1=0.3, mount_y_form_c3=0.5)
    both, plain = bearing_with({}, mount_form_c1=0.3, mount_form_c3=0.5), bearing_with({})
    sag = axis_only.equilibrium_state()[5] - axis_only.params.anchor_y
    assert sag == pytest.approx(both.equilibrium_state()[5] - both.params.anchor_y, rel=1e-12)
    plain.state[4], plain.state[5] = 4e-6, -6e-6
    for bearing in (axis_only, both):
        bearing.state[:] = plain.state          # the same state (each started from its own sag)
    no_contact = plain.contact(plain.state, 0.0, 0.0, 0.0, 0.0, 0.0)
    rates = [b.race_derivatives(b.state, no_contact) for b in (axis_only, both, plain)]
    assert rates[0][6] == pytest.approx(rates[2][6], rel=1e-12) and rates[0][6] != pytest.approx(rates[1][6])
    assert rates[0][7] == pytest.approx(rates[1][7], rel=1e-12) and rates[0][7] != pytest.approx(rates[2][7])
    forces = [b.mount_force() for b in (axis_only, both, plain)]
    assert forces[0][0] == pytest.approx(forces[2][0], rel=1e-12) and forces[0][1] == pytest.approx(forces[1][1], rel=1e-12)
    y_share = 0.5 * k_mt * 0.3 * 6e-6 ** 2 + 0.25 * 250.0 * 0.5 * 5e-6 * (6e-6 / 5e-6) ** 4
    assert axis_only.energy() - plain.energy() == pytest.approx(y_share, rel=1e-9)


def test_one_axis_mount_form_sets_that_axis_on_both_bearings_and_is_drafted_there(tmp_path):
    from rotordrop.fitting.forms.catalog import FORM_BY_NAME, registered
    from rotordrop.model_file import ModelSpec
    form = FORM_BY_NAME["mount_y_vs_displacement"]
    values = {"c1": 0.3, "c3": 0.5}
    expected = {role: {"mount_y_form_c1": 0.3, "mount_y_form_c3": 0.5} for role in ("bearing_A", "bearing_B")}
    with registered():
        effect = form.effect(2)
        assert effect.fmu_parameters(values) == expected
        model = ModelSpec().with_effect(effect.name, values)
        u = np.array([-5e-6, 2e-6, 6e-6])
        k_mt = model.load_rig().parameter("mount_stiffness")
        assert form.law(model, u) == pytest.approx(1.3 * k_mt * u + 250.0 * 0.5 * (u / 5e-6) ** 3, rel=1e-12)
    law_file, plugin, _, ports = drafted(form.name, values, 6e-6, tmp_path / "draft")
    assert "def mount_force" in law_file.read_text() and "mount_y_form_c1" in plugin.read_text()
    assert ports == expected


def test_a_built_in_form_at_zero_is_the_plain_models_simulation_in_the_cache():
    """A form built into the FMUs runs the plain code path at zero coefficients (bit for
    bit, above), so a simulation's cache key leaves it out there: the tier's start with a
    form off is the base's simulation and floor.  Not where a coefficient is on, and not
    for a form as a physics term (other FMUs, packed with its physics file)."""
    from rotordrop.fitting.forms.catalog import FORM_BY_NAME, registered
    from rotordrop.fitting.simulation_job import model_key
    from rotordrop.model_file import ModelSpec
    base = ModelSpec().with_effect("contact_friction", {"mu": 0.1})
    with registered():
        built_in = FORM_BY_NAME["friction_vs_load"].effect_name(2)
        assert model_key(base.with_effect(built_in, {"c1": 0.0, "c2": 0.0})) == model_key(base)
        assert model_key(base.with_effect(built_in, {"c1": 0.0, "c2": 1e-3})) != model_key(base)
        assert model_key(base.with_effect("amb_A_residual_vs_time_1", {"c1": 0.0})) == model_key(base)
    from rotordrop.effects import Effect, EffectParameter, CATALOG, register_effect
    term = Effect("a_term_form_of_this_test", "a physics term's form", (EffectParameter("c1", "1", -1.0, 1.0, 0.0, 0.1),),
                  lambda values: {"bearing_A": {"a_term.c1": values["c1"]}})
    register_effect(term)
    try:
        assert model_key(base.with_effect(term.name, {"c1": 0.0})) != model_key(base)
    finally:
        CATALOG.pop(term.name)


# ----- the contact's damping in the penetration's rate (contact_rate_c1, c2) -------------------------
RATE_SCALE = 0.1        # m/s: this test's own reading of the form's scale (docs/forms.md)


def own_rate_law(k_c, c_c, delta, rate, c1, c2):
    """This test's reading of the law: k_c delta + c_c delta' + c_c 0.1 m/s (c1 w + c2 w |w|),
    w = delta' / 0.1 m/s, and no force where the total is <= 0."""
    w = rate / RATE_SCALE
    return max(k_c * delta + c_c * rate + c_c * RATE_SCALE * (c1 * w + c2 * w * abs(w)), 0.0)


def along_normal(contact, angle=-1.2):
    """The contact force on the journal along the race-to-journal normal, as a push (N)."""
    return -(contact.force_x * math.cos(angle) + contact.force_y * math.sin(angle))


def test_the_rate_form_is_the_stated_damping_law_and_at_zero_the_plain_contact_bit_for_bit():
    formed, plain = bearing_with({}, contact_rate_c1=0.4, contact_rate_c2=0.7), bearing_with({})
    off = bearing_with({}, contact_rate_c1=0.0, contact_rate_c2=0.0)
    p = plain.params
    pulled = 0
    for delta, rate in ((12e-6, 0.08), (12e-6, 0.02), (4e-6, -0.01), (8e-6, -0.05), (6e-6, 0.0), (2e-6, -0.3)):
        expected = own_rate_law(p.contact_stiffness, p.contact_damping, delta, rate, 0.4, 0.7)
        got = contact_of(formed, delta, rate)
        assert got.normal_force == pytest.approx(expected, rel=1e-12, abs=1e-12)
        assert along_normal(got) == pytest.approx(expected, rel=1e-12, abs=1e-12)   # no friction: along n alone
        pulled += expected == 0.0
        assert contact_of(off, delta, rate) == contact_of(plain, delta, rate)      # the plain code path, every field
    assert pulled == 1          # the last rebound pulls harder than the spring pushes: no force


def test_the_rate_forms_linear_coefficient_is_the_contacts_damping_re_tuned():
    """c1 alone is the contact damping c_c (1 + c1) (c1 spans contact_damping), at every rate."""
    c_c = BackupBearingParameters().contact_damping
    formed, retuned = bearing_with({}, contact_rate_c1=0.6), bearing_with({}, contact_damping=1.6 * c_c)
    for rate in (0.08, 0.01, -0.03):
        assert contact_of(formed, 10e-6, rate).normal_force == \
            pytest.approx(contact_of(retuned, 10e-6, rate).normal_force, rel=1e-12)


def test_the_rate_form_only_dissipates_for_non_negative_coefficients():
    """The correction's power on the journal, (F_n - F_n plain) delta', is >= 0 for c1, c2 >= 0 at
    every penetration and rate (rebounds clipped at no force included), > 0 wherever the rate
    is not zero and the contact presses; a c2 < 0 damper weaker than the catalog's at speed feeds
    energy in there (what the coefficient's range lets the fit reach, docs/forms.md)."""
    plain = bearing_with({})
    deltas, rates = np.linspace(0.5e-6, 15e-6, 8), np.linspace(-0.3, 0.3, 25)
    for c1, c2 in ((0.0, 1.0), (0.5, 0.0), (0.3, 2.0)):
        formed = bearing_with({}, contact_rate_c1=c1, contact_rate_c2=c2)
        power = np.array([[(contact_of(formed, d, r).normal_force - contact_of(plain, d, r).normal_force) * r
                           for r in rates] for d in deltas])
        presses = np.array([[contact_of(plain, d, r).normal_force > 0.0 and r != 0.0 for r in rates] for d in deltas])
        assert np.all(power >= 0.0)
        assert np.all(power[presses] > 0.0) and np.sum(presses) > 0.5 * presses.size
    weaker = bearing_with({}, contact_rate_c2=-0.5)
    assert (contact_of(weaker, 10e-6, 0.25).normal_force - contact_of(plain, 10e-6, 0.25).normal_force) * 0.25 < 0.0


def restitution(params: dict, speed, mass=5.0, h=6e-3):
    """The journal's rebound speed over its impact speed: a free 5 kg journal (the host's
    effective mass, so the in-step journal reacts to the contact) moving straight down into the
    race at ``speed`` (m/s), one 6 ms step holding the whole impact (the bearing's integrator
    at rtol 1e-6); its velocity at the end is the impact speed plus the contact's impulse over
    its mass."""
    bearing = BackupBearing(BackupBearingParameters(**params), rtol=1e-6)
    p, state = bearing.params, bearing.state
    start = state[YB] - p.clearance + 0.2e-6         # 0.2 um above the race's bore, no spin, no friction
    result = bearing.step(h, JournalPrediction(state[XB], start, 0.0, -speed, effective_mass=mass))
    return (-speed + result.mean_force_y * h / mass) / speed


def test_over_an_impact_a_damping_growing_with_speed_rebounds_less_the_harder_the_impact():
    """The catalog's linear contact rebounds alike at every impact speed (a linear system: the
    restitution of a spring-dashpot does not depend on the speed), as does c1 (a re-tuned
    damping), lower; with c2 > 0 the hard impact (0.08 m/s, the reference rig's hardest) keeps
    less of its speed than the soft one (0.02 m/s), and every impact less than the plain one's."""
    e = {name: [restitution(params, v) for v in (0.02, 0.08)]
         for name, params in (("plain", {}), ("c1", {"contact_rate_c1": 0.5}), ("c2", {"contact_rate_c2": 2.0}))}
    assert 0.1 < e["plain"][0] < 1.0 and e["plain"][1] == pytest.approx(e["plain"][0], abs=1e-4)   # 0.843
    assert e["c1"][1] == pytest.approx(e["c1"][0], abs=1e-4) and e["c1"][0] < e["plain"][0] - 0.03   # 0.801
    assert e["c2"][1] < e["c2"][0] - 0.03 and max(e["c2"]) < e["plain"][0]       # 0.826 at 0.02, 0.783 at 0.08 m/s


@pytest.mark.parametrize("friction", [0.0, 0.1])
def test_the_contact_jacobian_holds_the_rate_forms_derivatives(friction):
    """The analytic contact block d(force x, force y, torque)/d(x_j, y_j, vx_j, vy_j, omega_b)
    with the rate form on equals central differences of the contact force (relative 1e-6), and
    along the normal its velocity columns are c_c (1 + c1 + 2 c2 |w|) (the plain damper's c_c
    re-tuned by the form's slope)."""
    c1, c2 = 0.3, 0.8
    bearing = bearing_with({}, friction_coefficient=friction, contact_rate_c1=c1, contact_rate_c2=c2)
    p = bearing.params
    y = np.concatenate([bearing.state, np.zeros(7)])
    angle, delta = -1.1, 9e-6
    nx, ny = math.cos(angle), math.sin(angle)
    y[XJ], y[XJ + 1] = y[XB] + (p.clearance + delta) * nx, y[YB] + (p.clearance + delta) * ny
    y[XJ + 2], y[XJ + 3] = 0.06 * nx - 0.02 * ny, 0.06 * ny + 0.02 * nx    # closing at 0.06 m/s, sliding 0.02
    y[WB], spin = 300.0, 800.0          # slip ~ 7 m/s: friction's tanh saturated, a smooth point
    block = bearing._contact_jacobian(y, spin)
    steps = (1e-9, 1e-9, 1e-5, 1e-5, 1e-2)
    numeric = np.empty((3, 5))
    for k, (column, step) in enumerate(zip((XJ, XJ + 1, XJ + 2, XJ + 3, WB), steps)):
        forces = []
        for sign in (1.0, -1.0):
            moved = y.copy()
            moved[column] += sign * step
            c = bearing.contact(moved, moved[XJ], moved[XJ + 1], moved[XJ + 2], moved[XJ + 3], spin)
            forces.append(np.array([c.force_x, c.force_y, c.torque]))
        numeric[:, k] = (forces[0] - forces[1]) / (2.0 * step)
    scale = np.max(np.abs(numeric[:2, :4]))
    assert np.allclose(block, numeric, rtol=1e-6, atol=1e-6 * scale)
    w = 0.06 / RATE_SCALE
    damping = p.contact_damping * (1.0 + c1 + 2.0 * c2 * w)
    normal_column = -(block[0, 2:4] * nx + block[1, 2:4] * ny)     # d(push along n)/d(journal velocity)
    if friction == 0.0:
        assert normal_column == pytest.approx([damping * nx, damping * ny], rel=1e-12)
    plain = bearing_with({}, friction_coefficient=friction)._contact_jacobian(y, spin)
    assert not np.allclose(block[:2, :4], plain[:2, :4], rtol=0.1)    # the form's columns are not the plain ones


def test_the_rate_form_sets_both_bearings_and_its_law_is_the_damping_law():
    from rotordrop.fitting.forms.catalog import FORM_BY_NAME, registered
    from rotordrop.model_file import ModelSpec
    form = FORM_BY_NAME["contact_vs_rate"]
    values = {"c2": 0.8, "c1": 0.3}
    assert [c.name for c in form.coefficients] == ["c2", "c1"] and form.spans(1) == set() \
        and form.spans(2) == {"contact_damping"} and "contact_damping" in form.in_series
    with registered():
        effect = form.effect(2)
        assert effect.zero_is_plain
        assert effect.fmu_parameters(values) == {role: {"contact_rate_c2": 0.8, "contact_rate_c1": 0.3}
                                                 for role in ("bearing_A", "bearing_B")}
        model = ModelSpec().with_effect(effect.name, values)
        c_c = model.load_rig().parameter("contact_damping")
        rate = np.array([-0.05, 0.0, 0.02, 0.08])
        w = rate / RATE_SCALE
        assert form.law(model, rate) == pytest.approx(c_c * rate + c_c * RATE_SCALE * (0.3 * w + 0.8 * w * np.abs(w)),
                                                      rel=1e-12)
        assert form.catalog_value(model, rate) == pytest.approx(c_c * rate, rel=1e-12)
        damped = model.with_parameters({"contact_damping": 2.0 * c_c})     # a re-tuned c_c scales the whole law
        assert form.law(damped, rate) == pytest.approx(2.0 * form.law(model, rate), rel=1e-12)


def test_the_rate_forms_visited_range_is_the_impacts_penetration_rate():
    """The range of |delta'| over a short drop's contacts (the gap's rate at the step ends)
    is the contact law's own rate, (F_n - k_c delta) / c_c, at its hardest (within 2 %), and
    reaches the first impact's speed (~0.06 m/s on the reference rig, the free fall over the
    clearance)."""
    from rotordrop.fitting.forms.catalog import FORM_BY_NAME
    from rotordrop.fitting.forms.law import visited_range
    from rotordrop.model_file import ModelSpec
    from types import SimpleNamespace
    model = ModelSpec()
    record = SimpleNamespace(speed0=SHORT_DROP.speed0, t_fail=SHORT_DROP.t_fail, t_end=SHORT_DROP.t_end, rate=None)
    low, high, pivot = visited_range(FORM_BY_NAME["contact_vs_rate"], model, record)
    result = simulate(model, SHORT_DROP)
    rig = model.load_rig()
    normal = np.asarray(result.step_values[("bearing_A", "normal_force")])
    delta = -np.asarray(result.step_values[("bearing_A", "gap")])
    own = (normal - rig.parameter("contact_stiffness") * delta)[normal > 0] / rig.parameter("contact_damping")
    assert low == 0.0 and 0.0 < pivot < high
    assert high == pytest.approx(np.max(np.abs(own)), rel=0.02)
    assert 0.04 < high < RATE_SCALE


def test_the_rate_law_is_drafted_as_a_plugin_on_both_bearings_damping(tmp_path):
    values = {"c2": 0.8, "c1": 0.3}
    law_file, plugin, picture, ports = drafted("contact_vs_rate", values, 0.08, tmp_path / "draft")
    namespace = {}
    exec(compile(law_file.read_text(), str(law_file), "exec"), namespace)   # the law file evaluates its law
    c_c, rate = 1500.0, -0.06
    w = rate / RATE_SCALE
    assert namespace["damping_force"](rate, c_c) == pytest.approx(
        c_c * rate + c_c * RATE_SCALE * (0.3 * w + 0.8 * w * abs(w)), rel=1e-12)
    assert "contact_rate_c1" in plugin.read_text() and picture.stat().st_size > 0
    assert ports == {role: {"contact_rate_c2": 0.8, "contact_rate_c1": 0.3} for role in ("bearing_A", "bearing_B")}
    bearing = BackupBearing(BackupBearingParameters(**ports["bearing_A"]))     # the FMU's own parameters
    assert contact_of(bearing, 10e-6, rate).normal_force == \
        pytest.approx(own_rate_law(2e7, 1500.0, 10e-6, rate, 0.3, 0.8), rel=1e-12)


FIRST_IMPACT = Scenario(speed0=1047.2, t_fail=0.005, t_end=0.03)     # the first impact at ~12 ms, ~5 ms long


def test_the_rate_form_at_zero_is_the_plain_drop_bit_for_bit_and_on_moves_the_rebound():
    from rotordrop.fitting.forms.catalog import FORM_BY_NAME, registered
    from rotordrop.model_file import ModelSpec
    form = FORM_BY_NAME["contact_vs_rate"]
    with registered([form]):
        plain = simulate(ModelSpec(), FIRST_IMPACT)
        off = simulate(ModelSpec().with_effect(form.effect_name(2), {"c2": 0.0, "c1": 0.0}), FIRST_IMPACT)
        on = simulate(ModelSpec().with_effect(form.effect_name(1), {"c2": 2.0}), FIRST_IMPACT)
    for plane in "AB":
        np.testing.assert_array_equal(np.asarray(off.positions[plane]), np.asarray(plain.positions[plane]))
        np.testing.assert_array_equal(np.asarray(off.mount_forces[plane]), np.asarray(plain.mount_forces[plane]))
        moved = np.abs(np.asarray(on.positions[plane]) - np.asarray(plain.positions[plane]))
        assert moved.max() > 1e-6                   # the damper moves the rebound by ~2 um


def test_a_first_impact_with_a_quadratic_damper_holds_it_in_the_fits_interval_but_cannot_claim_it():
    """A co-simulated first impact (30 ms, noisy) of a contact whose damping grows with the
    impact speed, c2 = 2 (at the reference rig's ~0.06 m/s first impact the damping force
    2.2 times the catalog's): fitted from zero, c2 comes back towards the truth with the truth in
    its 95 % interval; but the plain contact already reaches the floor on this record (what
    docs/forms.md, "Which ports", says of the rate: the damping acts only during the short
    impacts, whose rebound the floor's own chaotic share hides), so no record of this rig
    claims the law alone.  On four noise seeds: c2 = 1.41 .. 2.57, the truth inside every
    interval, zero inside three of them."""
    from rotordrop.fitting.assessment import new_evaluator
    from rotordrop.fitting.calibrate import effect_candidate, fit_candidate
    from rotordrop.fitting.forms.catalog import FORM_BY_NAME, registered
    from rotordrop.fitting.uncertainty import parameter_uncertainty
    from rotordrop.model_file import ModelSpec
    from rotordrop.simulation import simulate_record
    form = FORM_BY_NAME["contact_vs_rate"]
    with registered([form]):
        truth = ModelSpec().with_effect(form.effect_name(1), {"c2": 2.0})
        record = simulate_record(truth, FIRST_IMPACT, noise=True, seed=3202, name="rate_world")
        evaluator = new_evaluator(record, workers=1)
        plain = evaluator.floor_of(ModelSpec()).whitened(evaluator.evaluate(ModelSpec()).residuals)
        candidate = effect_candidate(ModelSpec(), form.effect_name(1))
        fit = fit_candidate(candidate, evaluator, max_nfev=8)
        intervals, _ = parameter_uncertainty(candidate, fit.z, evaluator, evaluator.floor_of(fit.model))
    low, high = intervals[form.effect_name(1)]["c2"]
    assert plain < evaluator.policy.explained          # the catalog's contact explains the record already
    assert fit.model.effects[form.effect_name(1)]["c2"] > 0.5 and low <= 2.0 <= high
