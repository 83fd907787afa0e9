#include "ur_reverse_interface/ros/robot_state_mapping.h"

#include <Eigen/Geometry>
#include <cmath>

namespace ur_reverse_interface
{
namespace mapping
{
sensor_msgs::JointState jointStateOf(const core::rtde::RobotState& state, const std::vector<std::string>& names,
                                     const ros::Time& stamp)
{
  sensor_msgs::JointState message;
  message.header.stamp = stamp;
  message.name = names;
  message.position.assign(state.actual_q.begin(), state.actual_q.end());
  message.velocity.assign(state.actual_qd.begin(), state.actual_qd.end());
  message.effort.assign(state.actual_current.begin(), state.actual_current.end());
  return message;
}

geometry_msgs::TransformStamped tcpTransformOf(const core::rtde::RobotState& state, const std::string& base_frame,
                                               const std::string& tool_frame, const ros::Time& stamp)
{
  geometry_msgs::TransformStamped transform;
  transform.header.stamp = stamp;
  transform.header.frame_id = base_frame;
  transform.child_frame_id = tool_frame;
  const auto& pose = state.actual_tcp_pose;
  transform.transform.translation.x = pose[0];
  transform.transform.translation.y = pose[1];
  transform.transform.translation.z = pose[2];
  const Eigen::Vector3d rotation(pose[3], pose[4], pose[5]);
  const double angle = rotation.norm();
  const Eigen::Quaterniond quaternion =
      angle > 0.0 ? Eigen::Quaterniond(Eigen::AngleAxisd(angle, rotation / angle)) : Eigen::Quaterniond::Identity();
  transform.transform.rotation.x = quaternion.x();
  transform.transform.rotation.y = quaternion.y();
  transform.transform.rotation.z = quaternion.z();
  transform.transform.rotation.w = quaternion.w();
  return transform;
}

RobotStatus robotStatusOf(const core::rtde::RobotState& state, bool safety_stopped, bool streaming,
                          const ros::Time& stamp)
{
  RobotStatus status;
  status.header.stamp = stamp;
  status.robot_mode = state.robot_mode;
  status.robot_mode_name = core::rtde::robotModeName(state.robot_mode);
  status.safety_mode = state.safety_mode;
  status.safety_mode_name = core::rtde::safetyModeName(state.safety_mode);
  status.runtime_state = state.runtime_state;
  status.runtime_state_name = core::rtde::runtimeStateName(state.runtime_state);
  status.safety_stopped = safety_stopped;
  status.streaming = streaming;
  return status;
}

bool sameStatus(const RobotStatus& a, const RobotStatus& b)
{
  return a.robot_mode == b.robot_mode && a.safety_mode == b.safety_mode && a.runtime_state == b.runtime_state &&
         a.safety_stopped == b.safety_stopped && a.streaming == b.streaming;
}

}  // namespace mapping
}  // namespace ur_reverse_interface
