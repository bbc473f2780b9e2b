"""The strongly connected parts of a small directed graph in topological order: the order
of the initialization's dependency graph (``master.run.initialization``) and of the
Gauss-Seidel data flow (``master.run.algorithm.step_order``).

``Graph.parts()`` gives the parts in the order networkx's
``lexicographical_topological_sort`` gives the condensation with the key "smallest
position in the graph of a member" (nodes are positioned in the order they were first
added), each part's members in that order. The keys are distinct, so that order is the
one topological order that always takes the ready part of smallest key next.

An acyclic graph (no algebraic loop: every part is one node without a self-loop) is
sorted here with the standard library, by Kahn's algorithm with a heap of positions, as
networkx's sort does it. A graph with a cycle or a self-loop is handed to networkx
(``condensation``, ``find_cycle``), which is imported only then: it costs ~0.2 s of every
run's start-up otherwise (issue #23).
"""
from __future__ import annotations

import heapq
from collections.abc import Hashable


class Graph:
    """A directed graph that keeps the order its nodes and edges were first added in
    (as a ``networkx.DiGraph`` does)."""

    def __init__(self, nodes=()):
        self._nodes: dict[Hashable, None] = dict.fromkeys(nodes)
        self._edges: dict[tuple[Hashable, Hashable], None] = {}

    def add_edge(self, u, v) -> None:
        """The edge u -> v, adding u and then v as nodes if they are new."""
        self._nodes.setdefault(u)
        self._nodes.setdefault(v)
        self._edges.setdefault((u, v))

    @property
    def nodes(self) -> list:
        """The nodes in the order they were added."""
        return list(self._nodes)

    def has_edge(self, u, v) -> bool:
        return (u, v) in self._edges

    def parts(self) -> list[list]:
        """The strongly connected parts in topological order (see the module)."""
        order = self._acyclic_order()
        if order is not None:
            return [[node] for node in order]
        import networkx as nx  # only for a loop: 0.2 s to import
        position = {n: i for i, n in enumerate(self._nodes)}
        dag = nx.condensation(self.to_networkx())
        ordered = nx.lexicographical_topological_sort(
            dag, key=lambda c: min(position[n] for n in dag.nodes[c]["members"]))
        return [sorted(dag.nodes[c]["members"], key=position.get) for c in ordered]

    def _acyclic_order(self) -> list | None:
        """The nodes in topological order, the ready node of smallest position first;
        None when the graph has a cycle or a self-loop."""
        nodes = list(self._nodes)
        position = {n: i for i, n in enumerate(nodes)}
        successors: dict = {n: [] for n in nodes}
        indegree = dict.fromkeys(nodes, 0)
        for u, v in self._edges:
            successors[u].append(v)
            indegree[v] += 1
        ready = [position[n] for n in nodes if indegree[n] == 0]
        heapq.heapify(ready)
        order = []
        while ready:
            node = nodes[heapq.heappop(ready)]
            order.append(node)
            for child in successors[node]:
                indegree[child] -= 1
                if indegree[child] == 0:
                    heapq.heappush(ready, position[child])
        return order if len(order) == len(nodes) else None

    def find_cycle(self, members) -> list[tuple]:
        """The edges (u, v) of a cycle among ``members`` (``networkx.find_cycle`` of their
        subgraph: for the error that names a loop)."""
        import networkx as nx  # only for a loop: 0.2 s to import
        return nx.find_cycle(self.to_networkx().subgraph(members))

    def to_networkx(self):
        """The same graph as a ``networkx.DiGraph``, nodes and edges added in the same
        order (so networkx walks it as it walked the graph built directly)."""
        import networkx as nx  # only for a loop: 0.2 s to import
        g = nx.DiGraph()
        g.add_nodes_from(self._nodes)
        g.add_edges_from(self._edges)
        return g
