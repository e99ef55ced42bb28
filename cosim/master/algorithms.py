"""The algorithms: each decides the next communication step and how the slaves of a ``Coupling``
are coupled over it; ``cosim.master.execution.run`` is the one time loop that drives them (in
the manner of libcosim's algorithm / observer split).

An algorithm is an ``Algorithm``: ``problems`` before the slaves are opened, ``start`` after
initialization, then ``step(t)`` once per communication point until ``finished(t)``. ``step``
makes one accepted step from t and returns a ``Step`` (its end and what it took); values read
after it belong to its end. A failed slave call raises ``FmuCallError`` out of ``step``, no fixed
point ``NotConverged``; the loop turns both into a ``SimulationError``.

The fixed-step algorithms count time in whole steps, t_k = t0 + k h [s]:

jacobi        all slaves step from t_k with the inputs of t_k; then every output is read and every
              input set (libcosim's fixed-step sequence: one step of lag per link).
gauss-seidel  slaves step one after another in execution order; each first takes the newest outputs
              of the others (t_{k+1} for those already stepped).
iterative     all slaves step with the mean of each input at t_k and t_{k+1}; the t_{k+1} interface
              values are iterated to a fixed point, rolling the slaves back with get/set state
              between iterations (trapezoidal coupling, second order). The first guess extrapolates
              the last step's change.

``adaptive`` (``cosim.master.adaptive.Adaptive``) chooses each step from an error estimate.
Adding an algorithm: a subclass of ``Algorithm`` (or ``FixedStep``, implementing ``couple``), its
name in ``cosim.master.execution.ALGORITHMS``, and a mock-slave test in
``tests/master/test_algorithms.py``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from cosim.master.coupling import Coupling
from cosim.master.errors import SystemValidationError

TOLERANCE = 1e-10       # iterative: relative change of every interface value at the fixed point
MAX_ITERATIONS = 20     # iterative: iterations per step before NotConverged
#: Most communication steps in one run (every output is recorded at each: memory grows with them).
MAX_STEPS = 10_000_000


class Step(NamedTuple):
    """One accepted communication step: its ``end`` [s], the ``iterations`` it took (iterative),
    the ``rejections`` before it (adaptive) and, when an output became non-finite over it, the
    (component, variable, value) of the slave that produced it (``non_finite``; the loop otherwise
    names the first non-finite output in execution order)."""

    end: float
    iterations: int = 1
    rejections: int = 0
    non_finite: tuple[str, str, float] | None = None


class StepFailure(Exception):
    """An algorithm cannot make its step; ``component`` and ``variable`` say where (None if
    nowhere in particular). The execution loop reports it as a SimulationError at the step's start."""

    def __init__(self, message: str, component: str | None = None, variable: str | None = None):
        super().__init__(message)
        self.component, self.variable = component, variable


class NotConverged(StepFailure):
    """The iterative step found no fixed point; names the input that moved most at the last iteration."""


class Algorithm:
    """What the time loop asks of an algorithm. ``name`` is its name in results; ``step_size`` [s]
    the fixed step (adaptive: the first step tried); ``recorded`` names the ``Step`` fields the
    result keeps per step ("iterations", "rejections")."""

    name = ""
    recorded: tuple[str, ...] = ()

    def __init__(self, step_size: float):
        self.step_size = step_size
        self.coupling: Coupling | None = None
        self.non_finite: tuple[str, str, float] | None = None   # of the last step, seen before feed-through

    def problems(self, coupling: Coupling, start_time: float, stop_time: float) -> list[str]:
        """Why the algorithm cannot run ``coupling`` from ``start_time`` to ``stop_time`` [s]
        (checked before any slave is instantiated); empty if it can."""
        return []

    def start(self, coupling: Coupling, start_time: float, stop_time: float) -> None:
        """Take the opened ``coupling`` at ``start_time`` [s] (after initialization)."""
        self.coupling, self.start_time, self.stop_time = coupling, start_time, stop_time

    def finished(self, t: float) -> bool:
        """Whether the run is over at t [s]."""
        raise NotImplementedError

    def step(self, t: float) -> Step:
        """One accepted communication step from t [s]."""
        raise NotImplementedError

    def warnings(self) -> list[str]:
        """What the run did that is legal but worth saying (asked at its end)."""
        return []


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


