"""Checks of a system against its FMUs' model descriptions, every problem at once, before a run.

Each check covers one concern and returns ``Problem`` records; ``check_system`` composes them and
``check_run`` adds what a run needs (experiment, overrides, start values). A problem's ``kind``
says what is wrong, so that a caller (the CLI) adds its advice by kind, not by message text.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from fmpy import read_model_description

from cosim.master.fmu_slave import variable_unit
from cosim.master.system import BASE_UNITS, System, UnitDefinition

#: Range of an FMI 2.0 Integer (fmi2Integer is a C int, 32 bits).
INTEGER_RANGE = (-2 ** 31, 2 ** 31 - 1)


@dataclass(frozen=True)
class Problem:
    """One problem found before a run: ``kind`` is one of KINDS, ``message`` says what and where."""

    kind: str
    message: str

    def __str__(self) -> str:
        return self.message


#: The kinds of problem, and what each covers.
KINDS = {
    "ssd": "the system file itself (XML, attributes, values, annotations)",
    "fmu": "an FMU that is missing, unreadable or not for co-simulation",
    "unknown-component": "a name that is no component of the system",
    "unknown-variable": "a name that is no variable of its component's FMU",
    "causality": "a connector, connection or link end of the wrong causality",
    "type-mismatch": "a value or connection end of another type than the FMU variable",
    "unit-mismatch": "units that differ in dimension, or in scale (connections are not scaled)",
    "parameter": "a bound parameter value the FMU cannot take (not finite, out of range, no unit conversion)",
    "connection": "a connection that cannot be made (an input connected twice, a String connection)",
    "link": "a parameter link that cannot be made",
    "signal": "a signal of the paper's map that names no variable",
    "experiment": "the stop time or communication step of the run",
    "override": "a value set for the run (``overrides``, the CLI's --set)",
    "stale": "an FMU or system file older than the sources it is built from",
}


def load_model_descriptions(system: System) -> tuple[dict, list[Problem]]:
    """fmpy model descriptions of every component, and the problems reading them."""
    descriptions, problems = {}, []
    for name, component in system.components.items():
        if not Path(component.source).is_file():
            problems.append(Problem("fmu", f"component {name!r}: FMU not found: {component.source}"))
            continue
        try:
            descriptions[name] = read_model_description(str(component.source))
        except Exception as err:  # noqa: BLE001 - fmpy raises plain Exceptions for bad archives and XML
            problems.append(Problem("fmu", f"component {name!r}: cannot read {component.source}: {err}"))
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


def integer_out_of_range(value) -> bool:
    """Whether a whole number ``value`` lies outside the FMI Integer range (it would wrap)."""
    return not INTEGER_RANGE[0] <= value <= INTEGER_RANGE[1]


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
        return value, Problem("unit-mismatch", f"{where}: no definition of unit "
                              f"{unit if given is None else target!r} to convert it")
    if given.exponents != wanted.exponents:
        return value, Problem("unit-mismatch", f"{where}: the FMU variable is in {target!r}, of another dimension")
    return ((given.factor * value + given.offset) - wanted.offset) / wanted.factor, None


def _binding_problem(name: str, pname: str, value, v, source: str) -> Problem | None:
    """Why the FMU variable ``v`` (None: no such variable) cannot be bound to ``value``, or None."""
    if v is None:
        return Problem("unknown-variable", f"component {name!r}: parameter {pname!r} is not a variable of {source}")
    if v.causality not in ("parameter", "input"):
        return Problem("causality", f"component {name!r}: {pname!r} is bound as a parameter but has causality "
                                    f"{v.causality!r}")
    if (isinstance(value, bool) and v.type != "Boolean") or not isinstance(value, _VALUE_TYPES[v.type]):
        return Problem("type-mismatch", f"component {name!r}: parameter {pname!r} is bound to the "
                                        f"{type(value).__name__} {value!r}, but the FMU variable is {v.type}")
    if isinstance(value, float) and not math.isfinite(value):
        return Problem("parameter", f"component {name!r}: parameter {pname!r} = {value!r}")
    if v.type in ("Integer", "Enumeration") and integer_out_of_range(value):
        return Problem("parameter", f"component {name!r}: parameter {pname!r} = {value} is outside the FMI "
                                    f"Integer range {INTEGER_RANGE[0]}..{INTEGER_RANGE[1]}")
    return None


def bound_values(system: System, descriptions: Mapping) -> tuple[dict[str, dict], list[Problem]]:
    """Component -> parameter -> bound value, in the FMU variable's unit (as bound for a component
    whose FMU could not be read), and the problems of the bindings (each value converted once)."""
    values, problems = {}, []
    for name, component in system.components.items():
        md = descriptions.get(name)
        values[name] = dict(component.parameters)
        if md is None:
            continue
        by_name = {v.name: v for v in md.modelVariables}
        for pname, value in component.parameters.items():
            problem = _binding_problem(name, pname, value, by_name.get(pname), component.source.name)
            if problem is None:
                values[name][pname], problem = bound_value(system, name, pname, md)
            if problem:
                problems.append(problem)
    return values, problems


def component_problems(system: System, descriptions: Mapping) -> list[Problem]:
    """FMUs that are not for co-simulation, and connectors that disagree with the FMU variable."""
    problems = []
    for name, component in system.components.items():
        md = descriptions.get(name)
        if md is None:
            continue
        if md.coSimulation is None:
            problems.append(Problem("fmu", f"component {name!r}: {component.source.name} is not a co-simulation FMU"))
        by_name = {v.name: v for v in md.modelVariables}
        for c in component.connectors.values():
            v = by_name.get(c.name)
            where = f"component {name!r}: connector {c.name!r}"
            if v is None:
                problems.append(Problem("unknown-variable", f"{where} is not a variable of {component.source.name}"))
                continue
            if c.kind != v.causality and c.kind != "inout":
                problems.append(Problem("causality", f"{where} has kind {c.kind!r} but the FMU declares causality "
                                                     f"{v.causality!r}"))
            if c.type != v.type:
                problems.append(Problem("type-mismatch", f"{where} is {c.type} but the FMU variable is {v.type}"))
            if c.unit and variable_unit(v) and c.unit != variable_unit(v):
                problems.append(Problem("unit-mismatch", f"{where} has unit {c.unit!r}, the FMU "
                                                         f"{variable_unit(v)!r}"))
    return problems


def _variables(descriptions: Mapping) -> dict[str, dict]:
    """Component -> variable name -> fmpy ScalarVariable."""
    return {name: {v.name: v for v in md.modelVariables} for name, md in descriptions.items()}


def _units_problem(start, end, descriptions: Mapping, start_element: str, end_element: str) -> str | None:
    """``unit_mismatch`` of two FMU variables, each unit defined by its own FMU."""
    start_unit, end_unit = variable_unit(start), variable_unit(end)
    return unit_mismatch(start_unit, unit_definition(descriptions[start_element], start_unit),
                         end_unit, unit_definition(descriptions[end_element], end_unit))


def connection_problems(system: System, descriptions: Mapping, warnings: list[str]) -> list[Problem]:
    """Connections whose ends are unknown or do not fit (causality, type, unit, an input fed twice);
    an end without a unit is a warning."""
    problems, variables, connected = [], _variables(descriptions), set()
    for c in system.connections:
        ends = []
        for element, connector in ((c.start_element, c.start_connector), (c.end_element, c.end_connector)):
            if element not in system.components:
                problems.append(Problem("unknown-component", f"connection {c}: no component {element!r}"))
                ends.append(None)
                continue
            v = variables.get(element, {}).get(connector)
            if element in variables and v is None:
                problems.append(Problem("unknown-variable", f"connection {c}: {element!r} has no variable "
                                                            f"{connector!r}"))
            ends.append(v)
        start, end = ends
        if start is None or end is None:
            continue
        if start.causality != "output" or end.causality != "input":
            problems.append(Problem("causality", f"connection {c}: causality {start.causality} -> {end.causality}, "
                                                 "expected output -> input"))
        if start.type != end.type:
            problems.append(Problem("type-mismatch", f"connection {c}: type {start.type} -> {end.type}"))
        elif start.type == "String":
            problems.append(Problem("connection", f"connection {c}: String connections are not supported "
                                                  "(Real, Integer and Boolean are)"))
        units = variable_unit(start), variable_unit(end)
        if None in units:
            if units != (None, None):
                warnings.append(f"connection {c}: {'start' if units[0] is None else 'end'} has no unit; "
                                f"taken as {units[1] if units[0] is None else units[0]!r}")
        else:
            mismatch = _units_problem(start, end, descriptions, c.start_element, c.end_element)
            if mismatch:
                problems.append(Problem("unit-mismatch", f"connection {c}: {mismatch}"))
        if (c.end_element, c.end_connector) in connected:
            problems.append(Problem("connection", f"connection {c}: input {c.end_element}.{c.end_connector} "
                                                  "is connected twice"))
        connected.add((c.end_element, c.end_connector))
    return problems


def unset_input_warnings(system: System, descriptions: Mapping, settable: set[str]) -> list[str]:
    """Inputs neither connected, bound nor in ``settable``: legal (FMI: they keep their start value)."""
    connected = {f"{c.end_element}.{c.end_connector}" for c in system.connections}
    return [f"input {name}.{v.name} is neither connected nor set: it keeps its start value {v.start}"
            for name, md in descriptions.items() for v in md.modelVariables
            if v.causality == "input" and f"{name}.{v.name}" not in connected | settable
            and v.name not in system.components[name].parameters]


def link_problems(system: System, descriptions: Mapping) -> list[Problem]:
    """Parameter links whose ends are unknown or do not fit (causality, unit)."""
    problems, variables = [], _variables(descriptions)
    for link in system.parameter_links:
        start = variables.get(link.start_element, {}).get(link.start_connector)
        end = variables.get(link.end_element, {}).get(link.end_connector)
        if start is None or end is None:
            problems.append(Problem("link", f"parameter link {link}: unknown variable"))
        elif start.causality not in ("calculatedParameter", "parameter") or end.causality != "parameter":
            problems.append(Problem("causality", f"parameter link {link}: causality {start.causality} -> "
                                                 f"{end.causality}, expected calculatedParameter -> parameter"))
        elif variable_unit(start) and variable_unit(end):
            mismatch = _units_problem(start, end, descriptions, link.start_element, link.end_element)
            if mismatch:
                problems.append(Problem("unit-mismatch", f"parameter link {link}: {mismatch}"))
    return problems


def signal_problems(system: System, descriptions: Mapping) -> list[Problem]:
    """Signals of the paper's map that name no variable of a readable FMU."""
    variables = _variables(descriptions)
    return [Problem("signal", f"signal {role!r}: no variable {variable!r}")
            for role, variable in system.signals.items()
            if variable.partition(".")[0] in variables
            and variable.partition(".")[2] not in variables[variable.partition(".")[0]]]


