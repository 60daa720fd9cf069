"""Start the hexrotor node set on a real ROS 2 install: `ros2 launch hexrotor_bringup hexrotor.launch.py`.

Arguments: namespace:=/hexrotor  airframe:=paper_hexrotor (name or file)  mode:=realtime|lockstep.
The node list and parameter files come from hexrotor_bringup.node_set, the same definition
`hexrotor up` uses in the bare (no ros2 launch) mode.
"""
from hexrotor_bringup.node_set import NODES, params_files
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _nodes(context):
    namespace = LaunchConfiguration("namespace").perform(context)
    airframe = LaunchConfiguration("airframe").perform(context)
    mode = LaunchConfiguration("mode").perform(context)
    actions = []
    for spec in NODES:
        parameters = [str(path) for path in params_files(spec, airframe)]
        if spec.name == "simulator":
            parameters.append({"mode": mode})
        actions.append(Node(package=spec.package, executable=spec.executable, name=spec.name,
                            namespace=namespace, parameters=parameters, output="screen"))
    return actions


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([
        DeclareLaunchArgument("namespace", default_value="/hexrotor"),
        DeclareLaunchArgument("airframe", default_value="paper_hexrotor"),
        DeclareLaunchArgument("mode", default_value="realtime"),
        OpaqueFunction(function=_nodes),
    ])
