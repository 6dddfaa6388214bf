"""Physics plugins (fmus/physics_terms.py, docs/effects.md "Adding physics: plugins"): a
user's force law inside the bearing physics, packed into the FMUs, in the monolithic
reference, in the FMU cache's and the sweeps' hashes, and diagnosed and calibrated like
any effect.  The worked example is examples/hertz_contact.py: a Hertzian contact
F_n = k_h delta^1.5 beside the rig's linear one."""
import math
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest

from fmus.backup_bearing.model import VXB, VYB, XB, XJ, YB, BackupBearing, JournalPrediction
from fmus.physics_terms import PhysicsTerm, TermParameter, bind, load_terms
from rotordrop.cli import main
from rotordrop.effects import CATALOG
from rotordrop.errors import InputError
from rotordrop.model_file import ModelSpec
from rotordrop.rig import Scenario
from rotordrop.simulation import DropAssembly, scenario_for, simulate, simulate_record
from rotordrop.simulation.fmu_cache import build_hash, ensure_fmus
from rotordrop.simulation.monolithic import MonolithicOptions, simulate_monolithic
from rotordrop.workers import plugins
from rotordrop.workers.pool import shutdown_pools

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
PLUGIN = EXAMPLES / "hertz_contact.py"
PHYSICS = EXAMPLES / "hertz_contact_physics.py"
SHORT_DROP = Scenario(speed0=1047.2, t_fail=0.005, t_end=0.025)   # as tests/test_masters.py
CLEARANCE = 0.25e-3


@pytest.fixture(scope="module")
def hertz():
    """The worked example loaded as a --plugin file (and unloaded after the module)."""
    plugins.load_plugin(PLUGIN)
    yield CATALOG["hertz_contact"]
    CATALOG.pop("hertz_contact", None)
    plugins._PLUGINS.remove(str(PLUGIN.resolve()))
    shutdown_pools()   # their workers loaded the plugin


@pytest.fixture(scope="module")
def hertz_fmus(hertz, private_fmu_cache):
    return ensure_fmus(physics_plugins=[PHYSICS])


def hertz_bearing(k_h):
    return BackupBearing(terms=bind(load_terms([PHYSICS]), {"hertz.k_h": k_h}))


# ----- the force law inside the bearing physics -------------------------------------------
@pytest.mark.parametrize("k_h", [0.0, 1e10])
def test_the_hertz_term_adds_k_h_delta_to_the_1_5_to_the_contact_normal_force(k_h):
    bearing = hertz_bearing(k_h)
    p, state = bearing.params, bearing.state
    angle, delta, rate = 0.7, 12e-6, 0.03            # rad, m, m/s (compressing)
    nx, ny = math.cos(angle), math.sin(angle)
    distance = p.clearance + delta
    contact = bearing.contact(state, state[XB] + distance * nx, state[YB] + distance * ny,
                              state[VXB] + rate * nx, state[VYB] + rate * ny, 0.0)
    expected = p.contact_stiffness * delta + p.contact_damping * rate + k_h * delta ** 1.5
    assert -(contact.force_x * nx + contact.force_y * ny) == pytest.approx(expected, rel=1e-12)
    assert contact.force_x * -ny + contact.force_y * nx == pytest.approx(0.0, abs=1e-9)   # mu = 0: no tangential
    assert (len(bearing.terms) == 1) == (k_h > 0)     # a term at its off value is not evaluated at all
    inside = bearing.contact(state, state[XB] + 0.9 * p.clearance, state[YB], 0.0, 0.0, 0.0)
    assert inside.force_x == inside.force_y == 0.0    # no force inside the clearance


