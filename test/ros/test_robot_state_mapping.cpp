// The robot's RTDE state as ROS messages.

#include <gtest/gtest.h>

#include <cmath>

#include "ur_reverse_interface/ros/robot_state_mapping.h"

using namespace ur_reverse_interface;
using core::rtde::RobotState;

TEST(RobotStateMapping, JointStatesCarryPositionsVelocitiesAndCurrents)
{
  RobotState state;
  state.actual_q = { 0.1, 0.2, 0.3, 0.4, 0.5, 0.6 };
  state.actual_qd = { -1, -2, -3, -4, -5, -6 };
  state.actual_current = { 1.5, 0, 0, 0, 0, 2.5 };
  const std::vector<std::string> names{ "a", "b", "c", "d", "e", "f" };
  const auto message = mapping::jointStateOf(state, names, ros::Time(12, 5));
  EXPECT_EQ(message.name, names);
  EXPECT_EQ(message.position, (std::vector<double>{ 0.1, 0.2, 0.3, 0.4, 0.5, 0.6 }));
  EXPECT_EQ(message.velocity, (std::vector<double>{ -1, -2, -3, -4, -5, -6 }));
  EXPECT_EQ(message.effort, (std::vector<double>{ 1.5, 0, 0, 0, 0, 2.5 }));
  EXPECT_EQ(message.header.stamp, ros::Time(12, 5));
}

TEST(RobotStateMapping, TheTcpTransformTurnsTheRotationVectorIntoAQuaternion)
{
  RobotState state;
  state.actual_tcp_pose = { 0.4, -0.1, 0.3, 0.0, 0.0, M_PI / 2 };
  const auto transform = mapping::tcpTransformOf(state, "base", "tool0_controller", ros::Time(1));
  EXPECT_EQ(transform.header.frame_id, "base");
  EXPECT_EQ(transform.child_frame_id, "tool0_controller");
  EXPECT_EQ(transform.transform.translation.x, 0.4);
  EXPECT_EQ(transform.transform.translation.y, -0.1);
  EXPECT_EQ(transform.transform.translation.z, 0.3);
  EXPECT_NEAR(transform.transform.rotation.x, 0.0, 1e-12);
  EXPECT_NEAR(transform.transform.rotation.y, 0.0, 1e-12);
  EXPECT_NEAR(transform.transform.rotation.z, std::sin(M_PI / 4), 1e-12);
  EXPECT_NEAR(transform.transform.rotation.w, std::cos(M_PI / 4), 1e-12);

  // A rotation of pi about (1, 1, 0) / sqrt(2), as the robot reports it.
  const double component = M_PI / std::sqrt(2.0);
  state.actual_tcp_pose = { 0, 0, 0, component, component, 0 };
  const auto flipped = mapping::tcpTransformOf(state, "base", "tool0_controller", ros::Time(1));
  EXPECT_NEAR(flipped.transform.rotation.x, 1 / std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(flipped.transform.rotation.y, 1 / std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(flipped.transform.rotation.w, 0.0, 1e-12);

  state.actual_tcp_pose = { 0, 0, 0, 0, 0, 0 };
  const auto identity = mapping::tcpTransformOf(state, "base", "tool0_controller", ros::Time(1));
  EXPECT_EQ(identity.transform.rotation.w, 1.0);
  EXPECT_EQ(identity.transform.rotation.x, 0.0);
}

TEST(RobotStateMapping, TheStatusNamesEachMode)
{
  RobotState state;
  state.robot_mode = 7;
  state.safety_mode = 3;
  state.runtime_state = 4;
  const auto status = mapping::robotStatusOf(state, true, true, ros::Time(3));
  EXPECT_EQ(status.robot_mode_name, "RUNNING");
  EXPECT_EQ(status.safety_mode, 3);
  EXPECT_EQ(status.safety_mode_name, "PROTECTIVE_STOP");
  EXPECT_EQ(status.runtime_state_name, "PAUSED");
  EXPECT_TRUE(status.safety_stopped);
  EXPECT_TRUE(status.streaming);

  auto later = mapping::robotStatusOf(state, true, true, ros::Time(9));
  EXPECT_TRUE(mapping::sameStatus(status, later)) << "only the stamp differs";
  later.streaming = false;
  EXPECT_FALSE(mapping::sameStatus(status, later));
  state.safety_mode = 1;
  EXPECT_FALSE(mapping::sameStatus(status, mapping::robotStatusOf(state, true, true, ros::Time(3))));
}
