"""Which face hosts an FMU: FMI 2.0 (orchestrator/fmi.py) or FMI 3.0 (orchestrator/fmi3.py),
by the version its model description declares."""
from __future__ import annotations

from .fmi import FmuArchive, FmuArchiveError, FmuInstance, InstanceFace
from .fmi3 import Fmi3Instance


def open_instance(archive: FmuArchive, instance_name: str) -> InstanceFace:
    """An instance of the archive's FMU through the face of its FMI version (2.0 or 3.0)."""
    version = archive.description.fmiVersion
    if version.startswith("3."):
        return Fmi3Instance(archive, instance_name)
    if version.startswith("2."):
        return FmuInstance(archive, instance_name)
    raise FmuArchiveError(f"{archive.path}: FMI {version} is not hosted (FMI 2.0 and 3.0 are)")
