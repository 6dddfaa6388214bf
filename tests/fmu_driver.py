"""Drive one FMU alone through fmpy's FMI 2.0 API (the way another tool would)."""
from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


class SingleFmu:
    def __init__(self, path, name="instance", parameters=None, start_time=0.0):
        self.description = read_model_description(str(path))
        self.folder = extract(str(path))
        self.refs = {v.name: v.valueReference for v in self.description.modelVariables}
        self.fmu = FMU2Slave(guid=self.description.guid, unzipDirectory=self.folder,
                             modelIdentifier=self.description.coSimulation.modelIdentifier, instanceName=name)
        self.instantiate()
        self.fmu.setupExperiment(startTime=start_time)
        self.fmu.enterInitializationMode()
        if parameters:
            self.set(parameters)
        self.fmu.exitInitializationMode()
        self.t = start_time

    def instantiate(self):
        """fmi2Instantiate with fmpy's default callbacks (a subclass may pass its own)."""
        self.fmu.instantiate()

    def set(self, values: dict):
        self.fmu.setReal([self.refs[k] for k in values], [float(v) for v in values.values()])

    def get(self, *names):
        values = self.fmu.getReal([self.refs[n] for n in names])
        return values[0] if len(names) == 1 else values

    def step(self, h):
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
        self.t += h

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.folder, ignore_errors=True)


def unpack_fmu(path, folder: Path, platform: str = "linux64", suffix: str = ".so") -> dict:
    """Unzip the FMU at ``path`` into ``folder`` for a C host: {"folder", "binary" (its
    ``platform`` binary), "guid", "refs" (variable name -> value reference)}."""
    with zipfile.ZipFile(path) as fmu:
        fmu.extractall(folder)
    description = read_model_description(str(path))
    identifier = description.coSimulation.modelIdentifier
    return {"folder": folder, "binary": folder / "binaries" / platform / f"{identifier}{suffix}",
            "guid": description.guid, "refs": {v.name: v.valueReference for v in description.modelVariables}}
