<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS (2.14, ROS 2 Jazzy) profile for running the cell across machines on a link that
  can lose packets: set FASTRTPS_DEFAULT_PROFILES_FILE to this file on every machine.

  A reliable writer repairs a lost sample when a reader answers its HEARTBEAT with a NACK;
  Fast DDS sends a periodic heartbeat every 3 s by default, and in lockstep every step
  waits for its messages, so one lost frame stalls the loop for up to 3 s (and the plant's
  drives hold after lockstep_timeout). A 20 ms heartbeat repairs it within a few round
  trips. Measured in tests/network/test_two_hosts.py (README, "Across machines"). The ROS QoS of
  each topic (reliability, durability, depth) still comes from the nodes.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="dualarm_lossy_link" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>20000000</nanosec>   <!-- 20 ms -->
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
