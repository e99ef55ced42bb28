"""Run a system of FMUs: fixed-step Jacobi, Gauss-Seidel, or an iterative strongly coupled step.

Lifecycle (fixed order): check the system against the FMUs -> instantiate all -> start values ->
enter initialization -> exit initialization of all but the targets of parameter links -> copy
linked parameters (calculatedParameter -> parameter) -> exit initialization of the targets ->
propagate initial outputs (one round per component, in execution order) -> steps -> terminate
and free every FMU (on every exit path). Time counts in whole steps,
t_k = t0 + k h. Values read after a step are stamped t_{k+1}; t0 is recorded before the first step.

Algorithms
----------
jacobi        all FMUs step from t_k with the inputs of t_k; then every output is read and every
              input set (libcosim's fixed-step sequence: one step of lag per link).
gauss-seidel  FMUs step one after another in execution order; each first takes the newest outputs
              of the others (t_{k+1} for those already stepped).
iterative     all FMUs step with the mean of each input at t_k and t_{k+1}; the t_{k+1} interface
              values are iterated to a fixed point, rolling the FMUs back with get/set FMU state
              between iterations (trapezoidal coupling).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fmpy import read_model_description

from cosim.master.errors import AlgebraicLoopError, SimulationError, SystemValidationError
from cosim.master.slave import FmuCallError, FmuSlave
from cosim.master.system import System, check_system

ALGORITHMS = ("jacobi", "gauss-seidel", "iterative")


@dataclass
class Result:
    """Recorded outputs: ``t`` [s] and one array per "component.variable" (the FMUs' units)."""

    t: np.ndarray
    values: dict[str, np.ndarray]
    units: dict[str, str] = field(default_factory=dict)
    algorithm: str = ""
    step_size: float = 0.0
    iterations: np.ndarray | None = None   # per step, for the iterative algorithm

    def __getitem__(self, name: str) -> np.ndarray:
        return self.values[name]

    def to_csv(self, path: str | Path) -> Path:
        """Write ``t`` and every recorded variable, units in the header."""
        names = list(self.values)
        header = ",".join(["t [s]"] + [f"{n} [{self.units.get(n, '')}]" for n in names])
        np.savetxt(path, np.column_stack([self.t] + [self.values[n] for n in names]),
                   delimiter=",", header=header, comments="")
        return Path(path)


def _unit(variable):
    return variable.unit or getattr(getattr(variable, "declaredType", None), "unit", None) or ""


def load_model_descriptions(system: System) -> tuple[dict, list[str]]:
    """fmpy model descriptions of every component, and the problems reading them."""
    descriptions, problems = {}, []
    for name, component in system.components.items():
        if not Path(component.source).is_file():
            problems.append(f"component {name!r}: FMU not found: {component.source}")
            continue
        try:
            descriptions[name] = read_model_description(str(component.source))
        except Exception as err:  # fmpy raises plain Exceptions for bad archives and XML
            problems.append(f"component {name!r}: cannot read {component.source}: {err}")
    return descriptions, problems


def execution_order(system: System, descriptions: dict) -> list[str]:
    """Components ordered so that each one's direct feed-through inputs come from earlier ones.

    Raises AlgebraicLoopError naming the variables of a feed-through cycle.
    """
    feeds = {}   # (component, input) -> outputs of that component that depend on it directly
    for name, md in descriptions.items():
        inputs = [v.name for v in md.modelVariables if v.causality == "input"]
        for output in md.outputs:
            deps = (inputs if output.dependencies is None
                    else [d.name for d in output.dependencies if d.causality == "input"])
            for dep in deps:
                feeds.setdefault((name, dep), []).append(output.variable.name)
    graph = {}   # variable-level: (component, output) -> [(component, output)]
    for c in system.connections:
        for out in feeds.get((c.end_element, c.end_connector), []):
            graph.setdefault((c.start_element, c.start_connector), []).append((c.end_element, out))
    _raise_on_cycle(graph)
    before = {name: set() for name in system.components}
    for c in system.connections:
        if feeds.get((c.end_element, c.end_connector)) and c.start_element != c.end_element:
            before[c.end_element].add(c.start_element)
    order, placed = [], set()
    while len(order) < len(before):
        ready = [n for n in before if n not in placed and before[n] <= placed]
        if not ready:   # component-level cycle without a variable-level one: keep SSD order
            ready = [next(n for n in before if n not in placed)]
        order.append(ready[0])
        placed.add(ready[0])
    return order


def _raise_on_cycle(graph: dict) -> None:
    state, stack = {}, []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for nxt in graph.get(node, []):
            if state.get(nxt) == "open":
                cycle = stack[stack.index(nxt):] + [nxt]
                raise AlgebraicLoopError(["algebraic loop: " + " -> ".join(f"{c}.{v}" for c, v in cycle)])
            if nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = "done"

    for node in list(graph):
        if node not in state:
            visit(node)


class _Coupled:
    """The instantiated FMUs and their compiled connections."""

    def __init__(self, system: System, descriptions: dict, order: list[str]):
        self.system, self.order = system, order
        self.slaves = {name: FmuSlave(name, system.components[name].source, descriptions[name])
                       for name in order}
        self.outputs = {name: [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
                        for name, md in descriptions.items()}
        self.inputs = {name: [] for name in order}          # connected Real inputs
        self.sources = {name: [] for name in order}         # (source component, index in its outputs)
        for c in system.connections:
            self.inputs[c.end_element].append(c.end_connector)
            self.sources[c.end_element].append((c.start_element, self.outputs[c.start_element].index(c.start_connector)))
        self.latest = {}
        self.current_inputs = {}
        self.increments = {}     # input change over the last step (iterative algorithm)

    def open(self, start_time, stop_time, start_values: dict[str, dict]):
        for name in self.order:
            slave = self.slaves[name]
            slave.instantiate(start_time, stop_time)
            slave.set_start_values(start_values.get(name, {}))
            slave.enter_initialization()
        # sources of parameter links leave initialization first, so that their calculated
        # parameters are final when they are copied into targets still in initialization mode
        sources = {link.start_element for link in self.system.parameter_links}
        targets = {link.end_element for link in self.system.parameter_links}
        if sources & targets:
            raise SystemValidationError([f"parameter links chain through {sorted(sources & targets)}"],
                                        str(self.system.path))
        for name in sorted(self.order, key=lambda n: n not in sources):
            if name not in targets:
                self.slaves[name].exit_initialization()
        for link in self.system.parameter_links:
            (value,) = self.slaves[link.start_element].get_real([link.start_connector])
            self.slaves[link.end_element].set_start_values({link.end_connector: value})
        for name in self.order:
            if name in targets:
                self.slaves[name].exit_initialization()
        self.read = {n: self.slaves[n].make_reader(self.outputs[n]) for n in self.order}
        self.write = {n: self.slaves[n].make_writer(self.inputs[n]) for n in self.order}
        self.step = {n: self.slaves[n].make_stepper() for n in self.order}
        self.latest = {n: self.read[n]() for n in self.order}
        for _ in self.order:
            for name in self.order:
                self.set_inputs(name, self.inputs_for(name))
                self.latest[name] = self.read[name]()

    def inputs_for(self, name) -> list[float]:
        latest = self.latest
        return [latest[src][i] for src, i in self.sources[name]]

    def set_inputs(self, name, values) -> None:
        if len(values):
            self.write[name](values)
            self.current_inputs[name] = values

    def close(self):
        errors = []
        for slave in self.slaves.values():
            try:
                slave.close()
            except Exception as err:   # keep freeing the others
                errors.append(f"{slave.name}: {err}")
        return errors


def simulate(system: System, algorithm: str = "gauss-seidel", stop_time: float | None = None,
             step_size: float | None = None, overrides: dict[str, float] | None = None,
             tolerance: float = 1e-10, max_iterations: int = 20) -> Result:
    """Run ``system`` and return every FMU output at every communication point.

    ``overrides`` maps "component.variable" to a value (parameters or unconnected inputs).
    Raises SystemValidationError before the run (listing every problem) and SimulationError
    during it; SimulationError.result holds what was recorded up to the failure.
    """
    if algorithm not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {algorithm!r}; choose one of {', '.join(ALGORITHMS)}")
    stop_time = system.stop_time if stop_time is None else stop_time
    step_size = system.step_size if step_size is None else step_size
    problems = []
    if stop_time is None or step_size is None or not step_size > 0:
        problems.append(f"stop time {stop_time!r} and step size {step_size!r} must be given and positive")
    descriptions, read_problems = load_model_descriptions(system)
    problems += read_problems
    start_values = {name: dict(c.parameters) for name, c in system.components.items()}
    for key, value in (overrides or {}).items():
        component, _, variable = key.partition(".")
        if component not in system.components:
            problems.append(f"--set {key}: no component {component!r}")
        elif component in descriptions and variable not in {v.name for v in descriptions[component].modelVariables}:
            problems.append(f"--set {key}: component {component!r} has no variable {variable!r}")
        else:
            start_values[component][variable] = value
    problems += check_system(system, descriptions, settable=set(overrides or {}))
    n_steps = 0
    if not problems:
        n_steps = int(round((stop_time - system.start_time) / step_size))
        if n_steps < 1 or not math.isclose(system.start_time + n_steps * step_size, stop_time, rel_tol=1e-9, abs_tol=1e-12):
            problems.append(f"stop time {stop_time} is not start time + a whole number of steps of {step_size}")
    if problems:
        raise SystemValidationError(problems, str(system.path))
    order = execution_order(system, descriptions)
    coupled = _Coupled(system, descriptions, order)
    if algorithm == "iterative":
        no_state = [n for n in order if not coupled.slaves[n].can_get_set_state]
        if no_state:
            raise SystemValidationError([f"component {n!r} cannot get/set its FMU state, which the iterative "
                                         f"algorithm needs for rollback" for n in no_state], str(system.path))
    names = [(n, v) for n in order for v in coupled.outputs[n]]
    units = {f"{n}.{v}": _unit(coupled.slaves[n].variables[v]) for n, v in names}
    rows: list[list[float]] = []       # one list per communication point; an array at the end
    iterations = np.zeros(n_steps, dtype=int) if algorithm == "iterative" else None
    t0 = system.start_time

    def result(count):
        table = np.array(rows[:count], dtype=float).reshape(count, len(names))
        return Result(t0 + np.arange(count) * step_size,
                      {f"{n}.{v}": table[:, j] for j, (n, v) in enumerate(names)},
                      units, algorithm, step_size, iterations[:max(count - 1, 0)] if iterations is not None else None)

    def record(row):
        values = [value for n in order for value in coupled.latest[n]]
        if not math.isfinite(sum(values)):          # NaN and inf propagate through the sum
            bad = [j for j, value in enumerate(values) if not math.isfinite(value)]
            if bad:
                n, v = names[bad[0]]
                raise SimulationError(f"output is {values[bad[0]]}", n, v, t0 + row * step_size, result(row))
        rows.append(values)

    step = {"jacobi": _jacobi_step, "gauss-seidel": _gauss_seidel_step, "iterative": _iterative_step}[algorithm]
    try:
        try:
            coupled.open(t0, stop_time, start_values)
        except FmuCallError as err:
            raise SimulationError(f"{err} during initialization", err.instance, None, t0, None, err.log) from None
        record(0)
        for k in range(n_steps):
            t = t0 + k * step_size
            try:
                count = step(coupled, t, step_size, tolerance, max_iterations)
            except FmuCallError as err:
                raise SimulationError(str(err), err.instance, None, t, result(k + 1), err.log) from None
            except _NotConverged as err:
                raise SimulationError(str(err), err.component, err.variable, t, result(k + 1)) from None
            if iterations is not None:
                iterations[k] = count
            record(k + 1)
    finally:
        coupled.close()
    return result(n_steps + 1)


def _jacobi_step(coupled: _Coupled, t, h, tolerance, max_iterations) -> int:
    for name in coupled.order:
        coupled.step[name](t, h)
    coupled.latest = {n: coupled.read[n]() for n in coupled.order}
    for name in coupled.order:
        coupled.set_inputs(name, coupled.inputs_for(name))
    return 1


def _gauss_seidel_step(coupled: _Coupled, t, h, tolerance, max_iterations) -> int:
    for name in coupled.order:
        coupled.set_inputs(name, coupled.inputs_for(name))
        coupled.step[name](t, h)
        coupled.latest[name] = coupled.read[name]()
    return 1


class _NotConverged(Exception):
    def __init__(self, message, component, variable):
        super().__init__(message)
        self.component, self.variable = component, variable


def _iterative_step(coupled: _Coupled, t, h, tolerance, max_iterations) -> int:
    order, slaves = coupled.order, coupled.slaves
    start = {n: np.asarray(coupled.current_inputs.get(n, ()), dtype=float) for n in order}
    end = {n: start[n] + coupled.increments.get(n, 0.0) for n in order}   # linear extrapolation
    states = {n: slaves[n].get_state() for n in order}
    try:
        for iteration in range(1, max_iterations + 1):
            if iteration > 1:
                for n in order:
                    slaves[n].set_state(states[n])
            for n in order:
                coupled.set_inputs(n, (0.5 * (start[n] + end[n])).tolist())
                coupled.step[n](t, h)
            coupled.latest = {n: coupled.read[n]() for n in order}
            for n in order:                      # t_{k+1} values through direct feed-through, in order
                coupled.set_inputs(n, coupled.inputs_for(n))
                coupled.latest[n] = coupled.read[n]()
            new_end = {n: np.array(coupled.inputs_for(n)) for n in order}
            for n in order:
                coupled.set_inputs(n, new_end[n].tolist())
            scaled = {n: np.abs(new_end[n] - end[n]) / (tolerance * (1.0 + np.abs(new_end[n])))
                      for n in order if len(new_end[n])}
            end = new_end
            if not scaled or not all(np.isfinite(v).all() for v in scaled.values()):
                return iteration                 # nothing to iterate, or a NaN for record() to name
            worst = max(scaled, key=lambda n: scaled[n].max())
            if scaled[worst].max() <= 1.0:
                coupled.increments = {n: end[n] - start[n] for n in order}
                return iteration
        variable = coupled.inputs[worst][int(np.argmax(scaled[worst]))]
        raise _NotConverged(f"no fixed point within {max_iterations} iterations", worst, variable)
    finally:
        for n in order:
            slaves[n].free_state(states[n])
