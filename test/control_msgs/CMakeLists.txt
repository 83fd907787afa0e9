# Test-only stand-in for control_msgs (see package.xml): built by scripts/build.sh --tests where control_msgs is not
# installed, into build/control_msgs, and found by ur_reverse_interface through the environment its devel space sets.
cmake_minimum_required(VERSION 3.16)
project(control_msgs)

find_package(catkin REQUIRED COMPONENTS actionlib_msgs message_generation std_msgs trajectory_msgs)

add_message_files(FILES JointTolerance.msg)
add_action_files(FILES FollowJointTrajectory.action)
generate_messages(DEPENDENCIES actionlib_msgs std_msgs trajectory_msgs)

catkin_package(CATKIN_DEPENDS actionlib_msgs message_runtime std_msgs trajectory_msgs)