def check_system(system: System, model_descriptions: Mapping, settable: set[str] = frozenset(),
                 warnings: list[str] | None = None,
                 binding_problems: list[Problem] | None = None) -> list[Problem]:
    """Every problem of ``system`` against its FMUs, at once.

    ``model_descriptions`` maps component name to fmpy's ModelDescription (missing for an FMU
    that could not be read). ``settable`` holds "component.variable" names set explicitly
    (overrides), which count as connected inputs. What is legal but worth saying (an input that
    keeps its start value, a connection end without a unit) is appended to ``warnings``.
    ``binding_problems``: those of ``bound_values``, if the caller has them already.
    """
    warnings = [] if warnings is None else warnings
    if binding_problems is None:
        binding_problems = bound_values(system, model_descriptions)[1]
    problems = [*system.problems, *component_problems(system, model_descriptions), *binding_problems,
                *connection_problems(system, model_descriptions, warnings),
                *link_problems(system, model_descriptions), *signal_problems(system, model_descriptions)]
    warnings += unset_input_warnings(system, model_descriptions, set(settable))
    return problems


def experiment_problems(system: System, stop_time: float | None, step_size: float | None) -> list[Problem]:
    """A stop time [s] that is not finite and after the start time, a step [s] that is not finite and > 0."""
    problems = []
    if stop_time is None or not math.isfinite(stop_time) or not stop_time > system.start_time:
        problems.append(Problem("experiment", f"stop time {stop_time!r} s: give a finite stop time after the start "
                                f"time {system.start_time:g} s (stop_time, or the system's ssd:DefaultExperiment "
                                "stopTime)"))
    if step_size is None or not math.isfinite(step_size) or not step_size > 0:
        problems.append(Problem("experiment", f"step size {step_size!r} s: give a finite communication step > 0 "
                                "(step_size, or the system's ssd:DefaultExperiment annotation "
                                "osp:FixedStepAlgorithm baseStepSize)"))
    return problems


