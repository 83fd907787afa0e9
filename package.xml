<?xml version="1.0"?>
<package format="3">
  <name>ur_reverse_interface</name>
  <version>0.1.0</version>
  <description>
    Streams motion commands from a control PC to a Universal Robots arm over the reverse-interface protocol:
    a ROS-free core (reverse interface, trajectory point interface, script sender, streaming loop) and a ROS 1 nodelet.
  </description>
  <maintainer email="maintainers@ur-reverse-interface.invalid">ur_reverse_interface maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>

  <depend>boost</depend>
  <depend>eigen</depend>
  <depend>roscpp</depend>
  <depend>roslib</depend>
  <depend>nodelet</depend>
  <depend>pluginlib</depend>
  <depend>dynamic_reconfigure</depend>
  <depend>diagnostic_updater</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>sensor_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>trajectory_msgs</depend>
  <depend>tf2</depend>
  <depend>tf2_ros</depend>
  <depend>tf2_eigen</depend>
  <depend>actionlib</depend>
  <depend>actionlib_msgs</depend>
  <!-- Optional at build time: the follow_joint_trajectory action is built where control_msgs is found (every ROS
       Noetic cell has it; on Debian, the test-only stand-in in test/control_msgs). -->
  <depend>control_msgs</depend>

  <test_depend>bond</test_depend>
  <test_depend>diagnostic_msgs</test_depend>
  <test_depend>gtest</test_depend>
  <test_depend>rosgraph_msgs</test_depend>
  <test_depend>rostest</test_depend>
  <test_depend>rosunit</test_depend>

  <export>
    <nodelet plugin="${prefix}/nodelet_plugins.xml"/>
    <nodelet plugin="${prefix}/bench/bench_nodelet_plugins.xml"/>
  </export>
</package>
