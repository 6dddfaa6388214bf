"""``rotordrop diagnose ... --draft DIR``: the proposed law as a physics plugin the user
adds, calibrates, renames and refines (docs/forms.md, "Add it, calibrate it").

Three files, readable and documented:

* ``<effect>_physics.py``: the physics file (fmus/physics_terms.py's API), the law's
  formula in its docstring, packed into the bearing FMUs (a form no physics term can carry,
  the AMB's residual, the race drag, one bearing's or one axis's law, the contact's damping:
  ``<effect>_law.py``, the law stated and evaluated);
* ``<effect>.py``: the ``--plugin`` file registering the effect ``<effect>`` with the
  form's coefficients as parameters (bounds from the form, typical = the fitted value);
* ``model.toml``: the diagnosed model with the effect on at its fitted coefficients and
  the catalog values fitted with it (``model calibrate --plugin <effect>.py`` refines them);
* ``law.png``: the law with its 95 % band over the visited range, against the catalog's.
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from fmus.amb.model import RESIDUAL_TIME
from fmus.backup_bearing.forms import RACE_DRAG_TORQUE_SCALE, RACE_SPIN_SCALE, RATE_SCALE
from fmus.backup_bearing.model import RACE_DRAG_SPIN_SCALE
from ...errors import InputError
from ...model_file import ModelSpec, write_model
from . import physics
from .catalog import FORM_BY_NAME

PHYSICS_HEADER = '''"""{title}

Drafted by ``rotordrop diagnose --draft`` from record {record} (docs/forms.md).

