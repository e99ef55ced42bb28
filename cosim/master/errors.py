"""Errors of the co-simulation master. Each is a ``CosimError`` and the built-in it refines."""

from __future__ import annotations

from cosim.physics.errors import CosimError

FMI_STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")   # fmi2Status names, by value


class SystemValidationError(CosimError, ValueError):
    """The system description is inconsistent; ``problems`` lists every problem found, as messages;
    ``kinds`` the kind of each (``cosim.master.checks.KINDS``; "other" for a plain message)."""

    def __init__(self, problems: list, source: str = ""):
        self.problems, self.source = [str(p) for p in problems], source
        self.kinds = [getattr(p, "kind", "other") for p in problems]
        super().__init__(f"{self._head()}:\n  - " + "\n  - ".join(self.problems))

    def _head(self) -> str:
        return f"{len(self.problems)} problem(s)" + (f" in {self.source}" if self.source else "")

    def one_line(self) -> str:
        """The message on one line: the problems joined by "; " (what the CLI prints)."""
        return f"{self._head()}: " + "; ".join(self.problems)


class AlgebraicLoopError(SystemValidationError):
    """Direct feed-through forms a cycle; the message names the variables on it."""


class SimulationError(CosimError, RuntimeError):
    """A run stopped early. ``component``, ``variable`` and ``time`` [s] say where; ``result`` holds
    everything recorded up to that point (a ``cosim.master.result.Result``; None if the failure
    came before t0 was recorded)."""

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


class FmuCallError(CosimError, RuntimeError):
    """A slave call failed (an FMI call returned error, discard or fatal): names the function,
    status (an fmi2Status value) and instance; ``log`` holds the instance's messages."""

    def __init__(self, function: str, status: int, instance: str, log: list[str]):
        self.function, self.status, self.instance, self.log = function, status, instance, log
        label = FMI_STATUS[status] if 0 <= status < len(FMI_STATUS) else str(status)
        super().__init__(f"{function} returned {label} in {instance!r}")


class FmuTerminated(FmuCallError):
    """A slave ended the simulation: its step was discarded and it reports fmi2Terminated (a
    clean stop, not a failure; what was recorded up to the step stands)."""
