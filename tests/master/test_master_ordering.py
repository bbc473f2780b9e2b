"""master.run.ordering: the topological order of a graph's strongly connected parts is the
one networkx's condensation and lexicographical_topological_sort give (the code the master
used before), and an acyclic graph is ordered without importing networkx."""
import sys

import networkx as nx
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from master.run.algorithm import step_order
from master.run.ordering import Graph


def networkx_parts(nodes, edges):
    """The order as the master computed it with networkx (initialization.py before)."""
    g = nx.DiGraph()
    g.add_nodes_from(nodes)
    g.add_edges_from(edges)
    order = {n: i for i, n in enumerate(g.nodes)}
    dag = nx.condensation(g)
    parts = nx.lexicographical_topological_sort(
        dag, key=lambda c: min(order[n] for n in dag.nodes[c]["members"]))
    return [sorted(dag.nodes[c]["members"], key=order.get) for c in parts]


def graph_of(nodes, edges) -> Graph:
    g = Graph(nodes)
    for u, v in edges:
        g.add_edge(u, v)
    return g


# node labels that are not their positions (the key is the position, never the label)
LABELS = [("out", 7), ("in", 3), ("in", 0), ("out", 1), ("in", 9), ("out", 4), ("in", 5),
          ("out", 8), ("in", 2), ("out", 6)]


@st.composite
def dags(draw):
    """(nodes, edges) of an acyclic graph: edges go forward in a random rank of the nodes,
    which is not their order of insertion."""
    n = draw(st.integers(1, len(LABELS)))
    nodes = draw(st.permutations(LABELS[:n]))
    rank = draw(st.permutations(range(n)))
    pairs = draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)), max_size=25))
    edges = [(nodes[a], nodes[b]) if rank[a] < rank[b] else (nodes[b], nodes[a])
             for a, b in pairs if a != b]
    return nodes, edges


@st.composite
def graphs(draw):
    """(nodes, edges) of any graph: cycles and self-loops allowed."""
    n = draw(st.integers(1, len(LABELS)))
    nodes = draw(st.permutations(LABELS[:n]))
    pairs = draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)), max_size=25))
    return nodes, [(nodes[a], nodes[b]) for a, b in pairs]


@settings(max_examples=300, deadline=None)
@given(dags())
def test_an_acyclic_graph_is_ordered_as_networkx_orders_it_without_networkx(graph):
    nodes, edges = graph
    expected = networkx_parts(nodes, edges)
    saved = sys.modules.get("networkx")
    sys.modules["networkx"] = None  # any import of networkx now raises ImportError
    try:
        got = graph_of(nodes, edges).parts()
    finally:
        sys.modules["networkx"] = saved
    assert got == expected


@settings(max_examples=300, deadline=None)
@given(graphs())
def test_any_graph_is_ordered_as_networkx_orders_it(graph):
    nodes, edges = graph
    assert graph_of(nodes, edges).parts() == networkx_parts(nodes, edges)


def test_a_graph_with_a_loop_needs_networkx(monkeypatch):
    monkeypatch.setitem(sys.modules, "networkx", None)
    with pytest.raises(ImportError):
        graph_of("ab", [("a", "b"), ("b", "a")]).parts()
    with pytest.raises(ImportError):  # a self-loop is a loop
        graph_of("ab", [("a", "a")]).parts()


def test_nodes_are_positioned_as_added_edges_add_them():
    g = graph_of((), [("y", "x"), ("z", "x"), ("y", "z")])
    assert g.nodes == ["y", "x", "z"] and g.parts() == [["y"], ["z"], ["x"]]
    assert g.has_edge("y", "z") and not g.has_edge("z", "y")


def test_find_cycle_is_networkx_find_cycle_of_the_members():
    edges = [("a", "b"), ("b", "c"), ("c", "a"), ("c", "d"), ("d", "d")]
    g = graph_of("dcba", edges)
    reference = nx.DiGraph()
    reference.add_nodes_from("dcba")
    reference.add_edges_from(edges)
    assert g.find_cycle(["a", "b", "c"]) == nx.find_cycle(reference.subgraph(["a", "b", "c"]))
    assert g.find_cycle(["d"]) == [("d", "d")]


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 8), st.lists(st.tuples(st.integers(0, 7), st.integers(0, 7)), max_size=20))
def test_step_order_is_the_networkx_order_of_the_data_flow(count, pairs):
    edges = [(a % count, b % count) for a, b in pairs]
    expected = [i for part in networkx_parts(range(count), [(a, b) for a, b in edges if a != b])
                for i in part]
    assert step_order(count, edges) == expected
