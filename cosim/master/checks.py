"""Checks of a system against its FMUs' model descriptions, every problem at once, before a run."""

from __future__ import annotations

import math
from pathlib import Path

from fmpy import read_model_description

from cosim.master.fmu_slave import variable_unit
from cosim.master.system import BASE_UNITS, System, UnitDefinition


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


#: Python types a bound value may have, per FMI variable type.
_VALUE_TYPES = {"Real": (float, int), "Integer": (int,), "Enumeration": (int,), "Boolean": (bool,), "String": (str,)}


def unit_definition(md, unit: str | None) -> UnitDefinition | None:
    """The definition of ``unit`` in an fmpy model description's UnitDefinitions, if any."""
    for u in getattr(md, "unitDefinitions", None) or []:
        if u.name == unit and u.baseUnit is not None:
            b = u.baseUnit
            return UnitDefinition(tuple(int(getattr(b, n) or 0) for n in BASE_UNITS),
                                  float(b.factor or 1.0), float(b.offset or 0.0))
    return None


def unit_mismatch(start: str, start_def: UnitDefinition | None, end: str, end_def: UnitDefinition | None) -> str | None:
    """Why a value in unit ``start`` cannot be used as one in unit ``end`` unchanged, or None.

    Units are compared by definition (base-unit exponents, factor, offset), not by name: "Nm" and
    "N.m" with the same definition are one unit. Values are not scaled on connections.
    """
    if start == end:
        return None
    if start_def is None or end_def is None:
        undefined = start if start_def is None else end
        return f"units {start!r} and {end!r} differ and {undefined!r} has no unit definition"
    if start_def.exponents != end_def.exponents:
        return f"unit mismatch {start!r} -> {end!r} (different dimensions)"
    if (start_def.factor, start_def.offset) != (end_def.factor, end_def.offset):
        return (f"units {start!r} -> {end!r} are one dimension with factor {start_def.factor / end_def.factor:g}; "
                "this master does not scale connections: give both ends one unit")
    return None


def bound_value(system: System, component: str, parameter: str, md):
    """The bound value of ``component.parameter`` in the FMU variable's own unit, and the problem
    if it cannot be given in it (a value with a unit is converted by the unit definitions of the
    SSD, its .ssv file or the FMU)."""
    c = system.components[component]
    value, unit = c.parameters[parameter], c.parameter_units.get(parameter)
    v = next((v for v in md.modelVariables if v.name == parameter), None)
    target = variable_unit(v) if v is not None else None
    if unit is None or target is None or unit == target or not isinstance(value, (int, float)):
        return value, None
    given = system.units.get(unit) or unit_definition(md, unit)
    wanted = unit_definition(md, target) or system.units.get(target)
    where = f"component {component!r}: parameter {parameter!r} = {value!r} {unit}"
    if given is None or wanted is None:
        return value, f"{where}: no definition of unit {unit if given is None else target!r} to convert it"
    if given.exponents != wanted.exponents:
        return value, f"{where}: the FMU variable is in {target!r}, of another dimension"
    return ((given.factor * value + given.offset) - wanted.offset) / wanted.factor, None


def check_system(system: System, model_descriptions: dict, settable: set[str] = frozenset(),
                 warnings: list[str] | None = None) -> list[str]:
    """Every problem of ``system`` against its FMUs, at once.

    ``model_descriptions`` maps component name to fmpy's ModelDescription (missing for an FMU
    that could not be read). ``settable`` holds "component.variable" names set explicitly
    (overrides), which count as connected inputs. What is legal but worth saying (an input that
    keeps its start value, a connection end without a unit) is appended to ``warnings``.
    """
    warnings = [] if warnings is None else warnings
    problems = list(system.problems)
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
            elif (isinstance(value, bool) and v.type != "Boolean") or not isinstance(value, _VALUE_TYPES[v.type]):
                problems.append(f"component {name!r}: parameter {pname!r} is bound to the {type(value).__name__} "
                                f"{value!r}, but the FMU variable is {v.type}")
            elif isinstance(value, float) and not math.isfinite(value):
                problems.append(f"component {name!r}: parameter {pname!r} = {value!r}")
            else:
                problems += [p for p in [bound_value(system, name, pname, md)[1]] if p]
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
        elif start.type == "String":
            problems.append(f"connection {c}: String connections are not supported (Real, Integer and Boolean are)")
        units = variable_unit(start), variable_unit(end)
        if None in units:
            if units != (None, None):
                warnings.append(f"connection {c}: {'start' if units[0] is None else 'end'} has no unit; "
                                f"taken as {units[1] if units[0] is None else units[0]!r}")
        else:
            mismatch = unit_mismatch(units[0], unit_definition(model_descriptions[c.start_element], units[0]),
                                     units[1], unit_definition(model_descriptions[c.end_element], units[1]))
            if mismatch:
                problems.append(f"connection {c}: {mismatch}")
        if f"{c.end_element}.{c.end_connector}" in connected:
            problems.append(f"connection {c}: input {c.end_element}.{c.end_connector} is connected twice")
        connected.add(f"{c.end_element}.{c.end_connector}")
    for name, by_name in variables.items():
        bound = set(system.components[name].parameters)
        for v in by_name.values():
            key = f"{name}.{v.name}"
            if v.causality == "input" and key not in connected and v.name not in bound and key not in settable:
                warnings.append(f"input {key} is neither connected nor set: it keeps its start value {v.start}")
    for link in system.parameter_links:
        start = variables.get(link.start_element, {}).get(link.start_connector)
        end = variables.get(link.end_element, {}).get(link.end_connector)
        if start is None or end is None:
            problems.append(f"parameter link {link}: unknown variable")
        elif start.causality not in ("calculatedParameter", "parameter") or end.causality != "parameter":
            problems.append(f"parameter link {link}: causality {start.causality} -> {end.causality}, "
                            f"expected calculatedParameter -> parameter")
        elif variable_unit(start) and variable_unit(end):
            mismatch = unit_mismatch(
                variable_unit(start), unit_definition(model_descriptions[link.start_element], variable_unit(start)),
                variable_unit(end), unit_definition(model_descriptions[link.end_element], variable_unit(end)))
            if mismatch:
                problems.append(f"parameter link {link}: {mismatch}")
    for role, variable in system.signals.items():
        element, _, var = variable.partition(".")
        if var not in variables.get(element, {}) and element in variables:
            problems.append(f"signal {role!r}: no variable {variable!r}")
    return problems
