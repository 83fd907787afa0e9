/**
 * @file reverse_interface_nodelet.h
 * @brief The ROS shell around the core: parameters, topics, services, status and diagnostics.
 */
#pragma once

#include <diagnostic_updater/diagnostic_updater.h>
#include <dynamic_reconfigure/server.h>
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/Twist.h>
#include <geometry_msgs/TwistStamped.h>
#include <nodelet/nodelet.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <std_srvs/SetBool.h>
#include <std_srvs/Trigger.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>
#include <trajectory_msgs/JointTrajectory.h>

#include <array>
#include <atomic>
#include <boost/thread/recursive_mutex.hpp>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "ur_reverse_interface/ReverseInterfaceConfig.h"
#include "ur_reverse_interface/RobotStatus.h"
#include "ur_reverse_interface/core/driver.h"
#include "ur_reverse_interface/core/io_thread.h"
#include "ur_reverse_interface/core/logging.h"
#include "ur_reverse_interface/core/streaming_loop.h"
#include "ur_reverse_interface/core/trajectory_start_watch.h"
#include "ur_reverse_interface/nodelet/script_command_services.h"
#ifdef UR_REVERSE_INTERFACE_HAVE_CONTROL_MSGS
#include "ur_reverse_interface/nodelet/follow_joint_trajectory_server.h"
#endif
#include "ur_reverse_interface/ros/command_mapping.h"
#include "ur_reverse_interface/ros/driver_diagnostics.h"
#include "ur_reverse_interface/ros/inline_callback_queue.h"
#include "ur_reverse_interface/ros/spsc_ring.h"

namespace ur_reverse_interface
{
/**
 * @brief Nodelet `ur_reverse_interface/ReverseInterfaceNodelet`: the ROS shell around one core::Driver, which owns the
 *        servers, the streaming loop and the rules between them. This class only maps ROS to it and back.
 *
 * Inputs (private namespace): joint_command, twist_command, twist_stamped_command, pose_command, joint_trajectory;
 * services cancel_trajectory, set_freedrive, stop, stop_program, resend_robot_program, and those of the script command
 * socket with the tool_contact action (ScriptCommandServices). Outputs: robot_program_running
 * and control_mode (latched), trajectory_result (with the reason; FAILURE from the driver when the robot can no
 * longer report), sent_frames (only while subscribed), /diagnostics (hardware id per robot). Parameters come from the
 * parameter server and dynamic_reconfigure (config/ReverseInterface.cfg); a port change rebinds the servers without
 * reloading, settings the robot cannot live with are refused. In headless_mode the program goes to robot_ip's
 * secondary interface when the servers start.
 *
 * Callbacks may run concurrently on the manager's threads. The setpoint path (message -> mapping -> driver) takes
 * only the driver's shared lock and allocates nothing.
 */
class ReverseInterfaceNodelet : public nodelet::Nodelet
{
public:
  ReverseInterfaceNodelet();
  /// Stops the streaming thread and closes every server (ports are free when it returns).
  ~ReverseInterfaceNodelet() override;

private:
  /// A frame as the streaming thread sent it, queued for the sent_frames topic.
  struct MonitoredFrame
  {
    core::ReverseFrame frame{};
    int64_t sent_ns = 0;
  };

  void onInit() override;
  void loadStaticParameters();
  core::LogHandler logHandler();
  core::DriverCallbacks driverCallbacks();

  /// Validates the timing against the robot's step (refused: logged, counted, and @p config set back to the timing
  /// that stays in effect, which is what the caller's reconfigure result then shows) and leaves the settings for the
  /// status timer to apply (the dynamic_reconfigure callback only checks and copies).
  void onReconfigure(ReverseInterfaceConfig& config, uint32_t level);
  core::DriverSettings driverSettingsOf(const ReverseInterfaceConfig& config) const;
  void applyPendingConfig();
  /// The diagnostics hardware id: the hardware_id parameter, else the robot's address, else the nodelet's name, so
  /// that several drivers in one manager are told apart.
  std::string hardwareId(const std::string& robot_ip) const;

