"""Physics plugins: a user's force law that an FMU's physics class calls (docs/effects.md,
"Adding physics: plugins").

A physics file is a plain Python file that imports nothing but this module, numpy and
the standard library (it is packed into the FMUs' resources, where no ``rotordrop``
exists) and lists its terms in a module-level ``PHYSICS_TERMS``::

    from fmus.physics_terms import PhysicsTerm, TermParameter

    def hertz(state, params):                    # force on the journal, N
        if state.penetration <= 0.0:
            return 0.0, 0.0
        f = params["k_h"] * state.penetration ** 1.5
        return -f * state.nx, -f * state.ny

    PHYSICS_TERMS = [PhysicsTerm("hertz", "journal", (TermParameter("k_h", "N/m1.5", 0.0, "..."),), hertz)]

Where a term acts (``acts_on``), and what ``state`` then holds:

* ``journal``: a force between journal and inner race, ``force`` returns the force on the
  journal (the race gets the opposite), or (fx, fy, torque on the rotor spin) (the race
  spin then gets -bore/journal radius times the torque, as from a friction force);
  ``JournalState`` (journal minus race position and velocity, the unit vector n from race
  to journal, penetration = distance - clearance (negative: a gap) and its rate, the
  spins, clearance and radii, the plain linear normal force k_c delta + c_c delta' and
  the slip velocity the plain friction sees);
* ``race``, ``mount``: a force from ground on the inner race or on the mount;
  ``BodyState`` (position relative to the housing anchor, velocity);
* ``rotor_node``: a force from ground on the rotor node at axial position ``z`` (m, a node
  is added to the FE mesh there when the term is on), ``force`` returns (fx, fy) or
  (fx, fy, torque on the spin); ``BodyState`` of the node plus ``spin``, ``angle``;
* ``spin_torque``: a torque on the rotor spin after t_fail, ``force`` returns the torque
  (N m); ``BodyState`` of nothing (zeros) plus ``spin``, ``angle``.

A term's parameters become FMU parameters ``<term>.<parameter>`` whose start value is
``off``, the value at which the term must exert no force; a term whose parameters are all
off is not evaluated at all, so a model with the term off runs exactly the plain physics.
``force(state, params)`` takes no time: the bearing's integrator is autonomous (a step's
inputs live in its state), so a law must depend on the state and parameters only.
Inside the rotor FMU a node force is evaluated at every RK4 stage with the spin at its
step mean; a torque is evaluated at the step start and held over the step (the spin
changes by ~1e-5 of itself in a millisecond), see fmus/rotor/terms.py.
"""
from __future__ import annotations

import hashlib
import importlib.util
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

RESOURCE_FOLDER = "physics_plugins"   # inside an FMU's resources
KIND_LOCATIONS = {"backup_bearing": ("journal", "race", "mount"),    # FMU kind -> where its terms act
                  "rotor": ("rotor_node", "spin_torque")}
LOCATIONS = tuple(loc for locs in KIND_LOCATIONS.values() for loc in locs)
POSITION_STEP = 1e-9   # m: finite-difference step of a term's Jacobian column (penetrations ~1e-5 m)
VELOCITY_STEP = 1e-6   # m/s


class PhysicsTermError(ValueError):
    """A physics file or term is malformed."""


@dataclass(frozen=True)
class TermParameter:
    name: str
    unit: str          # one of fmus/units.py's units, or a new one there
    off: float         # the value at which the term exerts no force (the FMU's start value)
    description: str = ""


@dataclass(frozen=True)
class PhysicsTerm:
    name: str
    acts_on: str                          # "journal", "race", "mount", "rotor_node", "spin_torque"
    parameters: tuple[TermParameter, ...]
    force: Callable                       # force(state, params) -> (fx, fy), N (see above)
    description: str = ""
    z: float | None = None                # rotor_node: axial position of the node, m

    def __post_init__(self):
        if not self.name.isidentifier():
            raise PhysicsTermError(f"physics term name {self.name!r} must be an identifier")
        if self.acts_on not in LOCATIONS:
            raise PhysicsTermError(f"physics term {self.name}: acts_on {self.acts_on!r} is not one of "
                                   f"{', '.join(LOCATIONS)}")
        if (self.acts_on == "rotor_node") != (self.z is not None):
            raise PhysicsTermError(f"physics term {self.name}: a rotor_node term, and only one, gives z (m)")

    def port(self, parameter: str) -> str:
        """The FMU parameter of one of the term's parameters."""
        return f"{self.name}.{parameter}"