def test_the_step_jacobian_holds_the_terms_derivatives():
    """The integrator's Jacobian with the term (its finite-difference columns) is the
    derivative of the right-hand side: the stiff Hertz law stays damped."""
    bearing = hertz_bearing(3e10)
    prediction = JournalPrediction(effective_mass=2.0)
    y = np.concatenate([bearing.state, np.zeros(7)])
    y[XJ], y[XJ + 1], y[XJ + 2] = y[XB] + CLEARANCE + 15e-6, y[YB] + 1e-6, 0.02
    jac = bearing._step_jacobian(y, prediction)
    force_0 = (0.0, 0.0)
    for column, step in ((XJ, 1e-10), (XB, 1e-10), (XJ + 2, 1e-7)):
        moved = y.copy()
        moved[column] += step
        numeric = (bearing._step_rhs(moved, prediction, force_0) - bearing._step_rhs(y, prediction, force_0)) / step
        assert np.allclose(jac[:, column], numeric, rtol=2e-3, atol=1e-3 * np.max(np.abs(numeric)))


def test_race_and_mount_terms_act_from_ground_on_their_body():
    pull = PhysicsTerm("pull", "race", (TermParameter("f", "N", 0.0),), lambda s, q: (q["f"], 0.0))
    push = PhysicsTerm("push", "mount", (TermParameter("f", "N", 0.0),), lambda s, q: (0.0, q["f"]))
    plain = BackupBearing()
    loaded = BackupBearing(terms=bind((pull, push), {"pull.f": 3.0, "push.f": 5.0}))
    no_contact = plain.contact(plain.state, 0.0, 0.0, 0.0, 0.0, 0.0)
    difference = np.subtract(loaded.race_derivatives(loaded.state, no_contact),
                             plain.race_derivatives(plain.state, no_contact))
    p = plain.params
    assert difference[VXB] == pytest.approx(3.0 / p.inner_mass) and difference[VYB] == 0.0
    assert difference[7] == pytest.approx(5.0 / p.mount_mass) and difference[6] == 0.0


# ----- the FMUs ---------------------------------------------------------------------------
def test_the_bearing_fmu_built_with_the_plugin_carries_it_and_its_parameter(hertz_fmus, fmu_paths):
    def parameters(path):
        with zipfile.ZipFile(path) as fmu:
            root = ElementTree.fromstring(fmu.read("modelDescription.xml"))
            packed = {n: fmu.read(n) for n in fmu.namelist() if n.startswith("resources/physics_plugins/")}
        return {v.get("name"): v for v in root.iter("ScalarVariable") if v.get("causality") == "parameter"}, packed

    found, packed = parameters(hertz_fmus["backup_bearing"])
    assert found["hertz.k_h"].find("Real").get("start") == "0" and found["hertz.k_h"].find("Real").get("unit") == "N/m1.5"
    assert list(packed.values()) == [PHYSICS.read_bytes()]
    assert "hertz.k_h" not in parameters(fmu_paths["backup_bearing"])[0]      # the plain FMU lacks it
    assert parameters(hertz_fmus["rotor"])[1] == {}                          # it acts on no rotor body
    assert hertz_fmus["backup_bearing"].parent != fmu_paths["backup_bearing"].parent


def test_co_simulation_with_the_term_agrees_with_the_monolithic_reference(hertz, hertz_fmus):
    model = ModelSpec().with_effect("hertz_contact", {"k_h": 1e10})
    reference = simulate_monolithic(model, SHORT_DROP, options=MonolithicOptions(rtol=1e-9))
    plain = simulate_monolithic(ModelSpec(), SHORT_DROP, options=MonolithicOptions(rtol=1e-9))
    cosim = simulate(model, SHORT_DROP)    # finds (or builds) the FMUs carrying the plugin itself

    def deviation(a, b):
        after = a.t >= SHORT_DROP.t_fail
        return max(np.max(np.abs(a.positions[p][i][after] - b.positions[p][i][after])) for p in "AB" for i in (0, 1))
    assert deviation(reference, plain) > 10e-6                      # the term changes the bounces ...
    assert deviation(cosim, reference) < 0.005 * CLEARANCE          # ... and both simulations agree on it


