"""Shared fixtures: each test module that talks ROS gets its own reserved ROS_DOMAIN_ID."""

from humanoid_vs_ros.ros.graph_env import isolate_this_process
import pytest


@pytest.fixture(scope='module')
def domain():
    """Reserve a free ROS_DOMAIN_ID (LOCALHOST discovery) for one test module; yield its id."""
    res = isolate_this_process()
    yield res.domain_id
    res.release()
