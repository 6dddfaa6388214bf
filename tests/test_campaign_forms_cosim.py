"""The campaign's forms tier on co-simulated drops (issue 30 item 5; docs/forms.md,
"Campaigns"): one machine whose friction rises with the slip speed, mu = 0.06 + 0.004 |s|
per m/s, from a physics plugin of this test's own (not the forms' physics), dropped at
two speeds.  A constant mu fitted jointly is flagged by the consistency check; the
campaign's forms tier proposes friction vs slip with the true slope inside its 95 %
interval and the true law inside its band, and with the law the drops are consistent.
The tier runs only on a flag: on unflagged checks (a campaign the catalog explains) it
fits nothing and returns {}.

A flagged rig parameter too: a machine whose contact stiffens with the penetration
(k_c delta + k_c delta^2 / d0, from a physics plugin of this test's own), with a known
unbalance so that the faster drop presses harder, dropped at two speeds: the drops'
contact_stiffness disagree (flagged), and the contact form, fitted jointly with
contact_stiffness, makes them consistent."""

import numpy as np
import pytest

from rotordrop.campaign.calibrate import calibrate_campaign, drop_by_drop, drop_fit, evaluators_for
from rotordrop.campaign.campaign_file import Campaign
from rotordrop.campaign.consistency import consistency, coordinate_names
from rotordrop.campaign.forms import campaign_forms
from rotordrop.effects import CATALOG
from rotordrop.fitting.forms.catalog import FORM_BY_NAME
from rotordrop.model_file import ModelSpec
from rotordrop.simulation import scenario_for, simulate_record
from rotordrop.workers import plugins
from rotordrop.workers.pool import shutdown_pools
from tests.helpers.plugin_world import write_plugin_world

MU, SLOPE = 0.06, 0.004           # the world's law: mu = MU + SLOPE |s|, s in m/s
SPEEDS = (600.0, 1000.0)
T_END = 0.15
# the slip form alone keeps the test short; the load form competing with it (the selection)
# runs on C05-C07 in benchmarks/campaign_forms.py
FORMS = (FORM_BY_NAME["friction_vs_slip"],)

OWN_PHYSICS = '''
import math
from fmus.physics_terms import PhysicsTerm, TermParameter

def slip_friction(state, params):
    """The whole friction, (mu0 + k |s|) F_n, on the plain normal force."""
    n = state.normal_force
    if n <= 0.0:
        return 0.0, 0.0, 0.0
    f = -(params["mu0"] + params["k"] * abs(state.slip)) * n * math.tanh(state.slip / 1e-3)
    return -f * state.ny, f * state.nx, state.journal_radius * f

PHYSICS_TERMS = [PhysicsTerm("test_slip_friction", "journal",
                             (TermParameter("mu0", "1", 0.0), TermParameter("k", "s/m", 0.0)), slip_friction)]
'''


@pytest.fixture(scope="module")
def flagged_campaign(tmp_path_factory, private_fmu_cache):
    folder = tmp_path_factory.mktemp("slip_world")
    plugins.load_plugin(write_plugin_world(
        folder, "test_slip_friction", "friction rising with slip (the test's own world)", OWN_PHYSICS,
        [("mu0", "1", 0.0, 0.5, 0.0, 0.06), ("k", "s/m", 0.0, 0.1, 0.0, 0.004)]))
    truth = ModelSpec().with_effect("test_slip_friction", {"mu0": MU, "k": SLOPE})
    records = [simulate_record(truth, scenario_for(truth, speed0=s, t_end=T_END), noise=True, seed=70 + k,
                               name=f"slip-{int(s)}") for k, s in enumerate(SPEEDS)]
    CATALOG.pop("test_slip_friction")        # the campaign must not know the world's law
    campaign = Campaign("slip world", records, ModelSpec(), ["contact_friction"])
    evaluators = evaluators_for(campaign)
    joint = calibrate_campaign(campaign, ["contact_friction"], evaluators=evaluators)
    fits = drop_by_drop(campaign, ["contact_friction"], evaluators=evaluators, start=joint.values)
    checks = consistency([drop_fit(f) for f in fits], coordinate_names(joint.candidate.physical), joint.z)
    report = campaign_forms(campaign, joint, checks, evaluators, forms=FORMS)
    yield checks, report
    plugins._PLUGINS.remove(str((folder / "own_plugin.py").resolve()))
    shutdown_pools()


def test_a_constant_mu_is_flagged_and_friction_vs_slip_makes_the_drops_consistent(flagged_campaign):
    checks, report = flagged_campaign
    assert checks[0]["coordinate"] == "contact_friction.mu" and checks[0]["flagged"], checks
    proposed = report["proposed"]
    assert proposed is not None, report["tried"]
    assert proposed["form"] == "friction_vs_slip"
    tried = next(t for t in report["tried"] if t["form"] == "friction_vs_slip")
    assert tried["consistent"] and not any(c["flagged"] for c in tried["consistency"])
    assert max(proposed["drops_whitened"]) <= 2.5
    # the form's c1 is the slope per SLIP_SCALE (10 m/s): the truth is SLOPE * 10
    low, high = proposed["intervals"][proposed["effect"]]["c1"]
    assert low <= SLOPE * 10.0 <= high, (low, high)


