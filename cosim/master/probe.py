"""Measuring the direct feed-through a modelDescription may not declare (vendor FMUs get their
``ModelStructure/Outputs`` dependencies wrong in practice).

Before the first step, after initialization, each probed slave's connected inputs are moved one
at a time and its outputs read again without a step (FMI 2.0 lets a master read outputs after
setting inputs): an output that changes depends on that input directly. The inputs are set back
and the slave's state restored (fmi2SetFMUstate where it can get and set its state). A Real
input moves by 1e-6 of its size (at least 1e-6), an Integer by 1, a Boolean flips; an output
counts as changed if its value is not bit-for-bit the same. A dependency that is flat at the
start (a saturated output) is not seen. Only slaves that state their declarations
(``declared_feedthrough``, as ``FmuSlave`` does) are probed.

Cost per probed slave with k connected inputs: k + 1 writes and k + 2 reads of its connected
inputs and outputs, and one get, set and free of its state.
"""

from __future__ import annotations

import math

from cosim.master.coupling import Coupling
from cosim.master.graph import feeds_of, order_components


def measure(coupling: Coupling) -> dict[str, dict[str, set[str]]]:
    """Per probed component: output -> the connected inputs it depends on directly, as measured."""
    measured = {}
    for name in coupling.order:
        slave, inputs = coupling.slaves[name], coupling.current_inputs.get(name)
        if not inputs or getattr(slave, "declared_feedthrough", None) is None:
            continue
        kinds = getattr(slave, "types", {})
        state = slave.get_state() if slave.can_get_set_state else None
        try:
            before = coupling.read[name]()
            depends: dict[str, set[str]] = {}
            for j, variable in enumerate(coupling.inputs[name]):
                moved = list(inputs)
                moved[j] = _moved(inputs[j], kinds.get(variable, "Real"))
                coupling.write[name](moved)
                for output, old, new in zip(coupling.outputs[name], before, coupling.read[name]()):
                    if old != new and not (math.isnan(old) and math.isnan(new)):
                        depends.setdefault(output, set()).add(variable)
            coupling.write[name](inputs)
            if state is not None:
                slave.set_state(state)
            coupling.latest[name] = coupling.read[name]()
        finally:
            if state is not None:
                coupling.free_states({name: state})
        measured[name] = depends
    return measured


def _moved(value: float, kind: str) -> float:
    if kind == "Boolean":
        return 0.0 if value else 1.0
    if kind in ("Integer", "Enumeration"):
        return value + 1.0
    return value + max(1e-6, 1e-6 * abs(value))


def undeclared(coupling: Coupling, measured: dict[str, dict[str, set[str]]]) -> list[tuple[str, str, str]]:
    """(component, output, input) of every measured dependency the slave does not declare."""
    missing = []
    for name, depends in measured.items():
        declared = coupling.slaves[name].declared_feedthrough
        for output, inputs in depends.items():
            missing += [(name, output, i) for i in sorted(inputs - set(declared.get(output, ())))]
    return missing


def adopt(coupling: Coupling, measured: dict[str, dict[str, set[str]]]) -> list[str]:
    """Make ``coupling`` use the declared and the measured dependencies: its execution order
    and which slaves feed through (``Coupling.feedthrough``). Returns a warning per undeclared
    dependency; AlgebraicLoopError if the measured ones close a feed-through cycle."""
    missing = undeclared(coupling, measured)
    if not missing:
        return []
    dependencies = {}
    for name in coupling.order:
        declared = getattr(coupling.slaves[name], "declared_feedthrough", None)
        if declared is None:                     # a slave that says nothing depends on every input
            declared = dict.fromkeys(coupling.outputs[name], coupling.inputs[name])
        found = measured.get(name, {})
        dependencies[name] = {output: [*inputs, *sorted(found.get(output, set()) - set(inputs))]
                              for output, inputs in declared.items()}
    coupling.order = order_components(coupling.order, coupling.connections, feeds_of(dependencies))
    coupling.feedthrough.update(n for n, _, _ in missing)
    return [f"component {n!r}: output {o!r} depends directly on input {i!r} (measured before the first step), "
            f"which its modelDescription does not declare; the master orders and propagates by the measured "
            f"dependency" for n, o, i in missing]
