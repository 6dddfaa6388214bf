"""The campaign's forms tier on co-simulated drops (issue 30 item 5; docs/forms.md,
"Campaigns"): one machine whose friction rises with the slip speed, mu = 0.06 + 0.004 |s|
per m/s, from a physics plugin of this test's own (not the forms' physics), dropped at
two speeds.  A constant mu fitted jointly is flagged by the consistency check; the
campaign's forms tier proposes friction vs slip with the true slope inside its 95 %
interval and the true law inside its band, and with the law the drops are consistent.
The tier runs only on a flag: on unflagged checks (a campaign the catalog explains) it
fits nothing and returns {}."""
import textwrap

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

OWN_PLUGIN = '''
from pathlib import Path
from rotordrop.effects import Effect, EffectParameter, register_effect

def ports(values):
    return {r: {"test_slip_friction.mu0": values["mu0"], "test_slip_friction.k": values["k"]}
            for r in ("bearing_A", "bearing_B")}

register_effect(Effect("test_slip_friction", "friction rising with slip (the test's own world)",
                       (EffectParameter("mu0", "1", 0.0, 0.5, 0.0, 0.06), EffectParameter("k", "s/m", 0.0, 0.1, 0.0, 0.004)),
                       ports, physics=(Path(__file__).with_name("own_physics.py"),)))
'''


@pytest.fixture(scope="module")
def flagged_campaign(tmp_path_factory, private_fmu_cache):
    folder = tmp_path_factory.mktemp("slip_world")
    (folder / "own_physics.py").write_text(textwrap.dedent(OWN_PHYSICS))
    (folder / "own_plugin.py").write_text(textwrap.dedent(OWN_PLUGIN))
    plugins.load_plugin(folder / "own_plugin.py")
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
