"""Global fits (issue 14): the scan covers each candidate's whole range (log-spaced where the
scale is log, both signs where signed), and the 95 % intervals of a fit hold the truth
95 % of the time on a problem whose answer is known (a linear residual with white noise,
fitted through the same least-squares path as a drop)."""
from concurrent.futures import Future

import numpy as np
import pytest

from rotordrop.analysis.residuals import Block
from rotordrop.fitting.calibrate import effect_candidate, fit_candidate, parameter_candidate
from rotordrop.fitting.policy import DEFAULT_POLICY
from rotordrop.fitting.floor import Floor
from rotordrop.fitting.scan import scan_points
from rotordrop.fitting.uncertainty import parameter_intervals
from rotordrop.model_file import ModelSpec

BASE = ModelSpec()


def _values(candidate, points):
    return [candidate.values(z) for z in points]


def test_scan_of_a_one_sided_linear_effect_doubles_up_to_two_thirds_of_its_range():
    friction = effect_candidate(BASE, "contact_friction")
    mus = sorted(v["mu"] for v in _values(friction, scan_points(friction)))
    assert mus == pytest.approx([0.05, 0.1, 0.2, 0.4])


def test_scan_of_a_log_effect_spans_its_decades():
    decay = effect_candidate(BASE, "amb_decay")
    taus = sorted(v["tau"] for v in _values(decay, scan_points(decay)))
    assert len(taus) == 4 and taus[0] < 1e-3 and taus[-1] > 1e-2
    ratios = np.diff(np.log10(taus))
    assert ratios == pytest.approx(np.full(3, ratios[0]))        # evenly spaced decades


def test_scan_of_a_signed_pair_covers_both_signs_of_each_coordinate():
    side = effect_candidate(BASE, "side_load")
    values = _values(side, scan_points(side))
    fx = sorted(v["Fx"] for v in values if v["Fy"] == 0.0 and v["Fx"] != 0.0)
    fy = sorted(v["Fy"] for v in values if v["Fx"] == 0.0 and v["Fy"] != 0.0)
    assert fx[0] < 0 < fx[-1] and fy[0] < 0 < fy[-1]
    assert len(fx) == len(fy) == 4


def test_scan_of_a_magnitude_angle_pair_goes_round_the_circle():
    unbalance = effect_candidate(BASE, "unbalance")
    phases = sorted({round(v["phase"], 6) for v in _values(unbalance, scan_points(unbalance))})
    assert len(phases) == 6 and phases[-1] - phases[0] > 0.8 * 2 * np.pi


def test_scan_of_a_rig_parameter_spans_x0_2_to_x5():
    stiffness = parameter_candidate(BASE, "contact_stiffness")
    nominal = BASE.load_rig().parameter("contact_stiffness")
    ratios = sorted(v["contact_stiffness"] / nominal for v in _values(stiffness, scan_points(stiffness)))
    assert ratios[0] == pytest.approx(0.2) and ratios[-1] == pytest.approx(5.0)


# ----- parameters pinned at a bound are not claimed (diagnose: at_bound) -------------------
def test_a_rig_parameter_at_its_x5_bound_is_pinned_and_one_inside_is_not():
    stiffness = parameter_candidate(BASE, "contact_stiffness")
    nominal = BASE.load_rig().parameter("contact_stiffness")
    at_bound = stiffness.coordinates[0].to_z({"contact_stiffness": 5.0 * nominal})
    inside = stiffness.coordinates[0].to_z({"contact_stiffness": 3.0 * nominal})
    assert stiffness.pinned(at_bound) == ["contact_stiffness.contact_stiffness"]
    assert stiffness.pinned(inside) == []
    assert stiffness.pinned([-1.0]) != []          # the x0.2 bound too


def test_an_effect_at_its_off_bound_is_off_not_pinned():
    friction = effect_candidate(BASE, "contact_friction")
    assert friction.pinned(friction.coordinates[0].to_z({"mu": 0.0})) == []      # off: nothing to claim
    assert friction.pinned(friction.coordinates[0].to_z({"mu": 0.6})) == ["contact_friction.mu"]
    assert friction.pinned(friction.coordinates[0].to_z({"mu": 0.3})) == []


