/**
 * @file robot_state_mapping.h
 * @brief The robot's RTDE state as ROS messages (joint_states, the TCP transform, the speed scaling, the status), as
 *        pure functions.
 */
#pragma once

#include <geometry_msgs/TransformStamped.h>
#include <ros/time.h>
#include <sensor_msgs/JointState.h>

#include <string>
#include <vector>

#include "ur_reverse_interface/RobotStatus.h"
#include "ur_reverse_interface/core/protocol/rtde_protocol.h"

namespace ur_reverse_interface
{
namespace mapping
{
/// joint_states: @p names, actual_q (rad), actual_qd (rad/s) and actual_current as effort (A: the robot reports joint
/// currents, not torques).
sensor_msgs::JointState jointStateOf(const core::rtde::RobotState& state, const std::vector<std::string>& names,
                                     const ros::Time& stamp);

/// @p base_frame to @p tool_frame from actual_TCP_pose: the position in m and the rotation as a rotation vector (axis
/// times angle, rad).
geometry_msgs::TransformStamped tcpTransformOf(const core::rtde::RobotState& state, const std::string& base_frame,
                                               const std::string& tool_frame, const ros::Time& stamp);

/// robot_status: the modes with their names. @p safety_stopped: the driver refuses motion; @p streaming: the state is
/// current.
RobotStatus robotStatusOf(const core::rtde::RobotState& state, bool safety_stopped, bool streaming,
                          const ros::Time& stamp);

/// Whether @p a and @p b say the same, their stamps aside.
bool sameStatus(const RobotStatus& a, const RobotStatus& b);

}  // namespace mapping
}  // namespace ur_reverse_interface
