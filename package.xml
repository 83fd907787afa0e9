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

  <depend>boost</depend>

  <test_depend>gtest</test_depend>
  <test_depend>rosunit</test_depend>
</package>