  void onJointCommand(const sensor_msgs::JointState::ConstPtr& message);
  void onTwistCommand(const geometry_msgs::Twist::ConstPtr& message);
  void onTwistStampedCommand(const geometry_msgs::TwistStamped::ConstPtr& message);
  void onPoseCommand(const geometry_msgs::PoseStamped::ConstPtr& message);
  void onJointTrajectory(const trajectory_msgs::JointTrajectory::ConstPtr& message);
  bool onCancelTrajectory(std_srvs::Trigger::Request& request, std_srvs::Trigger::Response& response);
  bool onSetFreedrive(std_srvs::SetBool::Request& request, std_srvs::SetBool::Response& response);
  bool onStop(std_srvs::Trigger::Request& request, std_srvs::Trigger::Response& response);
  bool onStopProgram(std_srvs::Trigger::Request& request, std_srvs::Trigger::Response& response);

  void sendRealtime(core::ControlMode mode, const core::Vector6d& values, core::StreamingLoop::Clock::time_point at);
  bool lookupRotation(const std::string& frame, Eigen::Isometry3d& base_from_frame, std::string& error);
  /// Sends a command stamped with @p frame, received now, in @p mode: @p map (a MappingResult from the transform
  /// from @p frame to the base frame and the values to fill) maps it; a missing transform or a refused command is
  /// rejected as @p input.
  template <typename Map>
  void sendStamped(const std::string& frame, const char* input, core::ControlMode mode, const Map& map);
  void reject(mapping::Rejection rejection, const std::string& input, const std::string& message);
  /// Fills a Trigger/SetBool response from @p status: @p done on success, else the reason.
  template <typename Response>
  static bool answer(Response& response, const core::Status& status, const char* done);

  /// Body of the command thread: realtime priority if allowed, then the command callbacks until shutdown.
  void runCommandThread();
  void onRobotProgramState(bool running);
  /// Publishes a trajectory_result and passes it to @p owner's goal; @p reason empty: as the robot reported it.
  void onTrajectoryResult(core::TrajectoryResult result, const std::string& reason, uint64_t owner);
  /// Starts @p points on the robot for @p owner (0: the joint_trajectory topic, else a goal of the trajectory action);
  /// the driver passes the owner back with the result.
  core::Status startTrajectory(const std::vector<core::TrajectoryPoint>& points, uint64_t owner);
  /// A trajectory started for @p owner (the driver's on_trajectory_started): one from the joint_trajectory topic ends
  /// the running goal (FollowJointTrajectoryServer::onTopicTrajectoryStarted()).
  void onTrajectoryStarted(uint64_t owner);
  /// Cancels @p owner's trajectory on the robot while it is the newest one started (Driver::cancelTrajectoryOf()).
  core::Status cancelTrajectoryOf(uint64_t owner);
  void onFrameSent(const core::ReverseFrame& frame);
  void onServersChanged(const core::ServerPorts& ports);
  /// On the driver's I/O thread: joint_states, the TCP transform, speed_scaling_factor, robot_status on change.
  void publishRobotState(const core::rtde::RobotState& state, bool safety_stopped);
  void onRobotStateStream(bool streaming);
  void publishRobotStatus(const RobotStatus& status);
  /// Sets (or deletes) the bound_ports parameter after a change; on the status timer's thread.
  void publishBoundPorts();
  bool onResendRobotProgram(std_srvs::Trigger::Request& request, std_srvs::Trigger::Response& response);
  /// Every STATUS_PERIOD on the timers thread: pending settings, bound ports, sent frames, control mode, diagnostics.
  void onStatusTimer();
  /// The status timer's: onStatusTimer(), then the next period armed.
  void onStatusDue();
  void updateDiagnostics(diagnostic_updater::DiagnosticStatusWrapper& status);

  // Parameters read once at start.
  std::vector<std::string> joint_names_;
  std::string base_frame_;
  std::string script_file_;
  core::DriverConfig driver_config_;
  std::size_t max_trajectory_points_ = 10000;
  /// SCHED_FIFO priority of the streaming thread (the command thread gets one less); 0: normal scheduling.
  int realtime_priority_ = 80;
  /// mlockall of the whole manager process by the streaming thread; off unless asked for (StreamingConfig).
  bool lock_memory_ = false;
  bool inline_commands_ = true;
  std::string hardware_id_;

