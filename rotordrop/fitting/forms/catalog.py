"""The forms: generic corrections to the force laws at the backup bearing's ports
and the AMB's (docs/forms.md), each a catalog-like effect whose physics is built into the
FMUs (their own parameters) and, for the bearing's, also a term of
``rotordrop/fitting/forms/physics.py``.

A ``Form`` names its port and local variable, its basis (the term's polynomial, in a
scaled variable, zero at zero coefficients), the orders tried (the fewest coefficients
first), the catalog effect its law builds on (``companion``: friction forms correct
``contact_friction``'s constant mu) and the catalog candidates its basis spans
(``Coefficient.spans``: the contact form's linear coefficient is a contact stiffness).  ``law``
gives the whole law at the port (catalog part plus the correction) for a model, so the
diagnosis can draw it against the catalog's.

The forms' effects are registered only while the forms tier runs (``registered``): the
catalog's diagnosis never sees them, and a form is never renamed as a catalog effect.
"""
from __future__ import annotations

import contextlib
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np

from fmus.amb.model import RESIDUAL_TIME
from fmus.backup_bearing.forms import RACE_DRAG_TORQUE_SCALE, RACE_SPIN_SCALE, RATE_SCALE
from fmus.backup_bearing.model import RACE_DRAG_SPIN_SCALE
from ...errors import InputError
from ...effects import CATALOG, Effect, EffectParameter, register_effect
from ...model_file import ModelSpec
from . import physics

PHYSICS_FILE = Path(physics.__file__).resolve()
ROLES = ("bearing_A", "bearing_B")
AMB_ROLES = ("amb_A", "amb_B")


@dataclass(frozen=True)
class Coefficient:
    name: str
    typical: float      # the screening's probe and the fit's step
    lower: float
    upper: float
    spans: str | None = None   # the catalog candidate this coefficient's direction is (it replaces it)


@dataclass(frozen=True)
class Form:
    name: str                    # the form's effect names are f"{name}_{order}"
    term: str | None             # the physics term (rotordrop/fitting/forms/physics.py); None: the FMU takes
                                 # no terms (the AMB), the form is only built in
    port: str
    variable: str                # the local variable, with its unit
    law_quantity: str            # what the law gives, with its unit
    basis: str                   # the correction's formula
    catalog_law: str
    coefficients: tuple          # Coefficient, in the order the orders add them
    scale: float = 1.0               # the variable's scale in its unit (the basis's x = variable / scale)
    companion: str | None = None     # the catalog effect the law builds on
    built_in: str | None = None      # the FMU's own parameters' prefix (fmus/backup_bearing/forms.py,
                                     # fmus/amb/model.py): native FMUs run it; None: the physics term (Python FMUs)
    roles: tuple = ROLES             # the FMUs the built-in parameters are set on
    rig_law: tuple = ()              # the rig parameters of the catalog's law at this port (a campaign's
                                     # flag on one of them tries the form: campaign/forms.py)
    limits_only: bool = False        # the tier reports its detection limit by a scan (forms.scan_limits),
                                     # never screens or fits it: the record cannot identify it (the race drag)
    in_series: tuple = ()            # the catalog parameters whose re-tuning a record may not tell from this
                                     # port's law: its own linear law and the springs in series with it
                                     # (forms.tier.conditional_on)
    replaces: tuple = ()             # the catalog effects whose law at this port the form's takes the place of
                                     # (the AMB's share left after the failure: amb_decay's exponential is one
                                     # shape of it): on such a base the form is fitted without the base's effect

    def spans(self, order: int) -> set:
        """The catalog candidates the first ``order`` coefficients span."""
        return {c.spans for c in self.coefficients[:order] if c.spans}

    @property
    def orders(self) -> range:
        return range(1, len(self.coefficients) + 1)

    def effect_name(self, order: int) -> str:
        return f"{self.name}_{order}"

    def effect(self, order: int) -> Effect:
        parameters = tuple(EffectParameter(c.name, "1", c.lower, c.upper, 0.0, c.typical)
                           for c in self.coefficients[:order])
        description = f"{self.port}: {self.law_quantity} vs {self.variable}, correction {self.basis} (order {order})"
        if self.built_in:        # at zero the FMUs take their plain code path (docs/forms.md)
            return Effect(self.effect_name(order), description, parameters,
                          partial(built_in_ports, self.built_in, self.roles), zero_is_plain=True)
        return Effect(self.effect_name(order), description, parameters, partial(term_ports, self.term),
                      physics=(PHYSICS_FILE,))

    def law(self, model: ModelSpec, x: np.ndarray) -> np.ndarray:
        """The whole law at the port for ``model`` at the variable's values ``x``."""
        return LAWS[self.built_in](model, self, np.asarray(x, float))

    def catalog_value(self, model: ModelSpec, x: np.ndarray) -> np.ndarray:
        """The catalog's law of ``model`` (the correction off) at ``x``."""
        return LAWS[self.built_in](model, self, np.asarray(x, float), catalog_only=True)


