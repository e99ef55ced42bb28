"""Checks of a system against its FMUs' model descriptions, every problem at once, before a run."""

from __future__ import annotations

import math
from pathlib import Path

from fmpy import read_model_description

from cosim.master.fmu_slave import variable_unit
from cosim.master.system import System


def load_model_descriptions(system: System) -> tuple[dict, list[str]]:
    """fmpy model descriptions of every component, and the problems reading them."""
    descriptions, problems = {}, []
    for name, component in system.components.items():
        if not Path(component.source).is_file():
            problems.append(f"component {name!r}: FMU not found: {component.source}")
            continue
        try:
            descriptions[name] = read_model_description(str(component.source))
        except Exception as err:  # noqa: BLE001 - fmpy raises plain Exceptions for bad archives and XML
            problems.append(f"component {name!r}: cannot read {component.source}: {err}")
    return descriptions, problems


def check_system(system: System, model_descriptions: dict, settable: set[str] = frozenset()) -> list[str]:
    """Every problem of ``system`` against its FMUs, at once.

    ``model_descriptions`` maps component name to fmpy's ModelDescription (missing for an FMU
    that could not be read). ``settable`` holds "component.variable" names set explicitly
    (overrides), which count as connected inputs.
    """
    problems = []
    variables = {}
    for name, component in system.components.items():
        md = model_descriptions.get(name)
        if md is None:
            continue
        if md.coSimulation is None:
            problems.append(f"component {name!r}: {component.source.name} is not a co-simulation FMU")
        by_name = {v.name: v for v in md.modelVariables}
        variables[name] = by_name
        for c in component.connectors.values():
            v = by_name.get(c.name)
            if v is None:
                problems.append(f"component {name!r}: connector {c.name!r} is not a variable of "
                                f"{component.source.name}")
                continue
            if c.kind != v.causality and c.kind != "inout":
                problems.append(f"component {name!r}: connector {c.name!r} has kind {c.kind!r} but the FMU "
                                f"declares causality {v.causality!r}")
            if c.type != v.type:
                problems.append(f"component {name!r}: connector {c.name!r} is {c.type} but the FMU variable "
                                f"is {v.type}")
            if c.unit and variable_unit(v) and c.unit != variable_unit(v):
                problems.append(f"component {name!r}: connector {c.name!r} has unit {c.unit!r}, "
                                f"the FMU {variable_unit(v)!r}")
        for pname, value in component.parameters.items():
            v = by_name.get(pname)
            if v is None:
                problems.append(f"component {name!r}: parameter {pname!r} is not a variable of {component.source.name}")
            elif v.causality not in ("parameter", "input"):
                problems.append(f"component {name!r}: {pname!r} is bound as a parameter but has causality "
                                f"{v.causality!r}")
            elif isinstance(value, float) and not math.isfinite(value):
                problems.append(f"component {name!r}: parameter {pname!r} = {value!r}")
    connected = set()
    for c in system.connections:
        ends = []
        for element, connector in ((c.start_element, c.start_connector), (c.end_element, c.end_connector)):
            if element not in system.components:
                problems.append(f"connection {c}: no component {element!r}")
                ends.append(None)
                continue
            v = variables.get(element, {}).get(connector)
            if element in variables and v is None:
                problems.append(f"connection {c}: {element!r} has no variable {connector!r}")
            ends.append(v)
        start, end = ends
        if start is None or end is None:
            continue
        if start.causality != "output" or end.causality != "input":
            problems.append(f"connection {c}: causality {start.causality} -> {end.causality}, expected output -> input")
        if start.type != end.type:
            problems.append(f"connection {c}: type {start.type} -> {end.type}")
        if variable_unit(start) != variable_unit(end):
            problems.append(f"connection {c}: unit mismatch {variable_unit(start)!r} -> {variable_unit(end)!r}")
        if f"{c.end_element}.{c.end_connector}" in connected:
            problems.append(f"connection {c}: input {c.end_element}.{c.end_connector} is connected twice")
        connected.add(f"{c.end_element}.{c.end_connector}")
    for name, by_name in variables.items():
        bound = set(system.components[name].parameters)
        for v in by_name.values():
            key = f"{name}.{v.name}"
            if v.causality == "input" and key not in connected and v.name not in bound and key not in settable:
                problems.append(f"input {key} is neither connected nor set")
    for link in system.parameter_links:
        start = variables.get(link.start_element, {}).get(link.start_connector)
        end = variables.get(link.end_element, {}).get(link.end_connector)
        if start is None or end is None:
            problems.append(f"parameter link {link}: unknown variable")
        elif start.causality not in ("calculatedParameter", "parameter") or end.causality != "parameter":
            problems.append(f"parameter link {link}: causality {start.causality} -> {end.causality}, "
                            f"expected calculatedParameter -> parameter")
        elif variable_unit(start) != variable_unit(end):
            problems.append(f"parameter link {link}: unit mismatch {variable_unit(start)!r} -> {variable_unit(end)!r}")
    for role, variable in system.signals.items():
        element, _, var = variable.partition(".")
        if var not in variables.get(element, {}) and element in variables:
            problems.append(f"signal {role!r}: no variable {variable!r}")
    return problems
