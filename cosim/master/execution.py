"""Running in time: ``run`` steps a ``Coupling`` of any slaves and records every output;
``simulate`` checks a ``System`` of FMUs, builds their ``FmuSlave``s and runs them.

Time counts in whole steps, t_k = t0 + k h [s]; the stop time must be a whole number of steps
after t0. t0 is recorded after initialization, before the first step; the values read after
step k are stamped t_{k+1}.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from cosim.master.algorithms import MAX_ITERATIONS, TOLERANCE, NotConverged, step_function
from cosim.master.checks import bound_value, check_system, load_model_descriptions
from cosim.master.coupling import Coupling
from cosim.master.errors import FmuCallError, FmuTerminated, SimulationError, SystemValidationError
from cosim.master.fmu_slave import FmuSlave
from cosim.master.graph import execution_order
from cosim.master.result import Result
from cosim.master.system import System

#: Most communication steps in one run (every output is recorded at each: memory grows with them).
MAX_STEPS = 10_000_000


def step_count(start_time: float, stop_time: float, step_size: float) -> int:
    """The whole number n >= 1 of steps with start_time + n step_size = stop_time [s] (to 1e-9
    relative); SystemValidationError if there is none."""
    n_steps = round((stop_time - start_time) / step_size) if step_size > 0 else 0
    if n_steps > MAX_STEPS:
        raise SystemValidationError([f"{n_steps:.3g} steps of {step_size:g} s to {stop_time:g} s: more than "
                                     f"{MAX_STEPS:.0e}; use a longer step or a shorter run"])
    if n_steps < 1 or not math.isclose(start_time + n_steps * step_size, stop_time, rel_tol=1e-9, abs_tol=1e-12):
        raise SystemValidationError([f"stop time {stop_time} is not start time + a whole number of steps "
                                     f"of {step_size}"])
    return n_steps


def run(coupling: Coupling, algorithm: str, start_time: float, stop_time: float, step_size: float,
        start_values: Mapping[str, Mapping] | None = None, tolerance: float = TOLERANCE,
        max_iterations: int = MAX_ITERATIONS) -> Result:
    """Open ``coupling``, step it with ``algorithm`` from ``start_time`` to ``stop_time`` in steps
    of ``step_size`` [s], record every output at every communication point, and close every slave
    (on every exit path).

    ``start_values`` maps component to variable -> value, set before initialization. Raises
    ValueError for an unknown algorithm, SystemValidationError before the first step (a stop time
    off the step grid, a slave that cannot get/set its state with the iterative algorithm, chained
    parameter links) and SimulationError from initialization on (a
    failed slave call, a non-finite output, no fixed point); SimulationError.result holds what was
    recorded up to the failure.
    """
    try:
        step = step_function(algorithm)
        n_steps = step_count(start_time, stop_time, step_size)
        order, slaves = coupling.order, coupling.slaves
        if algorithm == "iterative":
            no_state = [n for n in order if not slaves[n].can_get_set_state]
            if no_state:
                raise SystemValidationError([f"component {n!r} cannot get/set its FMU state, which the iterative "
                                             f"algorithm needs for rollback" for n in no_state])
        names = [(n, v) for n in order for v in coupling.outputs[n]]
        units = {f"{n}.{v}": slaves[n].units[v] for n, v in names}
        rows: list[list[float]] = []       # one list per communication point; an array at the end
        iterations = np.zeros(n_steps, dtype=int) if algorithm == "iterative" else None
        t0 = start_time

        def result(count):
            table = np.array(rows[:count], dtype=float).reshape(count, len(names))
            return Result(t0 + np.arange(count) * step_size,
                          {f"{n}.{v}": table[:, j] for j, (n, v) in enumerate(names)}, units, algorithm, step_size,
                          iterations[:max(count - 1, 0)] if iterations is not None else None)

        def record(row):
            values = [value for n in order for value in coupling.latest[n]]
            if not math.isfinite(sum(values)):          # NaN and inf propagate through the sum
                bad = [j for j, value in enumerate(values) if not math.isfinite(value)]
                if bad:
                    n, v = names[bad[0]]
                    raise SimulationError(f"output is {values[bad[0]]}", n, v, t0 + row * step_size, result(row))
            rows.append(values)

        try:
            coupling.open(t0, stop_time, start_values or {})
        except FmuCallError as err:
            raise SimulationError(f"{err} during initialization", err.instance, None, t0, None, err.log) from None
        record(0)
        for k in range(n_steps):
            t = t0 + k * step_size
            try:
                count = step(coupling, t, step_size, tolerance, max_iterations)
            except FmuTerminated as err:       # a clean stop: the results up to t stand
                ended = result(k + 1)
                ended.ended_by = err.instance
                return ended
            except FmuCallError as err:
                raise SimulationError(str(err), err.instance, None, t, result(k + 1), err.log) from None
            except NotConverged as err:
                raise SimulationError(str(err), err.component, err.variable, t, result(k + 1)) from None
            if iterations is not None:
                iterations[k] = count
            record(k + 1)
    finally:
        coupling.close()
    return result(n_steps + 1)


def override_problem(system: System, descriptions: dict, key: str, value) -> str | None:
    """Why "component.variable" ``key`` cannot be overridden with ``value``, or None if it can:
    only parameters (tunable or fixed) and inputs that no connection feeds can be set before a
    run, with a value of their type (a whole float counts as an Integer)."""
    component, _, variable = key.partition(".")
    if component not in system.components:
        return f"no component {component!r}"
    if component not in descriptions:
        return None                          # its FMU could not be read: reported on its own
    v = next((v for v in descriptions[component].modelVariables if v.name == variable), None)
    if v is None:
        return f"component {component!r} has no variable {variable!r}"
    if v.causality not in ("parameter", "input") or v.variability == "constant":
        return f"{variable!r} is a {v.variability} {v.causality}; only parameters and unconnected inputs can be set"
    feeding = [c for c in system.connections if (c.end_element, c.end_connector) == (component, variable)]
    if feeding:
        return f"{variable!r} is connected from {feeding[0].start_element}.{feeding[0].start_connector}"
    linked = [c for c in system.parameter_links if (c.end_element, c.end_connector) == (component, variable)]
    if linked:
        return f"{variable!r} takes its value from the parameter link {linked[0]}"
    numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
    fits = {"Real": numeric and math.isfinite(value), "String": isinstance(value, str),
            "Integer": numeric and float(value).is_integer(), "Enumeration": numeric and float(value).is_integer(),
            "Boolean": isinstance(value, bool) or value in (0, 1)}.get(v.type, False)
    if not fits:
        return f"{variable!r} is a {v.type}, not {value!r}"
    return None


def simulate(system: System, algorithm: str = "gauss-seidel", stop_time: float | None = None,
             step_size: float | None = None, overrides: dict[str, float] | None = None,
             tolerance: float = TOLERANCE, max_iterations: int = MAX_ITERATIONS) -> Result:
    """Run ``system`` and return every FMU output at every communication point.

    ``stop_time`` and ``step_size`` [s] default to the system's. ``overrides`` maps
    "component.variable" to a value (parameters or unconnected inputs). Raises
    SystemValidationError before the run (listing every problem) and SimulationError during it;
    SimulationError.result holds what was recorded up to the failure.
    """
    step_function(algorithm)                     # an unknown algorithm fails before any file is read
    stop_time = system.stop_time if stop_time is None else stop_time
    step_size = system.step_size if step_size is None else step_size
    problems = []
    if stop_time is None or not math.isfinite(stop_time) or not stop_time > system.start_time:
        problems.append(f"stop time {stop_time!r} s: give a finite stop time after the start time "
                        f"{system.start_time:g} s (stop_time, or the system's ssd:DefaultExperiment stopTime)")
    if step_size is None or not math.isfinite(step_size) or not step_size > 0:
        problems.append(f"step size {step_size!r} s: give a finite communication step > 0 (step_size, or the "
                        "system's ssd:DefaultExperiment annotation osp:FixedStepAlgorithm baseStepSize)")
    descriptions, read_problems = load_model_descriptions(system)
    problems += read_problems
    start_values = {name: {p: bound_value(system, name, p, descriptions[name])[0] if name in descriptions else v
                           for p, v in c.parameters.items()} for name, c in system.components.items()}
    for key, value in (overrides or {}).items():
        problem = override_problem(system, descriptions, key, value)
        if problem:
            problems.append(f"override {key!r}: {problem}")
        else:
            component, _, variable = key.partition(".")
            start_values[component][variable] = value
    warnings: list[str] = []
    problems += check_system(system, descriptions, settable=set(overrides or {}), warnings=warnings)
    if not problems:
        try:
            step_count(system.start_time, stop_time, step_size)
        except SystemValidationError as err:
            problems += err.problems
    if problems:
        raise SystemValidationError(problems, str(system.path))
    order = execution_order(system, descriptions)
    slaves = {}
    for name in order:
        try:
            slaves[name] = FmuSlave(name, system.components[name].source, descriptions[name])
        except Exception as err:   # noqa: BLE001 - fmpy raises plain Exceptions (no binary for this platform...)
            for slave in slaves.values():
                slave.close()
            raise SystemValidationError([f"component {name!r}: cannot load {system.components[name].source}: "
                                         f"{err}"], str(system.path)) from None
    try:
        result = run(Coupling(slaves, system.connections, order, system.parameter_links), algorithm,
                     system.start_time, stop_time, step_size, start_values, tolerance, max_iterations)
    except SystemValidationError as err:         # the run's own checks, named after the system file
        raise SystemValidationError(err.problems, str(system.path)) from None
    except SimulationError as err:
        if err.result is not None:
            err.result.warnings = warnings
        raise
    result.warnings = warnings
    return result
