/**
 * @file robot_state_topics.h
 * @brief The robot's state as ROS topics: joint_states, the TCP transform, speed_scaling_factor and robot_status.
 */
#pragma once

#include <ros/ros.h>
#include <tf2_ros/transform_broadcaster.h>

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "ur_reverse_interface/RobotStatus.h"
#include "ur_reverse_interface/core/protocol/rtde_protocol.h"

namespace ur_reverse_interface
{
/// Publishes what the driver reads of the robot's state (DriverCallbacks::on_robot_state, on_robot_state_stream).
class RobotStateTopics
{
public:
  struct Settings
  {
    std::vector<std::string> joint_names;
    std::string base_frame;
    std::string tool_frame;
    /// The TCP pose as the transform base_frame -> tool_frame.
    bool publish_tcp_transform = true;
  };

  /// Advertises joint_states in @p nh's namespace, the others in @p private_nh's (robot_status latched).
  RobotStateTopics(ros::NodeHandle& nh, ros::NodeHandle& private_nh, Settings settings);

  /// A usable robot state (on the driver's I/O thread): every topic, robot_status only when it changed.
  void onRobotState(const core::rtde::RobotState& state, bool safety_stopped);
  /// The state stream started or ended: robot_status with streaming set.
  void onStream(bool streaming);

private:
  void publishStatus(const RobotStatus& status);

  const Settings settings_;
  ros::Publisher joint_state_publisher_;
  ros::Publisher speed_scaling_publisher_;
  ros::Publisher robot_status_publisher_;
  std::unique_ptr<tf2_ros::TransformBroadcaster> tf_broadcaster_;
  std::mutex status_mutex_;  // guards last_status_ and status_published_
  RobotStatus last_status_;
  bool status_published_ = false;
};

}  // namespace ur_reverse_interface
