"""Slaves joined by their connections: initialization, and the interface values the algorithms
exchange between steps."""

from __future__ import annotations

import contextlib
import math
import sys
from collections.abc import Iterable, Mapping, Sequence

from cosim.master.errors import FmuCallError, SystemValidationError
from cosim.master.slave import Slave
from cosim.master.system import Connection


class Coupling:
    """Slaves joined by connections, stepped by the algorithms of ``cosim.master.algorithms``.

    ``slaves`` maps component name to Slave; ``connections`` join a Real output (start) to a Real
    input (end); ``order`` is the execution order, every component once (for FMUs,
    ``cosim.master.graph.execution_order``); ``parameter_links`` copy a (calculated) parameter of one
    slave into a parameter of another at initialization, without chains (a target is no source).

    After ``open``: ``read[name]``, ``write[name]`` and ``do_step[name]`` are the slave's reader of
    its outputs, writer of its connected inputs and stepper; ``latest[name]`` the newest values of
    its outputs; ``current_inputs[name]`` the values its connected inputs were last set to;
    ``increments[name]`` their change over the last step (the iterative algorithm's first guess).
    """

    def __init__(self, slaves: Mapping[str, Slave], connections: Iterable[Connection], order: Sequence[str],
                 parameter_links: Iterable[Connection] = ()):
        self.slaves, self.order = dict(slaves), list(order)
        self.connections = list(connections)
        self.parameter_links = list(parameter_links)
        #: the slaves some output of which depends directly on an input (declared or measured)
        self.feedthrough = {n for n in self.order if getattr(self.slaves[n], "has_feedthrough", True)}
        self.outputs = {name: list(self.slaves[name].outputs) for name in self.order}
        self.inputs = {name: [] for name in self.order}          # connected inputs
        self.sources = {name: [] for name in self.order}         # (source component, index in its outputs)
        for c in self.connections:
            self.inputs[c.end_element].append(c.end_connector)
            self.sources[c.end_element].append((c.start_element,
                                                self.outputs[c.start_element].index(c.start_connector)))
        self.read, self.write, self.do_step = {}, {}, {}
        self.latest = {}
        self.current_inputs = {}
        self.increments = {}
        self.linked = {}        # (component, parameter) -> the value a parameter link copied into it

    def open(self, start_time: float, stop_time: float | None, start_values: Mapping[str, Mapping]) -> None:
        """Instantiate and initialize every slave, copy the linked parameters, and propagate the
        initial outputs through the connections (one round per component, in execution order, so
        that chains of feed-through settle). ``start_values`` maps component to name -> value."""
        for name in self.order:
            slave = self.slaves[name]
            slave.instantiate(start_time, stop_time)
            slave.set_start_values(start_values.get(name, {}))
            slave.enter_initialization()
        # sources of parameter links leave initialization first, so that their calculated
        # parameters are final when they are copied into targets still in initialization mode
        sources = {link.start_element for link in self.parameter_links}
        targets = {link.end_element for link in self.parameter_links}
        if sources & targets:
            raise SystemValidationError([f"parameter links chain through {sorted(sources & targets)}"])
        for name in sorted(self.order, key=lambda n: n not in sources):
            if name not in targets:
                self.slaves[name].exit_initialization()
        for link in self.parameter_links:
            (value,) = self.slaves[link.start_element].get_real([link.start_connector])
            self.slaves[link.end_element].set_start_values({link.end_connector: value})
            self.linked[(link.end_element, link.end_connector)] = value
        for name in self.order:
            if name in targets:
                self.slaves[name].exit_initialization()
        self.read = {n: self.slaves[n].make_reader(self.outputs[n]) for n in self.order}
        self.write = {n: self.slaves[n].make_writer(self.inputs[n]) for n in self.order}
        self.do_step = {n: self.slaves[n].make_stepper() for n in self.order}
        self.latest = {n: self.read[n]() for n in self.order}
        for _ in self.order:
            self.refresh(self.order)

    def inputs_for(self, name: str) -> list[float]:
        """The newest values of the outputs connected to ``name``'s inputs."""
        latest = self.latest
        return [latest[src][i] for src, i in self.sources[name]]

    def first_non_finite(self) -> tuple[str, str, float] | None:
        """The (component, output, value) of the first NaN or infinite newest output in execution
        order, or None if every one is finite."""
        for name in self.order:
            values = self.latest[name]
            if not math.isfinite(sum(values)):         # NaN and inf propagate through the sum
                for variable, value in zip(self.outputs[name], values):
                    if not math.isfinite(value):
                        return name, variable, value
        return None

    def refresh(self, names: Iterable[str]) -> None:
        """For each of ``names`` in turn: set its connected inputs to the newest outputs of their
        sources, then read its outputs again (values through direct feed-through, in execution
        order)."""
        for name in names:
            self.set_inputs(name, self.inputs_for(name))
            self.latest[name] = self.read[name]()

    def exchange(self) -> None:
        """Set every slave's connected inputs to the newest outputs of their sources, in execution
        order (one pass: what Jacobi does after every step)."""
        for name in self.order:
            self.set_inputs(name, self.inputs_for(name))

    def set_inputs(self, name: str, values: Sequence[float]) -> None:
        """Set ``name``'s connected inputs (no call for a slave without any)."""
        if len(values):
            self.write[name](values)
            self.current_inputs[name] = values

    def free_states(self, states: Mapping) -> None:
        """Free the snapshots ``states`` (component -> state). Called while an exception is on its
        way (a ``finally`` after a failed call), a failing fmi2FreeFMUstate is ignored, so that it
        does not hide the failure that matters."""
        failing = sys.exc_info()[1] is not None
        for name, state in states.items():
            with contextlib.suppress(*((FmuCallError,) if failing else ())):
                self.slaves[name].free_state(state)

    def close(self) -> None:
        """Close every slave; one failing to close does not keep the others open."""
        for slave in self.slaves.values():
            with contextlib.suppress(Exception):
                slave.close()
