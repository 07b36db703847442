"""One fuzzy hydraulic cylinder: ``hdc_node`` with a params file, optionally in a namespace,
recording, on sim time, and with its position controller.

    ros2 launch fuzzy_hdc_ros hdc.launch.py
    ros2 launch fuzzy_hdc_ros hdc.launch.py namespace:=cyl record_path:=/tmp/cyl.mcap
    ros2 launch fuzzy_hdc_ros hdc.launch.py params_file:=/path/to/dry_friction.yaml
    ros2 launch fuzzy_hdc_ros hdc.launch.py use_sim_time:=true controller:=true

Arguments: ``namespace`` (default: none), ``params_file`` (default: the installed
config/hdc.yaml), ``record_path`` (an MCAP file; empty: no recording), ``use_sim_time``
(false) and ``controller`` (false: start ``hdc_position_controller`` in the same namespace,
with the same params file; it drives ``valve_voltage`` from ``position``). The params files
are keyed ``/**``, so they apply under any namespace or node name.
"""

from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

from launch import LaunchDescription

PACKAGE = "fuzzy_hdc_ros"


def generate_launch_description() -> LaunchDescription:
    namespace = LaunchConfiguration("namespace")
    params_file = LaunchConfiguration("params_file")
    use_sim_time = ParameterValue(LaunchConfiguration("use_sim_time"), value_type=bool)
    record_path = ParameterValue(LaunchConfiguration("record_path"), value_type=str)
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "namespace", default_value="", description="namespace of the device's topics"
            ),
            DeclareLaunchArgument(
                "params_file",
                default_value=PathJoinSubstitution(
                    [FindPackageShare(PACKAGE), "config", "hdc.yaml"]
                ),
                description="ROS 2 params file (keyed /**) for the device and the controller",
            ),
            DeclareLaunchArgument(
                "record_path", default_value="", description="MCAP bag to write (empty: none)"
            ),
            DeclareLaunchArgument(
                "use_sim_time",
                default_value="false",
                choices=["true", "false"],
                description="pace the model by /clock",
            ),
            DeclareLaunchArgument(
                "controller",
                default_value="false",
                choices=["true", "false"],
                description="also start hdc_position_controller",
            ),
            Node(
                package=PACKAGE,
                executable="hdc_node",
                namespace=namespace,
                parameters=[
                    params_file,
                    {"record_path": record_path, "use_sim_time": use_sim_time},
                ],
                output="screen",
                emulate_tty=True,
            ),
            Node(
                package=PACKAGE,
                executable="hdc_position_controller",
                namespace=namespace,
                parameters=[params_file, {"use_sim_time": use_sim_time}],
                output="screen",
                condition=IfCondition(LaunchConfiguration("controller")),
            ),
        ]
    )
