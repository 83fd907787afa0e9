#include "ur_reverse_interface/nodelet/nodelet_parameters.h"

#include <ros/package.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <utility>

#include "ur_reverse_interface/core/protocol/read_timeout.h"
#include "ur_reverse_interface/core/protocol/robot_program.h"

namespace ur_reverse_interface
{
namespace
{
/// Logs @p message as an error and returns @p fallback.
template <typename T>
T replaced(const core::LogHandler& log, const std::string& message, T fallback)
{
  core::logTo(log, core::LogLevel::ERROR, message);
  return fallback;
}

/// @p seconds as a time in ms that validateConfirmationTimeout() takes, else the default (logged).
std::chrono::milliseconds confirmationTimeoutOf(double seconds, const core::LogHandler& log)
{
  core::DriverSettings with_timeout;
  with_timeout.confirmation_timeout =
      std::chrono::milliseconds(std::isfinite(seconds) && std::abs(seconds) < 1e6 ? std::llround(seconds * 1000.0) : 0);
  const core::Status usable = core::validateConfirmationTimeout(with_timeout);
  if (usable.ok())
  {
    return with_timeout.confirmation_timeout;
  }
  std::ostringstream message;
  message << "confirmation_timeout " << seconds << " s: " << usable.reason() << "; using "
          << core::DEFAULT_CONFIRMATION_TIMEOUT.count() << " ms";
  return replaced(log, message.str(), core::DEFAULT_CONFIRMATION_TIMEOUT);
}
}  // namespace

StaticParameters loadStaticParameters(ros::NodeHandle& nh, const core::LogHandler& log)
{
  StaticParameters parameters;
  const std::string tf_prefix = nh.param<std::string>("tf_prefix", "");
  parameters.joint_names = nh.param<std::vector<std::string>>("joint_names", mapping::defaultJointNames(tf_prefix));
  if (parameters.joint_names.size() != 6)
  {
    parameters.joint_names = replaced(log,
                                      "joint_names has " + std::to_string(parameters.joint_names.size()) +
                                          " entries; a UR arm has 6. Using the default names instead.",
                                      mapping::defaultJointNames(tf_prefix));
  }
  parameters.base_frame = nh.param<std::string>("base_frame", tf_prefix + "base");
  parameters.tool_frame = nh.param<std::string>("tool_frame", tf_prefix + "tool0_controller");
  parameters.publish_tcp_transform = nh.param<bool>("publish_tcp_transform", true);
  parameters.pace_streaming_by_robot = nh.param<bool>("pace_streaming_by_robot", true);
  core::DriverConfig& driver = parameters.driver_config;
  driver.bind_address = nh.param<std::string>("bind_address", "");
  const int step_time_ms = nh.param<int>("step_time_ms", 2);
  driver.step_time =
      step_time_ms <= 0 || step_time_ms > 200
          ? replaced(log,
                     "step_time_ms " + std::to_string(step_time_ms) + " is outside (0, 200]; using 2 ms (e-Series)",
                     core::E_SERIES_STEP_TIME)
          : std::chrono::milliseconds(step_time_ms);
  const int max_points = nh.param<int>("max_trajectory_points", 10000);
  parameters.max_trajectory_points = max_points > 0 ? static_cast<std::size_t>(max_points) : 1;
  driver.retry_interval = std::chrono::milliseconds(
      static_cast<int64_t>(1000.0 * std::max(0.1, nh.param<double>("bind_retry_interval", 1.0))));
  parameters.inline_command_callbacks = nh.param<bool>("inline_command_callbacks", true);
  parameters.hardware_id = nh.param<std::string>("hardware_id", "");
  driver.headless_mode = nh.param<bool>("headless_mode", false);
  const int secondary_port = nh.param<int>("secondary_interface_port", core::DEFAULT_SECONDARY_INTERFACE_PORT);
  driver.secondary_interface_port =
      secondary_port <= 0 || secondary_port > 65535
          ? replaced(log,
                     "secondary_interface_port " + std::to_string(secondary_port) + " is not a port; using " +
                         std::to_string(core::DEFAULT_SECONDARY_INTERFACE_PORT),
                     core::DEFAULT_SECONDARY_INTERFACE_PORT)
          : static_cast<uint16_t>(secondary_port);
  parameters.realtime_priority = nh.param<int>("realtime_priority", 80);
  if (parameters.realtime_priority < 0 || parameters.realtime_priority > 99)
  {
    parameters.realtime_priority = replaced(
        log, "realtime_priority " + std::to_string(parameters.realtime_priority) + " is outside [0, 99]; using 80", 80);
  }
  parameters.lock_memory = nh.param<bool>("lock_memory", false);
  parameters.confirmation_timeout =
      confirmationTimeoutOf(nh.param<double>("confirmation_timeout",
                                             std::chrono::duration<double>(core::DEFAULT_CONFIRMATION_TIMEOUT).count()),
                            log);
  parameters.trajectory_start_timeout =
      nh.param<double>("trajectory_start_timeout", core::DEFAULT_TRAJECTORY_START_TIMEOUT);
  if (!std::isfinite(parameters.trajectory_start_timeout) || parameters.trajectory_start_timeout <= 0.0)
  {
    std::ostringstream message;
    message << "trajectory_start_timeout " << parameters.trajectory_start_timeout << " s is not a positive time; using "
            << core::DEFAULT_TRAJECTORY_START_TIMEOUT << " s";
    parameters.trajectory_start_timeout = replaced(log, message.str(), core::DEFAULT_TRAJECTORY_START_TIMEOUT);
  }
  parameters.trajectory_start_tolerance =
      nh.param<double>("trajectory_start_tolerance", mapping::DEFAULT_TRAJECTORY_START_TOLERANCE);
  if (!std::isfinite(parameters.trajectory_start_tolerance) || parameters.trajectory_start_tolerance < 0.0)
  {
    std::ostringstream message;
    message << "trajectory_start_tolerance " << parameters.trajectory_start_tolerance
            << " rad is not a distance >= 0; using " << mapping::DEFAULT_TRAJECTORY_START_TOLERANCE << " rad";
    parameters.trajectory_start_tolerance = replaced(log, message.str(), mapping::DEFAULT_TRAJECTORY_START_TOLERANCE);
  }

  std::string script_file = nh.param<std::string>("script_file", "");
  if (script_file.empty())
  {
    script_file = ros::package::getPath("ur_reverse_interface") + "/urscript/external_control.urscript";
  }
  const core::Status loaded = core::loadRobotProgramTemplate(script_file, driver.program_template);
  if (!loaded.ok())
  {
    parameters.no_driver_reason = "no robot program: " + loaded.reason() + " (parameter script_file)";
  }
  return parameters;
}

#ifdef UR_REVERSE_INTERFACE_HAVE_CONTROL_MSGS
FollowJointTrajectoryServer::Settings trajectoryActionSettings(ros::NodeHandle& nh, const StaticParameters& parameters,
                                                               const core::LogHandler& log)
{
  FollowJointTrajectoryServer::Settings settings;
  settings.execution.joint_names = parameters.joint_names;
  settings.execution.max_points = parameters.max_trajectory_points;
  settings.execution.start_timeout = parameters.trajectory_start_timeout;
  settings.execution.step_time = std::chrono::duration<double>(parameters.driver_config.step_time).count();
  settings.defaults = mapping::defaultTrajectoryTolerances(
      [&nh](const std::string& name, double fallback) { return nh.param<double>(name, fallback); },
      parameters.joint_names, log);
  settings.feedback_rate = nh.param<double>("action_monitor_rate", 20.0);
  settings.start_tolerance = parameters.trajectory_start_tolerance;
  return settings;
}
#endif

ReconfigurableSettings::ReconfigurableSettings(ros::NodeHandle& nh, const StaticParameters& parameters,
                                               core::LogHandler log)
  : parameters_(parameters), log_(std::move(log))
{
  server_ = std::make_unique<dynamic_reconfigure::Server<ReverseInterfaceConfig>>(server_mutex_, nh);
  server_->setCallback([this](ReverseInterfaceConfig& config, uint32_t level) { onReconfigure(config, level); });
}

std::optional<ReverseInterfaceConfig> ReconfigurableSettings::takePending()
{
  std::lock_guard<std::mutex> lock(pending_mutex_);
  if (!pending_new_)
  {
    return std::nullopt;
  }
  pending_new_ = false;
  return pending_;
}

core::DriverSettings ReconfigurableSettings::driverSettingsOf(const ReverseInterfaceConfig& config) const
{
  core::DriverSettings settings;
  settings.reverse_port = static_cast<uint16_t>(config.reverse_port);
  settings.trajectory_port = static_cast<uint16_t>(config.trajectory_port);
  settings.script_sender_port = static_cast<uint16_t>(config.script_sender_port);
  settings.script_command_port = static_cast<uint16_t>(config.script_command_port);
  settings.robot_ip = config.robot_ip;
  settings.program.servoj_gain = config.servoj_gain;
  settings.program.servoj_lookahead_time = config.servoj_lookahead_time;
  settings.program.speedj_acceleration = config.speedj_acceleration;
  settings.program.speedl_acceleration = config.speedl_acceleration;
  settings.program.max_joint_speed = config.max_joint_speed;
  settings.program.robot_software_version = config.robot_software_version;
  settings.streaming.control_rate = config.control_rate;
  settings.streaming.robot_receive_timeout = std::chrono::milliseconds(config.robot_receive_timeout_ms);
  settings.streaming.keepalive_timeout = std::chrono::milliseconds(config.keepalive_timeout_ms);
  settings.streaming.command_timeout = std::chrono::milliseconds(config.command_timeout_ms);
  settings.streaming.realtime_priority = parameters_.realtime_priority;
  settings.streaming.lock_memory = parameters_.lock_memory;
  // Without robot_ip there is no robot to read the state from (the diagnostics say so).
  settings.robot_state.enabled = config.robot_state && !config.robot_ip.empty();
  settings.robot_state.port = static_cast<uint16_t>(config.rtde_port);
  settings.robot_state.frequency = config.robot_state_rate;
  settings.robot_state.pace_streaming = parameters_.pace_streaming_by_robot;
  settings.confirmation_timeout = parameters_.confirmation_timeout;
  return settings;
}

void ReconfigurableSettings::onReconfigure(ReverseInterfaceConfig& config, uint32_t)
{
  std::lock_guard<std::mutex> lock(pending_mutex_);
  const std::chrono::milliseconds step_time = parameters_.driver_config.step_time;
  // What stays in effect where a group of values is refused: the last accepted values, or before any the defaults
  // with the robot generation's own timing (the parameter server's are the refused ones).
  ReverseInterfaceConfig kept = received_ ? pending_ : ReverseInterfaceConfig::__getDefault__();
  if (!received_)
  {
    kept.control_rate = 1000.0 / static_cast<double>(step_time.count());
    kept.robot_receive_timeout_ms = static_cast<int>(core::shippedRobotReceiveTimeout(step_time).count());
  }
  // The driver's own rules, a group at a time; a refused group goes back to what stays in effect, and the caller's
  // reconfigure result shows that. The other groups' changes are taken.
  const auto refuse = [&](const char* what, const core::Status& why, const std::string& kept_values) {
    ++refused_;
    core::logTo(log_, core::LogLevel::ERROR,
                std::string("refused the ") + what + ": " + why.reason() + "; keeping " + kept_values);
  };
  // Each group's rules look at its own values only, so one check of the settings as asked serves all three.
  const core::DriverSettings wanted = driverSettingsOf(config);
  const core::Status streaming = core::validateStreamingConfig(wanted.streaming, step_time);
  if (!streaming.ok())
  {
    config.control_rate = kept.control_rate;
    config.robot_receive_timeout_ms = kept.robot_receive_timeout_ms;
    config.keepalive_timeout_ms = kept.keepalive_timeout_ms;
    config.command_timeout_ms = kept.command_timeout_ms;
    std::ostringstream values;
    values << "control_rate " << kept.control_rate << " Hz, robot_receive_timeout_ms " << kept.robot_receive_timeout_ms
           << ", keepalive_timeout_ms " << kept.keepalive_timeout_ms << ", command_timeout_ms "
           << kept.command_timeout_ms;
    refuse("streaming settings", streaming, values.str());
  }
  const core::Status program = core::validateRobotProgramTuning(wanted.program);
  // Before any program settings were in effect (none yet, or only refused ones) there is nothing to keep: a robot
  // declared too old, say, must not be served the defaults' program. The driver refuses them and keeps its servers
  // down with the reason (diagnostics).
  const bool program_kept = received_ && core::validateRobotProgramTuning(driverSettingsOf(kept).program).ok();
  if (!program.ok() && program_kept)
  {
    config.servoj_gain = kept.servoj_gain;
    config.servoj_lookahead_time = kept.servoj_lookahead_time;
    config.speedj_acceleration = kept.speedj_acceleration;
    config.speedl_acceleration = kept.speedl_acceleration;
    config.max_joint_speed = kept.max_joint_speed;
    config.robot_software_version = kept.robot_software_version;
    std::ostringstream values;
    values << "servoj_gain " << kept.servoj_gain << ", servoj_lookahead_time " << kept.servoj_lookahead_time
           << ", speedj_acceleration " << kept.speedj_acceleration << ", speedl_acceleration "
           << kept.speedl_acceleration << ", max_joint_speed " << kept.max_joint_speed << ", robot_software_version '"
           << kept.robot_software_version << "'";
    refuse("robot program settings", program, values.str());
  }
  const core::Status robot_state = core::validateRobotStateSettings(wanted);
  if (!robot_state.ok())
  {
    config.robot_state = kept.robot_state;
    config.robot_state_rate = kept.robot_state_rate;
    std::ostringstream values;
    values << "robot_state " << (kept.robot_state ? "on" : "off") << ", robot_state_rate " << kept.robot_state_rate
           << " Hz";
    refuse("robot state settings", robot_state, values.str());
  }
  received_ = true;
  pending_ = config;
  pending_new_ = true;
}

}  // namespace ur_reverse_interface
