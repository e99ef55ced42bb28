"""The fixed-step algorithms' step functions: one macro step of every slave of a ``Coupling`` from t over h [s].

Each is called as ``step(coupling, t, h, tolerance, max_iterations)`` and returns its number of
iterations (1 for the fixed-step algorithms). Values read after the step belong to t + h.

jacobi        all slaves step from t_k with the inputs of t_k; then every output is read and every
              input set (libcosim's fixed-step sequence: one step of lag per link).
gauss-seidel  slaves step one after another in execution order; each first takes the newest outputs
              of the others (t_{k+1} for those already stepped).
iterative     all slaves step with the mean of each input at t_k and t_{k+1}; the t_{k+1} interface
              values are iterated to a fixed point, rolling the slaves back with get/set state
              between iterations (trapezoidal coupling, second order). The first guess extrapolates
              the last step's change.
"""

from __future__ import annotations

import numpy as np

from cosim.master.coupling import Coupling

TOLERANCE = 1e-10       # iterative: relative change of every interface value at the fixed point
MAX_ITERATIONS = 20     # iterative: iterations per step before NotConverged


def jacobi_step(coupling: Coupling, t: float, h: float, tolerance: float, max_iterations: int) -> int:
    """All slaves step from t with the inputs of t; then every output is read and every input set."""
    for step in coupling.do_step.values():
        step(t, h)
    coupling.latest = {n: read() for n, read in coupling.read.items()}
    coupling.exchange()
    return 1


def gauss_seidel_step(coupling: Coupling, t: float, h: float, tolerance: float, max_iterations: int) -> int:
    """Slaves step one after another in execution order, each with the newest outputs of the others."""
    for name in coupling.order:
        coupling.set_inputs(name, coupling.inputs_for(name))
        coupling.do_step[name](t, h)
        coupling.latest[name] = coupling.read[name]()
    return 1


class NotConverged(Exception):
    """The iterative step found no fixed point; names the input that moved most at the last iteration.
    The execution loop reports it as a SimulationError."""

    def __init__(self, message: str, component: str, variable: str):
        super().__init__(message)
        self.component, self.variable = component, variable


def iterative_step(coupling: Coupling, t: float, h: float, tolerance: float, max_iterations: int) -> int:
    """All slaves step with the mean of each input at t and t + h; the t + h interface values are
    iterated to a fixed point (each within ``tolerance`` relative), rolling the slaves back between
    iterations. Returns the number of iterations; raises NotConverged after ``max_iterations``."""
    order, slaves = coupling.order, coupling.slaves
    start = {n: np.asarray(coupling.current_inputs.get(n, ()), dtype=float) for n in order}
    end = {n: start[n] + coupling.increments.get(n, 0.0) for n in order}   # linear extrapolation
    states = {n: slaves[n].get_state() for n in order}
    try:
        for iteration in range(1, max_iterations + 1):
            if iteration > 1:
                for n in order:
                    slaves[n].set_state(states[n])
            for n in order:
                coupling.set_inputs(n, (0.5 * (start[n] + end[n])).tolist())
                coupling.do_step[n](t, h)
            coupling.latest = {n: coupling.read[n]() for n in order}
            coupling.refresh(order)              # t_{k+1} values through direct feed-through
            new_end = {n: np.array(coupling.inputs_for(n)) for n in order}
            for n in order:
                coupling.set_inputs(n, new_end[n].tolist())
            scaled = {n: np.abs(new_end[n] - end[n]) / (tolerance * (1.0 + np.abs(new_end[n])))
                      for n in order if len(new_end[n])}
            end = new_end
            if not scaled or not all(np.isfinite(v).all() for v in scaled.values()):
                return iteration                 # nothing to iterate, or a NaN for the recording to name
            worst = max(scaled, key=lambda n: scaled[n].max())
            if scaled[worst].max() <= 1.0:
                coupling.increments = {n: end[n] - start[n] for n in order}
                return iteration
        variable = coupling.inputs[worst][int(np.argmax(scaled[worst]))]
        raise NotConverged(f"no fixed point within {max_iterations} iterations", worst, variable)
    finally:
        coupling.free_states(states)


STEPS = {"jacobi": jacobi_step, "gauss-seidel": gauss_seidel_step, "iterative": iterative_step}
#: Every algorithm, the default first: ``adaptive`` (``cosim.master.adaptive``) has its own time loop.
ALGORITHMS = ("adaptive", *STEPS)


def step_function(algorithm: str):
    """The step function of a fixed-step ``algorithm``, None for ``adaptive``; ValueError naming
    the choices for an unknown one."""
    if algorithm not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {algorithm!r}; choose one of {', '.join(ALGORITHMS)}")
    return STEPS.get(algorithm)