class FixedStep(Algorithm):
    """A step of ``step_size`` [s] from t_k = t0 + k h to t0 + (k + 1) h; ``couple(t, h)``
    steps the slaves over it and returns its number of iterations."""

    def problems(self, coupling: Coupling, start_time: float, stop_time: float) -> list[str]:
        try:
            self.n_steps = step_count(start_time, stop_time, self.step_size)
        except SystemValidationError as err:
            return err.problems
        return []

    def start(self, coupling: Coupling, start_time: float, stop_time: float) -> None:
        super().start(coupling, start_time, stop_time)
        self.k = 0

    def finished(self, t: float) -> bool:
        return self.k >= self.n_steps

    def step(self, t: float) -> Step:
        h = self.step_size
        iterations = self.couple(self.start_time + self.k * h, h)
        self.k += 1
        return Step(self.start_time + self.k * h, iterations, non_finite=self.non_finite)

    def couple(self, t: float, h: float) -> int:
        raise NotImplementedError


class Jacobi(FixedStep):
    """All slaves step from t with the inputs of t; then every output is read and every input set."""

    name = "jacobi"

    def couple(self, t: float, h: float) -> int:
        coupling = self.coupling
        for step in coupling.do_step.values():
            step(t, h)
        coupling.latest = {n: read() for n, read in coupling.read.items()}
        coupling.exchange()
        return 1


class GaussSeidel(FixedStep):
    """Slaves step one after another in execution order, each with the newest outputs of the others."""

    name = "gauss-seidel"

    def couple(self, t: float, h: float) -> int:
        coupling = self.coupling
        for name in coupling.order:
            coupling.set_inputs(name, coupling.inputs_for(name))
            coupling.do_step[name](t, h)
            coupling.latest[name] = coupling.read[name]()
        return 1


class Iterative(FixedStep):
    """All slaves step with the mean of each input at t and t + h; the t + h interface values are
    iterated to a fixed point (each within ``tolerance`` relative), rolling the slaves back between
    iterations; NotConverged after ``max_iterations``."""

    name = "iterative"
    recorded = ("iterations",)

    def __init__(self, step_size: float, tolerance: float = TOLERANCE, max_iterations: int = MAX_ITERATIONS):
        super().__init__(step_size)
        self.tolerance, self.max_iterations = tolerance, max_iterations

    def problems(self, coupling: Coupling, start_time: float, stop_time: float) -> list[str]:
        no_state = [f"component {n!r} cannot get/set its FMU state, which the iterative algorithm needs for "
                    f"rollback" for n in coupling.order if not coupling.slaves[n].can_get_set_state]
        return super().problems(coupling, start_time, stop_time) + no_state

    def couple(self, t: float, h: float) -> int:
        coupling, tolerance = self.coupling, self.tolerance
        order, slaves = coupling.order, coupling.slaves
        self.non_finite = None
        start = {n: np.asarray(coupling.current_inputs.get(n, ()), dtype=float) for n in order}
        end = {n: start[n] + coupling.increments.get(n, 0.0) for n in order}   # linear extrapolation
        states = {n: slaves[n].get_state() for n in order}
        try:
            for iteration in range(1, self.max_iterations + 1):
                if iteration > 1:
                    for n in order:
                        slaves[n].set_state(states[n])
                for n in order:
                    coupling.set_inputs(n, (0.5 * (start[n] + end[n])).tolist())
                    coupling.do_step[n](t, h)
                coupling.latest = {n: coupling.read[n]() for n in order}
                self.non_finite = coupling.first_non_finite()   # before feed-through spreads it
                coupling.refresh(order)              # t_{k+1} values through direct feed-through
                new_end = {n: np.array(coupling.inputs_for(n)) for n in order}
                for n in order:
                    coupling.set_inputs(n, new_end[n].tolist())
                scaled = {n: np.abs(new_end[n] - end[n]) / (tolerance * (1.0 + np.abs(new_end[n])))
                          for n in order if len(new_end[n])}
                end = new_end
                if not scaled or not all(np.isfinite(v).all() for v in scaled.values()):
                    return iteration                 # nothing to iterate, or a NaN for the loop to name
                worst = max(scaled, key=lambda n: scaled[n].max())
                if scaled[worst].max() <= 1.0:
                    coupling.increments = {n: end[n] - start[n] for n in order}
                    return iteration
            variable = coupling.inputs[worst][int(np.argmax(scaled[worst]))]
            raise NotConverged(f"no fixed point within {self.max_iterations} iterations", worst, variable)
        finally:
            coupling.free_states(states)
