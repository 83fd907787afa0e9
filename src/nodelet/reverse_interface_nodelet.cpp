#include "ur_reverse_interface/nodelet/reverse_interface_nodelet.h"

#include <chrono>
#include <pluginlib/class_list_macros.hpp>

#include "ur_reverse_interface/nodelet/ros_log_handler.h"

namespace ur_reverse_interface
{
using mapping::Rejection;

namespace
{
constexpr std::chrono::milliseconds STATUS_PERIOD{ 50 };
}  // namespace

ReverseInterfaceNodelet::ReverseInterfaceNodelet() = default;

ReverseInterfaceNodelet::~ReverseInterfaceNodelet()
{
  // No new input may arrive while the driver goes; in-flight callbacks finish before the driver's lock is free.
  if (trajectory_topics_)
  {
    trajectory_topics_->shutdown();
  }
  if (command_inputs_)
  {
    command_inputs_->shutdown();
  }
  for (ros::ServiceServer& service : services_)
  {
    service.shutdown();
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
  if (status_)
  {
    status_->publishBoundPorts();  // the ports are free: bound_ports goes
  }
}

core::LogHandler ReverseInterfaceNodelet::logHandler()
{
  return rosLogHandler(getName());
}

core::DriverCallbacks ReverseInterfaceNodelet::driverCallbacks()
{
  core::DriverCallbacks callbacks;
  callbacks.on_robot_program_state = [this](bool connected) { status_->onRobotProgramState(connected); };
  callbacks.on_trajectory_result = [this](core::TrajectoryResult result, const std::string& reason, uint64_t owner) {
    onTrajectoryResult(result, reason, owner);
  };
  callbacks.on_trajectory_started = [this](uint64_t owner, std::optional<uint64_t>) { onTrajectoryStarted(owner); };
  callbacks.on_frame_sent = [this](const core::ReverseFrame& frame) { status_->onFrameSent(frame); };
  callbacks.on_servers_changed = [this](const core::ServerPorts& ports) { status_->onServersChanged(ports); };
  callbacks.on_tool_contact_result = [this](core::ToolContactResult result, const std::string& reason) {
    script_command_services_->onToolContactResult(result, reason);
  };
  callbacks.on_robot_state = [this](const core::rtde::RobotState& state, bool safety_stopped) {
    robot_state_topics_->onRobotState(state, safety_stopped);
#ifdef UR_REVERSE_INTERFACE_HAVE_CONTROL_MSGS
    trajectory_action_->onRobotState(state);
#endif
  };
  callbacks.on_robot_state_stream = [this](bool streaming, const std::string&) {
    robot_state_topics_->onStream(streaming);
#ifdef UR_REVERSE_INTERFACE_HAVE_CONTROL_MSGS
    trajectory_action_->onRobotStateStream(streaming);
#endif
  };
  return callbacks;
}

void ReverseInterfaceNodelet::onInit()
{
  ros::NodeHandle& nh = getPrivateNodeHandle();
  parameters_ = loadStaticParameters(nh, logHandler());
  parameters_.driver_config.log_handler = logHandler();
  const std::string& no_driver_reason = parameters_.no_driver_reason;
  if (!no_driver_reason.empty())
  {
    NODELET_FATAL_STREAM("cannot start: " << no_driver_reason);
  }
  ros_timers_ = std::make_shared<core::IoThread>("ur_ros_timers", logHandler());
  rejections_ = std::make_unique<InputRejections>(logHandler());
  const auto reject = [this](Rejection rejection, const std::string& input, const std::string& message) {
    rejections_->reject(rejection, input, message);
  };
  status_ = std::make_unique<DriverStatus>(getNodeHandle(), nh, getName(), parameters_.hardware_id);
  trajectory_topics_ = std::make_unique<TrajectoryTopics>(
      nh, TrajectoryTopics::Settings{ parameters_.joint_names, parameters_.max_trajectory_points }, *rejections_,
      logHandler());
  robot_state_topics_ = std::make_unique<RobotStateTopics>(
      getNodeHandle(), nh,
      RobotStateTopics::Settings{ parameters_.joint_names, parameters_.base_frame, parameters_.tool_frame,
                                  parameters_.publish_tcp_transform });
  command_inputs_ = std::make_unique<RealtimeCommandInputs>(
      getNodeHandle(),
      RealtimeCommandInputs::Settings{ parameters_.joint_names, parameters_.base_frame,
                                       parameters_.inline_command_callbacks, parameters_.realtime_priority },
      *rejections_, logHandler());
  script_command_services_ = std::make_unique<ScriptCommandServices>(
      [this](const std::string& frame, Eigen::Isometry3d& base_from_frame, std::string& error) {
        return command_inputs_->lookupRotation(frame, base_from_frame, error);
      },
      reject);
#ifdef UR_REVERSE_INTERFACE_HAVE_CONTROL_MSGS
  trajectory_action_ = std::make_unique<FollowJointTrajectoryServer>(
      trajectoryActionSettings(nh, parameters_, logHandler()),
      [this](const std::vector<core::TrajectoryPoint>& points, uint64_t owner) {
        return driver_->executeTrajectory(points, owner);
      },
      [this](uint64_t owner) {
        return withDriver([&](core::Driver& driver) { return driver.cancelTrajectoryOf(owner); });
      },
      reject, logHandler());
#endif
  if (no_driver_reason.empty())
  {
    driver_ = std::make_unique<core::Driver>(parameters_.driver_config, driverCallbacks());
  }
  status_->start(driver_.get(), no_driver_reason,
                 [this](mapping::NodeletStatistics& figures) { fillFigures(figures); });
  reconfigure_ = std::make_unique<ReconfigurableSettings>(nh, parameters_, logHandler());
  applyPendingConfig();
  status_->publishBoundPorts();

  // Inputs last: nothing arrives before the servers exist.
  command_inputs_->start(nh, driver_.get(), no_driver_reason);
  trajectory_topics_->start(nh, driver_.get(), no_driver_reason);
  services_.push_back(nh.advertiseService("cancel_trajectory", &ReverseInterfaceNodelet::onCancelTrajectory, this));
  services_.push_back(nh.advertiseService("set_freedrive", &ReverseInterfaceNodelet::onSetFreedrive, this));
  services_.push_back(nh.advertiseService("stop", &ReverseInterfaceNodelet::onStop, this));
  services_.push_back(nh.advertiseService("stop_program", &ReverseInterfaceNodelet::onStopProgram, this));
  services_.push_back(
      nh.advertiseService("resend_robot_program", &ReverseInterfaceNodelet::onResendRobotProgram, this));
  script_command_services_->start(nh, driver_.get(), no_driver_reason);
#ifdef UR_REVERSE_INTERFACE_HAVE_CONTROL_MSGS
  trajectory_action_->start(nh, driver_.get(), no_driver_reason, *ros_timers_);
#endif
  status_timer_ = std::make_unique<core::IoTimer>(*ros_timers_, [this] { onStatusDue(); });
  ros_timers_->post([this] { status_timer_->armAt(std::chrono::steady_clock::now() + STATUS_PERIOD); });
}

void ReverseInterfaceNodelet::onStatusDue()
{
  try
  {
    applyPendingConfig();
    status_->publish();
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

void ReverseInterfaceNodelet::applyPendingConfig()
{
  const std::optional<ReverseInterfaceConfig> config = reconfigure_->takePending();
  if (!config)
  {
    return;
  }
  status_->setRobotIp(config->robot_ip);
  robot_state_without_robot_ip_ = config->robot_state && config->robot_ip.empty();
  if (robot_state_without_robot_ip_)
  {
    NODELET_WARN("robot_state is on but robot_ip is empty: the robot's state (joint_states, robot_status) is not read; "
                 "set robot_ip to the robot's address");
  }
  if (driver_)
  {
    // A refusal or a failed start is logged by the driver, and a failed start retried by it.
    static_cast<void>(driver_->configure(reconfigure_->driverSettingsOf(*config)));
  }
}

void ReverseInterfaceNodelet::fillFigures(mapping::NodeletStatistics& figures)
{
  figures.command_thread = command_inputs_->commandThreadScheduling();
  figures.refused_settings = reconfigure_ ? reconfigure_->refused() : 0;
  figures.robot_state_without_robot_ip = robot_state_without_robot_ip_;
  figures.rejections = rejections_->counts();
#ifdef UR_REVERSE_INTERFACE_HAVE_CONTROL_MSGS
  figures.trajectory_action = trajectory_action_->statistics();
#endif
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

void ReverseInterfaceNodelet::onTrajectoryResult(core::TrajectoryResult result, const std::string& reason,
                                                 uint64_t owner)
{
  trajectory_topics_->publishResult(result, reason);
#ifdef UR_REVERSE_INTERFACE_HAVE_CONTROL_MSGS
  if (owner != 0)
  {
    trajectory_action_->onTrajectoryResult(owner, result, reason);
  }
#else
  static_cast<void>(owner);  // no action to pass it to
#endif
}

template <typename Action>
core::Status ReverseInterfaceNodelet::withDriver(Action&& action)
{
  return driver_ ? action(*driver_) : core::Status::failure(parameters_.no_driver_reason);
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
  return answer(response, withDriver([](core::Driver& driver) { return driver.cancelTrajectory(); }),
                "trajectory cancel sent");
}

bool ReverseInterfaceNodelet::onSetFreedrive(std_srvs::SetBool::Request& request, std_srvs::SetBool::Response& response)
{
  return answer(response, withDriver([&](core::Driver& driver) { return driver.setFreedrive(request.data); }),
                request.data ? "freedrive started" : "freedrive stopped");
}

bool ReverseInterfaceNodelet::onStop(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response)
{
  return answer(response, withDriver([](core::Driver& driver) { return driver.stopMotion(); }), "switched to IDLE");
}

bool ReverseInterfaceNodelet::onStopProgram(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response)
{
  return answer(response, withDriver([](core::Driver& driver) { return driver.stopProgram(); }),
                "STOPPED sent: the robot program exits");
}

bool ReverseInterfaceNodelet::onResendRobotProgram(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response)
{
  const core::Status sent = withDriver([](core::Driver& driver) { return driver.sendProgramToRobot(); });
  if (!sent.ok())
  {
    NODELET_WARN_STREAM("resend_robot_program: " << sent.reason());
  }
  return answer(response, sent, "sent the robot program to the secondary interface");
}

}  // namespace ur_reverse_interface

PLUGINLIB_EXPORT_CLASS(ur_reverse_interface::ReverseInterfaceNodelet, nodelet::Nodelet)