def test_a_seal_rub_on_a_rotor_node_agrees_with_the_monolithic_reference_and_brakes_the_spin(private_fmu_cache):
    """examples/seal_rub.py: a force on the flywheel node with a friction torque, in the
    rotor FMU (RK4 stages, torque held over a step) and in the monolithic reference."""
    plugins.load_plugin(EXAMPLES / "seal_rub.py")
    try:
        model = ModelSpec().with_effect("seal_rub", {"k_s": 2e6, "c_s": 2.2e-4, "mu_s": 0.2})
        options = MonolithicOptions(rtol=1e-9)
        reference, plain = (simulate_monolithic(m, SHORT_DROP, options=options) for m in (model, ModelSpec()))
        cosim = simulate(model, SHORT_DROP)
        seal_fmus = ensure_fmus(physics_plugins=model.physics_files())
        with zipfile.ZipFile(seal_fmus["rotor"]) as fmu:
            assert b'name="seal.k_s"' in fmu.read("modelDescription.xml")
        off = simulate(scenario=SHORT_DROP, fmu_paths=seal_fmus)     # the term at its off values
        plain_cosim = simulate(scenario=SHORT_DROP, fmu_paths=ensure_fmus())   # all-Python, as seal_fmus
        assert np.array_equal(off.positions["A"][1], plain_cosim.positions["A"][1])
        assert np.array_equal(off.speed, plain_cosim.speed)
    finally:
        CATALOG.pop("seal_rub", None)
        plugins._PLUGINS.remove(str((EXAMPLES / "seal_rub.py").resolve()))
    after = reference.t >= SHORT_DROP.t_fail
    effect = max(np.max(np.abs(reference.positions[p][i][after] - plain.positions[p][i][after])) for p in "AB" for i in (0, 1))
    deviation = max(np.max(np.abs(cosim.positions[p][i][after] - reference.positions[p][i][after])) for p in "AB" for i in (0, 1))
    assert effect > 50e-6 and deviation < 0.005 * CLEARANCE, (effect, deviation)
    assert reference.speed[-1] < plain.speed[-1] - 0.5              # the rub's torque brakes the spin
    assert cosim.speed[-1] == pytest.approx(reference.speed[-1], abs=0.05)


def test_the_term_off_gives_the_plain_run_bit_for_bit(hertz_fmus, fmu_paths):
    off = {"bearing_A": {"hertz.k_h": 0.0}, "bearing_B": {"hertz.k_h": 0.0}}
    with_plugin = simulate(scenario=SHORT_DROP, fmu_paths=hertz_fmus, assembly=DropAssembly(fmu_overrides=off))
    plain = simulate(scenario=SHORT_DROP, fmu_paths=fmu_paths)
    for p in "AB":
        assert np.array_equal(with_plugin.positions[p][1], plain.positions[p][1])
        assert np.array_equal(with_plugin.mount_forces[p][1], plain.mount_forces[p][1])


def test_fmus_without_the_plugin_are_refused_for_a_model_that_needs_it(hertz, fmu_paths):
    model = ModelSpec().with_effect("hertz_contact", {"k_h": 1e10})
    with pytest.raises(InputError, match=r"hertz\.k_h.*native \(C\) FMU cannot run Python physics plugins"):
        simulate(model, SHORT_DROP, fmu_paths=fmu_paths)   # e.g. --system with the native bearings


def test_build_fmus_packs_a_plugins_physics_and_native_refuses_it(hertz, tmp_path, capsys):
    assert main(["build-fmus", "--out", str(tmp_path / "py"), "--plugin", str(PLUGIN)]) == 0
    with zipfile.ZipFile(tmp_path / "py" / "backup_bearing.fmu") as fmu:
        assert b'name="hertz.k_h"' in fmu.read("modelDescription.xml")
    capsys.readouterr()
    assert main(["build-fmus", "--native", "--out", str(tmp_path / "c"), "--plugin", str(PLUGIN)]) == 2
    assert "hertz_contact" in capsys.readouterr().err and not (tmp_path / "c" / "backup_bearing.fmu").exists()


