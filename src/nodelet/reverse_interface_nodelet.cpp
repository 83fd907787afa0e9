#include "ur_reverse_interface/nodelet/reverse_interface_nodelet.h"

#include <ros/package.h>
#include <std_msgs/Bool.h>
#include <std_msgs/Float64.h>
#include <tf2_eigen/tf2_eigen.h>

#include <chrono>
#include <cmath>
#include <pluginlib/class_list_macros.hpp>
#include <sstream>

#include "ur_reverse_interface/ControlModeState.h"
#include "ur_reverse_interface/ReverseFrameStamped.h"
#include "ur_reverse_interface/TrajectoryExecutionResult.h"
#include "ur_reverse_interface/core/read_timeout.h"
#include "ur_reverse_interface/core/realtime_thread.h"
#include "ur_reverse_interface/core/robot_program.h"
#include "ur_reverse_interface/ros/robot_state_mapping.h"

namespace ur_reverse_interface
{
using mapping::MappingResult;
using mapping::Rejection;

namespace
{
constexpr std::chrono::milliseconds STATUS_PERIOD{ 50 };
}  // namespace

ReverseInterfaceNodelet::ReverseInterfaceNodelet() = default;

ReverseInterfaceNodelet::~ReverseInterfaceNodelet()
{
  // No new input may arrive while the driver goes; in-flight callbacks finish before the driver's lock is free.
  for (ros::Subscriber* subscriber :
       { &joint_command_subscriber_, &twist_command_subscriber_, &twist_stamped_command_subscriber_,
         &pose_command_subscriber_, &joint_trajectory_subscriber_ })
  {
    subscriber->shutdown();
  }
  command_thread_running_ = false;
  if (command_thread_.joinable())
  {
    command_thread_.join();  // no command callback runs from here on
  }
  for (ros::ServiceServer* service : { &cancel_trajectory_service_, &set_freedrive_service_, &stop_service_,
                                       &stop_program_service_, &resend_program_service_ })
  {
    service->shutdown();
  }
  if (script_command_services_)
  {
    script_command_services_->shutdown();
  }
#ifdef UR_REVERSE_INTERFACE_HAVE_CONTROL_MSGS
  if (trajectory_action_)
  {
    trajectory_action_->shutdown();
  }
#endif
  // Stops the status and the goal's wakes: none runs from here on.
  if (ros_timers_)
  {
    ros_timers_->stop();
  }
  driver_.reset();
  publishBoundPorts();  // the ports are free: bound_ports goes
}

core::LogHandler ReverseInterfaceNodelet::logHandler()
{
  return [this](core::LogLevel level, const std::string& message) {
    switch (level)
    {
      case core::LogLevel::DEBUG:
        NODELET_DEBUG_STREAM(message);
        break;
      case core::LogLevel::INFO:
        NODELET_INFO_STREAM(message);
        break;
      case core::LogLevel::WARN:
        NODELET_WARN_STREAM(message);
        break;
      case core::LogLevel::ERROR:
        NODELET_ERROR_STREAM(message);
        break;
    }
  };
}

core::DriverCallbacks ReverseInterfaceNodelet::driverCallbacks()
{
  core::DriverCallbacks callbacks;
  callbacks.on_robot_program_state = [this](bool connected) { onRobotProgramState(connected); };
  callbacks.on_trajectory_result = [this](core::TrajectoryResult result, const std::string& reason, uint64_t owner) {
    onTrajectoryResult(result, reason, owner);
  };
  callbacks.on_trajectory_started = [this](uint64_t owner, std::optional<uint64_t>) { onTrajectoryStarted(owner); };
  callbacks.on_frame_sent = [this](const core::ReverseFrame& frame) { onFrameSent(frame); };
  callbacks.on_servers_changed = [this](const core::ServerPorts& ports) { onServersChanged(ports); };
  callbacks.on_tool_contact_result = [this](core::ToolContactResult result, const std::string& reason) {
    script_command_services_->onToolContactResult(result, reason);
  };
  callbacks.on_robot_state = [this](const core::rtde::RobotState& state, bool safety_stopped) {
    publishRobotState(state, safety_stopped);
#ifdef UR_REVERSE_INTERFACE_HAVE_CONTROL_MSGS
    trajectory_action_->onRobotState(state);
#endif
  };
  callbacks.on_robot_state_stream = [this](bool streaming, const std::string&) {
    onRobotStateStream(streaming);
#ifdef UR_REVERSE_INTERFACE_HAVE_CONTROL_MSGS
    trajectory_action_->onRobotStateStream(streaming);
#endif
  };
  return callbacks;
}

void ReverseInterfaceNodelet::onInit()
{
  ros::NodeHandle& nh = getPrivateNodeHandle();
  loadStaticParameters();
  ros_timers_ = std::make_shared<core::IoThread>("ur_ros_timers", logHandler());

  robot_program_running_publisher_ = nh.advertise<std_msgs::Bool>("robot_program_running", 1, true);
  control_mode_publisher_ = nh.advertise<ControlModeState>("control_mode", 1, true);
  trajectory_result_publisher_ = nh.advertise<TrajectoryExecutionResult>("trajectory_result", 10);
  sent_frames_publisher_ = nh.advertise<ReverseFrameStamped>("sent_frames", 1000);
  joint_state_publisher_ = getNodeHandle().advertise<sensor_msgs::JointState>("joint_states", 100);
  speed_scaling_publisher_ = nh.advertise<std_msgs::Float64>("speed_scaling_factor", 100);
  robot_status_publisher_ = nh.advertise<RobotStatus>("robot_status", 1, true);
  tf_broadcaster_ = std::make_unique<tf2_ros::TransformBroadcaster>();
  std_msgs::Bool not_running;
  robot_program_running_publisher_.publish(not_running);

  tf_buffer_ = std::make_unique<tf2_ros::Buffer>();
  tf_listener_ = std::make_unique<tf2_ros::TransformListener>(*tf_buffer_, getNodeHandle(), false);

  diagnostics_ = std::make_unique<diagnostic_updater::Updater>(getNodeHandle(), nh, getName());
  diagnostics_->setHardwareID(hardwareId(""));
  diagnostics_->add("reverse interface", this, &ReverseInterfaceNodelet::updateDiagnostics);

  driver_config_.log_handler = logHandler();
  script_command_services_ = std::make_unique<ScriptCommandServices>(
      [this](const std::string& frame, Eigen::Isometry3d& base_from_frame, std::string& error) {
        return lookupRotation(frame, base_from_frame, error);
      },
      [this](Rejection rejection, const std::string& input, const std::string& message) {
        reject(rejection, input, message);
      });
#ifdef UR_REVERSE_INTERFACE_HAVE_CONTROL_MSGS
  FollowJointTrajectoryServer::Settings action_settings;
  action_settings.execution.joint_names = joint_names_;
  action_settings.execution.max_points = max_trajectory_points_;
  action_settings.execution.start_timeout = trajectory_start_timeout_;
  action_settings.execution.step_time = std::chrono::duration<double>(driver_config_.step_time).count();
  action_settings.defaults = mapping::defaultTrajectoryTolerances(
      [&nh](const std::string& name, double fallback) { return nh.param<double>(name, fallback); }, joint_names_,
      logHandler());
  action_settings.feedback_rate = nh.param<double>("action_monitor_rate", 20.0);
  action_settings.start_tolerance = trajectory_start_tolerance_;
  trajectory_action_ = std::make_unique<FollowJointTrajectoryServer>(
      action_settings,
      [this](const std::vector<core::TrajectoryPoint>& points, uint64_t owner) {
        return startTrajectory(points, owner);
      },
      [this](uint64_t owner) { return cancelTrajectoryOf(owner); },
      [this](Rejection rejection, const std::string& input, const std::string& message) {
        reject(rejection, input, message);
      },
      logHandler());
#endif
  if (no_driver_reason_.empty())
  {
    driver_ = std::make_unique<core::Driver>(driver_config_, driverCallbacks());
  }

  reconfigure_server_ = std::make_unique<dynamic_reconfigure::Server<ReverseInterfaceConfig>>(reconfigure_mutex_, nh);
  reconfigure_server_->setCallback(
      [this](ReverseInterfaceConfig& config, uint32_t level) { onReconfigure(config, level); });
  applyPendingConfig();
  publishBoundPorts();

  // Inputs last: nothing arrives before the servers exist.
  const ros::TransportHints hints = ros::TransportHints().tcpNoDelay();
  ros::NodeHandle command_nh(nh);
  inline_command_queue_ = std::make_unique<mapping::InlineCallbackQueue>(command_queue_);
  if (inline_commands_)
  {
    command_nh.setCallbackQueue(inline_command_queue_.get());
  }
  else
  {
    command_nh.setCallbackQueue(&command_queue_);
  }
  joint_command_subscriber_ =
      command_nh.subscribe("joint_command", 1, &ReverseInterfaceNodelet::onJointCommand, this, hints);
  twist_command_subscriber_ =
      command_nh.subscribe("twist_command", 1, &ReverseInterfaceNodelet::onTwistCommand, this, hints);
  twist_stamped_command_subscriber_ =
      command_nh.subscribe("twist_stamped_command", 1, &ReverseInterfaceNodelet::onTwistStampedCommand, this, hints);
  pose_command_subscriber_ =
      command_nh.subscribe("pose_command", 1, &ReverseInterfaceNodelet::onPoseCommand, this, hints);
  command_thread_running_ = true;
  command_thread_ = std::thread([this] { runCommandThread(); });
  joint_trajectory_subscriber_ =
      nh.subscribe("joint_trajectory", 10, &ReverseInterfaceNodelet::onJointTrajectory, this);
  cancel_trajectory_service_ =
      nh.advertiseService("cancel_trajectory", &ReverseInterfaceNodelet::onCancelTrajectory, this);
  set_freedrive_service_ = nh.advertiseService("set_freedrive", &ReverseInterfaceNodelet::onSetFreedrive, this);
  stop_service_ = nh.advertiseService("stop", &ReverseInterfaceNodelet::onStop, this);
  stop_program_service_ = nh.advertiseService("stop_program", &ReverseInterfaceNodelet::onStopProgram, this);
  resend_program_service_ =
      nh.advertiseService("resend_robot_program", &ReverseInterfaceNodelet::onResendRobotProgram, this);
  script_command_services_->start(nh, driver_.get(), no_driver_reason_);
#ifdef UR_REVERSE_INTERFACE_HAVE_CONTROL_MSGS
  trajectory_action_->start(nh, driver_.get(), no_driver_reason_, *ros_timers_);
#endif
  status_timer_ = std::make_unique<core::IoTimer>(*ros_timers_, [this] { onStatusDue(); });
  ros_timers_->post([this] { status_timer_->armAt(std::chrono::steady_clock::now() + STATUS_PERIOD); });
}

void ReverseInterfaceNodelet::onStatusDue()
{
  try
  {
    onStatusTimer();
  }
  catch (const std::exception& error)
  {
    // Logged, and the status goes on: one failed update must not end them all.
    NODELET_ERROR_STREAM("the status update failed: " << error.what());
  }
  // On the period's grid; a period missed (a slow reconfigure) is not made up for with a burst.
  const auto now = std::chrono::steady_clock::now();
  const auto next = status_timer_->expiry() + STATUS_PERIOD;
  status_timer_->armAt(next > now ? next : now + STATUS_PERIOD);
}

bool ReverseInterfaceNodelet::onResendRobotProgram(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response)
{
  const core::Status sent = driver_ ? driver_->sendProgramToRobot() : core::Status::failure(no_driver_reason_);
  if (!sent.ok())
  {
    NODELET_WARN_STREAM("resend_robot_program: " << sent.reason());
  }
  return answer(response, sent, "sent the robot program to the secondary interface");
}

void ReverseInterfaceNodelet::runCommandThread()
{
  core::nameThisThread("ur_commands");
  // One below the streaming thread; no timer slack to change (it waits on a queue, not on deadlines), no mlockall
  // (the streaming thread's business).
  const std::string scheduling =
      core::applyRealtimeSettings(realtime_priority_ > 1 ? realtime_priority_ - 1 : 0, false, false).summary;
  NODELET_INFO_STREAM("command thread: " << scheduling);
  {
    std::lock_guard<std::mutex> lock(command_thread_mutex_);
    command_thread_scheduling_ = scheduling;
  }
  while (command_thread_running_ && ros::ok())
  {
    command_queue_.callAvailable(ros::WallDuration(0.1));
  }
}

void ReverseInterfaceNodelet::loadStaticParameters()
{
  ros::NodeHandle& nh = getPrivateNodeHandle();
  const std::string tf_prefix = nh.param<std::string>("tf_prefix", "");
  joint_names_ = nh.param<std::vector<std::string>>("joint_names", mapping::defaultJointNames(tf_prefix));
  if (joint_names_.size() != 6)
  {
    NODELET_ERROR_STREAM("joint_names has " << joint_names_.size()
                                            << " entries; a UR arm has 6. Using the default names instead.");
    joint_names_ = mapping::defaultJointNames(tf_prefix);
  }
  base_frame_ = nh.param<std::string>("base_frame", tf_prefix + "base");
  tool_frame_ = nh.param<std::string>("tool_frame", tf_prefix + "tool0_controller");
  publish_tcp_transform_ = nh.param<bool>("publish_tcp_transform", true);
  pace_streaming_by_robot_ = nh.param<bool>("pace_streaming_by_robot", true);
  driver_config_.bind_address = nh.param<std::string>("bind_address", "");
  const int step_time_ms = nh.param<int>("step_time_ms", 2);
  if (step_time_ms <= 0 || step_time_ms > 200)
  {
    NODELET_ERROR_STREAM("step_time_ms " << step_time_ms << " is outside (0, 200]; using 2 ms (e-Series)");
    driver_config_.step_time = core::E_SERIES_STEP_TIME;
  }
  else
  {
    driver_config_.step_time = std::chrono::milliseconds(step_time_ms);
  }
  const int max_points = nh.param<int>("max_trajectory_points", 10000);
  max_trajectory_points_ = max_points > 0 ? static_cast<std::size_t>(max_points) : 1;
  driver_config_.retry_interval = std::chrono::milliseconds(
      static_cast<int64_t>(1000.0 * std::max(0.1, nh.param<double>("bind_retry_interval", 1.0))));
  inline_commands_ = nh.param<bool>("inline_command_callbacks", true);
  hardware_id_ = nh.param<std::string>("hardware_id", "");
  driver_config_.headless_mode = nh.param<bool>("headless_mode", false);
  const int secondary_port = nh.param<int>("secondary_interface_port", core::DEFAULT_SECONDARY_INTERFACE_PORT);
  if (secondary_port <= 0 || secondary_port > 65535)
  {
    NODELET_ERROR_STREAM("secondary_interface_port " << secondary_port << " is not a port; using "
                                                     << core::DEFAULT_SECONDARY_INTERFACE_PORT);
  }
  else
  {
    driver_config_.secondary_interface_port = static_cast<uint16_t>(secondary_port);
  }
  realtime_priority_ = nh.param<int>("realtime_priority", 80);
  if (realtime_priority_ < 0 || realtime_priority_ > 99)
  {
    NODELET_ERROR_STREAM("realtime_priority " << realtime_priority_ << " is outside [0, 99]; using 80");
    realtime_priority_ = 80;
  }
  lock_memory_ = nh.param<bool>("lock_memory", false);
  const double confirmation_timeout = nh.param<double>(
      "confirmation_timeout", std::chrono::duration<double>(core::DEFAULT_CONFIRMATION_TIMEOUT).count());
  core::DriverSettings with_timeout;
  with_timeout.confirmation_timeout =
      std::chrono::milliseconds(std::isfinite(confirmation_timeout) && std::abs(confirmation_timeout) < 1e6
                                    ? std::llround(confirmation_timeout * 1000.0)
                                    : 0);
  const core::Status timeout_usable = core::validateConfirmationTimeout(with_timeout);
  if (!timeout_usable.ok())
  {
    NODELET_ERROR_STREAM("confirmation_timeout " << confirmation_timeout << " s: " << timeout_usable.reason()
                                                 << "; using " << core::DEFAULT_CONFIRMATION_TIMEOUT.count() << " ms");
    with_timeout.confirmation_timeout = core::DEFAULT_CONFIRMATION_TIMEOUT;
  }
  confirmation_timeout_ = with_timeout.confirmation_timeout;
  trajectory_start_timeout_ = nh.param<double>("trajectory_start_timeout", core::DEFAULT_TRAJECTORY_START_TIMEOUT);
  if (!std::isfinite(trajectory_start_timeout_) || trajectory_start_timeout_ <= 0.0)
  {
    NODELET_ERROR_STREAM("trajectory_start_timeout " << trajectory_start_timeout_ << " s is not a positive time; using "
                                                     << core::DEFAULT_TRAJECTORY_START_TIMEOUT << " s");
    trajectory_start_timeout_ = core::DEFAULT_TRAJECTORY_START_TIMEOUT;
  }
  trajectory_start_tolerance_ =
      nh.param<double>("trajectory_start_tolerance", mapping::DEFAULT_TRAJECTORY_START_TOLERANCE);
  if (!std::isfinite(trajectory_start_tolerance_) || trajectory_start_tolerance_ < 0.0)
  {
    NODELET_ERROR_STREAM("trajectory_start_tolerance " << trajectory_start_tolerance_
                                                       << " rad is not a distance >= 0; using "
                                                       << mapping::DEFAULT_TRAJECTORY_START_TOLERANCE << " rad");
    trajectory_start_tolerance_ = mapping::DEFAULT_TRAJECTORY_START_TOLERANCE;
  }

  script_file_ = nh.param<std::string>("script_file", "");
  if (script_file_.empty())
  {
    script_file_ = ros::package::getPath("ur_reverse_interface") + "/urscript/external_control.urscript";
  }
  const core::Status loaded = core::loadRobotProgramTemplate(script_file_, driver_config_.program_template);
  if (!loaded.ok())
  {
    no_driver_reason_ = "no robot program: " + loaded.reason() + " (parameter script_file)";
    NODELET_FATAL_STREAM("cannot start: " << no_driver_reason_);
  }
}

core::DriverSettings ReverseInterfaceNodelet::driverSettingsOf(const ReverseInterfaceConfig& config) const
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
  settings.streaming.realtime_priority = realtime_priority_;
  settings.streaming.lock_memory = lock_memory_;
  // Without robot_ip there is no robot to read the state from (updateDiagnostics() says so).
  settings.robot_state.enabled = config.robot_state && !config.robot_ip.empty();
  settings.robot_state.port = static_cast<uint16_t>(config.rtde_port);
  settings.robot_state.frequency = config.robot_state_rate;
  settings.robot_state.pace_streaming = pace_streaming_by_robot_;
  settings.confirmation_timeout = confirmation_timeout_;
  return settings;
}