@dataclass(frozen=True)
class RaceGeometry:
    """The bearing's gap as a journal term sees it, m: the radial clearance, the journal's
    radius and the inner race's bore radius (journal radius + clearance); and the plain
    contact's stiffness (N/m) and damping (N s/m), from which a term that corrects the
    friction law reads the plain contact's normal force."""
    clearance: float
    journal_radius: float
    bore_radius: float
    contact_stiffness: float = 0.0
    contact_damping: float = 0.0


class JournalState:
    """The journal relative to the inner race, as a journal term sees it: its position
    (dx, dy, m) and velocity (dvx, dvy, m/s) relative to the race, the rotor's and the
    race's spins (rad/s) and the gap's geometry (a ``RaceGeometry``, whose values it also
    holds as ``clearance``, ``journal_radius``, ``bore_radius``)."""
    __slots__ = ("dx", "dy", "dvx", "dvy", "distance", "nx", "ny", "penetration", "penetration_rate",
                 "spin", "race_spin", "clearance", "journal_radius", "bore_radius", "contact_stiffness",
                 "normal_force", "slip")

    def __init__(self, dx, dy, dvx, dvy, spin, race_spin, geometry: RaceGeometry):
        clearance, journal_radius, bore_radius = geometry.clearance, geometry.journal_radius, geometry.bore_radius
        contact_stiffness, contact_damping = geometry.contact_stiffness, geometry.contact_damping
        self.dx, self.dy, self.dvx, self.dvy = dx, dy, dvx, dvy
        self.distance = math.hypot(dx, dy)
        d = self.distance if self.distance > 0.0 else 1.0
        self.nx, self.ny = dx / d, dy / d                       # unit vector race -> journal
        self.penetration = self.distance - clearance            # m; negative: a gap
        self.penetration_rate = dvx * self.nx + dvy * self.ny   # m/s
        self.spin, self.race_spin = spin, race_spin             # rad/s
        self.clearance, self.journal_radius, self.bore_radius = clearance, journal_radius, bore_radius
        self.contact_stiffness = contact_stiffness                 # k_c, N/m
        # the plain contact's normal force (N, >= 0) and slip (m/s, along t = (-ny, nx)):
        # what the plain friction sees, for a term that corrects the friction law
        normal = contact_stiffness * self.penetration + contact_damping * self.penetration_rate
        self.normal_force = normal if self.penetration > 0.0 and normal > 0.0 else 0.0
        self.slip = -dvx * self.ny + dvy * self.nx + spin * journal_radius - race_spin * bore_radius


class BodyState:
    """The inner race, the mount (relative to the anchor) or a rotor node, as a term sees
    it; ``spin`` and ``angle`` (rad/s, rad) are the rotor's, for rotor terms."""
    __slots__ = ("x", "y", "vx", "vy", "spin", "angle")

    def __init__(self, x, y, vx, vy, spin=0.0, angle=0.0):
        self.x, self.y, self.vx, self.vy, self.spin, self.angle = x, y, vx, vy, spin, angle


@dataclass(frozen=True)
class BoundTerm:
    """A term with its parameter values, as a physics object evaluates it."""
    term: PhysicsTerm
    params: dict

    def force(self, state) -> tuple[float, float]:
        value = self.term.force(state, self.params)
        return float(value[0]), float(value[1])

    def journal_load(self, state) -> tuple[float, float, float]:
        """(fx, fy, torque on the rotor spin) of a journal term (a torque is optional)."""
        value = self.term.force(state, self.params)
        return float(value[0]), float(value[1]), float(value[2]) if len(value) > 2 else 0.0

    def load(self, state) -> tuple[float, float, float]:
        """(fx, fy, torque) of a rotor term: a node force with an optional torque, or a torque."""
        value = self.term.force(state, self.params)
        if self.term.acts_on == "spin_torque":
            return 0.0, 0.0, float(value)
        return float(value[0]), float(value[1]), float(value[2]) if len(value) > 2 else 0.0