def term_ports(term: str, values: dict) -> dict:
    """The form's coefficients on both bearings' term parameters (module level: the
    effect travels to worker processes by reference)."""
    return {role: {f"{term}.{k}": float(v) for k, v in values.items()} for role in ROLES}


def built_in_ports(prefix: str, roles: tuple, values: dict) -> dict:
    """The form's coefficients on the FMUs' own parameters ``<prefix>_<c>`` (both bearings,
    or both AMBs)."""
    return {role: {f"{prefix}_{k}": float(v) for k, v in values.items()} for role in roles}


def coefficients_of(model: ModelSpec, form: Form) -> dict:
    """``form``'s coefficients in ``model`` (its highest order present), {} where it is off."""
    for order in reversed(form.orders):
        values = model.effects.get(form.effect_name(order))
        if values is not None:
            return values
    return {}


def _poly(values: dict, x: np.ndarray) -> np.ndarray:
    return sum(values.get(f"c{k}", 0.0) * x ** k for k in (1, 2, 3))


def _rig_value(model: ModelSpec, key: str, default: float = 0.0) -> float:
    if key in model.parameters:
        return float(model.parameters[key])
    try:
        return float(model.load_rig().parameter(key))
    except InputError:
        return default


def _friction(model, form, load_or_slip, catalog_only=False):
    """mu + c1 x + c2 x^2, x = the normal load or the slip speed over the form's scale."""
    friction = model.effects.get("contact_friction", {})
    # the rig's only where the model has no mu: looking a key up in the rig reads the rig file
    mu = friction["mu"] if "mu" in friction else _rig_value(model, "friction_coefficient")
    return mu + (0.0 if catalog_only else _poly(coefficients_of(model, form), load_or_slip / form.scale))


def _contact(model, form, delta, catalog_only=False):
    k_c = _rig_value(model, "contact_stiffness")
    extra = 0.0 if catalog_only else k_c * physics.PENETRATION_SCALE * _poly(coefficients_of(model, form),
                                                                             delta / physics.PENETRATION_SCALE)
    return np.maximum(k_c * delta + extra, 0.0)


def _contact_rate(model, form, rate, catalog_only=False):
    """The normal force's part in the penetration's rate ``rate`` = delta' (m/s; a speed |delta'|
    gives the force's size, the law being odd), c_c delta' + c_c 0.1 m/s (c1 w + c2 w |w|),
    w = delta' / 0.1 m/s (N): the catalog's damper re-tuned (c1) and growing with the impact
    speed (c2).  Not clipped: beside the static part k_c delta it may be negative (a
    rebound), and only the whole force is (<= 0: no force)."""
    c_c = _rig_value(model, "contact_damping")
    values = {} if catalog_only else coefficients_of(model, form)
    w = rate / RATE_SCALE
    return c_c * rate + c_c * RATE_SCALE * (values.get("c1", 0.0) * w + values.get("c2", 0.0) * w * np.abs(w))


