"""The coupled system as an SSP file (System Structure and Parameterization 1.0).

``write_ssp`` packs a ``SystemDescription`` into an ``.ssp`` archive::

    SystemStructure.ssd          the SSD: components, connectors, parameter values,
                                 connections, default experiment, annotations
    resources/<kind>.fmu         one FMU per FMU kind, shared by its components

``read_ssp`` reads such an archive (or a plain ``.ssd`` with its FMUs beside it, or an
unpacked SSP folder) back into an equal ``SystemDescription``: same components,
bit-identical parameter values (written with ``repr``), same connections, times and
annotations.  Anything it cannot represent faithfully (nested systems, connection
transformations, parameter mappings...) is refused rather than dropped.

``write_osp_system_structure`` writes libcosim's native ``OspSystemStructure.xml``.

Every problem with a file is an ``SspError``: one line naming the file and what is wrong.
Only the standard library's ``xml.etree`` and ``zipfile`` are used, plus fmpy to read
the FMUs' model descriptions.  See docs/ssp.md.
"""
from .interface import FmuInterface, Variable, fmu_interface, ports_of_system
from .osp import write_osp_system_structure
from .read import read_ssp
from .values import (ANNOTATION_TYPE, FMU_MIME, NS_OSP_ANNOTATIONS, NS_OSP_STRUCTURE, NS_ROTORDROP, NS_SSC, NS_SSD,
                     NS_SSV, PARAMETER_SET_MIME, SSD_NAME, SspError)
from .write import ssd_document, write_ssd, write_ssp

__all__ = ["ANNOTATION_TYPE", "FMU_MIME", "NS_OSP_ANNOTATIONS", "NS_OSP_STRUCTURE", "NS_ROTORDROP", "NS_SSC", "NS_SSD",
           "NS_SSV", "PARAMETER_SET_MIME", "SSD_NAME", "FmuInterface", "SspError", "Variable", "fmu_interface",
           "ports_of_system", "read_ssp", "ssd_document", "write_osp_system_structure", "write_ssd", "write_ssp"]
