"""Running in time: ``run`` steps a ``Coupling`` of any slaves and records every output;
``simulate`` checks a ``System`` of FMUs, builds their ``FmuSlave``s and runs them.

The fixed-step algorithms count time in whole steps, t_k = t0 + k h [s]; the stop time must be a
whole number of steps after t0. The adaptive algorithm's steps follow its error estimate and end
exactly at the stop time and at every sample instant. t0 is recorded after initialization,
before the first step; the values read after a step are stamped with its end.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import numpy as np

from cosim.master.adaptive import AdaptiveCoupling, StepControl, sample_instants_after
from cosim.master.algorithms import MAX_ITERATIONS, TOLERANCE, NotConverged, step_function
from cosim.master.checks import bound_value, check_system, load_model_descriptions
from cosim.master.coupling import Coupling
from cosim.master.errors import FmuCallError, FmuTerminated, SimulationError, SystemValidationError
from cosim.master.fmu_slave import FmuSlave
from cosim.master.graph import execution_order
from cosim.master.native import ALGORITHMS as NATIVE_ALGORITHMS
from cosim.master.native import CHUNK, NativeLoop, native_loop, unavailable_reason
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


class _Recording:
    """The outputs of every slave at each communication point, and what each step took."""

    def __init__(self, coupling: Coupling, algorithm: str, step_size: float):
        self.coupling, self.algorithm, self.step_size = coupling, algorithm, step_size
        self.names = [(n, v) for n in coupling.order for v in coupling.outputs[n]]
        self.units = {f"{n}.{v}": coupling.slaves[n].units[v] for n, v in self.names}
        self.times: list[float] = []
        self.rows: list[list[float]] = []      # one list per communication point, since the last block
        self.blocks: list[np.ndarray] = []      # the rows before, as arrays (points x outputs)
        self.iterations: list[int] = []         # per step
        self.rejections: list[int] = []         # per accepted step (adaptive)

    def record(self, t: float) -> None:
        """Append the newest outputs as the point ``t`` [s]; SimulationError naming the first
        non-finite output (the result then ends before t)."""
        values = [value for n in self.coupling.order for value in self.coupling.latest[n]]
        if not math.isfinite(sum(values)):          # NaN and inf propagate through the sum
            bad = [j for j, value in enumerate(values) if not math.isfinite(value)]
            if bad:
                n, v = self.names[bad[0]]
                raise SimulationError(f"output is {values[bad[0]]}", n, v, t, self.result())
        self.times.append(t)
        self.rows.append(values)

    def extend(self, times: np.ndarray, block: np.ndarray) -> None:
        """Append the points ``times`` [s] with their rows of outputs ``block`` (points x outputs)."""
        self.blocks.append(self._pending())
        self.blocks.append(block)
        self.times.extend(times.tolist())

    def _pending(self) -> np.ndarray:
        """The rows recorded one by one since the last block, as a block; they are taken out of ``rows``."""
        block = np.array(self.rows, dtype=float).reshape(len(self.rows), len(self.names))
        self.rows = []
        return block

    def result(self) -> Result:
        self.blocks.append(self._pending())
        table = np.concatenate(self.blocks)
        self.blocks = [table]
        count = len(table)
        steps = max(count - 1, 0)
        return Result(np.array(self.times, dtype=float),
                      {f"{n}.{v}": table[:, j] for j, (n, v) in enumerate(self.names)}, self.units,
                      self.algorithm, self.step_size,
                      np.array(self.iterations[:steps], dtype=int) if self.algorithm == "iterative" else None,
                      rejections=np.array(self.rejections[:steps], dtype=int) if self.algorithm == "adaptive" else None)


def run(coupling: Coupling, algorithm: str, start_time: float, stop_time: float, step_size: float,
        start_values: Mapping[str, Mapping] | None = None, tolerance: float = TOLERANCE,
        max_iterations: int = MAX_ITERATIONS, control: StepControl | None = None,
        sample_periods: Mapping[str, float] | None = None,
        progress: Callable[[float], None] | None = None, native: bool = True) -> Result:
    """Open ``coupling``, step it with ``algorithm`` from ``start_time`` to ``stop_time`` [s], record
    every output at every communication point, and close every slave (on every exit path).

    The fixed-step algorithms step ``step_size`` [s]; ``adaptive`` starts with it and then follows
    ``control`` (default ``StepControl()``), meeting every instant k * period of
    ``sample_periods`` (component -> period [s]). ``start_values`` maps component to variable ->
    value, set before initialization. ``progress(t)`` is called after each communication point
    (after each ``CHUNK`` of them in C). With ``native``, Jacobi and Gauss-Seidel steps run in
    C where ``cosim.master.native`` can run them, with the same calls and results.
    Raises ValueError for an unknown algorithm, SystemValidationError before the first step (a
    stop time off the step grid, a slave that cannot get/set its state with the iterative
    algorithm, chained parameter links, bad step control settings) and SimulationError from
    initialization on (a failed slave call, a non-finite output, no fixed point);
    SimulationError.result holds what was recorded up to the failure.
    """
    try:
        step = step_function(algorithm)          # None for adaptive
        order, slaves = coupling.order, coupling.slaves
        control = control or StepControl()
        fixed_step = algorithm != "adaptive" or not all(getattr(s, "can_vary_step", True) for s in slaves.values())
        n_steps = step_count(start_time, stop_time, step_size) if fixed_step else 0
        if algorithm == "adaptive" and control.problems():
            raise SystemValidationError([f"adaptive step control: {p}" for p in control.problems()])
        if not fixed_step and (stop_time - start_time) / control.max_step > MAX_STEPS:
            raise SystemValidationError([f"{stop_time - start_time:.3g} s in steps of at most {control.max_step:g} s: "
                                         f"more than {MAX_STEPS:.0e} steps; use a longer max step or a shorter run"])
        if algorithm == "iterative":
            no_state = [n for n in order if not slaves[n].can_get_set_state]
            if no_state:
                raise SystemValidationError([f"component {n!r} cannot get/set its FMU state, which the iterative "
                                             f"algorithm needs for rollback" for n in no_state])
        recording = _Recording(coupling, algorithm, step_size)
        try:
            coupling.open(start_time, stop_time, start_values or {})
        except FmuCallError as err:
            raise SimulationError(f"{err} during initialization", err.instance, None, start_time, None,
                                  err.log) from None
        recording.record(start_time)
        if algorithm == "adaptive":
            return _run_adaptive(coupling, recording, start_time, stop_time, step_size, n_steps, control,
                                 dict(sample_periods or {}), progress)
        loop = native_loop(coupling) if native and algorithm in NATIVE_ALGORITHMS else None
        if loop:
            return _run_native(loop, recording, start_time, step_size, n_steps, progress)
        for k in range(n_steps):
            t = start_time + k * step_size
            try:
                count = step(coupling, t, step_size, tolerance, max_iterations)
            except FmuTerminated as err:       # a clean stop: the results up to t stand
                return _ended(recording, err.instance)
            except FmuCallError as err:
                raise SimulationError(str(err), err.instance, None, t, recording.result(), err.log) from None
            except NotConverged as err:
                raise SimulationError(str(err), err.component, err.variable, t, recording.result()) from None
            recording.iterations.append(count)
            recording.record(start_time + (k + 1) * step_size)
            if progress:
                progress(recording.times[-1])
    finally:
        coupling.close()
    return recording.result()


def _run_native(loop: NativeLoop, recording: _Recording, t0: float, h: float, n_steps: int,
                progress: Callable[[float], None] | None) -> Result:
    """The Jacobi or Gauss-Seidel time loop in C, ``CHUNK`` steps of h [s] a call; a failure
    ends it as the Python loop's would, with what was recorded before."""
    coupling, gauss_seidel = loop.coupling, recording.algorithm == "gauss-seidel"
    done = 0
    while done < n_steps:
        rows, failure = loop.run(gauss_seidel, t0, h, done, min(CHUNK, n_steps - done))
        recording.extend(t0 + np.arange(done + 1, done + 1 + len(rows)) * h, rows)
        done += len(rows)
        if failure is not None and failure.slave is None:
            n, v = recording.names[failure.position]
            raise SimulationError(f"output is {loop.latest[failure.position]}", n, v, t0 + (done + 1) * h,
                                  recording.result())
        if failure is not None:
            name = coupling.order[failure.slave]
            try:
                coupling.slaves[name].fail(failure.function, failure.status)
            except FmuTerminated as err:
                return _ended(recording, err.instance)
            except FmuCallError as err:
                raise SimulationError(str(err), err.instance, None, t0 + done * h, recording.result(),
                                      err.log) from None
        if progress:
            progress(recording.times[-1])
    return recording.result()


