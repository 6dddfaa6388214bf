"""Master algorithms: one small class per method over ``MasterAlgorithm``, registered by
name in ``MASTERS``.  A user's master is one more class::

    from orchestrator.masters import GaussSeidelMaster, register_master

    @register_master
    class ShortStepMaster(GaussSeidelMaster):
        name = "short-gauss-seidel"
"""
from ..errors import InputError
from .adaptive import AdaptiveMaster
from .base import MasterAlgorithm
from .gauss_seidel import GaussSeidelMaster
from .jacobi import JacobiMaster

MASTERS: dict[str, type[MasterAlgorithm]] = {cls.name: cls for cls in (JacobiMaster, GaussSeidelMaster, AdaptiveMaster)}
DEFAULT_MASTER = "adaptive"


class UnknownMaster(InputError):
    """A master algorithm asked for by a name that is not registered."""


def register_master(cls: type[MasterAlgorithm]) -> type[MasterAlgorithm]:
    """Register a master class under its ``name`` (usable as a class decorator)."""
    if not (isinstance(cls, type) and issubclass(cls, MasterAlgorithm)) or cls.name == MasterAlgorithm.name:
        raise TypeError(f"{cls!r}: a master is a MasterAlgorithm subclass with its own name")
    if MASTERS.get(cls.name, cls) is not cls:
        raise InputError(f"a master named {cls.name!r} is already registered")
    MASTERS[cls.name] = cls
    return cls


def master_class(name: str) -> type[MasterAlgorithm]:
    """The registered master called ``name``; `UnknownMaster` (bad input) otherwise."""
    try:
        return MASTERS[name]
    except KeyError:
        raise UnknownMaster(f"unknown master {name!r}; choose from {', '.join(sorted(MASTERS))}") from None


__all__ = ["MASTERS", "DEFAULT_MASTER", "MasterAlgorithm", "JacobiMaster", "GaussSeidelMaster", "AdaptiveMaster",
           "UnknownMaster", "master_class", "register_master"]