Port: {port}.  Variable: {variable}.
Law: {law_quantity} = {basis}
(the catalog's: {catalog_law}).  Fitted: {fitted}.
The law is constrained only over the range the drop visited, {variable} {low:.4g} .. {high:.4g};
outside it the record says nothing.  At zero coefficients the term exerts no force.
"""
import math

from fmus.physics_terms import PhysicsTerm, TermParameter
'''

FRICTION_BODY = '''
SCALE = {scale!r}            # {scale_unit}: the variable's scale, x = {variable_expression} / SCALE
FRICTION_SLIP_SCALE = {slip_scale!r}   # m/s: the plain friction's regularisation


def {term}(state, params):
    """The friction coefficient's correction {polynomial} on the plain normal force, along
    the tangent t = (-n_y, n_x), with its torque on the rotor spin (N, N, N m)."""
    if state.normal_force <= 0.0:
        return 0.0, 0.0, 0.0
    x = {variable_expression} / SCALE
    extra_mu = {polynomial}
    friction = -extra_mu * state.normal_force * math.tanh(state.slip / FRICTION_SLIP_SCALE)
    return -friction * state.ny, friction * state.nx, state.journal_radius * friction
'''

CONTACT_BODY = '''
SCALE = {scale!r}            # m: x = delta / SCALE


def {term}(state, params):
    """The normal force's correction k_c SCALE ({polynomial}) along the contact normal (N);
    the contact never pulls."""
    if state.penetration <= 0.0:
        return 0.0, 0.0
    x = state.penetration / SCALE
    extra = max(state.contact_stiffness * SCALE * ({polynomial}), -state.normal_force)
    return -extra * state.nx, -extra * state.ny
'''

MOUNT_BODY = '''
SCALE = {scale!r}            # m: u = displacement / SCALE
FORCE_SCALE = {force_scale!r}      # N


def {term}(state, params):
    """A force from ground on the mount, per axis, -FORCE_SCALE c3 u^3 (N)."""
    return (-FORCE_SCALE * params["c3"] * (state.x / SCALE) ** 3,
            -FORCE_SCALE * params["c3"] * (state.y / SCALE) ** 3)
'''

TERMS_FOOTER = '''

PHYSICS_TERMS = [PhysicsTerm({term!r}, {acts_on!r}, (
{parameters}), {term}, {description!r})]
'''

PLUGIN = '''"""--plugin file: the ``{effect}`` effect, {law_quantity} = {basis} at the {port}
(drafted by ``rotordrop diagnose --draft`` from record {record}).

{how}

    rotordrop model calibrate model.toml RECORD.toml --plugin {plugin_name} --effect {effect} --out calibrated.toml
    rotordrop compare RECORD.toml --model calibrated.toml --plugin {plugin_name} --json compare.json

Rename the effect freely; widen the bounds if a calibration pins a coefficient at one.
"""
from pathlib import Path

from rotordrop.effects import Effect, EffectParameter, register_effect

PHYSICS = Path(__file__).resolve().with_name({physics_name!r})
PARAMETERS = (
{parameters})


def {effect}_parameters(values):
    """The coefficients -> {target} on {roles_text}."""
    return {{role: {{{port_pattern}: v for k, v in values.items()}} for role in {roles!r}}}


register_effect(Effect({effect!r}, {description!r}, PARAMETERS, {effect}_parameters{physics_argument}))
{term_registration}'''

BUILT_IN_HOW = """The law is built into the backup-bearing FMUs (their parameters {prefix}_c1 ...,
fmus/backup_bearing/forms.py), so it runs in the native FMUs at full speed and in other
tools.  To refine the law itself, edit {physics_name} (the same law as a physics term,
packed into the Python bearing FMUs) and use the effect ``{effect}_term`` instead."""
TERM_HOW = """Its physics: {physics_name}, packed into the (Python) bearing FMUs; edit the law there."""
TERM_REGISTRATION = """

def {effect}_term_parameters(values):
    \"\"\"The coefficients -> the physics term's FMU parameters on both bearings.\"\"\"
    return {{role: {{f"{term}.{{k}}": v for k, v in values.items()}} for role in ("bearing_A", "bearing_B")}}


register_effect(Effect({name!r}, {description!r}, PARAMETERS, {effect}_term_parameters,
                       physics=(PHYSICS,)))
"""
AMB_HOW = """The law is built into the AMB FMUs (their parameters residual_c1, residual_c2,
fmus/amb/model.py), so it runs in the native FMUs at full speed and in other tools.  The
AMB FMU takes no physics terms: {law_name} states the law (its formula, the fitted values
and a function evaluating it); another shape of fade needs the AMB's physics class."""
RACE_HOW = """The law is built into the backup-bearing FMUs (their parameters race_drag_c1, race_drag_c2,
fmus/backup_bearing/forms.py), so it runs in the native FMUs at full speed and in other
tools.  No physics term can put a torque on the race spin: {law_name} states the law (its
formula, the fitted values and a function evaluating it); another shape needs the
bearing's physics class."""
ONE_PART_HOW = """The law is built into the backup-bearing FMU of {where} (its parameters {parameters},
fmus/backup_bearing/forms.py), so it runs in the native FMUs at full speed and in other
tools.  {why}, so this law ({port}) is
stated in {law_name} (its formula, the fitted values and a function evaluating it)."""
# why no physics term carries the law: one part's (a bearing's, an axis's), or the contact's damping
ONE_PART_WHY = "A physics term acts on both bearings and both axes alike"
DAMPING_WHY = ("A physics term sees the contact's stiffness k_c but not its damping c_c\n"
               "(fmus/physics_terms.JournalState), which this law scales")
CONTACT_FUNCTION = '''SCALE = {scale!r}             # m: x = penetration / SCALE


def contact_force(penetration, k_c, c1=FITTED.get("c1", 0.0), c2=FITTED.get("c2", 0.0)):
    """The contact's static normal force (N) at ``penetration`` (m) >= 0, the rig's contact
    stiffness ``k_c`` (N/m) re-tuned by c1 and stiffening by c2 (never pulling)."""
    x = penetration / SCALE
    return max(k_c * penetration + k_c * SCALE * (c1 * x + c2 * x * x), 0.0)
'''
CONTACT_RATE_FUNCTION = '''SCALE = {scale!r}             # m/s: w = rate / SCALE


def damping_force(rate, c_c, c1=FITTED.get("c1", 0.0), c2=FITTED.get("c2", 0.0)):
    """The contact normal force's part in the penetration's rate (N) at ``rate`` = delta'
    (m/s, > 0 closing), the rig's contact damping ``c_c`` (N s/m) re-tuned by c1 and growing
    with the impact speed by c2 (odd in the rate: with c1, c2 >= 0 it only dissipates); the
    whole normal force k_c delta + this exerts no force where it is <= 0."""
    w = rate / SCALE
    return c_c * rate + c_c * SCALE * (c1 * w + c2 * w * abs(w))
'''
MOUNT_FUNCTION = '''SCALE = {scale!r}             # m: u = displacement / SCALE
FORCE_SCALE = {force_scale!r}     # N


def mount_force(displacement, k_mt, c1=FITTED.get("c1", 0.0), c3=FITTED.get("c3", 0.0)):
    """The mount's static force along one axis (N) at ``displacement`` (m), the rig's
    stiffness ``k_mt`` (N/m) re-tuned by c1 and stiffening by c3."""
    return k_mt * (1.0 + c1) * displacement + FORCE_SCALE * c3 * (displacement / SCALE) ** 3
'''
LAW_FILE = '''"""{title}

Drafted by ``rotordrop diagnose --draft`` from record {record} (docs/forms.md).

Port: {port}.  Variable: {variable}.
Law: {law_quantity} = {basis}
(the catalog's: {catalog_law}).  Fitted: {fitted}.
The FMUs run it as their own parameters {prefix}_c1 ... ({where}); no physics term
reaches this port, so this file only states and evaluates the law.
Constrained only over {variable} {low:.4g} .. {high:.4g}.
"""
import math

FITTED = {coefficients!r}
{function}'''
AMB_FUNCTION = '''RESIDUAL_TIME = {residual_time!r}    # s: tau = (t - t_fail) / RESIDUAL_TIME


def share(since_failure, c1=FITTED.get("c1", 0.0), c2=FITTED.get("c2", 0.0)):
    """The form's share w of the AMB's own law left since_failure s after it failed (1)."""
    tau = since_failure / RESIDUAL_TIME
    return (1.0 - tau) ** 2 * (c1 + c2 * tau) if 0.0 <= tau < 1.0 else 0.0
'''
RACE_FUNCTION = '''SPIN_SCALE = {spin_scale!r}        # rad/s: v = |w_b| / SPIN_SCALE
TORQUE_SCALE = {torque_scale!r}     # N m
SIGN_SCALE = {sign_scale!r}         # rad/s: the Coulomb drag's regularisation


def extra_drag(spin, c1=FITTED.get("c1", 0.0), c2=FITTED.get("c2", 0.0)):
    """The form's drag torque against the race spin ``spin`` (rad/s), beyond the catalog's (N m)."""
    v = abs(spin) / SPIN_SCALE
    return TORQUE_SCALE * math.tanh(spin / SIGN_SCALE) * (c1 * v + c2 * v * v)
'''



def write_draft(form_report: dict, diagnosed: ModelSpec, record: str, folder: Path) -> list[Path]:
    """Write the draft of ``form_report`` (a Diagnosis's ``form["proposed"]``) into
    ``folder`` (refused when it exists and is not empty: nothing is overwritten)."""
    folder = Path(folder)
    check_draft_folder(folder)
    form = FORM_BY_NAME[form_report["form"]]
    effect = f"drafted_{form.name}"
    coefficients = form_report["coefficients"]
    fitted = ", ".join(f"{k} = {v:.6g}" for k, v in coefficients.items())
    description = f"{form.law_quantity} = {form.basis} at the {form.port} (drafted from {record})"
    if form.term is None:
        return _write_built_in_draft(form_report, form, diagnosed, record, folder)
    physics_text = PHYSICS_HEADER.format(title=f"{effect}: {description}.", record=record, port=form.port,
                                         variable=form.variable, law_quantity=form.law_quantity, basis=form.basis,
                                         catalog_law=form.catalog_law, fitted=fitted,
                                         low=form_report["visited_range"][0], high=form_report["visited_range"][1])
    physics_text += _body(form, effect, coefficients) + TERMS_FOOTER.format(
        term=effect, acts_on="mount" if form.name == "mount_vs_displacement" else "journal",
        parameters="".join(f"    TermParameter({k!r}, '1', 0.0, 'coefficient {k} of the polynomial'),\n"
                           for k in coefficients), description=description)
    bounds = {c.name: c for c in form.coefficients}
    physics_name = f"{effect}_physics.py"
    parameters = "".join(f"    EffectParameter({k!r}, '1', {bounds[k].lower!r}, {bounds[k].upper!r}, 0.0, "
                         f"{_typical(v, bounds[k])!r}),\n" for k, v in coefficients.items())
    if form.built_in:
        how = BUILT_IN_HOW.format(prefix=form.built_in, physics_name=physics_name, effect=effect)
        port_pattern, target, physics_argument = f'f"{form.built_in}_{{k}}"', "the bearing's own parameters", ""
        term_registration = TERM_REGISTRATION.format(name=f"{effect}_term", description=description + ", as a "
                                                     "physics term", effect=effect, term=effect)
    else:
        how, term_registration = TERM_HOW.format(physics_name=physics_name), ""
        port_pattern, target, physics_argument = f'f"{effect}.{{k}}"', "the physics term's FMU parameters", \
            ", physics=(PHYSICS,)"
    plugin_text = PLUGIN.format(effect=effect, law_quantity=form.law_quantity, basis=form.basis, port=form.port,
                                record=record, how=how, plugin_name=f"{effect}.py", physics_name=physics_name,
                                parameters=parameters, target=target, port_pattern=port_pattern, term=effect,
                                description=description, physics_argument=physics_argument,
                                term_registration=term_registration, roles=form.roles, roles_text="both bearings")
    folder.mkdir(parents=True, exist_ok=True)
    written = [folder / f"{effect}_physics.py", folder / f"{effect}.py", folder / "model.toml", folder / "law.png"]
    written[0].write_text(physics_text)
    written[1].write_text(plugin_text)
    write_model(_drafted_model(form_report, diagnosed, effect), written[2])
    draw_law(form_report, written[3])
    return written


def _built_in_only(form) -> dict:
    """What the draft of a form with no physics term says: how it runs, and its law file's code."""
    if form.built_in == "residual":
        where = "both AMBs" if len(form.roles) > 1 else form.roles[0].replace("_", " ").replace("amb", "AMB")
        return {"how": AMB_HOW, "where": "fmus/amb/model.py", "roles_text": where,
                "function": AMB_FUNCTION.format(residual_time=RESIDUAL_TIME)}
    where = " and ".join(role.replace("_", " ") for role in form.roles)
    if form.built_in.startswith("mount_") or form.built_in in ("contact_form", "contact_rate"):
        # one bearing's, one axis's, or the contact's damping (both bearings')
        how = ONE_PART_HOW.format(where=where, parameters=", ".join(f"{form.built_in}_{c.name}"
                                                                    for c in form.coefficients),
                                  why=DAMPING_WHY if form.built_in == "contact_rate" else ONE_PART_WHY,
                                  port=form.port, law_name="{law_name}")
        if form.built_in.startswith("mount_"):
            function = MOUNT_FUNCTION.format(scale=physics.MOUNT_SCALE, force_scale=physics.MOUNT_FORCE_SCALE)
        elif form.built_in == "contact_form":
            function = CONTACT_FUNCTION.format(scale=physics.PENETRATION_SCALE)
        else:
            function = CONTACT_RATE_FUNCTION.format(scale=RATE_SCALE)
        return {"how": how, "where": "fmus/backup_bearing/forms.py", "roles_text": where, "function": function}
    return {"how": RACE_HOW, "where": "fmus/backup_bearing/forms.py", "roles_text": "both bearings",
            "function": RACE_FUNCTION.format(spin_scale=RACE_SPIN_SCALE, torque_scale=RACE_DRAG_TORQUE_SCALE,
                                             sign_scale=RACE_DRAG_SPIN_SCALE)}


def _write_built_in_draft(form_report: dict, form, diagnosed: ModelSpec, record: str, folder: Path) -> list[Path]:
    """The draft of a form no physics term can carry (the AMB's residual, the race drag,
    one bearing's mount or contact, one axis's mount, the contact's damping):
    the law stated in a file of its own, the plugin on the FMUs' own parameters, the model,
    the plot."""
    effect = f"drafted_{form.name}"
    coefficients = form_report["coefficients"]
    fitted = ", ".join(f"{k} = {v:.6g}" for k, v in coefficients.items())
    description = f"{form.law_quantity} = {form.basis} at the {form.port} (drafted from {record})"
    law_name = f"{effect}_law.py"
    kind = _built_in_only(form)
    law_text = LAW_FILE.format(title=f"{effect}: {description}.", record=record, port=form.port,
                               variable=form.variable, law_quantity=form.law_quantity, basis=form.basis,
                               catalog_law=form.catalog_law, fitted=fitted, prefix=form.built_in,
                               where=kind["where"], low=form_report["visited_range"][0],
                               high=form_report["visited_range"][1], coefficients=dict(coefficients),
                               function=kind["function"])
    bounds = {c.name: c for c in form.coefficients}
    parameters = "".join(f"    EffectParameter({k!r}, '1', {bounds[k].lower!r}, {bounds[k].upper!r}, 0.0, "
                         f"{_typical(v, bounds[k])!r}),\n" for k, v in coefficients.items())
    plugin_text = PLUGIN.format(effect=effect, law_quantity=form.law_quantity, basis=form.basis, port=form.port,
                                record=record, how=kind["how"].format(law_name=law_name), plugin_name=f"{effect}.py",
                                physics_name=law_name, parameters=parameters, target="the FMUs' own parameters",
                                port_pattern=f'f"{form.built_in}_{{k}}"', term=effect, description=description,
                                physics_argument="", term_registration="", roles=form.roles,
                                roles_text=kind["roles_text"])
    folder.mkdir(parents=True, exist_ok=True)
    written = [folder / law_name, folder / f"{effect}.py", folder / "model.toml", folder / "law.png"]
    written[0].write_text(law_text)
    written[1].write_text(plugin_text)
    write_model(_drafted_model(form_report, diagnosed, effect), written[2])
    draw_law(form_report, written[3])
    return written


def draw_law(form_report: dict, path: Path) -> None:
    """The proposed law with its 95 % band over the visited range, against the catalog's
    (the report's figure, rotordrop/output/law_section.py)."""
    from ...output.law_section import law_figure, plt   # here: matplotlib, only a draft draws
    figure = law_figure(form_report)
    figure.savefig(path, dpi=110)
    plt.close(figure)


def check_draft_folder(folder: Path) -> None:
    folder = Path(folder)
    if folder.exists() and (not folder.is_dir() or any(folder.iterdir())):
        raise InputError(f"{folder}: --draft folder exists and is not empty (nothing overwritten)")


def _typical(value: float, bound) -> float:
    """The fitted value where a calibration starts, inside the bounds and off zero."""
    value = min(max(float(value), bound.lower), bound.upper)
    return value if value != 0.0 else bound.typical


def _polynomial(coefficients: dict) -> str:
    return " + ".join(f'params["{k}"] * x ** {k[1:]}' if k != "c1" else 'params["c1"] * x' for k in coefficients)


def _body(form, effect, coefficients) -> str:
    polynomial = _polynomial(coefficients)
    if form.name == "friction_vs_load":
        return FRICTION_BODY.format(scale=physics.LOAD_SCALE, scale_unit="N", variable_expression="state.normal_force",
                                    slip_scale=physics.FRICTION_SLIP_SCALE, term=effect, polynomial=polynomial)
    if form.name == "friction_vs_slip":
        return FRICTION_BODY.format(scale=physics.SLIP_SCALE, scale_unit="m/s", variable_expression="abs(state.slip)",
                                    slip_scale=physics.FRICTION_SLIP_SCALE, term=effect, polynomial=polynomial)
    if form.name == "contact_vs_penetration":
        return CONTACT_BODY.format(scale=physics.PENETRATION_SCALE, term=effect, polynomial=polynomial)
    return MOUNT_BODY.format(scale=physics.MOUNT_SCALE, force_scale=physics.MOUNT_FORCE_SCALE, term=effect)


def _drafted_model(form_report: dict, diagnosed: ModelSpec, effect: str) -> ModelSpec:
    """The diagnosed model with the fitted catalog values and the drafted effect on."""
    effects = {k: v for k, v in form_report["model_effects"].items() if k != form_report["effect"]}
    effects[effect] = dict(form_report["coefficients"])
    rig = diagnosed.rig
    if diagnosed.base_dir and (Path(diagnosed.base_dir) / rig).is_file():
        rig = str((Path(diagnosed.base_dir) / rig).resolve())    # the draft's folder is elsewhere
    return replace(diagnosed, name=effect, rig=rig, base_dir=None, effects=effects,
                   parameters=dict(form_report["model_parameters"]), t_fail_offset=0.0)
