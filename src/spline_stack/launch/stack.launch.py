"""ROS 2 launch file: the three nodes plus ``ros2 bag record -s mcap`` (for a ROS 2 machine).

    ros2 launch spline_stack stack.launch.py scenario:=intro_spline_adaptive mode:=realtime bag:=bags/run1

Without ROS 2, ``spline-stack launch`` does the same with the embedded recorder.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, RegisterEventHandler, Shutdown
from launch.event_handlers import OnProcessExit
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

TOPICS = ["/plant/state", "/reference", "/controller/command", "/clock", "/plant/diagnostics",
          "/controller/diagnostics", "/reference/diagnostics"]


def generate_launch_description() -> LaunchDescription:
    scenario = LaunchConfiguration("scenario")
    mode = LaunchConfiguration("mode")
    bag = LaunchConfiguration("bag")
    params = [{"scenario": scenario, "mode": mode}]
    plant = Node(package="spline_plant", executable="plant_node", name="plant",
                 parameters=[{"scenario": scenario, "mode": mode, "wait_for_subscribers": 3}])
    return LaunchDescription([
        DeclareLaunchArgument("scenario", default_value="intro_spline_adaptive"),
        DeclareLaunchArgument("mode", default_value="realtime"),
        DeclareLaunchArgument("bag", default_value="bags/ros2_run"),
        ExecuteProcess(cmd=["ros2", "bag", "record", "-s", "mcap", "-o", bag, *TOPICS], output="screen"),
        Node(package="spline_controller", executable="reference_node", name="reference", parameters=params),
        Node(package="spline_controller", executable="controller_node", name="controller", parameters=params),
        plant,
        # the plant exits at the end of the run: stop everything (ros2 bag finalises on SIGINT)
        RegisterEventHandler(OnProcessExit(target_action=plant, on_exit=[Shutdown()])),
    ])