void ReverseInterfaceNodelet::onReconfigure(ReverseInterfaceConfig& config, uint32_t)
{
  std::lock_guard<std::mutex> lock(pending_mutex_);
  const std::chrono::milliseconds step_time = driver_config_.step_time;
  // What stays in effect where a group of values is refused: the last accepted values, or before any the defaults
  // with the robot generation's own timing (the parameter server's are the refused ones).
  ReverseInterfaceConfig kept = config_received_ ? pending_config_ : ReverseInterfaceConfig::__getDefault__();
  if (!config_received_)
  {
    kept.control_rate = 1000.0 / static_cast<double>(step_time.count());
    kept.robot_receive_timeout_ms = static_cast<int>(core::shippedRobotReceiveTimeout(step_time).count());
  }
  // The driver's own rules, a group at a time; a refused group goes back to what stays in effect, and the caller's
  // reconfigure result shows that. The other groups' changes are taken.
  const auto refuse = [&](const char* what, const core::Status& why, const std::string& kept_values) {
    ++refused_settings_;
    NODELET_ERROR_STREAM("refused the " << what << ": " << why.reason() << "; keeping " << kept_values);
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
  const bool program_kept = config_received_ && core::validateRobotProgramTuning(driverSettingsOf(kept).program).ok();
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
  config_received_ = true;
  pending_config_ = config;
  config_pending_ = true;
}

std::string ReverseInterfaceNodelet::hardwareId(const std::string& robot_ip) const
{
  if (!hardware_id_.empty())
  {
    return hardware_id_;
  }
  return robot_ip.empty() ? "UR arm of " + getName() : "UR arm at " + robot_ip;
}

void ReverseInterfaceNodelet::applyPendingConfig()
{
  ReverseInterfaceConfig config;
  {
    std::lock_guard<std::mutex> lock(pending_mutex_);
    if (!config_pending_)
    {
      return;
    }
    config = pending_config_;
    config_pending_ = false;
  }
  diagnostics_->setHardwareID(hardwareId(config.robot_ip));
  robot_state_without_robot_ip_ = config.robot_state && config.robot_ip.empty();
  if (robot_state_without_robot_ip_)
  {
    NODELET_WARN("robot_state is on but robot_ip is empty: the robot's state (joint_states, robot_status) is not read; "
                 "set robot_ip to the robot's address");
  }
  if (driver_)
  {
    // A refusal or a failed start is logged by the driver, and a failed start retried by it.
    static_cast<void>(driver_->configure(driverSettingsOf(config)));
  }
}

void ReverseInterfaceNodelet::publishRobotState(const core::rtde::RobotState& state, bool safety_stopped)
{
  const ros::Time now = ros::Time::now();
  joint_state_publisher_.publish(mapping::jointStateOf(state, joint_names_, now));
  if (publish_tcp_transform_)
  {
    tf_broadcaster_->sendTransform(mapping::tcpTransformOf(state, base_frame_, tool_frame_, now));
  }
  std_msgs::Float64 factor;
  factor.data = core::rtde::speedScalingFactor(state);
  speed_scaling_publisher_.publish(factor);
  publishRobotStatus(mapping::robotStatusOf(state, safety_stopped, true, now));
}

void ReverseInterfaceNodelet::onRobotStateStream(bool streaming)
{
  RobotStatus status;
  {
    std::lock_guard<std::mutex> lock(robot_status_mutex_);
    status = last_robot_status_;
  }
  status.streaming = streaming;
  status.header.stamp = ros::Time::now();
  publishRobotStatus(status);
}

void ReverseInterfaceNodelet::publishRobotStatus(const RobotStatus& status)
{
  {
    std::lock_guard<std::mutex> lock(robot_status_mutex_);
    if (robot_status_published_ && mapping::sameStatus(status, last_robot_status_))
    {
      return;
    }
    robot_status_published_ = true;
    last_robot_status_ = status;
  }
  robot_status_publisher_.publish(status);
}

void ReverseInterfaceNodelet::onServersChanged(const core::ServerPorts& ports)
{
  // Called under the driver's lock: the parameter server call (a round trip to the master) waits for the status timer.
  std::lock_guard<std::mutex> lock(bound_ports_mutex_);
  bound_ports_ = ports;
  bound_ports_changed_ = true;
}

void ReverseInterfaceNodelet::publishBoundPorts()
{
  core::ServerPorts ports;
  {
    std::lock_guard<std::mutex> lock(bound_ports_mutex_);
    if (!bound_ports_changed_)
    {
      return;
    }
    bound_ports_changed_ = false;
    ports = bound_ports_;
  }
  if (ports.reverse == 0)
  {
    getPrivateNodeHandle().deleteParam("bound_ports");
    return;
  }
  // One struct in one call: a reader never sees the new reverse port next to the old trajectory port.
  XmlRpc::XmlRpcValue bound_ports;
  bound_ports["reverse"] = static_cast<int>(ports.reverse);
  bound_ports["trajectory"] = static_cast<int>(ports.trajectory);
  bound_ports["script_sender"] = static_cast<int>(ports.script_sender);
  bound_ports["script_command"] = static_cast<int>(ports.script_command);
  getPrivateNodeHandle().setParam("bound_ports", bound_ports);
}

void ReverseInterfaceNodelet::onFrameSent(const core::ReverseFrame& frame)
{
  if (!monitor_frames_)
  {
    return;
  }
  const int64_t now_ns =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
  // One producer at a time: the driver reports one frame at a time.
  if (!sent_frames_.push(MonitoredFrame{ frame, now_ns }))
  {
    ++monitor_overflows_;
  }
}

void ReverseInterfaceNodelet::reject(Rejection rejection, const std::string& input, const std::string& message)
{
  const std::size_t index = static_cast<std::size_t>(rejection);
  ++rejections_[index];
  rejection_throttles_[index].log(logHandler(), core::LogLevel::ERROR, [&] {
    return "refused " + input + ": " + message + " (" + mapping::toString(rejection) + "); nothing was sent";
  });
}

void ReverseInterfaceNodelet::sendRealtime(core::ControlMode mode, const core::Vector6d& values,
                                           core::StreamingLoop::Clock::time_point at)
{
  if (!driver_)
  {
    reject(Rejection::NO_ROBOT, core::toString(mode), no_driver_reason_);
    return;
  }
  const core::Status status = driver_->setRealtimeCommand(mode, values, at);
  if (!status.ok())
  {
    reject(driver_->robotConnected() ? Rejection::COMMAND_REFUSED : Rejection::NO_ROBOT, core::toString(mode),
           status.reason());
  }
}

void ReverseInterfaceNodelet::onJointCommand(const sensor_msgs::JointState::ConstPtr& message)
{
  const auto received = core::StreamingLoop::Clock::now();
  core::ControlMode mode = core::ControlMode::IDLE;
  core::Vector6d values;
  const MappingResult result = mapping::mapJointState(*message, joint_names_, mode, values);
  if (!result.ok())
  {
    reject(result.rejection, "a joint_command", result.message);
    return;
  }
  sendRealtime(mode, values, received);
}

void ReverseInterfaceNodelet::onTwistCommand(const geometry_msgs::Twist::ConstPtr& message)
{
  const auto received = core::StreamingLoop::Clock::now();
  core::Vector6d values;
  const MappingResult result = mapping::mapTwist(*message, Eigen::Matrix3d::Identity(), values);
  if (!result.ok())
  {
    reject(result.rejection, "a twist_command", result.message);
    return;
  }
  sendRealtime(core::ControlMode::SPEEDL, values, received);
}

bool ReverseInterfaceNodelet::lookupRotation(const std::string& frame, Eigen::Isometry3d& base_from_frame,
                                             std::string& error)
{
  if (frame.empty())
  {
    error = "header.frame_id is empty";
    return false;
  }
  if (frame == base_frame_)
  {
    base_from_frame = Eigen::Isometry3d::Identity();
    return true;
  }
  try
  {
    base_from_frame = tf2::transformToEigen(tf_buffer_->lookupTransform(base_frame_, frame, ros::Time(0)));
    return true;
  }
  catch (const tf2::TransformException& exception)
  {
    error = "no transform from '" + frame + "' to '" + base_frame_ + "': " + exception.what();
    return false;
  }
}

template <typename Map>
void ReverseInterfaceNodelet::sendStamped(const std::string& frame, const char* input, core::ControlMode mode,
                                          const Map& map)
{
  const auto received = core::StreamingLoop::Clock::now();
  Eigen::Isometry3d base_from_frame;
  std::string error;
  if (!lookupRotation(frame, base_from_frame, error))
  {
    reject(Rejection::TRANSFORM_UNAVAILABLE, input, error);
    return;
  }
  core::Vector6d values;
  const MappingResult result = map(base_from_frame, values);
  if (!result.ok())
  {
    reject(result.rejection, input, result.message);
    return;
  }
  sendRealtime(mode, values, received);
}

void ReverseInterfaceNodelet::onTwistStampedCommand(const geometry_msgs::TwistStamped::ConstPtr& message)
{
  sendStamped(message->header.frame_id, "a twist_stamped_command", core::ControlMode::SPEEDL,
              [&](const Eigen::Isometry3d& base_from_frame, core::Vector6d& values) {
                return mapping::mapTwist(message->twist, base_from_frame.rotation(), values);
              });
}

void ReverseInterfaceNodelet::onPoseCommand(const geometry_msgs::PoseStamped::ConstPtr& message)
{
  sendStamped(message->header.frame_id, "a pose_command", core::ControlMode::POSE,
              [&](const Eigen::Isometry3d& base_from_frame, core::Vector6d& values) {
                return mapping::mapPose(message->pose, base_from_frame, values);
              });
}

void ReverseInterfaceNodelet::onJointTrajectory(const trajectory_msgs::JointTrajectory::ConstPtr& message)
{
  std::vector<core::TrajectoryPoint> points;
  const MappingResult result = mapping::mapJointTrajectory(*message, joint_names_, max_trajectory_points_, points);
  if (!result.ok())
  {
    reject(result.rejection, "a joint_trajectory", result.message);
    return;
  }
  if (!driver_)
  {
    reject(Rejection::NO_ROBOT, "a joint_trajectory", no_driver_reason_);
    return;
  }
  const core::Status started = startTrajectory(points, 0);
  if (!started.ok())
  {
    reject(driver_->trajectoryConnected() ? Rejection::COMMAND_REFUSED : Rejection::NO_ROBOT, "a joint_trajectory",
           started.reason());
    return;
  }
  NODELET_INFO_STREAM("executing a trajectory of " << points.size() << " points");
}

core::Status ReverseInterfaceNodelet::startTrajectory(const std::vector<core::TrajectoryPoint>& points, uint64_t owner)
{
  return driver_->executeTrajectory(points, owner);
}

void ReverseInterfaceNodelet::onTrajectoryStarted(uint64_t owner)
{
#ifdef UR_REVERSE_INTERFACE_HAVE_CONTROL_MSGS
  if (owner == 0)
  {
    // Under the driver's trajectory lock: no goal can start between this trajectory and the goal's end.
    trajectory_action_->onTopicTrajectoryStarted();
  }
#else
  static_cast<void>(owner);  // no action to tell
#endif
}

core::Status ReverseInterfaceNodelet::cancelTrajectoryOf(uint64_t owner)
{
  return driver_ ? driver_->cancelTrajectoryOf(owner) : core::Status::failure(no_driver_reason_);
}

template <typename Response>
bool ReverseInterfaceNodelet::answer(Response& response, const core::Status& status, const char* done)
{
  response.success = status.ok();
  response.message = status.ok() ? done : status.reason();
  return true;
}

bool ReverseInterfaceNodelet::onCancelTrajectory(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response)
{
  return answer(response, driver_ ? driver_->cancelTrajectory() : core::Status::failure(no_driver_reason_),
                "trajectory cancel sent");
}

bool ReverseInterfaceNodelet::onSetFreedrive(std_srvs::SetBool::Request& request, std_srvs::SetBool::Response& response)
{
  return answer(response, driver_ ? driver_->setFreedrive(request.data) : core::Status::failure(no_driver_reason_),
                request.data ? "freedrive started" : "freedrive stopped");
}

bool ReverseInterfaceNodelet::onStop(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response)
{
  return answer(response, driver_ ? driver_->stopMotion() : core::Status::failure(no_driver_reason_),
                "switched to IDLE");
}

bool ReverseInterfaceNodelet::onStopProgram(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response)
{
  return answer(response, driver_ ? driver_->stopProgram() : core::Status::failure(no_driver_reason_),
                "STOPPED sent: the robot program exits");
}

void ReverseInterfaceNodelet::onRobotProgramState(bool running)
{
  std_msgs::Bool message;
  message.data = running;
  robot_program_running_publisher_.publish(message);
}

void ReverseInterfaceNodelet::onTrajectoryResult(core::TrajectoryResult result, const std::string& reason,
                                                 uint64_t owner)
{
  TrajectoryExecutionResult message;
  message.header.stamp = ros::Time::now();
  message.result = static_cast<int32_t>(result);
  message.name = core::toString(result);
  message.reason = reason.empty() ? std::string("reported by the robot program") : reason;
  trajectory_result_publisher_.publish(message);
#ifdef UR_REVERSE_INTERFACE_HAVE_CONTROL_MSGS
  if (owner != 0)
  {
    trajectory_action_->onTrajectoryResult(owner, result, reason);
  }
#else
  static_cast<void>(owner);  // no action to pass it to
#endif
}

void ReverseInterfaceNodelet::onStatusTimer()
{
  applyPendingConfig();
  publishBoundPorts();

  monitor_frames_ = sent_frames_publisher_.getNumSubscribers() > 0;
  MonitoredFrame sent;
  while (sent_frames_.pop(sent))
  {
    if (!monitor_frames_)
    {
      continue;  // nobody listens any more; empty the queue
    }
    ReverseFrameStamped message;
    message.header.stamp.fromNSec(static_cast<uint64_t>(sent.sent_ns));
    message.mode = sent.frame[core::FRAME_CONTROL_MODE_INDEX];
    core::ControlMode mode = core::ControlMode::UNINITIALIZED;
    message.mode_name = core::controlModeFromWire(message.mode, mode) ? core::toString(mode) : "INVALID";
    message.read_timeout_ms = sent.frame[core::FRAME_READ_TIMEOUT_INDEX];
    for (std::size_t i = 0; i < 6; ++i)
    {
      message.fields[i] = sent.frame[core::FRAME_FIRST_VALUE_INDEX + i];
      message.values[i] = core::scaleFromWire(message.fields[i]);
    }
    sent_frames_publisher_.publish(message);
  }

  const int32_t mode = static_cast<int32_t>(driver_ ? driver_->activeMode() : core::ControlMode::UNINITIALIZED);
  if (mode != published_mode_)
  {
    published_mode_ = mode;
    ControlModeState message;
    message.header.stamp = ros::Time::now();
    message.mode = mode;
    message.name = core::toString(static_cast<core::ControlMode>(mode));
    control_mode_publisher_.publish(message);
  }
  diagnostics_->update();
}

void ReverseInterfaceNodelet::updateDiagnostics(diagnostic_updater::DiagnosticStatusWrapper& status)
{
  if (!driver_)
  {
    status.summary(diagnostic_msgs::DiagnosticStatus::ERROR, no_driver_reason_);
    return;
  }
  const core::DriverStatistics driver = driver_->statistics();
  mapping::NodeletStatistics nodelet;
  {
    std::lock_guard<std::mutex> lock(command_thread_mutex_);
    nodelet.command_thread = command_thread_scheduling_;
  }
  nodelet.refused_settings = refused_settings_;
  nodelet.sent_frames_overflows = monitor_overflows_;
  nodelet.robot_state_without_robot_ip = robot_state_without_robot_ip_;
  for (std::size_t i = 0; i < mapping::REJECTION_COUNT; ++i)
  {
    nodelet.rejections[i] = rejections_[i];
  }
#ifdef UR_REVERSE_INTERFACE_HAVE_CONTROL_MSGS
  nodelet.trajectory_action = trajectory_action_->statistics();
#endif
  const ros::WallTime now = ros::WallTime::now();
  const double send_rate = last_diagnostics_.isZero()
                               ? 0.0
                               : mapping::sendRate(frames_at_last_diagnostics_, driver.reverse.frames_sent,
                                                   (now - last_diagnostics_).toSec());
  last_diagnostics_ = now;
  frames_at_last_diagnostics_ = driver.reverse.frames_sent;
  mapping::fillDriverDiagnostics(driver, nodelet, send_rate, status);
}

}  // namespace ur_reverse_interface

PLUGINLIB_EXPORT_CLASS(ur_reverse_interface::ReverseInterfaceNodelet, nodelet::Nodelet)