def _mount(model, form, u, catalog_only=False):
    """The mount's static force along one axis, k_mt (1 + c1) u + 250 N c3 (u / 5 um)^3 (N):
    both bearings' (c3 only), one bearing's (``mount_A_vs_displacement``: c1 and c3) or one
    axis's (``mount_y_vs_displacement``: c1 and c3)."""
    k_mt = _rig_value(model, "mount_stiffness")
    values = {} if catalog_only else coefficients_of(model, form)
    return k_mt * (1.0 + values.get("c1", 0.0)) * u \
        + physics.MOUNT_FORCE_SCALE * values.get("c3", 0.0) * (u / physics.MOUNT_SCALE) ** 3


def _amb_residual(model, form, since_failure, catalog_only=False):
    """The share of the AMB's own law left after failure: the catalog's (0, or
    exp(-t / tau) with amb_decay) plus the form's (1 - tau)^2 (c1 + c2 tau)."""
    decay = model.effects.get("amb_decay", {}).get("tau")
    catalog = np.exp(-since_failure / decay) if decay else np.zeros_like(since_failure)
    if catalog_only:
        return catalog
    values = coefficients_of(model, form)
    tau = since_failure / RESIDUAL_TIME
    share = (1.0 - tau) ** 2 * (values.get("c1", 0.0) + values.get("c2", 0.0) * tau)
    return catalog + np.where(tau < 1.0, share, 0.0)


def _race_drag(model, form, spin, catalog_only=False):
    """The inner race's drag torque at race spin ``spin`` >= 0 (N m): the catalog's Coulomb
    and viscous drag, plus the form's 0.005 N m (c1 v + c2 v^2), v = spin / 1000 rad/s."""
    regularised = np.tanh(spin / RACE_DRAG_SPIN_SCALE)
    catalog = _rig_value(model, "inner_race_drag_torque") * regularised + _rig_value(model, "inner_race_viscous_drag") \
        * spin
    if catalog_only:
        return catalog
    return catalog + RACE_DRAG_TORQUE_SCALE * regularised * _poly(coefficients_of(model, form), spin / RACE_SPIN_SCALE)


# each form's whole law at its port, by the FMU parameters' prefix it is built in as (``Form.built_in``):
# a form of one bearing, one axis or one AMB draws the law of the port it re-tunes there
LAWS = {
    "friction_load": _friction,
    "friction_slip": _friction,
    "contact_form": _contact,
    "contact_rate": _contact_rate,
    "mount_form": _mount,
    "mount_x_form": _mount,
    "mount_y_form": _mount,
    "residual": _amb_residual,
    "race_drag": _race_drag,
}

