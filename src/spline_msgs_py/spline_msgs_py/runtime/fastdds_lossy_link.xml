<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS (rclpy backend) reliable-protocol timing for a control loop over a lossy link:
     the same purpose as LOSSY_LINK_CONFIG in dds_config.py for Cyclone. The rclpy runtime points
     FASTRTPS_DEFAULT_PROFILES_FILE here unless it is set (loopback and network modes alike: on
     loopback a stalled reader's full socket buffer loses datagrams too). Fast DDS's defaults (a
     periodic heartbeat every 3 s, 5 ms response delays) let one lost datagram stall a reliable reader until
     the next heartbeat: seconds at 100 Hz. Here writers heartbeat every 2 ms and nobody delays
     an answer. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="spline_stack_lossy_link_writer" is_default_profile="true">
    <times>
      <initialHeartbeatDelay><sec>0</sec><nanosec>1000000</nanosec></initialHeartbeatDelay>
      <heartbeatPeriod><sec>0</sec><nanosec>2000000</nanosec></heartbeatPeriod>
      <nackResponseDelay><sec>0</sec><nanosec>0</nanosec></nackResponseDelay>
    </times>
  </data_writer>
  <data_reader profile_name="spline_stack_lossy_link_reader" is_default_profile="true">
    <times>
      <initialAcknackDelay><sec>0</sec><nanosec>1000000</nanosec></initialAcknackDelay>
      <heartbeatResponseDelay><sec>0</sec><nanosec>0</nanosec></heartbeatResponseDelay>
    </times>
  </data_reader>
</profiles>
