"""Fixtures of the integration tests (real rclpy graphs, separate processes)."""

import pytest

from ebf_identifier.graph.harness import new_domain
from ebf_identifier.graph.harness import node_env
from ebf_identifier.graph.harness import Processes
from ebf_identifier.graph.harness import RclpyGraph
from ebf_identifier.graph.harness import release_domain


@pytest.fixture
def domain():
    """A private ROS domain id for this test (no other test on the machine has it)."""
    d = new_domain()
    yield d
    release_domain(d)


@pytest.fixture(scope='module')
def module_domain():
    """A private ROS domain id for a module's shared run (e.g. one recorded run)."""
    d = new_domain()
    yield d
    release_domain(d)


@pytest.fixture
def procs(tmp_path, domain):
    """Processes of this test on its domain; all stopped at teardown."""
    p = Processes(tmp_path, node_env(domain))
    yield p
    p.close()


@pytest.fixture
def graph(domain):
    """An in-process rclpy node on this test's domain."""
    g = RclpyGraph(domain)
    yield g
    g.close()