FORMS = (
    Form("friction_vs_load", "form_friction_load", "contact friction (both bearings)", "normal load F_n (N)",
         "friction coefficient mu (1)", "mu + c1 (F_n / 100 N) + c2 (F_n / 100 N)^2", "mu constant",
         (Coefficient("c1", 0.02, -0.2, 0.5), Coefficient("c2", 0.01, -0.2, 0.2)), companion="contact_friction",
         built_in="friction_load", scale=physics.LOAD_SCALE),
    Form("friction_vs_slip", "form_friction_slip", "contact friction (both bearings)", "slip speed |s| (m/s)",
         "friction coefficient mu (1)", "mu + c1 (|s| / 10 m/s) + c2 (|s| / 10 m/s)^2", "mu constant",
         (Coefficient("c1", 0.02, -0.2, 0.5), Coefficient("c2", 0.01, -0.2, 0.2)), companion="contact_friction",
         built_in="friction_slip", scale=physics.SLIP_SCALE),
    Form("contact_vs_penetration", "form_contact", "backup-bearing contact (both bearings)", "penetration delta (m)",
         "contact normal force F_n (N, static part)",
         "k_c delta + k_c 1e-5 m (c1 (delta / 1e-5 m) + c2 (delta / 1e-5 m)^2)", "F_n = k_c delta + c_c delta'",
         (Coefficient("c2", 0.3, -1.0, 3.0), Coefficient("c1", 0.3, -0.99, 3.0, spans="contact_stiffness")),
         built_in="contact_form", scale=physics.PENETRATION_SCALE, rig_law=("contact_stiffness",),
         in_series=("contact_stiffness", "mount_stiffness")),
    # one bearing's contact (issue 30: "per bearing"): its linear part first (that bearing's
    # contact stiffer or softer than the other's, which no catalog candidate can be:
    # contact_stiffness is both bearings'), then its stiffening; on that bearing's FMU alone
    *(Form(f"contact_{b}_vs_penetration", None, f"backup-bearing contact (bearing {b})", "penetration delta (m)",
           "contact normal force F_n (N, static part)",
           "k_c delta + k_c 1e-5 m (c1 (delta / 1e-5 m) + c2 (delta / 1e-5 m)^2)", "F_n = k_c delta + c_c delta'",
           (Coefficient("c1", 0.3, -0.99, 3.0), Coefficient("c2", 0.3, -1.0, 3.0)), built_in="contact_form",
           scale=physics.PENETRATION_SCALE, roles=(f"bearing_{b}",),
           in_series=("contact_stiffness", "mount_stiffness"))
      for b in "AB"),
    # the contact's damping in the penetration's rate (issue 30: "normal force vs penetration
    # delta (and its rate)"): a damping growing with the impact speed first (c2, a quadratic
    # damper, which no catalog candidate can be), then the damping re-tuned (c1, which spans
    # contact_damping and replaces it, as the penetration form's c1 does contact_stiffness).
    # Both bearings only.  Limits only (as the race drag): on this rig's drops the plain
    # contact explains a record made with the law (c2 = 1 and 3 on 0.15 s drops: 0.87 and
    # 1.25 floor units) and a fit from zero stopped short of the truth with an interval
    # excluding it, so the tier reports its limit by a scan (forms.scan_limits, ~10
    # simulations) rather than screen it (~45-80) for a law it cannot claim (docs/forms.md,
    # "Which ports").  Its in_series: the contact's own damping and the springs that set an
    # impact's restitution with it (the contact's, the mount's in series)
    Form("contact_vs_rate", None, "backup-bearing contact damping (both bearings)", "penetration rate |delta'| (m/s)",
         "contact normal force's rate part F_d (N)",
         "c_c delta' + c_c 0.1 m/s (c1 w + c2 w |w|), w = delta' / 0.1 m/s", "F_d = c_c delta'",
         (Coefficient("c2", 0.3, -0.5, 3.0), Coefficient("c1", 0.3, -0.9, 3.0, spans="contact_damping")),
         built_in="contact_rate", scale=RATE_SCALE, limits_only=True,
         in_series=("contact_damping", "contact_stiffness", "mount_stiffness")),
    Form("mount_vs_displacement", "form_mount", "mount (both bearings, each axis)", "mount displacement u (m)",
         "mount force (N, static part)", "k_mt u + 250 N c3 (u / 5e-6 m)^3", "F = k_mt u + c_mt u'",
         (Coefficient("c3", 0.05, -0.2, 2.0),), built_in="mount_form", scale=physics.MOUNT_SCALE,
         rig_law=("mount_stiffness",), in_series=("mount_stiffness", "contact_stiffness")),
    # one bearing's mount (issue 30: "per bearing"): its linear part first (a mount softer or
    # stiffer than the other's, which no catalog candidate can be: mount_stiffness is both
    # bearings'), then its stiffening; the built-in parameters on that bearing's FMU alone
    *(Form(f"mount_{b}_vs_displacement", None, f"mount (bearing {b}, each axis)", "mount displacement u (m)",
           "mount force (N, static part)", "k_mt (1 + c1) u + 250 N c3 (u / 5e-6 m)^3", "F = k_mt u + c_mt u'",
           (Coefficient("c1", 0.2, -0.9, 3.0), Coefficient("c3", 0.05, -0.2, 2.0)), built_in="mount_form",
           scale=physics.MOUNT_SCALE, roles=(f"bearing_{b}",), in_series=("mount_stiffness", "contact_stiffness"))
      for b in "AB"),
    # one axis's mount at both bearings (issue 30: "per axis"): a mount stiffer or softer, or
    # stiffening, vertically than horizontally (a pedestal, a bracket), which no catalog
    # candidate can be (mount_stiffness is both axes'); the built-in parameters along that axis
    *(Form(f"mount_{axis}_vs_displacement", None, f"mount (both bearings, {axis} axis only)",
           f"mount displacement u_{axis} (m)", f"mount force along {axis} (N, static part)",
           "k_mt (1 + c1) u + 250 N c3 (u / 5e-6 m)^3", "F = k_mt u + c_mt u'",
           (Coefficient("c1", 0.2, -0.45, 3.0), Coefficient("c3", 0.05, -0.2, 2.0)), built_in=f"mount_{axis}_form",
           scale=physics.MOUNT_SCALE, in_series=("mount_stiffness", "contact_stiffness"))
      for axis in "xy"),
    # the AMBs' residual: both alike, or one AMB's alone (a coil or amplifier of one plane
    # that fails later or holds more: its lift tilts the falling rotor, which the probes of
    # the two planes tell from both AMBs' share); the built-in parameters on those AMBs' FMUs
    *(Form(name, None, f"AMB after failure ({where})", "time since failure t - t_fail (s)",
           "share of the AMB's own force left (1)", "(1 - tau)^2 (c1 + c2 tau), tau = (t - t_fail) / 0.02 s < 1",
           "0 (exp(-(t - t_fail) / tau) with amb_decay)",
           (Coefficient("c1", 0.1, -1.0, 1.5), Coefficient("c2", 0.1, -3.0, 3.0)), built_in="residual",
           scale=RESIDUAL_TIME, roles=roles, replaces=("amb_decay",))
      for name, where, roles in (("amb_residual_vs_time", "both AMBs", AMB_ROLES),
                                 ("amb_A_residual_vs_time", "AMB A", ("amb_A",)),
                                 ("amb_B_residual_vs_time", "AMB B", ("amb_B",)))),
    Form("race_drag_vs_spin", None, "inner-race drag (both bearings)", "race spin w_b (rad/s)",
         "inner-race drag torque (N m)", "T_d tanh(w_b / 0.1 rad/s) + b_ir w_b + 0.005 N m (c1 v + c2 v^2), "
         "v = |w_b| / 1000 rad/s", "T_d tanh(w_b / 0.1 rad/s) + b_ir w_b",
         (Coefficient("c1", 0.5, -0.5, 10.0), Coefficient("c2", 0.5, -5.0, 10.0)), built_in="race_drag",
         scale=RACE_SPIN_SCALE, limits_only=True),
)
# The forms the tier tries.  The race drag only for its detection limit, by a scan
# (``limits_only``, forms.scan_limits): under Coulomb friction the journal feels mu F_n
# whatever the race spins at, so while it slips (most of a drop) the drag changes only the
# race's spin, which is not measured; on a co-simulated full drop made with c1 = 4 the
# error is flat from c1 = 2 to 8 and a local fit stalls with an interval excluding the
# truth (docs/forms.md, "Which ports this rig can resolve").  A user adds it by hand.
ALL_FORMS = FORMS
FORM_BY_NAME = {f.name: f for f in ALL_FORMS}


def form_of_effect(name: str) -> tuple[Form, int] | None:
    """(form, order) of one of the forms' effect names, or None."""
    base, _, order = name.rpartition("_")
    form = FORM_BY_NAME.get(base)
    return (form, int(order)) if form is not None and order.isdigit() else None


@contextlib.contextmanager
def registered(forms=FORMS):
    """The forms' effects in the catalog while the tier runs, removed afterwards (so a
    later catalog diagnosis in the same process does not see them)."""
    added = []
    try:
        for form in forms:
            for order in form.orders:
                effect = form.effect(order)
                if effect.name not in CATALOG:
                    register_effect(effect)
                    added.append(effect.name)
        yield
    finally:
        for name in added:
            CATALOG.pop(name, None)
