"""Several fuzzy cylinders side by side: ``count`` devices in the namespaces
``<prefix>1`` .. ``<prefix>N``, one params file for all, each with its own bag.

    ros2 launch fuzzy_hdc_ros multi_hdc.launch.py
    ros2 launch fuzzy_hdc_ros multi_hdc.launch.py count:=3 record_dir:=/tmp/runs
    ros2 launch fuzzy_hdc_ros multi_hdc.launch.py prefix:=arm params_file:=/path/to/p.yaml

Then ``ros2 topic pub -r 50 /cyl2/valve_voltage std_msgs/msg/Float64 "{data: 0.3}"`` drives
the second one. Arguments: ``count`` (2, 1 .. 32), ``prefix`` (cyl), ``params_file`` (the
installed config/hdc.yaml), ``record_dir`` (empty: no recording; else
``<record_dir>/<prefix>K.mcap``) and ``use_sim_time`` (false).
"""

import os

from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

from launch import LaunchDescription

PACKAGE = "fuzzy_hdc_ros"
MAX_COUNT = 32


def _cylinders(context):
    text = LaunchConfiguration("count").perform(context)
    if not text.isdigit() or not 1 <= int(text) <= MAX_COUNT:
        raise ValueError(f"count must be an integer in 1 .. {MAX_COUNT}, got {text!r}")
    prefix = LaunchConfiguration("prefix").perform(context)
    record_dir = LaunchConfiguration("record_dir").perform(context)
    sim = LaunchConfiguration("use_sim_time").perform(context).lower() in ("true", "1")
    params_file = LaunchConfiguration("params_file").perform(context)
    nodes = []
    for k in range(1, int(text) + 1):
        ns = f"{prefix}{k}"
        overrides = {"use_sim_time": sim}
        if record_dir:
            overrides["record_path"] = os.path.join(record_dir, f"{ns}.mcap")
        nodes.append(
            Node(
                package=PACKAGE,
                executable="hdc_node",
                namespace=ns,
                parameters=[params_file, overrides],
                output="screen",
            )
        )
    return nodes


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription(
        [
            DeclareLaunchArgument("count", default_value="2", description="number of cylinders"),
            DeclareLaunchArgument("prefix", default_value="cyl", description="namespace prefix"),
            DeclareLaunchArgument(
                "params_file",
                default_value=PathJoinSubstitution(
                    [FindPackageShare(PACKAGE), "config", "hdc.yaml"]
                ),
                description="ROS 2 params file (keyed /**) for every cylinder",
            ),
            DeclareLaunchArgument(
                "record_dir", default_value="", description="directory of the bags (empty: none)"
            ),
            DeclareLaunchArgument(
                "use_sim_time",
                default_value="false",
                choices=["true", "false"],
                description="pace the models by /clock",
            ),
            OpaqueFunction(function=_cylinders),
        ]
    )
