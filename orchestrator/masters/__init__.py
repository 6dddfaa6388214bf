"""Master algorithms: one small class per method over ``MasterAlgorithm``."""
from .adaptive import AdaptiveMaster
from .base import MasterAlgorithm
from .gauss_seidel import GaussSeidelMaster
from .jacobi import JacobiMaster

MASTERS = {cls.name: cls for cls in (JacobiMaster, GaussSeidelMaster, AdaptiveMaster)}
DEFAULT_MASTER = "adaptive"

__all__ = ["MASTERS", "DEFAULT_MASTER", "MasterAlgorithm", "JacobiMaster", "GaussSeidelMaster", "AdaptiveMaster"]
