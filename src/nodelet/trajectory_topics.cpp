#include "ur_reverse_interface/nodelet/trajectory_topics.h"

#include <utility>

#include "ur_reverse_interface/TrajectoryExecutionResult.h"
#include "ur_reverse_interface/ros/command_mapping.h"

namespace ur_reverse_interface
{
using mapping::Rejection;

TrajectoryTopics::TrajectoryTopics(ros::NodeHandle& nh, Settings settings, InputRejections& rejections,
                                   core::LogHandler log_handler)
  : settings_(std::move(settings)), rejections_(rejections), log_handler_(std::move(log_handler))
{
  result_publisher_ = nh.advertise<TrajectoryExecutionResult>("trajectory_result", 10);
}

void TrajectoryTopics::start(ros::NodeHandle& nh, core::Driver* driver, const std::string& no_driver_reason)
{
  driver_ = driver;
  no_driver_reason_ = no_driver_reason;
  subscriber_ = nh.subscribe("joint_trajectory", 10, &TrajectoryTopics::onJointTrajectory, this);
}

void TrajectoryTopics::shutdown()
{
  subscriber_.shutdown();
}

void TrajectoryTopics::publishResult(core::TrajectoryResult result, const std::string& reason)
{
  TrajectoryExecutionResult message;
  message.header.stamp = ros::Time::now();
  message.result = static_cast<int32_t>(result);
  message.name = core::toString(result);
  message.reason = reason.empty() ? std::string("reported by the robot program") : reason;
  result_publisher_.publish(message);
}

void TrajectoryTopics::onJointTrajectory(const trajectory_msgs::JointTrajectory::ConstPtr& message)
{
  std::vector<core::TrajectoryPoint> points;
  const mapping::MappingResult result =
      mapping::mapJointTrajectory(*message, settings_.joint_names, settings_.max_points, points);
  if (!result.ok())
  {
    rejections_.reject(result.rejection, "a joint_trajectory", result.message);
    return;
  }
  if (!driver_)
  {
    rejections_.reject(Rejection::NO_ROBOT, "a joint_trajectory", no_driver_reason_);
    return;
  }
  const core::Status started = driver_->executeTrajectory(points, 0);
  if (!started.ok())
  {
    rejections_.reject(driver_->trajectoryConnected() ? Rejection::COMMAND_REFUSED : Rejection::NO_ROBOT,
                       "a joint_trajectory", started.reason());
    return;
  }
  core::logTo(log_handler_, core::LogLevel::INFO,
              "executing a trajectory of " + std::to_string(points.size()) + " points");
}

}  // namespace ur_reverse_interface
