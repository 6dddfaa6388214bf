"""The coupled system as plain data: components (FMU instances with parameter values)
and connections between their ports.  This is what an SSP file holds
(``orchestrator.ssp``) and what a master algorithm runs (``orchestrator.coupling``).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .errors import InputError


class SystemError_(InputError):
    """A system description is inconsistent (unknown component, dangling connection...)."""


@dataclass
class Component:
    name: str                       # instance name, e.g. "bearing_A"
    fmu: str                        # FMU kind / file stem: "rotor", "backup_bearing", "amb"
    parameters: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class Connection:
    source: str                     # component name
    source_port: str                # output variable of the source FMU
    target: str
    target_port: str                # input variable of the target FMU

    def __str__(self):
        return f"{self.source}.{self.source_port} -> {self.target}.{self.target_port}"


@dataclass
class SystemDescription:
    name: str
    components: list[Component]
    connections: list[Connection]
    fmu_paths: dict[str, Path]      # FMU kind -> FMU file
    start_time: float = 0.0
    stop_time: float = 0.45
    annotations: dict = field(default_factory=dict)   # non-FMU data (measurement model...)

    def component(self, name: str) -> Component:
        for c in self.components:
            if c.name == name:
                return c
        raise SystemError_(f"system {self.name}: unknown component {name!r}")

    def validate(self, ports_of=None):
        """Check names and connections.  ``ports_of(kind)`` (optional) returns the FMU's
        {variable name: causality} so ports are checked against the FMU itself."""
        names = [c.name for c in self.components]
        if len(set(names)) != len(names):
            raise SystemError_(f"system {self.name}: duplicate component names in {names}")
        for c in self.components:
            if c.fmu not in self.fmu_paths:
                raise SystemError_(f"system {self.name}: component {c.name} uses FMU {c.fmu!r}, which the system does not provide")
            if not Path(self.fmu_paths[c.fmu]).is_file():
                raise SystemError_(f"system {self.name}: FMU file {self.fmu_paths[c.fmu]} of component {c.name} is missing")
        targets = set()
        for conn in self.connections:
            for end in (conn.source, conn.target):
                if end not in names:
                    raise SystemError_(f"system {self.name}: connection {conn} names unknown component {end!r}")
            if (conn.target, conn.target_port) in targets:
                raise SystemError_(f"system {self.name}: input {conn.target}.{conn.target_port} is connected twice")
            targets.add((conn.target, conn.target_port))
        if ports_of is None:
            return
        for conn in self.connections:
            source_ports = ports_of(self.component(conn.source).fmu)
            target_ports = ports_of(self.component(conn.target).fmu)
            if source_ports.get(conn.source_port) != "output":
                raise SystemError_(f"system {self.name}: connection {conn}: {conn.source_port!r} is not an output of {conn.source}")
            if target_ports.get(conn.target_port) != "input":
                raise SystemError_(f"system {self.name}: connection {conn}: {conn.target_port!r} is not an input of {conn.target}")
        for c in self.components:
            ports = ports_of(c.fmu)
            for name in c.parameters:
                if ports.get(name) != "parameter":
                    raise SystemError_(f"system {self.name}: component {c.name} has no parameter {name!r}")
