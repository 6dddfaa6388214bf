"""What every part of the SSP code shares: the namespaces and names of the format, the
error type, and the spelling of parameter values (bit-exact floats, XML Schema's special
values)."""
from __future__ import annotations

import math
import re

from ..errors import InputError

NS_SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
NS_SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
NS_SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
NS_OSP_ANNOTATIONS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
NS_OSP_STRUCTURE = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"
NS_ROTORDROP = "urn:rotordrop:ssp-annotations:1"

SSD_NAME = "SystemStructure.ssd"
FMU_MIME = "application/x-fmu-sharedlibrary"
PARAMETER_SET_MIME = "application/x-ssp-parameter-set"
ANNOTATION_TYPE = "org.rotordrop.annotations"
OSP_ANNOTATION_TYPE = "com.opensimulationplatform"

CONNECTOR_KINDS = ("input", "output", "parameter", "calculatedParameter")
VALUE_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration", "Binary")
SUPPORTED_PARAMETER_TYPES = ("Real", "Integer", "Boolean")
SAFE_KIND = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")
BASE_UNIT_KEYS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


class SspError(InputError):
    """An SSP / SSD file is broken or holds something this reader cannot represent.
    The message names the file and what is wrong, on one line."""



def format_real(value) -> str:
    f = float(value)
    if math.isnan(f):
        return "NaN"
    if math.isinf(f):
        return "INF" if f > 0 else "-INF"
    return repr(f)          # shortest string that reads back to the same double


def parse_real(text) -> float:
    if text is None:
        raise ValueError("no value")
    return float(text.strip())    # accepts repr output, INF, -INF, NaN


def format_value(value, type_: str) -> str:
    if type_ == "Real":
        return format_real(value)
    if type_ == "Integer":
        if isinstance(value, float) and not value.is_integer():
            raise ValueError(f"{value!r} is not an integer")
        return str(int(value))
    if type_ == "Boolean":
        return "true" if value else "false"
    raise ValueError(f"parameters of type {type_} are not supported")


def parse_value(text, type_: str):
    if text is None:
        raise ValueError("no value attribute")
    if type_ == "Real":
        return parse_real(text)
    if type_ == "Integer":
        return int(text.strip())
    if type_ == "Boolean":
        t = text.strip()
        if t in ("true", "1"):
            return True
        if t in ("false", "0"):
            return False
        raise ValueError(f"{text!r} is not a boolean")
    raise ValueError(f"parameters of type {type_} are not supported")


def one_line(error) -> str:
    """An exception's message on one line (its type's name if it has none)."""
    return " ".join(str(error).split()) or type(error).__name__
