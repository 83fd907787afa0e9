#include "ur_reverse_interface/nodelet/realtime_command_inputs.h"

#include <tf2_eigen/tf2_eigen.h>

#include <utility>

#include "ur_reverse_interface/core/streaming/realtime_thread.h"
#include "ur_reverse_interface/ros/command_mapping.h"

namespace ur_reverse_interface
{
using mapping::MappingResult;
using mapping::Rejection;

RealtimeCommandInputs::RealtimeCommandInputs(ros::NodeHandle& nh, Settings settings, InputRejections& rejections,
                                             core::LogHandler log_handler)
  : settings_(std::move(settings)),
    rejections_(rejections),
    log_handler_(std::move(log_handler)),
    tf_listener_(tf_buffer_, nh, false)
{
}

RealtimeCommandInputs::~RealtimeCommandInputs()
{
  shutdown();
}

void RealtimeCommandInputs::start(ros::NodeHandle& nh, core::Driver* driver, const std::string& no_driver_reason)
{
  driver_ = driver;
  no_driver_reason_ = no_driver_reason;
  const ros::TransportHints hints = ros::TransportHints().tcpNoDelay();
  ros::NodeHandle command_nh(nh);
  inline_queue_ = std::make_unique<mapping::InlineCallbackQueue>(queue_);
  command_nh.setCallbackQueue(
      settings_.inline_callbacks ? static_cast<ros::CallbackQueueInterface*>(inline_queue_.get()) : &queue_);
  subscribers_.push_back(command_nh.subscribe("joint_command", 1, &RealtimeCommandInputs::onJointCommand, this, hints));
  subscribers_.push_back(command_nh.subscribe("twist_command", 1, &RealtimeCommandInputs::onTwistCommand, this, hints));
  subscribers_.push_back(
      command_nh.subscribe("twist_stamped_command", 1, &RealtimeCommandInputs::onTwistStampedCommand, this, hints));
  subscribers_.push_back(command_nh.subscribe("pose_command", 1, &RealtimeCommandInputs::onPoseCommand, this, hints));
  running_ = true;
  thread_ = std::thread([this] { runCommandThread(); });
}

void RealtimeCommandInputs::shutdown()
{
  // No new input may arrive while the driver goes; in-flight callbacks finish before the driver's lock is free.
  for (ros::Subscriber& subscriber : subscribers_)
  {
    subscriber.shutdown();
  }
  running_ = false;
  if (thread_.joinable())
  {
    thread_.join();  // no command callback runs from here on
  }
}

std::string RealtimeCommandInputs::commandThreadScheduling() const
{
  std::lock_guard<std::mutex> lock(scheduling_mutex_);
  return scheduling_;
}

void RealtimeCommandInputs::runCommandThread()
{
  core::nameThisThread("ur_commands");
  // One below the streaming thread; no timer slack to change (it waits on a queue, not on deadlines), no mlockall
  // (the streaming thread's business).
  const int priority = settings_.realtime_priority > 1 ? settings_.realtime_priority - 1 : 0;
  const std::string scheduling = core::applyRealtimeSettings(priority, false, false).summary;
  core::logTo(log_handler_, core::LogLevel::INFO, "command thread: " + scheduling);
  {
    std::lock_guard<std::mutex> lock(scheduling_mutex_);
    scheduling_ = scheduling;
  }
  while (running_ && ros::ok())
  {
    queue_.callAvailable(ros::WallDuration(0.1));
  }
}

void RealtimeCommandInputs::send(core::ControlMode mode, const core::Vector6d& values,
                                 core::Driver::Clock::time_point received)
{
  if (!driver_)
  {
    rejections_.reject(Rejection::NO_ROBOT, core::toString(mode), no_driver_reason_);
    return;
  }
  const core::Status status = driver_->setRealtimeCommand(mode, values, received);
  if (!status.ok())
  {
    rejections_.reject(driver_->robotConnected() ? Rejection::COMMAND_REFUSED : Rejection::NO_ROBOT,
                       core::toString(mode), status.reason());
  }
}

void RealtimeCommandInputs::onJointCommand(const sensor_msgs::JointState::ConstPtr& message)
{
  const auto received = core::Driver::Clock::now();
  core::ControlMode mode = core::ControlMode::IDLE;
  core::Vector6d values;
  const MappingResult result = mapping::mapJointState(*message, settings_.joint_names, mode, values);
  if (!result.ok())
  {
    rejections_.reject(result.rejection, "a joint_command", result.message);
    return;
  }
  send(mode, values, received);
}

void RealtimeCommandInputs::onTwistCommand(const geometry_msgs::Twist::ConstPtr& message)
{
  const auto received = core::Driver::Clock::now();
  core::Vector6d values;
  const MappingResult result = mapping::mapTwist(*message, Eigen::Matrix3d::Identity(), values);
  if (!result.ok())
  {
    rejections_.reject(result.rejection, "a twist_command", result.message);
    return;
  }
  send(core::ControlMode::SPEEDL, values, received);
}

bool RealtimeCommandInputs::lookupRotation(const std::string& frame, Eigen::Isometry3d& base_from_frame,
                                           std::string& error)
{
  if (frame.empty())
  {
    error = "header.frame_id is empty";
    return false;
  }
  if (frame == settings_.base_frame)
  {
    base_from_frame = Eigen::Isometry3d::Identity();
    return true;
  }
  try
  {
    base_from_frame = tf2::transformToEigen(tf_buffer_.lookupTransform(settings_.base_frame, frame, ros::Time(0)));
    return true;
  }
  catch (const tf2::TransformException& exception)
  {
    error = "no transform from '" + frame + "' to '" + settings_.base_frame + "': " + exception.what();
    return false;
  }
}

template <typename Map>
void RealtimeCommandInputs::sendStamped(const std::string& frame, const char* input, core::ControlMode mode,
                                        const Map& map)
{
  const auto received = core::Driver::Clock::now();
  Eigen::Isometry3d base_from_frame;
  std::string error;
  if (!lookupRotation(frame, base_from_frame, error))
  {
    rejections_.reject(Rejection::TRANSFORM_UNAVAILABLE, input, error);
    return;
  }
  core::Vector6d values;
  const MappingResult result = map(base_from_frame, values);
  if (!result.ok())
  {
    rejections_.reject(result.rejection, input, result.message);
    return;
  }
  send(mode, values, received);
}

void RealtimeCommandInputs::onTwistStampedCommand(const geometry_msgs::TwistStamped::ConstPtr& message)
{
  sendStamped(message->header.frame_id, "a twist_stamped_command", core::ControlMode::SPEEDL,
              [&](const Eigen::Isometry3d& base_from_frame, core::Vector6d& values) {
                return mapping::mapTwist(message->twist, base_from_frame.rotation(), values);
              });
}

void RealtimeCommandInputs::onPoseCommand(const geometry_msgs::PoseStamped::ConstPtr& message)
{
  sendStamped(message->header.frame_id, "a pose_command", core::ControlMode::POSE,
              [&](const Eigen::Isometry3d& base_from_frame, core::Vector6d& values) {
                return mapping::mapPose(message->pose, base_from_frame, values);
              });
}

}  // namespace ur_reverse_interface