# ----- hashes -----------------------------------------------------------------------------
def test_the_fmu_build_hash_and_the_sweep_id_follow_the_plugins_content(tmp_path):
    from rotordrop.batch.sweep import shared_digest
    from rotordrop.effects import Effect, EffectParameter, register_effect
    physics = tmp_path / "law.py"
    physics.write_bytes(PHYSICS.read_bytes())
    register_effect(Effect("hertz_copy", "a copy of the Hertz law", (EffectParameter("k_h", "N/m1.5", 1e8, 1e12, 0.0, 3e9),),
                           lambda v: {"bearing_A": {"hertz.k_h": v["k_h"]}}, physics=(physics,)))
    try:
        model = ModelSpec().with_effect("hertz_copy", {"k_h": 1e10})
        before = build_hash([physics]), shared_digest(model, {}, ["hertz_copy"]), shared_digest(ModelSpec(), {}, ["hertz_copy"])
        physics.write_text(PHYSICS.read_text().replace("delta ** 1.5", "delta ** 1.4"))
        after = build_hash([physics]), shared_digest(model, {}, ["hertz_copy"]), shared_digest(ModelSpec(), {}, ["hertz_copy"])
    finally:
        del CATALOG["hertz_copy"]
    assert all(b != a for b, a in zip(before, after))
    assert build_hash() not in (before[0], after[0])


# ----- the worked example: unexplained without it, named and calibrated with it ------------
K_H = 4e11   # N/m^1.5: at 1e10-6e10 a linear contact_stiffness up to x5 absorbs the law (docs/effects.md)


@pytest.mark.slow
def test_hertz_data_is_unexplained_by_contact_stiffness_alone_and_named_and_fitted_with_the_plugin(hertz):
    """Candidates restricted to keep the test cheap (~55 s on two busy cores; a record of
    35 ms after t_fail): without the plugin the catalog candidate that absorbs a stiffer
    contact, contact_stiffness (at its x5 bound it leaves 3.3 floor units; at k_h <= 6e10
    it explains the record, docs/effects.md); with it, hertz_contact alone.  Not what a full
    diagnosis says without the plugin: it claims amb_negative_stiffness with contact_stiffness
    at its bound (1.8 floor units, measured once, docs/effects.md); with the plugin the full
    diagnosis names hertz_contact alone.  One evaluator: the baseline and its floor are
    simulated once for both.  Neither diagnosis computes what no assertion here reads: the
    detection limits (limits=False; tests/test_unit_limits.py, tests/test_diagnose.py) and,
    on the unexplained one, the forms tier (forms=False; tests/test_forms_*.py): they only
    fill ``limits`` and ``form``, never the verdict, the ranking or the errors asserted."""
    from rotordrop.fitting.diagnose import diagnose
    from rotordrop.fitting.policy import DEFAULT_POLICY
    EXPLAINED = DEFAULT_POLICY.explained
    from rotordrop.fitting.evaluator import Evaluator
    truth = ModelSpec().with_effect("hertz_contact", {"k_h": K_H})
    record = simulate_record(truth, scenario_for(truth, t_end=0.085), noise=True, seed=3, name="hertz")
    evaluator = Evaluator(record)
    without = diagnose(record, effects=[], parameters=("contact_stiffness",), evaluator=evaluator, top=1,
                       forms=False, limits=False)
    assert without.unexplained and without.missing_effects == [] and without.recalibrate == []
    assert without.ranking[0].whitened > EXPLAINED
    found = diagnose(record, effects=["hertz_contact"], parameters=(), evaluator=evaluator, top=1, limits=False)
    assert found.missing_effects == ["hertz_contact"] and not found.unexplained
    assert found.ranking[0].parameters["k_h"] == pytest.approx(K_H, rel=0.2)
    # calibrating k_h (the diagnosis's fit) makes the error fall, to within the floor
    assert found.final_error < 0.9 * found.baseline_error
    assert found.final_whitened <= EXPLAINED < found.baseline_whitened