  /// The nodelet's timers thread ("ur_ros_timers"): the status and the trajectory goal's wakes, steady-clock timed and
  /// independent of the manager's queue. Stopped before the driver goes.
  std::shared_ptr<core::IoThread> ros_timers_;
  std::unique_ptr<core::IoTimer> status_timer_;
  /// Everything that talks to the robot; null when the robot program could not be loaded (no_driver_reason_ says why).
  std::unique_ptr<core::Driver> driver_;
  std::string no_driver_reason_;
  /// Made before the driver (whose tool contact results it takes) and shut down before the driver goes.
  std::unique_ptr<ScriptCommandServices> script_command_services_;
#ifdef UR_REVERSE_INTERFACE_HAVE_CONTROL_MSGS
  std::unique_ptr<FollowJointTrajectoryServer> trajectory_action_;
#endif
  std::mutex bound_ports_mutex_;  // guards bound_ports_ and bound_ports_changed_
  core::ServerPorts bound_ports_;
  bool bound_ports_changed_ = false;

  // dynamic_reconfigure: the callback only checks the settings and copies them into pending_config_.
  boost::recursive_mutex reconfigure_mutex_;
  std::unique_ptr<dynamic_reconfigure::Server<ReverseInterfaceConfig>> reconfigure_server_;
  std::mutex pending_mutex_;
  ReverseInterfaceConfig pending_config_;
  bool config_pending_ = false;
  /// pending_config_ holds an accepted configuration (it keeps the last one after it was applied).
  bool config_received_ = false;
  std::atomic<uint64_t> refused_settings_{ 0 };

  // The realtime command topics never wait for the manager's shared worker threads (nor for a trajectory or a
  // service call being handled there): their callbacks run inline on the delivering thread (inline_commands_), or on
  // a thread of their own, which also takes what cannot run inline.
  ros::CallbackQueue command_queue_;
  std::unique_ptr<mapping::InlineCallbackQueue> inline_command_queue_;
  std::thread command_thread_;
  std::atomic<bool> command_thread_running_{ false };
  std::mutex command_thread_mutex_;  // guards command_thread_scheduling_
  std::string command_thread_scheduling_ = "not started";
  ros::Subscriber joint_command_subscriber_;
  ros::Subscriber twist_command_subscriber_;
  ros::Subscriber twist_stamped_command_subscriber_;
  ros::Subscriber pose_command_subscriber_;
  ros::Subscriber joint_trajectory_subscriber_;
  ros::ServiceServer cancel_trajectory_service_;
  ros::ServiceServer set_freedrive_service_;
  ros::ServiceServer stop_service_;
  ros::ServiceServer stop_program_service_;
  ros::ServiceServer resend_program_service_;
  ros::Publisher robot_program_running_publisher_;
  ros::Publisher control_mode_publisher_;
  ros::Publisher trajectory_result_publisher_;
  ros::Publisher sent_frames_publisher_;
  ros::Publisher joint_state_publisher_;
  ros::Publisher speed_scaling_publisher_;
  ros::Publisher robot_status_publisher_;
  std::unique_ptr<tf2_ros::TransformBroadcaster> tf_broadcaster_;
  std::string tool_frame_;
  bool publish_tcp_transform_ = true;
  bool pace_streaming_by_robot_ = true;
  /// Parameters confirmation_timeout (the driver's) and trajectory_start_timeout (the action's), read at load.
  std::chrono::milliseconds confirmation_timeout_ = core::DEFAULT_CONFIRMATION_TIMEOUT;
  double trajectory_start_timeout_ = core::DEFAULT_TRAJECTORY_START_TIMEOUT;
  /// The action's tolerance for a first point at time 0 (rad, per joint); read at start.
  double trajectory_start_tolerance_ = mapping::DEFAULT_TRAJECTORY_START_TOLERANCE;
  /// robot_state asked for while robot_ip is empty (the diagnostics say so).
  std::atomic<bool> robot_state_without_robot_ip_{ false };
  std::mutex robot_status_mutex_;
  RobotStatus last_robot_status_;
  bool robot_status_published_ = false;

  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  std::unique_ptr<diagnostic_updater::Updater> diagnostics_;

  // Monitoring of sent frames: the streaming thread produces, the status timer consumes.
  std::atomic<bool> monitor_frames_{ false };
  mapping::SpscRing<MonitoredFrame, 4096> sent_frames_;
  std::atomic<uint64_t> monitor_overflows_{ 0 };
  int32_t published_mode_ = -100;

  std::array<std::atomic<uint64_t>, mapping::REJECTION_COUNT> rejections_{};
  std::array<core::LogThrottle, mapping::REJECTION_COUNT> rejection_throttles_;
  uint64_t frames_at_last_diagnostics_ = 0;
  ros::WallTime last_diagnostics_;
};

}  // namespace ur_reverse_interface
