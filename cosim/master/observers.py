"""Observers of a run: told of the start and of every accepted communication step by the time
loop (``cosim.master.execution.run``); they record and report, and never step a slave.

``Recording`` keeps every output at every communication point and makes the ``Result``;
``Progress`` passes the simulated time to a callback. Your own observer has the same two methods.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np

from cosim.master.algorithms import Algorithm, Step
from cosim.master.coupling import Coupling
from cosim.master.result import Result


class Observer(Protocol):
    """What the time loop tells an observer; the coupling's ``latest`` holds the newest outputs."""

    def started(self, t: float, coupling: Coupling) -> None:
        """After initialization, at the start time t [s]."""

    def stepped(self, step: Step, coupling: Coupling) -> None:
        """After an accepted step, which ended at ``step.end`` [s]."""


class Recording:
    """The outputs of every slave at each communication point, what each step took (the
    ``Step`` fields the algorithm names in ``recorded``), and the ``warnings`` of the run so far."""

    def __init__(self, coupling: Coupling, algorithm: Algorithm, warnings: list[str] = ()):
        self.coupling, self.algorithm, self.warnings = coupling, algorithm, list(warnings)
        self.names = [(n, v) for n in coupling.order for v in coupling.outputs[n]]
        self.units = {f"{n}.{v}": coupling.slaves[n].units[v] for n, v in self.names}
        self.times: list[float] = []
        self.rows: list[list[float]] = []       # one list per communication point
        self.per_step: dict[str, list[int]] = {field: [] for field in algorithm.recorded}

    def started(self, t: float, coupling: Coupling) -> None:
        self._record(t)

    def stepped(self, step: Step, coupling: Coupling) -> None:
        for field, values in self.per_step.items():
            values.append(getattr(step, field))
        self._record(step.end)

    def _record(self, t: float) -> None:
        self.times.append(t)
        self.rows.append([value for n in self.coupling.order for value in self.coupling.latest[n]])

    def result(self) -> Result:
        """Everything recorded so far."""
        table = np.array(self.rows, dtype=float).reshape(len(self.rows), len(self.names))
        steps = max(len(table) - 1, 0)
        per_step = {field: np.array(values[:steps], dtype=int) for field, values in self.per_step.items()}
        return Result(np.array(self.times, dtype=float),
                      {f"{n}.{v}": table[:, j] for j, (n, v) in enumerate(self.names)}, self.units,
                      self.algorithm.name, self.algorithm.step_size, **per_step, warnings=list(self.warnings))


class Progress:
    """Calls ``report(t)`` with the time [s] reached after every accepted step."""

    def __init__(self, report: Callable[[float], None]):
        self.report = report

    def started(self, t: float, coupling: Coupling) -> None:
        pass

    def stepped(self, step: Step, coupling: Coupling) -> None:
        self.report(step.end)