def test_a_log_effect_is_pinned_at_its_upper_bound_only():
    windage = effect_candidate(BASE, "windage")      # lower bound 0: an artificial floor 3 decades down
    coordinate = windage.coordinates[0]
    assert windage.pinned(coordinate.to_z({"b_w": 1e-3})) == ["windage.b_w"]
    assert windage.pinned(coordinate.to_z({"b_w": 1e-8})) == []
    assert windage.pinned(coordinate.to_z({"b_w": 2e-4})) == []


def test_a_magnitude_is_pinned_at_its_upper_bound_whatever_its_angle():
    unbalance = effect_candidate(BASE, "unbalance")
    coordinate = unbalance.coordinates[0]
    for phase in (-3.0, 0.0, 2.0):
        assert unbalance.pinned(coordinate.to_z({"u": 1e-3, "phase": phase})) == ["unbalance.u"]
        assert unbalance.pinned(coordinate.to_z({"u": 3e-5, "phase": phase})) == []


# ----- intervals on a problem with a known answer ---------------------------------------
N_RESIDUALS = 400
TRUE_MU = 0.12
SIGMA = 0.01


class LinearDrop:
    policy = DEFAULT_POLICY
    """An evaluator whose residual is linear in mu plus a fixed white-noise draw: the fit
    and its interval see what they see on a drop, the answer is known."""

    def __init__(self, seed):
        rng = np.random.default_rng(seed)
        self.gradient = np.sin(np.linspace(0.0, 9.0, N_RESIDUALS)) + 0.3
        self.noise = rng.normal(0.0, SIGMA, N_RESIDUALS)
        self.floor = Floor(np.full(N_RESIDUALS, SIGMA ** 2), np.zeros(N_RESIDUALS), np.zeros(N_RESIDUALS),
                           np.zeros(N_RESIDUALS), [Block("windows", 0, N_RESIDUALS, 1, 0, 1.0)])

    def _evaluation(self, model):
        mu = model.effects["contact_friction"]["mu"]
        residuals = (mu - TRUE_MU) * self.gradient + self.noise

        class Evaluation:
            pass
        e = Evaluation()
        e.model, e.residuals, e.error, e.failed = model, residuals, float(np.sqrt(np.mean(residuals ** 2))), None
        return e

    def submit(self, model, keep=False, variant=None):
        future = Future()
        future.set_result(self._evaluation(model))
        return future

    def evaluate(self, model, keep=False):
        return self._evaluation(model)

    def objective(self, evaluation, weights=None):
        return evaluation.residuals / np.sqrt((weights or self.floor).variance)

    def score(self, evaluation, weights=None):
        return float(np.sqrt(np.mean(self.objective(evaluation, weights) ** 2)))


def test_fit_and_95_percent_interval_hold_the_truth_at_the_nominal_rate():
    friction = effect_candidate(BASE, "contact_friction")
    held, fitted = 0, []
    trials = 120
    for seed in range(trials):
        evaluator = LinearDrop(seed)
        fit = fit_candidate(friction, evaluator, friction.to_z({"mu": 0.2}), max_nfev=20)
        low, high = parameter_intervals(friction, fit.z, evaluator, evaluator.floor)["contact_friction"]["mu"]
        held += low <= TRUE_MU <= high
        fitted.append(fit.values["mu"])
    assert np.mean(fitted) == pytest.approx(TRUE_MU, abs=2e-4)
    assert 0.88 <= held / trials <= 1.0


