"""Running in time: ``run`` is the one time loop, for every algorithm and any slaves; ``simulate``
checks a ``System`` of FMUs, builds their ``FmuSlave``s and runs them.

The loop opens the coupling (initialization), asks the algorithm (``cosim.master.algorithms``)
for one accepted step after another until it is finished, tells the observers
(``cosim.master.observers``: the recording, progress) after each, and handles every failure in
one place: a failed slave call, a step the algorithm cannot make, a non-finite output and an FMU
ending the simulation. t0 is recorded after initialization, before the first step; the values
read after a step are stamped with its end.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping

from cosim.master.adaptive import Adaptive, StepControl
from cosim.master.algorithms import (
    MAX_ITERATIONS,
    TOLERANCE,
    Algorithm,
    GaussSeidel,
    Iterative,
    Jacobi,
    StepFailure,
    step_count,
)
from cosim.master.checks import Problem, check_run, load_model_descriptions, replaced_by_links
from cosim.master.coupling import Coupling
from cosim.master.errors import FmuCallError, FmuTerminated, SimulationError, SystemValidationError
from cosim.master.fmu_slave import FmuSlave
from cosim.master.graph import execution_order
from cosim.master.observers import Observer, Progress, Recording
from cosim.master.probe import adopt, measure
from cosim.master.result import Result
from cosim.master.system import System

#: Every algorithm by name, the default first.
ALGORITHMS = ("adaptive", "jacobi", "gauss-seidel", "iterative")


def make_algorithm(name: str, step_size: float, tolerance: float = TOLERANCE, max_iterations: int = MAX_ITERATIONS,
                   control: StepControl | None = None, sample_periods: Mapping[str, float] | None = None) -> Algorithm:
    """The algorithm ``name`` with its settings: ``step_size`` [s] (adaptive: the first step);
    ``tolerance`` and ``max_iterations`` for ``iterative``; ``control`` and ``sample_periods``
    (component -> period [s]) for ``adaptive``. ValueError naming the choices for an unknown one."""
    check_algorithm(name)
    if name == "adaptive":
        return Adaptive(step_size, control, sample_periods)
    if name == "iterative":
        return Iterative(step_size, tolerance, max_iterations)
    return {"jacobi": Jacobi, "gauss-seidel": GaussSeidel}[name](step_size)


def check_algorithm(name: str) -> None:
    """ValueError naming the choices if ``name`` is no algorithm."""
    if name not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {name!r}; choose one of {', '.join(ALGORITHMS)}")


def run(coupling: Coupling, algorithm: str | Algorithm, start_time: float, stop_time: float,
        step_size: float | None = None, start_values: Mapping[str, Mapping] | None = None,
        tolerance: float = TOLERANCE, max_iterations: int = MAX_ITERATIONS, control: StepControl | None = None,
        sample_periods: Mapping[str, float] | None = None, progress: Callable[[float], None] | None = None,
        observers: Iterable[Observer] = (), probe: bool = True) -> Result:
    """Open ``coupling``, step it with ``algorithm`` from ``start_time`` to ``stop_time`` [s], record
    every output at every communication point, and close every slave (on every exit path).

    ``algorithm`` is an ``Algorithm``, or a name built by ``make_algorithm`` with ``step_size``
    [s] and the settings after it. ``start_values`` maps component to variable -> value, set
    before initialization. ``progress(t)`` is called after each communication point; ``observers``
    are told of the start and of every step as well. With ``probe``, the direct feed-through of
    the slaves that declare theirs is measured after initialization (``cosim.master.probe``) and
    used where the declaration misses it (with a warning). Raises ValueError for an unknown algorithm,
    SystemValidationError before the first step (the algorithm's ``problems``, chained parameter
    links) and SimulationError from initialization on (a failed slave call, a non-finite output, a
    step the algorithm cannot make); SimulationError.result holds what was recorded up to the failure.
    """
    if isinstance(algorithm, str):
        algorithm = make_algorithm(algorithm, step_size, tolerance, max_iterations, control, sample_periods)
    try:
        problems = algorithm.problems(coupling, start_time, stop_time)
        if problems:
            raise SystemValidationError(problems)
        try:
            coupling.open(start_time, stop_time, start_values or {})
            probed = adopt(coupling, measure(coupling)) if probe else []
        except FmuCallError as err:
            raise SimulationError(f"{err} during initialization", err.instance, None, start_time, None,
                                  err.log) from None
        recording = Recording(coupling, algorithm, probed)
        watchers = [recording, *observers, *([Progress(progress)] if progress else [])]
        _stop_if_not_finite(coupling.first_non_finite(), start_time, recording)
        algorithm.start(coupling, start_time, stop_time)
        for watcher in watchers:
            watcher.started(start_time, coupling)
        t = start_time
        while not algorithm.finished(t):
            try:
                step = algorithm.step(t)
            except FmuTerminated as err:         # the FMU ended the simulation: the results up to t stand
                ended = recording.result()
                ended.ended_by = err.instance
                ended.warnings += algorithm.warnings()
                return ended
            except FmuCallError as err:
                raise SimulationError(str(err), err.instance, None, t, recording.result(), err.log) from None
            except StepFailure as err:
                raise SimulationError(str(err), err.component, err.variable, t, recording.result()) from None
            _stop_if_not_finite(step.non_finite or coupling.first_non_finite(), step.end, recording)
            t = step.end
            for watcher in watchers:
                watcher.stepped(step, coupling)
    finally:
        coupling.close()
    result = recording.result()
    result.warnings += algorithm.warnings()
    return result


def _stop_if_not_finite(non_finite: tuple[str, str, float] | None, t: float, recording: Recording) -> None:
    """SimulationError naming the output that is not finite at t [s] (the result ends before t)."""
    if non_finite is not None:
        component, variable, value = non_finite
        raise SimulationError(f"output is {value}", component, variable, t, recording.result())


def simulate(system: System, algorithm: str = "adaptive", stop_time: float | None = None,
             step_size: float | None = None, overrides: dict[str, float] | None = None,
             tolerance: float = TOLERANCE, max_iterations: int = MAX_ITERATIONS,
             control: StepControl | None = None, progress: Callable[[float], None] | None = None,
             probe: bool = True) -> Result:
    """Run ``system`` and return every FMU output at every communication point.

    ``stop_time`` and ``step_size`` [s] (the fixed step; adaptive: the first step) default to the
    system's. ``overrides`` maps "component.variable" to a value (parameters or unconnected
    inputs). ``control`` sets the adaptive algorithm; the sample periods it meets are the
    parameters the system names (``System.sample_periods``). ``probe``: measure the FMUs'
    direct feed-through before the first step (``run``). Raises
    SystemValidationError before the run (listing every problem) and SimulationError during it;
    SimulationError.result holds what was recorded up to the failure.
    """
    check_algorithm(algorithm)                   # an unknown algorithm fails before any file is read
    stop_time = system.stop_time if stop_time is None else stop_time
    step_size = system.step_size if step_size is None else step_size
    descriptions, problems = load_model_descriptions(system)
    warnings: list[str] = []
    start_values, run_problems = check_run(system, descriptions, stop_time, step_size, overrides or {}, warnings)
    problems += run_problems
    periods = sample_periods(system, descriptions, start_values, problems)
    if not problems and algorithm != "adaptive":
        try:
            step_count(system.start_time, stop_time, step_size)
        except SystemValidationError as err:
            problems += [Problem("experiment", p) for p in err.problems]
    if algorithm == "adaptive":
        problems += [f"adaptive step control: {p}" for p in (control or StepControl()).problems()]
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
    coupling = Coupling(slaves, system.connections, order, system.parameter_links)
    try:
        result = run(coupling, algorithm, system.start_time, stop_time, step_size, start_values, tolerance,
                     max_iterations, control, periods, progress, probe=probe)
    except SystemValidationError as err:         # the run's own checks, named after the system file
        raise SystemValidationError(err.problems, str(system.path)) from None
    except SimulationError as err:
        if err.result is not None:
            err.result.warnings = warnings + err.result.warnings
        raise
    result.warnings = warnings + replaced_by_links(start_values, coupling.linked) + result.warnings
    return result


def sample_periods(system: System, descriptions: dict, start_values: Mapping[str, Mapping],
                   problems: list[str]) -> dict[str, float]:
    """Component -> sample period [s] > 0, from the parameter ``System.sample_periods`` names for it
    (its bound or overridden value, else the FMU's start value); a missing parameter or a value
    that is not a finite number >= 0 is appended to ``problems``."""
    periods = {}
    for component, parameter in system.sample_periods.items():
        if component not in descriptions:
            if component not in system.components:
                problems.append(f"sample period of {component!r}: no such component")
            continue
        variable = next((v for v in descriptions[component].modelVariables if v.name == parameter), None)
        if variable is None:
            problems.append(f"sample period of {component!r}: it has no parameter {parameter!r}")
            continue
        value = start_values.get(component, {}).get(parameter, variable.start)
        try:
            period = float(value)
        except (TypeError, ValueError):
            period = math.nan
        if not (math.isfinite(period) and period >= 0):
            problems.append(f"sample period of {component!r}: {parameter} = {value!r} is not a finite number >= 0 s")
        elif period > 0:
            periods[component] = period
    return periods