def landing(t: float, h: float, event: float, min_step: float) -> float:
    """Where a step of h from t [s] ends: at ``event`` if it would end within ``min_step`` of it
    or beyond it (no sliver of a step before an event), else at t + h."""
    return event if t + h >= event - min_step else t + h


def _ended(recording: _Recording, instance: str) -> Result:
    """The result of a run that ``instance`` ended (fmi2Terminated) before the stop time."""
    ended = recording.result()
    ended.ended_by = instance
    return ended


def _run_adaptive(coupling: Coupling, recording: _Recording, t0: float, stop_time: float, first_step: float,
                  n_fixed: int, control: StepControl, periods: dict[str, float],
                  progress: Callable[[float], None] | None) -> Result:
    """The adaptive algorithm's time loop (``cosim.master.adaptive``): steps of the error
    estimate, each rejected one rolled back and retried; with ``n_fixed`` > 0 (a slave that cannot
    vary its step) n_fixed steps of ``first_step`` [s], none rejected. Slaves that cannot get/set
    their state get no rejections either: each step only sets the next one."""
    slaves = coupling.slaves
    periods = {n: p for n, p in periods.items() if p > 0}
    adaptive = AdaptiveCoupling(coupling, control, set(periods))
    adaptive.start(t0)
    rollback = not n_fixed and all(s.can_get_set_state for s in slaves.values())
    h = first_step if n_fixed else min(max(first_step, control.min_step), control.max_step)
    t, rejected, forced, previous = t0, 0, 0, 1.0
    while (len(recording.times) - 1 < n_fixed) if n_fixed else t < stop_time:
        if n_fixed:
            end = event = t0 + len(recording.times) * first_step
        else:
            event = sample_instants_after(t, periods, stop_time)
            end = landing(t, h, event, control.min_step)
        if len(recording.times) + rejected > MAX_STEPS:
            raise SimulationError(f"more than {MAX_STEPS:.0e} steps", None, None, t, recording.result())
        states = {n: slaves[n].get_state() for n in coupling.order} if rollback else {}
        try:
            error = adaptive.attempt(t, end - t)
            proposal = control.next_step(end - t, error, previous, adaptive.order_in_use, grow=not rejected)
            shorter = n_fixed == 0 and landing(t, proposal, event, control.min_step) < end
            retry = error > 1.0 and rollback and shorter
            if retry:
                for n in coupling.order:
                    slaves[n].set_state(states[n])
                adaptive.reject()
        except FmuTerminated as err:
            return _ended(recording, err.instance)
        except FmuCallError as err:
            raise SimulationError(str(err), err.instance, None, t, recording.result(), err.log) from None
        finally:
            coupling.free_states(states)
        if retry:
            rejected += 1
            h = proposal
            continue
        forced += error > 1.0
        previous = error
        adaptive.accept(end)
        if not n_fixed:
            h = max(proposal, h) if end - t < h else proposal   # landing on an event keeps the step
        t = end
        recording.rejections.append(rejected)
        rejected = 0
        recording.record(t)
        if progress:
            progress(t)
    result = recording.result()
    if n_fixed:
        fixed = [n for n, s in slaves.items() if not getattr(s, "can_vary_step", True)]
        result.warnings.append(f"{', '.join(fixed)} cannot vary the communication step: the adaptive algorithm "
                               f"stepped at a fixed {first_step:g} s, no step rejected")
    elif not rollback:
        no_state = [n for n, s in slaves.items() if not s.can_get_set_state]
        result.warnings.append(f"{', '.join(no_state)} cannot get/set its state: the adaptive algorithm "
                               "rejected no step (each error estimate only set the next step)")
    if forced:
        result.warnings.append(f"{forced} step(s) accepted with an error estimate above 1"
                               + (f" at the smallest step {control.min_step:g} s" if rollback else ""))
    return result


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


