"""User-defined effects: plugin files a user names on the command line (``--plugin``),
and the effects that must travel to worker processes with each job.

Plugin files (``load_plugin``) are loaded again by every worker of a pool; effects
registered from an importable module travel with each job by reference (their
``fmu_parameters`` must then be a module-level function).
"""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from ..effects import CATALOG, get_effect, register_effect
from ..errors import InputError

_PLUGINS: list[str] = []          # plugin files loaded in this process, in order


class PluginError(InputError):
    """A --plugin file cannot be loaded."""


def load_plugin(path: str | Path) -> None:
    """Execute a user's Python file that registers effects (``register_effect``).  This is
    the only way rotordrop runs user code: the user names the file explicitly."""
    path = Path(path).resolve()
    if str(path) in _PLUGINS:
        return
    if not path.is_file():
        raise PluginError(f"{path}: plugin file not found")
    module_name = f"rotordrop_plugin_{abs(hash(str(path))):x}"
    spec = importlib.util.spec_from_file_location(module_name, path)
    if spec is None or spec.loader is None:
        raise PluginError(f"{path}: not a Python file")
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module   # so its functions pickle by reference
    try:
        spec.loader.exec_module(module)
    except InputError as err:
        raise PluginError(f"{path}: {err}") from None
    except Exception as err:  # noqa: BLE001 - any failure of user code is bad input
        del sys.modules[module_name]
        raise PluginError(f"{path}: the plugin failed: {type(err).__name__}: {err}") from None
    _PLUGINS.append(str(path))


def loaded_plugins() -> tuple[str, ...]:
    return tuple(_PLUGINS)


def foreign_effects(names) -> tuple:
    """The registered Effect objects, among ``names``, that a spawned worker does not know
    by itself (neither built in nor from a plugin file); they are sent with each job."""
    shipped = []
    for name in names:
        effect = get_effect(name)
        module = getattr(effect.fmu_parameters, "__module__", "")
        if module == "rotordrop.effects" or module.startswith("rotordrop_plugin_"):
            continue
        shipped.append(effect)
    return tuple(shipped)


def register_shipped(effects) -> None:
    for effect in effects:
        if effect.name not in CATALOG:
            register_effect(effect)
