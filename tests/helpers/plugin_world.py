"""A test's own physics plugin world: a journal physics term (its source, ``physics``) and
the effect that sets it at both backup bearings, written beside each other in a folder
(what a user's ``--plugin`` files are)."""
from __future__ import annotations

import textwrap
from pathlib import Path

PLUGIN = '''
from pathlib import Path
from rotordrop.effects import Effect, EffectParameter, register_effect

def ports(values):
    return {{r: {{f"{name}.{{key}}": values[key] for key in {keys!r}}} for r in ("bearing_A", "bearing_B")}}

register_effect(Effect("{name}", "{description}", ({parameters},), ports,
                       physics=(Path(__file__).with_name("own_physics.py"),)))
'''


def write_plugin_world(folder: Path, name: str, description: str, physics: str, parameters: list) -> Path:
    """``own_physics.py`` (``physics``, a module defining PHYSICS_TERMS with the term
    ``name``) and ``own_plugin.py`` registering the effect ``name`` whose ``parameters``
    (``EffectParameter`` argument tuples: name, unit, low, high, off, typical) set the
    term's parameters of the same names at both bearings; returns the plugin's path."""
    (folder / "own_physics.py").write_text(textwrap.dedent(physics))
    listed = ", ".join(f"EffectParameter{tuple(p)!r}" for p in parameters)
    source = PLUGIN.format(name=name, description=description, parameters=listed,
                           keys=tuple(p[0] for p in parameters))
    plugin = folder / "own_plugin.py"
    plugin.write_text(source)
    return plugin
