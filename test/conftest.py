"""
Shared fixtures: a reserved ROS_DOMAIN_ID per test module, and a one-context node graph.

rclpy is imported inside the fixtures only, so the ROS-free suites (``test/core``,
``test/vision``, ``test/walking``, ``test/sim``, ``test/analysis``) run where ROS is absent.
"""

import pytest


@pytest.fixture(scope='module')
def domain():
    """Reserve a free ROS_DOMAIN_ID (LOCALHOST discovery) for one test module; yield its id."""
    from humanoid_vs_ros.ros import fastdds
    from humanoid_vs_ros.ros.graph_env import isolate_this_process
    fastdds.use_profile(writer_heartbeat=True)  # as every node process, before rclpy.init
    res = isolate_this_process()
    yield res.domain_id
    res.release()


@pytest.fixture
def graph(domain):
    """Yield ``(make, executor)``: ``make(name)`` adds a node to one fresh context's executor."""
    import rclpy
    import rclpy.utilities

    from humanoid_vs_ros.ros.executors import make_executor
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


@pytest.fixture
def small_filesystem(tmp_path):
    """
    Yield ``mount(size) -> Path``: a fresh tmpfs of ``size`` (e.g. ``'12m'``) in tmp_path.

    A real file system that fills up (ENOSPC from the kernel). Skips where ``mount`` is refused
    (it needs root); unmounted at the end of the test.
    """
    import subprocess
    mounted = []

    def mount(size: str):
        d = tmp_path / f'fs{len(mounted)}'
        d.mkdir()
        run = subprocess.run(['mount', '-t', 'tmpfs', '-o', f'size={size}', 'tmpfs', str(d)],
                             capture_output=True, text=True)
        if run.returncode != 0:
            pytest.skip(f'cannot mount a {size} tmpfs here (needs root): {run.stderr.strip()}')
        mounted.append(d)
        return d

    yield mount
    for d in mounted:
        subprocess.run(['umount', '-l', str(d)], capture_output=True)
