/**
 * @file nodelet_parameters.h
 * @brief The nodelet's parameters: those read once at load, and the dynamic_reconfigure ones
 * (config/ReverseInterface.cfg), checked by the driver's rules before they are taken.
 */
#pragma once

#include <dynamic_reconfigure/server.h>
#include <ros/ros.h>

#include <atomic>
#include <boost/thread/recursive_mutex.hpp>
#include <chrono>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "ur_reverse_interface/ReverseInterfaceConfig.h"
#include "ur_reverse_interface/core/driver/driver.h"
#include "ur_reverse_interface/core/execution/trajectory_start_watch.h"
#include "ur_reverse_interface/core/logging.h"
#include "ur_reverse_interface/ros/command_mapping.h"
#ifdef UR_REVERSE_INTERFACE_HAVE_CONTROL_MSGS
#include "ur_reverse_interface/nodelet/follow_joint_trajectory_server.h"
#endif

namespace ur_reverse_interface
{
/// What the nodelet reads once, at load; an unusable value is logged and replaced by its default.
struct StaticParameters
{
  std::vector<std::string> joint_names;
  std::string base_frame;
  std::string tool_frame;
  bool publish_tcp_transform = true;
  bool pace_streaming_by_robot = true;
  /// The driver's config, the robot program template loaded from script_file included.
  core::DriverConfig driver_config;
  std::size_t max_trajectory_points = 10000;
  bool inline_command_callbacks = true;
  std::string hardware_id;
  int realtime_priority = 80;
  /// mlockall of the whole manager process by the streaming thread; off unless asked for (StreamingConfig).
  bool lock_memory = false;
  /// The driver's confirmation_timeout and the action's trajectory_start_timeout and trajectory_start_tolerance.
  std::chrono::milliseconds confirmation_timeout = core::DEFAULT_CONFIRMATION_TIMEOUT;
  double trajectory_start_timeout = core::DEFAULT_TRAJECTORY_START_TIMEOUT;
  double trajectory_start_tolerance = mapping::DEFAULT_TRAJECTORY_START_TOLERANCE;
  /// Why there can be no driver (the robot program could not be loaded); empty when there can.
  std::string no_driver_reason;
};

/// Reads the parameters of @p nh's namespace, logging through @p log what it replaces; a robot program that cannot
/// be loaded is said in no_driver_reason.
StaticParameters loadStaticParameters(ros::NodeHandle& nh, const core::LogHandler& log);

#ifdef UR_REVERSE_INTERFACE_HAVE_CONTROL_MSGS
/// The trajectory action's settings: from @p parameters, and its tolerances and feedback rate from @p nh's namespace.
FollowJointTrajectoryServer::Settings trajectoryActionSettings(ros::NodeHandle& nh, const StaticParameters& parameters,
                                                               const core::LogHandler& log);
#endif

/**
 * @brief The dynamic_reconfigure server: the callback checks a request by the driver's rules, a group of values at a
 *        time (a refused group goes back to what stays in effect, which the caller's result then shows, and is logged
 *        and counted), and leaves the settings for takePending().
 */
class ReconfigurableSettings
{
public:
  /// Starts the server in @p nh's namespace; its first callback (the parameter server's values) comes at once.
  ReconfigurableSettings(ros::NodeHandle& nh, const StaticParameters& parameters, core::LogHandler log);

  /// The settings accepted since the last call; nothing when none came.
  std::optional<ReverseInterfaceConfig> takePending();
  /// The driver's settings for @p config, with the parameters read at load.
  core::DriverSettings driverSettingsOf(const ReverseInterfaceConfig& config) const;
  /// Requests (or groups of one) refused before they reached the driver.
  uint64_t refused() const
  {
    return refused_;
  }

private:
  void onReconfigure(ReverseInterfaceConfig& config, uint32_t level);

  const StaticParameters& parameters_;
  const core::LogHandler log_;
  std::mutex pending_mutex_;  // guards pending_, pending_new_ and received_
  ReverseInterfaceConfig pending_;
  bool pending_new_ = false;
  /// pending_ holds an accepted configuration (it keeps the last one after it was taken).
  bool received_ = false;
  std::atomic<uint64_t> refused_{ 0 };
  boost::recursive_mutex server_mutex_;
  std::unique_ptr<dynamic_reconfigure::Server<ReverseInterfaceConfig>> server_;
};

}  // namespace ur_reverse_interface
