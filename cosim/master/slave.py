"""What the master uses of a slave (one simulator instance): ``FmuSlave`` for an FMU, or your own."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol, runtime_checkable


@runtime_checkable
class Slave(Protocol):
    """One simulator instance, driven by ``cosim.master.coupling.Coupling``.

    Lifecycle, always in this order (cf. libcosim's ``cosim::slave``):

    1. ``instantiate(t0, t_stop)``, ``set_start_values(parameters)``, ``enter_initialization()``;
    2. a source of parameter links: ``exit_initialization()``, then ``get_real`` of its (calculated)
       parameters; a target: ``set_start_values`` of the linked parameters, then
       ``exit_initialization()``;
    3. ``make_reader(outputs)``, ``make_writer(connected inputs)``, ``make_stepper()``, once each;
    4. the run: the writer sets inputs, the stepper steps from t over h [s] (t = t0 + k h), the
       reader returns the outputs; the iterative algorithm also takes a ``get_state()`` before each
       step, ``set_state`` before every iteration but the first, ``free_state`` after;
    5. ``close()``, on every exit path, even if ``instantiate`` was never called or failed.

    Optional attributes the adaptive algorithm reads (true when absent): ``can_vary_step`` (the
    step may change from one call to the next) and ``has_feedthrough`` (some output depends
    directly on an input). A slave with ``declared_feedthrough`` (output -> the inputs it says the
    output depends on directly) has its real feed-through measured before the first step
    (``cosim.master.probe``), with ``types`` (variable -> "Real", "Integer", "Boolean") saying how
    to move each input.

    A failed call raises ``cosim.master.errors.FmuCallError``. Values are Real (float) except the
    start values, which may be Integer, Boolean or String.
    """

    outputs: Sequence[str]          # the Real outputs, read and recorded in this order
    units: Mapping[str, str]        # unit of each output ("" for none)
    can_get_set_state: bool         # get_state/set_state/free_state work (the iterative algorithm needs them)

    def instantiate(self, start_time: float, stop_time: float | None) -> None:
        """Create the instance for a run from ``start_time`` to ``stop_time`` [s]."""

    def set_start_values(self, values: Mapping[str, float | int | bool | str]) -> None:
        """Set parameters and start values by name."""

    def enter_initialization(self) -> None: ...

    def exit_initialization(self) -> None: ...

    def get_real(self, names: Sequence[str]) -> list[float]:
        """The values of ``names`` (used for the sources of parameter links)."""

    def make_reader(self, names: Sequence[str]) -> Callable[[], list[float]]:
        """A function returning the current values of ``names``."""

    def make_writer(self, names: Sequence[str]) -> Callable[[Sequence[float]], None]:
        """A function setting ``names`` to a sequence of values."""

    def make_stepper(self) -> Callable[[float, float], None]:
        """A function stepping from t over h [s]."""

    def get_state(self) -> Any:
        """A snapshot of the instance, for ``set_state`` and ``free_state``."""

    def set_state(self, state: Any) -> None: ...

    def free_state(self, state: Any) -> None: ...

    def close(self) -> None:
        """Release the instance; safe on every exit path."""
