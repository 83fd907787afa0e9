<?xml version="1.0"?>
<package format="2">
  <name>control_msgs</name>
  <version>0.0.1</version>
  <description>
    Test-only stand-in for control_msgs, for machines where it is not packaged (Debian 12 and 11): only
    FollowJointTrajectory.action and JointTolerance.msg, with the same type names and md5sums as control_msgs, so
    that ur_reverse_interface's trajectory action can be built and tested there. Never install it beside the real
    control_msgs; every ROS Noetic cell has the real one.
  </description>
  <maintainer email="ur-reverse-interface@example.invalid">ur_reverse_interface developers</maintainer>
  <license>Apache-2.0</license>
  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>
  <depend>actionlib_msgs</depend>
  <depend>std_msgs</depend>
  <depend>trajectory_msgs</depend>
</package>
