"""ROS 2 launch of liepc_guidance: ``ros2 launch liepc_guidance liepc.launch.py [ARG:=VALUE]``.

Arguments:
  plant:=sim        sim_node closes the loop (default); plant:=mavlink: mavlink_bridge to an
                    autopilot (ArduPlane GUIDED / PX4 OFFBOARD, docs/MAVLINK.md);
                    plant:=mavros: the guidance reads MAVROS's /mavros/local_position/odom
                    (remapped), the bridge only sends setpoints (its odom -> mavlink/odom)
  namespace:=uav1   vehicle namespace (default none)
  odom_qos:=...     sensor_data (default; matches best-effort publishers such as MAVROS) or
                    reliable (lockstep runs)
  guidance_params:=FILE  sim_params:=FILE  bridge_params:=FILE   parameter files (default:
                    the package's config/guidance.yaml, sim.yaml, mavlink_bridge.yaml)
  connection:=udpin:127.0.0.1:14550   the bridge's MAVLink connection
  use_sim_time:=true|false   default: true with plant:=sim, else false

Send a mission afterwards: ``liepc-mission send FILE`` (YAML, QGC .plan, QGC WPL 110).
"""

from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import (
    LaunchConfiguration,
    PathJoinSubstitution,
    PythonExpression,
)
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

from launch import LaunchDescription

PACKAGE = "liepc_guidance"


def _is(plant: str):
    return IfCondition(PythonExpression(["'", LaunchConfiguration("plant"), "' == '", plant,
                                         "'"]))


def generate_launch_description() -> LaunchDescription:
    """sim_node or mavlink_bridge (or MAVROS), and guidance_node."""
    config = PathJoinSubstitution([FindPackageShare(PACKAGE), "config"])
    ns = LaunchConfiguration("namespace")
    use_sim_time = LaunchConfiguration("use_sim_time")
    args = [
        DeclareLaunchArgument("plant", default_value="sim",
                              choices=["sim", "mavlink", "mavros"]),
        DeclareLaunchArgument("namespace", default_value=""),
        DeclareLaunchArgument("odom_qos", default_value="sensor_data",
                              choices=["sensor_data", "reliable"]),
        DeclareLaunchArgument("guidance_params",
                              default_value=PathJoinSubstitution([config, "guidance.yaml"])),
        DeclareLaunchArgument("sim_params",
                              default_value=PathJoinSubstitution([config, "sim.yaml"])),
        DeclareLaunchArgument("bridge_params",
                              default_value=PathJoinSubstitution([config,
                                                                  "mavlink_bridge.yaml"])),
        DeclareLaunchArgument("connection", default_value="udpin:127.0.0.1:14550"),
        DeclareLaunchArgument("use_sim_time", default_value=PythonExpression(
            ["'true' if '", LaunchConfiguration("plant"), "' == 'sim' else 'false'"])),
    ]
    sim = Node(package=PACKAGE, executable="sim_node", name="sim_node", namespace=ns,
               parameters=[LaunchConfiguration("sim_params")], condition=_is("sim"),
               output="screen")
    bridge = Node(package=PACKAGE, executable="mavlink_bridge", name="mavlink_bridge",
                  namespace=ns,
                  parameters=[LaunchConfiguration("bridge_params"),
                              {"connection": LaunchConfiguration("connection")}],
                  condition=_is("mavlink"), output="screen")
    bridge_beside_mavros = Node(
        package=PACKAGE, executable="mavlink_bridge", name="mavlink_bridge", namespace=ns,
        parameters=[LaunchConfiguration("bridge_params"),
                    {"connection": LaunchConfiguration("connection")}],
        remappings=[("odom", "mavlink/odom")], condition=_is("mavros"), output="screen")
    guidance_parameters = [LaunchConfiguration("guidance_params"),
                           {"use_sim_time": use_sim_time,
                            "odom_qos": LaunchConfiguration("odom_qos")}]
    guidance = Node(package=PACKAGE, executable="guidance_node", name="guidance_node",
                    namespace=ns, parameters=guidance_parameters,
                    condition=IfCondition(PythonExpression(
                        ["'", LaunchConfiguration("plant"), "' != 'mavros'"])),
                    output="screen")
    guidance_mavros = Node(package=PACKAGE, executable="guidance_node", name="guidance_node",
                           namespace=ns, parameters=guidance_parameters,
                           remappings=[("odom", "/mavros/local_position/odom")],
                           condition=_is("mavros"), output="screen")
    return LaunchDescription([*args, sim, bridge, bridge_beside_mavros, guidance,
                              guidance_mavros])
