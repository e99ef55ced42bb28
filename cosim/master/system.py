"""The system a run is built from: components (FMU instances), connectors, connections, parameter
bindings, the default experiment [s], the paper's signal map and parameter links. ``cosim.master.ssp``
reads and writes it as SSP 1.0; ``cosim.master.checks`` checks it against the FMUs.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

# XML namespaces of SSP 1.0, libcosim's OSP annotations and ours, and the annotation types
SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"
TVC = "https://tvc-cosim.example/SSP/Annotations"
NS = {"ssd": SSD, "ssc": SSC, "ssv": SSV, "osp": OSP, "tvc": TVC}
OSP_ANNOTATION = "com.opensimulationplatform"
TVC_ANNOTATION = "org.tvc-cosim"


@dataclass
class Connector:
    """A component connector: ``kind`` is input, output, parameter or calculatedParameter."""

    name: str
    kind: str
    type: str = "Real"
    unit: str | None = None


@dataclass
class Component:
    """One FMU instance of the system."""

    name: str
    source: Path                       # FMU file
    connectors: dict[str, Connector] = field(default_factory=dict)
    parameters: dict[str, float | int | bool | str] = field(default_factory=dict)
    parameter_units: dict[str, str] = field(default_factory=dict)   # unit a bound Real value is given in


#: The SI base units of a unit definition, in the order of ``UnitDefinition.exponents``.
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


@dataclass(frozen=True)
class UnitDefinition:
    """An SSP/FMI unit: SI base-unit exponents (kg, m, s, A, K, mol, cd, rad) and value_SI = factor
    value + offset."""

    exponents: tuple[int, ...]
    factor: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class Connection:
    """start_element.start_connector -> end_element.end_connector."""

    start_element: str
    start_connector: str
    end_element: str
    end_connector: str

    def __str__(self) -> str:
        return f"{self.start_element}.{self.start_connector} -> {self.end_element}.{self.end_connector}"


@dataclass
class System:
    """A system structure; ``path`` is the file it was read from (messages name it)."""

    name: str
    path: Path
    components: dict[str, Component]
    connections: list[Connection]                 # output -> input
    start_time: float = 0.0                       # [s]
    stop_time: float | None = None                # [s]
    step_size: float | None = None                # macro step [s]
    signals: dict[str, str] = field(default_factory=dict)   # role -> "component.variable"
    parameter_links: list[Connection] = field(default_factory=list)   # (calculated) parameter -> parameter
    units: dict[str, UnitDefinition] = field(default_factory=dict)     # the SSD's ssd:Units
    sample_periods: dict[str, str] = field(default_factory=dict)       # component -> its sample-period parameter
    problems: list[str] = field(default_factory=list)                  # found while reading the file
