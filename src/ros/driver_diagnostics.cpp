#include "ur_reverse_interface/ros/driver_diagnostics.h"

#include <diagnostic_msgs/DiagnosticStatus.h>

namespace ur_reverse_interface
{
namespace mapping
{
double sendRate(uint64_t frames_before, uint64_t frames_now, double elapsed_seconds)
{
  if (elapsed_seconds <= 0.0 || frames_now < frames_before)
  {
    return 0.0;
  }
  return static_cast<double>(frames_now - frames_before) / elapsed_seconds;
}

void fillDriverDiagnostics(const core::DriverStatistics& driver, const NodeletStatistics& nodelet, double send_rate_hz,
                           diagnostic_updater::DiagnosticStatusWrapper& status)
{
  if (!driver.servers_running)
  {
    status.summary(
        diagnostic_msgs::DiagnosticStatus::ERROR,
        "servers not running: " + (driver.start_error.empty() ? std::string("stopped") : driver.start_error));
  }
  else if (driver.safety_stopped)
  {
    status.summary(diagnostic_msgs::DiagnosticStatus::ERROR,
                   "the robot's safety system stopped it (safety mode " +
                       (driver.latest_robot_state ? core::rtde::safetyModeName(driver.latest_robot_state->safety_mode)
                                                  : std::string("unknown")) +
                       "): motion commands are refused");
  }
  else if (driver.robot_connected && driver.reverse.robot_behind)
  {
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN,
                   "robot program behind: it has not read the frames sent (paused, stalled, or slower than "
                   "control_rate); frames are held back");
  }
  else if (driver.robot_connected && !driver.reverse.robot_reports_reads &&
           driver.reverse.frames_sent_on_connection >= core::FRAMES_BEFORE_NOT_REPORTING)
  {
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN,
                   "robot program connected, but it does not report the frames it read (not this driver's program?): "
                   "frames that queue at a slow or paused robot are not held back");
  }
  else if (driver.robot_state_enabled && !driver.robot_state.streaming)
  {
    status.summary(
        diagnostic_msgs::DiagnosticStatus::WARN,
        "no robot state from the RTDE interface: " +
            (driver.robot_state.last_error.empty() ? std::string("connecting") : driver.robot_state.last_error));
  }
  else if (driver.robot_connected)
  {
    status.summary(diagnostic_msgs::DiagnosticStatus::OK, "robot program connected");
  }
  else
  {
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN, "waiting for the robot program");
  }
  status.add("robot connected", driver.robot_connected);
  status.add("trajectory socket connected", driver.trajectory_connected);
  status.add("robot address", driver.robot_address);
  status.add("reverse port", driver.reverse_port);
  status.add("trajectory port", driver.trajectory_port);
  status.add("script sender port", driver.script_sender_port);
  status.add("script command port", driver.script_command_port);
  status.add("script command socket connected", driver.script_command_connected);
  status.add("tool contact", core::toString(driver.tool_contact));
  status.add("control mode", core::toString(driver.active_mode));
  status.add("send rate [Hz]", send_rate_hz);
  status.add("frames sent", driver.reverse.frames_sent);
  status.add("streaming thread", driver.streaming_thread.summary);
  status.add("command thread", nodelet.command_thread);
  status.add("late cycles", driver.streaming.late_cycles);
  status.add("max cycle lateness [us]", driver.streaming.max_lateness_us);
  status.add("deadman trips", driver.streaming.deadman_trips);
  status.add("write failures", driver.reverse.failed_writes + driver.streaming.write_failures);
  status.add("refused commands", driver.streaming.rejected_commands);
  status.add("refused settings", nodelet.refused_settings + driver.refused_settings);
  status.add("server starts", driver.server_starts);
  status.add("failed server starts", driver.failed_server_starts);
  status.add("trajectories started", driver.trajectories_started);
  status.add("refused trajectories", driver.refused_trajectories);
  status.add("trajectories failed without a robot result", driver.trajectories_lost);
  status.add("trajectory cancels the robot did not answer in time", driver.trajectories_cancel_unconfirmed);
  status.add("trajectory results while none ran", driver.unexpected_trajectory_results);
  status.add("refused connections",
             driver.reverse.server.refused_connections + driver.trajectory.server.refused_connections +
                 driver.script_commands.server.refused_connections + driver.script_sender.refused_connections);
  status.add("script commands sent", driver.script_commands.commands_sent);
  status.add("refused script commands", driver.script_commands.refused_commands);
  status.add("failed script commands", driver.script_commands.failed_commands);
  status.add("tool contacts", driver.tool_contacts);
  status.add("refused tool contact requests", driver.refused_tool_contact_requests);
  status.add("motion refused while the tool is in contact", driver.streaming.refused_while_held);
  status.add("tool contact detections ended without a robot result", driver.tool_contacts_lost);
  status.add("tool contact ends the robot did not answer in time", driver.tool_contact_ends_unconfirmed);
  status.add("tool contact results", driver.script_commands.tool_contact_results);
  status.add("tool contact results while none ran", driver.unexpected_tool_contact_results);
  status.add("malformed tool contact results",
             driver.script_commands.unknown_results + driver.script_commands.malformed_result_bytes);
  status.add("trajectory points sent", driver.trajectory.points_sent);
  status.add("trajectory results", driver.trajectory.results_received);
  status.add("malformed trajectory results",
             driver.trajectory.unknown_results + driver.trajectory.malformed_result_bytes);
  status.add("ignored bytes on reverse socket", driver.reverse.ignored_bytes_received);
  status.add("robot reports frames read", driver.reverse.robot_reports_reads);
  status.add("frames unread at the robot", driver.reverse.frames_in_flight);
  status.add("most frames unread at the robot", driver.reverse.max_frames_in_flight_seen);
  status.add("ms since the robot read a frame", driver.reverse.ms_since_robot_read);
  status.add("times the robot fell behind", driver.reverse.robot_behind_episodes);
  status.add("frames held back for a robot behind", driver.reverse.held_back_frames);
  status.add("invalid read reports", driver.reverse.invalid_reports);
  status.add("programs sent", driver.script_sender.programs_sent);
  status.add("programs sent to the secondary interface", driver.programs_sent_to_robot);
  status.add("failed program sends to the secondary interface", driver.failed_program_sends);
  status.add("sent_frames overflows", nodelet.sent_frames_overflows);
  std::string robot_state = "off (robot_state false)";
  if (nodelet.robot_state_without_robot_ip)
  {
    robot_state = "off: robot_ip is empty";
  }
  else if (driver.robot_state_enabled)
  {
    robot_state = driver.robot_state.streaming ? "streaming" : "not streaming: " + driver.robot_state.last_error;
  }
  status.add("robot state (RTDE)", robot_state);
  status.add("RTDE controller version", driver.robot_state.controller_version);
  status.add("RTDE frequency [Hz]", driver.robot_state.frequency);
  status.add("RTDE data packages", driver.robot_state.data_packages);
  status.add("RTDE streams lost", driver.robot_state.streams_lost);
  status.add("RTDE failed setups", driver.robot_state.failed_setups);
  status.add("RTDE malformed packages", driver.robot_state.malformed_packages);
  status.add("RTDE unexpected packages", driver.robot_state.unexpected_packages);
  status.add("RTDE timestamp gaps", driver.robot_state.timestamp_gaps);
  status.add("RTDE variables the robot lacks", driver.robot_state.variables_left_out);
  status.add("RTDE text messages", driver.robot_state.text_messages);
  status.add("robot states ignored: NaN or infinite", driver.robot_states_non_finite);
  status.add("robot states ignored: out of order", driver.robot_states_out_of_order);
  if (driver.latest_robot_state)
  {
    const core::rtde::RobotState& state = *driver.latest_robot_state;
    status.add("robot mode", core::rtde::robotModeName(state.robot_mode));
    status.add("safety mode", core::rtde::safetyModeName(state.safety_mode));
    status.add("program state (runtime)", core::rtde::runtimeStateName(state.runtime_state));
    status.add("speed scaling", core::rtde::speedScalingFactor(state));
  }
  status.add("streaming paced by the robot", driver.robot_paced);
  status.add("cycles moved onto robot steps", driver.streaming.robot_steps);
  status.add("safety stopped", driver.safety_stopped);
  status.add("safety stops", driver.safety_stops);
  status.add("trajectories ended by a safety stop", driver.trajectories_ended_by_safety_stop);
  const TrajectoryActionStatistics& action = nodelet.trajectory_action;
  status.add("follow_joint_trajectory",
             action.available ? (action.goal_active ? "a goal runs" : "idle") : "not built (no control_msgs)");
  status.add("follow_joint_trajectory goals accepted", action.accepted);
  status.add("follow_joint_trajectory goals rejected", action.rejected);
  status.add("follow_joint_trajectory goals succeeded", action.succeeded);
  status.add("follow_joint_trajectory goals aborted", action.aborted);
  status.add("follow_joint_trajectory goals canceled", action.canceled);
  for (std::size_t i = 1; i < REJECTION_COUNT; ++i)
  {
    status.add(std::string("rejected input: ") + toString(static_cast<Rejection>(i)), nodelet.rejections[i]);
  }
}

}  // namespace mapping
}  // namespace ur_reverse_interface