def simulate(system: System, algorithm: str = "adaptive", stop_time: float | None = None,
             step_size: float | None = None, overrides: dict[str, float] | None = None,
             tolerance: float = TOLERANCE, max_iterations: int = MAX_ITERATIONS,
             control: StepControl | None = None, progress: Callable[[float], None] | None = None,
             native: bool = True) -> Result:
    """Run ``system`` and return every FMU output at every communication point.

    ``stop_time`` and ``step_size`` [s] (the fixed step; adaptive: the first step) default to the
    system's. ``overrides`` maps "component.variable" to a value (parameters or unconnected
    inputs). ``control`` sets the adaptive algorithm; the sample periods it meets are the
    parameters the system names (``System.sample_periods``). ``native``: as for ``run``. Raises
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
    periods = sample_periods(system, descriptions, start_values, problems)
    if not problems and algorithm != "adaptive":
        try:
            step_count(system.start_time, stop_time, step_size)
        except SystemValidationError as err:
            problems += err.problems
    if algorithm == "adaptive":
        problems += [f"adaptive step control: {p}" for p in (control or StepControl()).problems()]
    if problems:
        raise SystemValidationError(problems, str(system.path))
    no_c_loop = unavailable_reason() if native and algorithm in NATIVE_ALGORITHMS else None
    if no_c_loop:
        warnings.append(f"the {algorithm} time loop ran in Python, not in C: {no_c_loop}")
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
                     system.start_time, stop_time, step_size, start_values, tolerance, max_iterations,
                     control, periods, progress, native)
    except SystemValidationError as err:         # the run's own checks, named after the system file
        raise SystemValidationError(err.problems, str(system.path)) from None
    except SimulationError as err:
        if err.result is not None:
            err.result.warnings = warnings + err.result.warnings
        raise
    result.warnings = warnings + result.warnings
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