def override_problem(system: System, descriptions: Mapping, key: str, value) -> Problem | None:
    """Why "component.variable" ``key`` cannot be overridden with ``value``, or None if it can:
    only parameters (tunable or fixed) and inputs that no connection feeds can be set before a
    run, with a value of their type (a whole float in the FMI Integer range counts as an Integer)."""
    def refused(why: str) -> Problem:
        return Problem("override", f"override {key!r}: {why}")

    component, _, variable = key.partition(".")
    if component not in system.components:
        return refused(f"no component {component!r}")
    if component not in descriptions:
        return None                          # its FMU could not be read: reported on its own
    v = next((v for v in descriptions[component].modelVariables if v.name == variable), None)
    if v is None:
        return refused(f"component {component!r} has no variable {variable!r}")
    if v.causality not in ("parameter", "input") or v.variability == "constant":
        return refused(f"{variable!r} is a {v.variability} {v.causality}; only parameters and unconnected inputs "
                       "can be set")
    feeding = [c for c in system.connections if (c.end_element, c.end_connector) == (component, variable)]
    if feeding:
        return refused(f"{variable!r} is connected from {feeding[0].start_element}.{feeding[0].start_connector}")
    linked = [c for c in system.parameter_links if (c.end_element, c.end_connector) == (component, variable)]
    if linked:
        return refused(f"{variable!r} takes its value from the parameter link {linked[0]}")
    numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
    whole = numeric and math.isfinite(value) and float(value).is_integer()
    fits = {"Real": numeric and math.isfinite(value), "String": isinstance(value, str), "Integer": whole,
            "Enumeration": whole, "Boolean": isinstance(value, bool) or value in (0, 1)}.get(v.type, False)
    if not fits:
        return refused(f"{variable!r} is a {v.type}, not {value!r}")
    if v.type in ("Integer", "Enumeration") and integer_out_of_range(value):
        return refused(f"{variable!r} is an FMI Integer ({INTEGER_RANGE[0]}..{INTEGER_RANGE[1]}), not {value:g}")
    return None


