<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>dualarm_sim</name>
  <version>0.1.0</version>
  <description>
    The simulated dual-arm cell: its plant (two arms rigidly holding one load, closed-chain
    dynamics with pinocchio or MuJoCo, wrist force/torque sensor models), the twin that runs
    every node's law in one loop, and the bringup that starts, records and replays the cell
    (the starter, the bag library and recorder, the live view, the ros2 verbs).
  </description>
  <maintainer email="dualarm-cell@example.com">Dual-arm cell developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>dualarm_control</exec_depend>
  <exec_depend>dualarm_msgs</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <!-- pinocchio, numpy, mujoco and mcap come from the pinned Python environment
       (requirements/). -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
