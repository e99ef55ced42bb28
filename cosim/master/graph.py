"""Execution order of the components from their connections and declared feed-through, and
algebraic-loop detection (FMI 2.0 ``ModelStructure/Outputs``; an output without ``dependencies``
depends on every input)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from cosim.master.errors import AlgebraicLoopError
from cosim.master.system import System


def execution_order(system: System, descriptions: dict) -> list[str]:
    """Components ordered so that each one's direct feed-through inputs come from earlier ones.

    ``descriptions`` maps component name to fmpy's ModelDescription. Raises AlgebraicLoopError
    naming the variables of a feed-through cycle.
    """
    return order_components(list(system.components), system.connections, declared_feeds(descriptions))


def declared_dependencies(md) -> dict[str, list[str]]:
    """Output -> the inputs fmpy's ModelDescription ``md`` declares it to depend on directly (every
    input where it declares nothing)."""
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    return {o.variable.name: inputs if o.dependencies is None else [d.name for d in o.dependencies
                                                                    if d.causality == "input"]
            for o in md.outputs}


def feeds_of(dependencies: Mapping[str, Mapping[str, Iterable[str]]]) -> dict[tuple[str, str], list[str]]:
    """(component, input) -> the outputs of that component that depend on the input directly, from
    component -> output -> inputs."""
    feeds = {}
    for name, outputs in dependencies.items():
        for output, inputs in outputs.items():
            for dep in inputs:
                feeds.setdefault((name, dep), []).append(output)
    return feeds


def declared_feeds(descriptions: dict) -> dict[tuple[str, str], list[str]]:
    """(component, input) -> the outputs of that component its modelDescription declares to
    depend on the input directly."""
    return feeds_of({name: declared_dependencies(md) for name, md in descriptions.items()})


def order_components(components: list[str], connections, feeds: dict[tuple[str, str], list[str]]) -> list[str]:
    """``components`` ordered so that each one's direct feed-through inputs (``feeds``: (component,
    input) -> outputs depending on it) come from earlier ones; ties keep the given order.
    AlgebraicLoopError naming the variables of a feed-through cycle."""
    graph = {}   # variable-level: (component, output) -> [(component, output)]
    for c in connections:
        for out in feeds.get((c.end_element, c.end_connector), []):
            graph.setdefault((c.start_element, c.start_connector), []).append((c.end_element, out))
    _raise_on_cycle(graph)
    before = {name: set() for name in components}
    for c in connections:
        if feeds.get((c.end_element, c.end_connector)) and c.start_element != c.end_element:
            before[c.end_element].add(c.start_element)
    order, placed = [], set()
    while len(order) < len(before):
        ready = [n for n in before if n not in placed and before[n] <= placed]
        if not ready:   # component-level cycle without a variable-level one: keep the given order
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
                cycle = [*stack[stack.index(nxt):], nxt]
                raise AlgebraicLoopError(["algebraic loop: " + " -> ".join(f"{c}.{v}" for c, v in cycle)])
            if nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = "done"

    for node in list(graph):
        if node not in state:
            visit(node)
