/**
 * @file trajectory_topics.h
 * @brief The trajectory topics: joint_trajectory in, trajectory_result out.
 */
#pragma once

#include <ros/ros.h>
#include <trajectory_msgs/JointTrajectory.h>

#include <cstddef>
#include <string>
#include <vector>

#include "ur_reverse_interface/core/driver/driver.h"
#include "ur_reverse_interface/nodelet/input_rejections.h"

namespace ur_reverse_interface
{
/// Maps joint_trajectory messages to Driver::executeTrajectory() (owner 0) and publishes every trajectory's result.
class TrajectoryTopics
{
public:
  struct Settings
  {
    std::vector<std::string> joint_names;
    /// Longer trajectories are refused.
    std::size_t max_points = 10000;
  };

  /// Advertises trajectory_result in @p nh's namespace.
  TrajectoryTopics(ros::NodeHandle& nh, Settings settings, InputRejections& rejections, core::LogHandler log_handler);

  /// Subscribes joint_trajectory in @p nh's namespace. @p driver null: every trajectory is refused with
  /// @p no_driver_reason; else it must outlive shutdown().
  void start(ros::NodeHandle& nh, core::Driver* driver, const std::string& no_driver_reason);
  void shutdown();

  /// Publishes a trajectory_result; @p reason empty: as the robot reported it.
  void publishResult(core::TrajectoryResult result, const std::string& reason);

private:
  void onJointTrajectory(const trajectory_msgs::JointTrajectory::ConstPtr& message);

  const Settings settings_;
  InputRejections& rejections_;
  const core::LogHandler log_handler_;
  core::Driver* driver_ = nullptr;
  std::string no_driver_reason_;
  ros::Subscriber subscriber_;
  ros::Publisher result_publisher_;
};

}  // namespace ur_reverse_interface