def check_run(system: System, descriptions: Mapping, stop_time: float | None, step_size: float | None,
              overrides: Mapping[str, object], warnings: list[str]) -> tuple[dict[str, dict], list[Problem]]:
    """The start values of a run (component -> variable -> value: the bound parameters in their FMU
    units, then ``overrides``) and every problem of it: the experiment, the overrides and
    ``check_system``. Warnings are appended to ``warnings``."""
    start_values, binding_problems = bound_values(system, descriptions)
    problems = experiment_problems(system, stop_time, step_size)
    for key, value in overrides.items():
        problem = override_problem(system, descriptions, key, value)
        if problem:
            problems.append(problem)
        else:
            component, _, variable = key.partition(".")
            start_values[component][variable] = value
    problems += check_system(system, descriptions, set(overrides), warnings, binding_problems)
    return start_values, problems


def replaced_by_links(start_values: Mapping[str, Mapping], linked: Mapping[tuple[str, str], float]) -> list[str]:
    """Warnings for the bound values a parameter link replaced with another value at initialization
    (``linked``: (component, parameter) -> the value copied). A bound link target is legal: masters
    that do not read our annotation use it; it differs when the link's source parameters change."""
    return [f"{component}.{parameter} is bound to {start_values[component][parameter]!r}, but its parameter link "
            f"set it to {value!r} at initialization (the link's value was used)"
            for (component, parameter), value in linked.items()
            if parameter in start_values.get(component, {})
            and not math.isclose(start_values[component][parameter], value, rel_tol=1e-12, abs_tol=0.0)]
