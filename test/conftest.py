"""Session-wide test hooks."""
import pytest

import graph_harness


@pytest.fixture(autouse=True)
def no_graph_left_running():
    """Kill every launch.sh graph a test started and left running (a test that failed before its
    stop): orphans would run for good on the CI machine, and a later test that reuses their domain
    would see their topics. Graphs of module fixtures are set up before this fixture and stay."""
    before = set(map(id, graph_harness.running_graphs()))
    yield
    for graph in graph_harness.running_graphs():
        if id(graph) not in before:
            graph.kill()


@pytest.fixture(autouse=True, scope='session')
def no_graph_left_at_the_end():
    """The same for the graphs of module fixtures whose teardown did not stop them."""
    yield
    for graph in graph_harness.running_graphs():
        graph.kill()
