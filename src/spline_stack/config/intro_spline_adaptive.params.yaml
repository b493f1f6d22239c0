# ROS 2 parameter file for all nodes of one run:
#   ros2 run spline_plant plant_node --ros-args --params-file src/spline_stack/config/intro_spline_adaptive.params.yaml
/**:
  ros__parameters:
    scenario: intro_spline_adaptive   # name or path of a scenario YAML
    mode: realtime                    # realtime | lockstep
    duration: 0.0                     # [s], 0 = the scenario's
    rate_hz: 0.0                      # [Hz], 0 = the scenario's
plant:
  ros__parameters:
    wait_for_subscribers: 2           # controller + reference (no recorder)
    command_timeout: 0.02             # [s] then the safe command (zeros)
