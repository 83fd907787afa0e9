#include "ur_reverse_interface/nodelet/robot_state_topics.h"

#include <sensor_msgs/JointState.h>
#include <std_msgs/Float64.h>

#include <utility>

#include "ur_reverse_interface/ros/robot_state_mapping.h"

namespace ur_reverse_interface
{
RobotStateTopics::RobotStateTopics(ros::NodeHandle& nh, ros::NodeHandle& private_nh, Settings settings)
  : settings_(std::move(settings))
{
  joint_state_publisher_ = nh.advertise<sensor_msgs::JointState>("joint_states", 100);
  speed_scaling_publisher_ = private_nh.advertise<std_msgs::Float64>("speed_scaling_factor", 100);
  robot_status_publisher_ = private_nh.advertise<RobotStatus>("robot_status", 1, true);
  tf_broadcaster_ = std::make_unique<tf2_ros::TransformBroadcaster>();
}

void RobotStateTopics::onRobotState(const core::rtde::RobotState& state, bool safety_stopped)
{
  const ros::Time now = ros::Time::now();
  joint_state_publisher_.publish(mapping::jointStateOf(state, settings_.joint_names, now));
  if (settings_.publish_tcp_transform)
  {
    tf_broadcaster_->sendTransform(mapping::tcpTransformOf(state, settings_.base_frame, settings_.tool_frame, now));
  }
  std_msgs::Float64 factor;
  factor.data = core::rtde::speedScalingFactor(state);
  speed_scaling_publisher_.publish(factor);
  publishStatus(mapping::robotStatusOf(state, safety_stopped, true, now));
}

void RobotStateTopics::onStream(bool streaming)
{
  RobotStatus status;
  {
    std::lock_guard<std::mutex> lock(status_mutex_);
    status = last_status_;
  }
  status.streaming = streaming;
  status.header.stamp = ros::Time::now();
  publishStatus(status);
}

void RobotStateTopics::publishStatus(const RobotStatus& status)
{
  {
    std::lock_guard<std::mutex> lock(status_mutex_);
    if (status_published_ && mapping::sameStatus(status, last_status_))
    {
      return;
    }
    status_published_ = true;
    last_status_ = status;
  }
  robot_status_publisher_.publish(status);
}

}  // namespace ur_reverse_interface
