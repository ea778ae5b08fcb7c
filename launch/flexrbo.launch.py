"""Launch the flexrbo_ros node suite (for full ROS 2 Jazzy installs).

    ros2 launch flexrbo_ros flexrbo.launch.py                      # simulator, 2 workers, optimiser
    ros2 launch flexrbo_ros flexrbo.launch.py workers:=4 simulator:=false
    ros2 launch flexrbo_ros flexrbo.launch.py config:=/path/to/my.yaml

Nodes in namespace /flexrbo: simulator, reliability_1 .. reliability_<workers>, optimiser.
Every node reads ``config`` (default: the installed config/flexrbo.yaml); its section
/flexrbo/reliability is given to every worker. ``flexrbo up`` does the same without launch.
"""

import os

import yaml
from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

NAMESPACE = "flexrbo"


def _worker_parameters(config: str) -> dict:
    """The /flexrbo/reliability section of the parameter file (for each worker)."""
    with open(config, encoding="utf-8") as f:
        data = yaml.safe_load(f) or {}
    section = data.get(f"/{NAMESPACE}/reliability", {}) or {}
    return dict(section.get("ros__parameters", {}) or {})


def _nodes(context, *args, **kwargs):
    config = LaunchConfiguration("config").perform(context)
    workers = int(LaunchConfiguration("workers").perform(context))
    if workers < 0:
        raise ValueError("workers must be >= 0")
    worker_params = _worker_parameters(config)
    nodes = [
        Node(package="flexrbo_ros", executable="simulator_node", name="simulator", namespace=NAMESPACE,
             parameters=[config], output="screen", emulate_tty=True,
             condition=IfCondition(LaunchConfiguration("simulator"))),
        Node(package="flexrbo_ros", executable="optimiser_node", name="optimiser", namespace=NAMESPACE,
             parameters=[config], output="screen", emulate_tty=True,
             condition=IfCondition(LaunchConfiguration("optimiser"))),
    ]
    for k in range(1, workers + 1):
        nodes.append(Node(package="flexrbo_ros", executable="reliability_node", name=f"reliability_{k}",
                          namespace=NAMESPACE, parameters=[config, worker_params], output="screen",
                          emulate_tty=True))
    return nodes


def generate_launch_description() -> LaunchDescription:
    default_config = os.path.join(get_package_share_directory("flexrbo_ros"), "config", "flexrbo.yaml")
    return LaunchDescription([
        DeclareLaunchArgument("workers", default_value="2", description="number of reliability workers"),
        DeclareLaunchArgument("config", default_value=default_config, description="ROS parameter file"),
        DeclareLaunchArgument("simulator", default_value="true", description="start the simulator"),
        DeclareLaunchArgument("optimiser", default_value="true", description="start the optimiser"),
        OpaqueFunction(function=_nodes),
    ])