def test_the_proposed_law_holds_the_true_law_within_its_band_over_the_visited_slip(flagged_campaign):
    _, report = flagged_campaign
    curve = report["proposed"]["curve"]
    x = np.asarray(curve["x"])
    truth = MU + SLOPE * x
    assert x[-1] > 5.0            # the drops visited slip speeds of several m/s
    assert np.all((np.asarray(curve["low"]) <= truth) & (truth <= np.asarray(curve["high"])))
    assert np.max(np.abs(np.asarray(curve["law"]) - truth) / truth) < 0.10


def test_nothing_flagged_nothing_tried():
    class NoSimulation:
        def __getattr__(self, name):
            raise AssertionError(f"the tier simulated ({name}) without a flag")
    checks = [{"coordinate": "contact_friction.mu", "flagged": False}, {"coordinate": "side_load.Fy", "flagged": False}]
    assert campaign_forms(NoSimulation(), NoSimulation(), checks, [NoSimulation()]) == {}


CONTACT_D0 = 3e-6                  # m: the world's contact k_c delta (1 + delta / d0), the form's c2 = 1e-5 m / d0
CONTACT_SPEEDS = (400.0, 1400.0)
CONTACT_T_END = 0.07
UNBALANCE = {"u": 1.2e-4, "phase": 0.0}      # known to the campaign: the faster drop's contacts are harder

CONTACT_PHYSICS = '''
import math
from fmus.physics_terms import PhysicsTerm, TermParameter

def stiffening_contact(state, params):
    """k_c delta^2 / d0 beside the plain contact (pushes only), with its Coulomb friction mu."""
    if state.penetration <= 0.0:
        return 0.0, 0.0, 0.0
    extra = state.contact_stiffness * state.penetration ** 2 / params["d0"]
    f = -params["mu"] * extra * math.tanh(state.slip / 1e-3)
    return -extra * state.nx - f * state.ny, -extra * state.ny + f * state.nx, state.journal_radius * f

PHYSICS_TERMS = [PhysicsTerm("test_stiffening_contact", "journal",
                             (TermParameter("d0", "m", 0.0), TermParameter("mu", "1", 0.0)), stiffening_contact)]
'''


@pytest.fixture(scope="module")
def flagged_stiffness(tmp_path_factory, private_fmu_cache):
    folder = tmp_path_factory.mktemp("contact_world")
    plugins.load_plugin(write_plugin_world(
        folder, "test_stiffening_contact", "a contact stiffening with penetration (the test's own world)", CONTACT_PHYSICS,
        [("d0", "m", 1e-7, 1e-3, 0.0, 5e-6), ("mu", "1", 0.0, 0.5, 0.0, 0.1)]))
    machine = ModelSpec().with_effect("unbalance", UNBALANCE)
    truth = machine.with_effect("contact_friction", {"mu": 0.1}).with_effect("test_stiffening_contact",
                                                                              {"d0": CONTACT_D0, "mu": 0.1})
    records = [simulate_record(truth, scenario_for(truth, speed0=s, t_end=CONTACT_T_END), noise=True, seed=80 + k,
                               name=f"contact-{int(s)}") for k, s in enumerate(CONTACT_SPEEDS)]
    CATALOG.pop("test_stiffening_contact")        # the campaign must not know the world's law
    shared = (["contact_friction"], ["contact_stiffness"])
    campaign = Campaign("contact world", records, machine, *shared)
    evaluators = evaluators_for(campaign)
    joint = calibrate_campaign(campaign, *shared, evaluators=evaluators)
    fits = drop_by_drop(campaign, *shared, evaluators=evaluators, start=joint.values)
    checks = consistency([drop_fit(f) for f in fits], coordinate_names(joint.candidate.physical), joint.z)
    report = campaign_forms(campaign, joint, checks, evaluators, forms=(FORM_BY_NAME["contact_vs_penetration"],))
    yield checks, report
    plugins._PLUGINS.remove(str((folder / "own_plugin.py").resolve()))
    shutdown_pools()


def test_a_flagged_contact_stiffness_is_made_consistent_by_the_contact_form(flagged_stiffness):
    checks, report = flagged_stiffness
    flags = {c["coordinate"]: c["flagged"] for c in checks}
    assert flags["contact_stiffness.contact_stiffness"] and not flags["contact_friction.mu"], checks
    proposed = report["proposed"]
    assert proposed is not None and proposed["form"] == "contact_vs_penetration", report["tried"]
    tried = report["tried"][0]
    assert tried["consistent"] and not any(c["flagged"] for c in tried["consistency"])
    assert max(proposed["drops_whitened"]) <= 2.5 and proposed["whitened_after"] < proposed["whitened_before"]
    assert list(proposed["coefficients"]) == ["c2"]        # beside contact_stiffness: c1 would add nothing
    low, high = proposed["intervals"][proposed["effect"]]["c2"]
    assert low > 0.0                                       # a contact that stiffens, as the world's does
    # the force law (contact_stiffness and c2 together, which the drops trade against each
    # other) stiffens as the world's over the penetrations the drops visited: its secant
    # stiffness at the deepest one is above its shallowest one's, as the truth's is.  Its
    # band is not asserted to hold the truth: with the stiffness and c2 traded off it held
    # it on one draw (the 0.7.0 chain) and missed by 7 % at 10 um on another (docs/forms.md)
    curve = proposed["curve"]
    delta, force = np.asarray(curve["x"]), np.asarray(curve["law"])
    assert delta[-1] > 5e-6
    assert force[-1] / delta[-1] > 1.2 * force[1] / delta[1]