class JitteryDrop(LinearDrop):
    """The linear drop with a jitter in mu far finer than the interval (as the late,
    chaotic motion of a drop makes the residual jitter): its slope dominates a small-step
    Jacobian, which then claims an interval several times too narrow."""
    JITTER = 0.1 * SIGMA     # amplitude: its change moves the objective by ~2 (chi2 units)
    PERIOD = 1.37e-4         # in mu: far below the Jacobian's step (3e-3) and the interval

    def __init__(self, seed):
        super().__init__(seed)
        self.gradient = 0.1 * self.gradient       # a weakly identified parameter
        self.pattern = np.random.default_rng(1000 + seed).normal(0.0, 1.0, N_RESIDUALS)

    def _evaluation(self, model):
        e = super()._evaluation(model)
        mu = model.effects["contact_friction"]["mu"]
        e.residuals = e.residuals + self.JITTER * np.sin(2 * np.pi * mu / self.PERIOD) * self.pattern
        return e


def _coverage(evaluator_class, profile, trials=120):
    friction = effect_candidate(BASE, "contact_friction")
    held = 0
    for seed in range(trials):
        evaluator = evaluator_class(seed)
        g = evaluator.gradient       # the least-squares fit of the smooth part
        z = friction.to_z({"mu": TRUE_MU - float(g @ evaluator.noise / (g @ g))})
        low, high = parameter_intervals(friction, z, evaluator, evaluator.floor,
                                        profile=profile)["contact_friction"]["mu"]
        held += low <= TRUE_MU <= high
    return held / trials


def test_the_profile_widens_an_interval_that_a_jittery_jacobian_made_too_narrow():
    # the same points, with and without the check on the objective: the small-step
    # Jacobian alone misses the truth most of the time, the profiled interval holds it
    assert _coverage(JitteryDrop, profile=False) < 0.8
    assert _coverage(JitteryDrop, profile=True) >= 0.88


def test_the_profile_leaves_a_linear_problem_alone():
    friction = effect_candidate(BASE, "contact_friction")
    evaluator = LinearDrop(3)
    g = evaluator.gradient       # at the least-squares fit, the objective rises as t^2
    z = friction.to_z({"mu": TRUE_MU - float(g @ evaluator.noise / (g @ g))})
    plain = parameter_intervals(friction, z, evaluator, evaluator.floor, profile=False)["contact_friction"]["mu"]
    profiled = parameter_intervals(friction, z, evaluator, evaluator.floor)["contact_friction"]["mu"]
    assert profiled == pytest.approx(plain, rel=1e-9)


class DiscrepantDrop(LinearDrop):
    """The linear drop seen by a second implementation: its residual carries a model-form
    discrepancy of one allowance std per residual, shaped like the parameter's own
    signature (the worst case: it moves the fit instead of staying in the residual), and
    the floor states that allowance."""
    ALLOWANCE = 0.5 * SIGMA

    def __init__(self, seed, noise=True):
        super().__init__(seed)
        self.noise = self.noise * noise + self.ALLOWANCE * np.sign(self.gradient)
        self.floor.allowance[:] = self.ALLOWANCE ** 2


def test_the_allowance_bias_is_the_shift_that_a_discrepancy_shaped_like_the_signature_causes():
    from rotordrop.fitting.uncertainty import allowance_bias, whitened_jacobian
    friction = effect_candidate(BASE, "contact_friction")
    evaluator = DiscrepantDrop(0, noise=False)
    g = evaluator.gradient
    shift_mu = -float(g @ evaluator.noise / (g @ g))            # the least-squares fit's error
    z = np.asarray(friction.to_z({"mu": TRUE_MU + shift_mu}))
    bias_z = allowance_bias(whitened_jacobian(friction, evaluator, z, evaluator.floor), evaluator.floor)
    step = friction.coordinates[0].step                          # mu per unit of z
    assert bias_z[0] * step == pytest.approx(abs(shift_mu), rel=1e-6)


def test_intervals_hold_the_truth_under_a_discrepancy_of_the_allowance_s_size():
    friction = effect_candidate(BASE, "contact_friction")
    held = 0
    for seed in range(40):
        evaluator = DiscrepantDrop(seed)
        g = evaluator.gradient
        z = friction.to_z({"mu": TRUE_MU - float(g @ evaluator.noise / (g @ g))})
        low, high = parameter_intervals(friction, z, evaluator, evaluator.floor)["contact_friction"]["mu"]
        held += low <= TRUE_MU <= high
    assert held / 40 >= 0.95