def load_term_file(path: str | Path) -> tuple[PhysicsTerm, ...]:
    """The terms of one physics file, loaded from the file itself (no ``sys.path`` entry, a
    module name made from its path and content, so two FMUs never shadow each other's)."""
    path = Path(path)
    source = path.read_bytes()
    name = "rotordrop_physics_" + hashlib.sha256(str(path.resolve()).encode() + source).hexdigest()[:16]
    if name in sys.modules:   # this path with this content is loaded already: its terms serve
        return _terms_of(sys.modules[name], path)
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise PhysicsTermError(f"{path}: not a Python file")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module   # a unique name (path and content): dataclasses and pickling find it
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    try:
        return _terms_of(module, path)
    except PhysicsTermError:
        del sys.modules[name]   # not a physics file: nothing of it stays loaded
        raise


def _terms_of(module, path) -> tuple[PhysicsTerm, ...]:
    terms = tuple(getattr(module, "PHYSICS_TERMS", ()))
    if not terms or not all(isinstance(t, PhysicsTerm) for t in terms):
        raise PhysicsTermError(f"{path}: a physics file lists its PhysicsTerm objects in PHYSICS_TERMS")
    return terms


def load_terms(paths) -> tuple[PhysicsTerm, ...]:
    """The terms of several physics files; two terms of one name are an error."""
    terms, seen = [], set()
    for path in paths:
        for term in load_term_file(path):
            if term.name in seen:
                raise PhysicsTermError(f"{path}: a physics term named {term.name!r} is already loaded")
            seen.add(term.name)
            terms.append(term)
    return tuple(terms)


def packed_terms(resources, kind: str) -> tuple[PhysicsTerm, ...]:
    """The terms packed into an FMU's resources folder that act on FMU ``kind``'s bodies."""
    if not resources:
        return ()
    folder = Path(resources) / RESOURCE_FOLDER
    files = sorted(folder.glob("*.py")) if folder.is_dir() else []
    return terms_of(load_terms(files), kind)


def terms_of(terms, kind: str) -> tuple[PhysicsTerm, ...]:
    """The terms that act on a body of FMU ``kind``."""
    return tuple(t for t in terms if t.acts_on in KIND_LOCATIONS.get(kind, ()))


def term_ports(terms) -> list[tuple[str, TermParameter]]:
    return [(term.port(p.name), p) for term in terms for p in term.parameters]


def bind(terms, values: dict) -> tuple[BoundTerm, ...]:
    """The terms with their values from ``values`` ({"<term>.<parameter>": value}, missing
    ones off), leaving out every term whose parameters are all off."""
    bound = []
    for term in terms:
        params = {p.name: float(values.get(term.port(p.name), p.off)) for p in term.parameters}
        if any(params[p.name] != p.off for p in term.parameters):
            bound.append(BoundTerm(term, params))
    return tuple(bound)


def split_values(values: dict, terms) -> tuple[dict, dict]:
    """(the other parameters, the terms' parameters "<term>.<parameter>") of one
    component's values."""
    ports = {port for port, _ in term_ports(terms)}
    return ({k: v for k, v in values.items() if k not in ports}, {k: v for k, v in values.items() if k in ports})


def total_force(bound, state) -> tuple[float, float]:
    fx = fy = 0.0
    for term in bound:
        tx, ty = term.force(state)
        fx, fy = fx + tx, fy + ty
    return fx, fy


def total_journal_load(bound, state) -> tuple[float, float, float]:
    fx = fy = torque = 0.0
    for term in bound:
        tx, ty, tq = term.journal_load(state)
        fx, fy, torque = fx + tx, fy + ty, torque + tq
    return fx, fy, torque


def force_gradient(function, point) -> list[tuple[float, float]]:
    """Forward-difference columns d(fx, fy)/d(point[i]) of ``function(*point)`` for a
    point (x, y, vx, vy): a term's Jacobian column for the bearing's stiff integrator (a
    W-method, second order with any Jacobian; this one keeps a stiff law stable)."""
    base = function(*point)
    columns = []
    for i, step in enumerate((POSITION_STEP, POSITION_STEP, VELOCITY_STEP, VELOCITY_STEP)):
        moved = list(point)
        moved[i] += step
        fx, fy = function(*moved)
        columns.append(((fx - base[0]) / step, (fy - base[1]) / step))
    return columns
