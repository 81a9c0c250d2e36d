"""
Import this first to make every ROS 2 package unimportable in this process (ROS-free checks).

``python -c "import no_ros, pytest; pytest.main(['test/core'])"`` runs a suite as on a machine
without ROS: any import of rclpy or a message package raises ModuleNotFoundError.
"""

import importlib.abc
import sys

ROS_PACKAGES = ('rclpy', 'rcl_interfaces', 'rosgraph_msgs', 'builtin_interfaces', 'std_msgs',
                'geometry_msgs', 'sensor_msgs', 'nav_msgs', 'diagnostic_msgs',
                'visualization_msgs', 'trajectory_msgs', 'ament_index_python', 'rosidl_runtime_py',
                'rpyutils', 'ament_flake8', 'ament_pep257')


class _NoRos(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ROS_PACKAGES:
            raise ModuleNotFoundError(f'No module named {name!r} (ROS is blocked)', name=name)
        return None


sys.meta_path.insert(0, _NoRos())
