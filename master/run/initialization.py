"""Initialization in dependency order, after the FMUs' InitialUnknowns.

The graph has one node per connected input and per output that feeds one.
An output depends on a connection's input of its own FMU when its
``InitialUnknowns`` entry lists it (no ``dependencies`` attribute: on every
input; an FMU without InitialUnknowns: each output on every input; an output
that is not an initial unknown: on nothing), and every input on the output
that feeds it. The strongly connected parts of that graph, taken in
topological order, are evaluated once each: an output by a get, an input by a
set from its source; a cyclic part (an algebraic loop) by get/set rounds until
no input changes (Reals within a relative 1e-10), bounded, with an error that
names the loop when it does not converge.
"""

from __future__ import annotations

import math

from master.errors import MasterError
from master.fmi.model import FmuModel
from master.run.execution import Execution, _convert
from master.run.ordering import Graph
from master.run.wiring import Input, Wiring, access_type


def _close(a, b) -> bool:
    if a == b or (a != a and b != b):  # NaN counts as unchanged
        return True
    return isinstance(a, float) and isinstance(b, float) and math.isclose(a, b, rel_tol=1e-10, abs_tol=1e-300)


def dependency_graph(wiring: Wiring, models: list[FmuModel]) -> Graph:
    """Nodes ``("in", slot)`` (connected inputs) and ``("out", slot)`` (outputs that
    feed one), edges from what a value needs to the value."""
    g = Graph()
    by_component: dict[int, list[Input]] = {}
    for inp in wiring.inputs:
        g.add_edge(("out", inp.source_slot), ("in", inp.slot))
        by_component.setdefault(inp.index, []).append(inp)
    read_vrs = _read_slots(wiring)
    for node in list(g.nodes):
        if node[0] == "out":
            index, vr, _ = read_vrs[node[1]]
            for inp in _initial_dependencies(models[index], vr, by_component.get(index, [])):
                g.add_edge(("in", inp.slot), node)
    return g


def _read_slots(wiring: Wiring) -> dict[int, tuple[int, int, str]]:
    """slot -> (component index, value reference, access type) of every read connector."""
    return {g.first + j: (g.index, vr, g.type) for g in wiring.reads for j, vr in enumerate(g.vrs)}


_SOURCES = ("output", "calculatedParameter", "local")  # what a link may read


def _initial_dependencies(model: FmuModel, vr: int, inputs: list[Input]) -> list[Input]:
    unknowns = model.description.initialUnknowns
    if not unknowns:
        return inputs
    entry = next((u for u in unknowns if u.variable.valueReference == vr
                  and u.variable.causality in _SOURCES), None)
    if entry is None:
        return []
    if entry.dependencies is None:
        return inputs
    names = {d.valueReference for d in entry.dependencies if d.causality in ("input", "parameter")}
    return [i for i in inputs if i.vr in names]


def _label(node, execution: Execution, models) -> str:
    kind, slot = node
    if kind == "in":
        inp = next(i for i in execution.wiring.inputs if i.slot == slot)
        index, vr, family, causalities = inp.index, inp.vr, inp.type, ("input", "parameter")
    else:
        (index, vr, family), causalities = _read_slots(execution.wiring)[slot], _SOURCES
    var = next(v for v in models[index].description.modelVariables if v.valueReference == vr
               and access_type(v.type) == family and v.causality in causalities)
    return f"{execution.slaves[index].name}.{var.name}"


def initialize(execution: Execution, models: list[FmuModel], max_iterations: int = 100) -> None:
    """Enter initialization mode, settle the connected values in dependency order,
    exit initialization mode and exchange once more."""
    execution.enter_initialization()
    graph = dependency_graph(execution.wiring, models)
    plan = _Plan(execution)
    for members in graph.parts():
        if len(members) == 1 and not graph.has_edge(members[0], members[0]):
            plan.evaluate(members)
        else:
            plan.solve_loop(graph, members, models, max_iterations)
    execution.read()
    execution.write()
    execution.exit_initialization()
    execution.read()
    execution.write()


class _Plan:
    """Evaluates graph nodes on the execution's slots."""

    def __init__(self, execution: Execution):
        self.ex = execution
        self.reads = _read_slots(execution.wiring)
        self.inputs = {i.slot: i for i in execution.wiring.inputs}

    def evaluate(self, nodes) -> None:
        ex, values = self.ex, self.ex.values
        for kind, slot in nodes:
            if kind == "out":
                index, vr, family = self.reads[slot]
                values[slot] = ex.get(index, family, [vr])[0]
        for kind, slot in nodes:
            if kind == "in":
                inp = self.inputs[slot]
                value = _convert(inp.convert, values[inp.source_slot])
                values[slot] = value
                s = ex.slaves[inp.index]
                if type(value) is bytes:  # a String as fmi2GetString gave it; fmpy's set takes text
                    value = value.decode("utf-8")
                s.call(f"fmi2Set{inp.type}", getattr(s.fmu, f"set{inp.type}"), [inp.vr], [value],
                       when=s.when())

    def solve_loop(self, graph, members, models, max_iterations: int) -> None:
        values = self.ex.values
        inputs = [slot for kind, slot in members if kind == "in"]
        before = [values[i] for i in inputs]
        for _ in range(max_iterations):
            self.evaluate(members)
            after = [values[i] for i in inputs]
            if all(_close(a, b) for a, b in zip(before, after)):
                return
            before = after
        cycle = graph.find_cycle(members)
        loop = " -> ".join([_label(u, self.ex, models) for u, _ in cycle]
                           + [_label(cycle[0][0], self.ex, models)])
        raise MasterError(f"initialization: the algebraic loop {loop} did not converge in "
                          f"{max_iterations} iterations")
