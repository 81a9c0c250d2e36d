"""Shared fixtures: a reserved ROS_DOMAIN_ID per test module, and a one-context node graph."""

from humanoid_vs_ros.ros.graph_env import isolate_this_process
from humanoid_vs_ros.ros.runner import make_executor
import pytest
import rclpy
import rclpy.utilities


@pytest.fixture(scope='module')
def domain():
    """Reserve a free ROS_DOMAIN_ID (LOCALHOST discovery) for one test module; yield its id."""
    res = isolate_this_process()
    yield res.domain_id
    res.release()


@pytest.fixture
def graph(domain):
    """Yield ``(make, executor)``: ``make(name)`` adds a node to one fresh context's executor."""
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    ex = make_executor(ctx)
    nodes = []

    def make(name):
        node = rclpy.create_node(name, context=ctx)
        nodes.append(node)
        ex.add_node(node)
        return node

    yield make, ex
    ex.shutdown()
    for n in nodes:
        n.destroy_node()
    rclpy.utilities.try_shutdown(context=ctx)
