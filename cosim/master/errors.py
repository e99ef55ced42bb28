"""Domain exceptions of the co-simulation master."""

from __future__ import annotations


class SystemValidationError(ValueError):
    """The system description is inconsistent; ``problems`` lists every problem found."""

    def __init__(self, problems: list[str], source: str = ""):
        self.problems = list(problems)
        where = f" in {source}" if source else ""
        super().__init__(f"{len(self.problems)} problem(s){where}:\n  - " + "\n  - ".join(self.problems))


class AlgebraicLoopError(SystemValidationError):
    """Direct feed-through forms a cycle; the message names the variables on it."""


class SimulationError(RuntimeError):
    """A run stopped early. ``component``, ``variable`` and ``time`` say where; ``result`` holds
    everything recorded up to that point (a ``cosim.master.simulate.Result``)."""

    def __init__(self, message: str, component: str | None, variable: str | None, time: float,
                 result=None, fmu_log: list[str] | None = None):
        self.component, self.variable, self.time = component, variable, time
        self.result = result
        self.fmu_log = list(fmu_log or [])
        where = ", ".join(part for part in (f"component {component!r}" if component else "",
                                            f"variable {variable!r}" if variable else "",
                                            f"t = {time:.6g} s") if part)
        log = ("\n  FMU log:\n    " + "\n    ".join(self.fmu_log[-10:])) if self.fmu_log else ""
        super().__init__(f"{message} ({where}){log}")
