"""ROS 2 launch file: the three nodes plus ``ros2 bag record -s mcap`` (for a ROS 2 machine).

    ros2 launch spline_stack stack.launch.py scenario:=intro_spline_adaptive mode:=realtime bag:=bags/run1

``bag`` is the folder ``ros2 bag record`` creates. Omitted, it is a fresh
``bags/<scenario>_<mode>_<YYYYmmdd_HHMMSS>``; given and already existing, the launch fails with a
message naming it before anything starts (``ros2 bag record`` would refuse the folder and leave
the plant waiting for its third subscriber). The decision is
:func:`spline_stack.launch_support.resolve_bag_path`.

The plant publishes its first state only when ``/plant/state`` has three subscribers
(controller, reference, recorder) and ``/controller/command`` a publisher; it exits at the end of
the run, which shuts the launch down (``ros2 bag`` finalises the bag on SIGINT).

Without ROS 2, ``spline-stack launch`` does the same with the embedded recorder.
"""
from launch import LaunchDescription
from launch.actions import (
    DeclareLaunchArgument, ExecuteProcess, LogInfo, OpaqueFunction, RegisterEventHandler, Shutdown,
)
from launch.event_handlers import OnProcessExit
from launch_ros.actions import Node

from spline_stack.launch_support import resolve_bag_path

TOPICS = ["/plant/state", "/reference", "/controller/command", "/clock", "/plant/diagnostics",
          "/controller/diagnostics", "/reference/diagnostics"]

ARGUMENTS = {
    "scenario": ("intro_spline_adaptive", "scenario name (spline-stack scenarios) or path to a scenario YAML"),
    "mode": ("realtime", "realtime | lockstep"),
    "duration": ("0.0", "run length [s]; 0 = the scenario's"),
    "rate_hz": ("0.0", "realtime loop rate [Hz]; 0 = the scenario's"),
    "bag": ("", "output folder, must not exist; empty = bags/<scenario>_<mode>_<time>"),
}


def _stack(context, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003 - launch's OpaqueFunction signature
    cfg = context.launch_configurations
    scenario, mode = cfg["scenario"], cfg["mode"]
    bag = resolve_bag_path(cfg.get("bag", ""), scenario, mode)  # raises before any process starts
    common = {"scenario": scenario, "mode": mode, "duration": float(cfg["duration"]),
              "rate_hz": float(cfg["rate_hz"])}
    plant = Node(package="spline_plant", executable="plant_node", name="plant",
                 parameters=[{**common, "wait_for_subscribers": 3, "wait_for_command_publishers": 1}])
    return [
        LogInfo(msg=f"recording to {bag}"),
        ExecuteProcess(cmd=["ros2", "bag", "record", "-s", "mcap", "-o", str(bag), *TOPICS], output="screen"),
        Node(package="spline_controller", executable="reference_node", name="reference", parameters=[common]),
        Node(package="spline_controller", executable="controller_node", name="controller", parameters=[common]),
        plant,
        # the plant exits at the end of the run: stop everything (ros2 bag finalises on SIGINT)
        RegisterEventHandler(OnProcessExit(target_action=plant, on_exit=[Shutdown()])),
    ]


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([
        *(DeclareLaunchArgument(name, default_value=default, description=doc)
          for name, (default, doc) in ARGUMENTS.items()),
        OpaqueFunction(function=_stack),
    ])
