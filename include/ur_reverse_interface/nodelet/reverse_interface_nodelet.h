/**
 * @file reverse_interface_nodelet.h
 * @brief The ROS shell around the core: it wires one core::Driver to the classes that map ROS to it and back.
 */
#pragma once

#include <nodelet/nodelet.h>
#include <ros/ros.h>
#include <std_srvs/SetBool.h>
#include <std_srvs/Trigger.h>

#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include "ur_reverse_interface/core/driver/driver.h"
#include "ur_reverse_interface/core/transport/io_thread.h"
#include "ur_reverse_interface/nodelet/driver_status.h"
#include "ur_reverse_interface/nodelet/input_rejections.h"
#include "ur_reverse_interface/nodelet/nodelet_parameters.h"
#include "ur_reverse_interface/nodelet/realtime_command_inputs.h"
#include "ur_reverse_interface/nodelet/robot_state_topics.h"
#include "ur_reverse_interface/nodelet/script_command_services.h"
#include "ur_reverse_interface/nodelet/trajectory_topics.h"
#ifdef UR_REVERSE_INTERFACE_HAVE_CONTROL_MSGS
#include "ur_reverse_interface/nodelet/follow_joint_trajectory_server.h"
#endif

namespace ur_reverse_interface
{
/**
 * @brief Nodelet `ur_reverse_interface/ReverseInterfaceNodelet`: the ROS shell around one core::Driver, which owns the
 *        servers, the streaming loop and the rules between them. This class only wires it to the ROS side.
 *
 * Inputs (private namespace): the realtime command topics (RealtimeCommandInputs), joint_trajectory
 * (TrajectoryTopics); services
 * cancel_trajectory, set_freedrive, stop, stop_program, resend_robot_program, and those of the script command
 * socket with the tool_contact action (ScriptCommandServices); the follow_joint_trajectory action
 * (FollowJointTrajectoryServer). Outputs: the driver's status (DriverStatus), the robot's state (RobotStateTopics),
 * trajectory_result (TrajectoryTopics: with the reason; FAILURE from the driver when the robot can no longer report).
 * Parameters come from the parameter server and dynamic_reconfigure (NodeletParameters); a port change rebinds the
 * servers without reloading, settings the robot cannot live with are refused. In headless_mode the program goes to
 * robot_ip's secondary interface when the servers start.
 */
class ReverseInterfaceNodelet : public nodelet::Nodelet
{
public:
  ReverseInterfaceNodelet();
  /// Stops the streaming thread and closes every server (ports are free when it returns).
  ~ReverseInterfaceNodelet() override;

private:
  void onInit() override;
  core::LogHandler logHandler();
  core::DriverCallbacks driverCallbacks();
  /// Gives the driver the settings dynamic_reconfigure accepted last, if new.
  void applyPendingConfig();
  void fillFigures(mapping::NodeletStatistics& figures);

  bool onCancelTrajectory(std_srvs::Trigger::Request& request, std_srvs::Trigger::Response& response);
  bool onSetFreedrive(std_srvs::SetBool::Request& request, std_srvs::SetBool::Response& response);
  bool onStop(std_srvs::Trigger::Request& request, std_srvs::Trigger::Response& response);
  bool onStopProgram(std_srvs::Trigger::Request& request, std_srvs::Trigger::Response& response);
  bool onResendRobotProgram(std_srvs::Trigger::Request& request, std_srvs::Trigger::Response& response);
  /// Fills a Trigger/SetBool response from @p status: @p done on success, else the reason.
  template <typename Response>
  static bool answer(Response& response, const core::Status& status, const char* done);
  /// @p action on the driver, or failure with the reason there is none.
  template <typename Action>
  core::Status withDriver(Action&& action);

  /// Publishes a trajectory_result and passes it to @p owner's goal; @p reason empty: as the robot reported it.
  void onTrajectoryResult(core::TrajectoryResult result, const std::string& reason, uint64_t owner);
  /// A trajectory started for @p owner (the driver's on_trajectory_started): one from the joint_trajectory topic ends
  /// the running goal (FollowJointTrajectoryServer::onTopicTrajectoryStarted()).
  void onTrajectoryStarted(uint64_t owner);
  /// Every STATUS_PERIOD on the timers thread: pending settings, then the status; the next period armed.
  void onStatusDue();

  /// Read once at start; ReconfigurableSettings keeps a reference.
  StaticParameters parameters_;
  std::unique_ptr<InputRejections> rejections_;
  /// The nodelet's timers thread ("ur_ros_timers"): the status and the trajectory goal's wakes, steady-clock timed and
  /// independent of the manager's queue. Stopped before the driver goes; destroyed after everything with a timer on it.
  std::shared_ptr<core::IoThread> ros_timers_;
  std::unique_ptr<core::IoTimer> status_timer_;
  /// Made before the driver, whose callbacks they take, and gone after it.
  std::unique_ptr<DriverStatus> status_;
  std::unique_ptr<RobotStateTopics> robot_state_topics_;
  std::unique_ptr<RealtimeCommandInputs> command_inputs_;
  std::unique_ptr<TrajectoryTopics> trajectory_topics_;
  std::unique_ptr<ScriptCommandServices> script_command_services_;
#ifdef UR_REVERSE_INTERFACE_HAVE_CONTROL_MSGS
  std::unique_ptr<FollowJointTrajectoryServer> trajectory_action_;
#endif
  /// Everything that talks to the robot; null when the robot program could not be loaded (no_driver_reason says why).
  std::unique_ptr<core::Driver> driver_;
  std::unique_ptr<ReconfigurableSettings> reconfigure_;
  /// robot_state asked for while robot_ip is empty (the diagnostics say so).
  std::atomic<bool> robot_state_without_robot_ip_{ false };

  std::vector<ros::ServiceServer> services_;
};

}  // namespace ur_reverse_interface
