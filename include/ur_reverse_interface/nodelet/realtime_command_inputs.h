/**
 * @file realtime_command_inputs.h
 * @brief The realtime command topics (joint_command, twist_command, twist_stamped_command, pose_command): mapped and
 *        streamed at once, never waiting for the manager's shared worker threads.
 */
#pragma once

#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/Twist.h>
#include <geometry_msgs/TwistStamped.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include <Eigen/Geometry>
#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "ur_reverse_interface/core/driver/driver.h"
#include "ur_reverse_interface/core/logging.h"
#include "ur_reverse_interface/nodelet/input_rejections.h"
#include "ur_reverse_interface/ros/inline_callback_queue.h"

namespace ur_reverse_interface
{
/**
 * @brief Subscribes the realtime command topics and hands each setpoint to Driver::setRealtimeCommand().
 *
 * Their callbacks run inline on the delivering thread (inline_callbacks), or on a thread of their own ("ur_commands",
 * one realtime priority below the streaming thread), which also takes what cannot run inline. The setpoint path
 * takes only the driver's shared lock and allocates nothing. Stamped commands are turned into the base frame with
 * tf (lookupRotation(), which the script command services use too).
 */
class RealtimeCommandInputs
{
public:
  struct Settings
  {
    std::vector<std::string> joint_names;
    std::string base_frame;
    bool inline_callbacks = true;
    /// The streaming thread's SCHED_FIFO priority; the command thread takes one below (0: none).
    int realtime_priority = 0;
  };

  /// Listens to tf on @p nh from now on.
  RealtimeCommandInputs(ros::NodeHandle& nh, Settings settings, InputRejections& rejections,
                        core::LogHandler log_handler);
  /// shutdown().
  ~RealtimeCommandInputs();

  RealtimeCommandInputs(const RealtimeCommandInputs&) = delete;
  RealtimeCommandInputs& operator=(const RealtimeCommandInputs&) = delete;

  /// Subscribes in @p nh's namespace and starts the command thread. @p driver null: every command is refused with
  /// @p no_driver_reason; else it must outlive shutdown().
  void start(ros::NodeHandle& nh, core::Driver* driver, const std::string& no_driver_reason);
  /// No command callback runs once it returns.
  void shutdown();

  /// The transform taking poses in @p frame into the base frame; false with @p error when tf has none.
  bool lookupRotation(const std::string& frame, Eigen::Isometry3d& base_from_frame, std::string& error);
  /// What the command thread got of realtime scheduling ("not started" before it runs).
  std::string commandThreadScheduling() const;

private:
  void onJointCommand(const sensor_msgs::JointState::ConstPtr& message);
  void onTwistCommand(const geometry_msgs::Twist::ConstPtr& message);
  void onTwistStampedCommand(const geometry_msgs::TwistStamped::ConstPtr& message);
  void onPoseCommand(const geometry_msgs::PoseStamped::ConstPtr& message);
  void send(core::ControlMode mode, const core::Vector6d& values, core::Driver::Clock::time_point received);
  /// Sends a command stamped with @p frame, received now, in @p mode: @p map (a MappingResult from the transform
  /// from @p frame to the base frame and the values to fill) maps it; a missing transform or a refused command is
  /// refused as @p input.
  template <typename Map>
  void sendStamped(const std::string& frame, const char* input, core::ControlMode mode, const Map& map);
  /// Body of the command thread: realtime priority if allowed, then the command callbacks until shutdown.
  void runCommandThread();

  const Settings settings_;
  InputRejections& rejections_;
  const core::LogHandler log_handler_;
  core::Driver* driver_ = nullptr;
  std::string no_driver_reason_;
  tf2_ros::Buffer tf_buffer_;
  tf2_ros::TransformListener tf_listener_;
  ros::CallbackQueue queue_;
  std::unique_ptr<mapping::InlineCallbackQueue> inline_queue_;
  std::thread thread_;
  std::atomic<bool> running_{ false };
  mutable std::mutex scheduling_mutex_;  // guards scheduling_
  std::string scheduling_ = "not started";
  std::vector<ros::Subscriber> subscribers_;
};

}  // namespace ur_reverse_interface
