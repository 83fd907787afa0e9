// The diagnostics an operator sees, as a pure function of the driver's and the nodelet's figures.
#include <diagnostic_msgs/DiagnosticStatus.h>
#include <gtest/gtest.h>

#include <map>
#include <string>

#include "ur_reverse_interface/ros/driver_diagnostics.h"

namespace ur_reverse_interface
{
namespace mapping
{
namespace
{
std::map<std::string, std::string> valuesOf(const diagnostic_updater::DiagnosticStatusWrapper& status)
{
  std::map<std::string, std::string> values;
  for (const auto& entry : status.values)
  {
    EXPECT_EQ(values.count(entry.key), 0u) << "duplicate key " << entry.key;
    values[entry.key] = entry.value;
  }
  return values;
}

core::DriverStatistics connectedDriver()
{
  core::DriverStatistics driver;
  driver.servers_running = true;
  driver.reverse_port = 50001;
  driver.trajectory_port = 50003;
  driver.script_sender_port = 50002;
  driver.robot_connected = true;
  driver.trajectory_connected = true;
  driver.robot_address = "192.168.56.101";
  driver.active_mode = core::ControlMode::SERVOJ;
  driver.streaming_thread.summary = "SCHED_FIFO 80, timer slack 1 ns, memory not locked (lock_memory is off)";
  driver.reverse.frames_sent = 1000;
  driver.reverse.robot_reports_reads = true;
  driver.reverse.frames_sent_on_connection = 600;
  driver.reverse.frames_in_flight = 1;
  driver.reverse.max_frames_in_flight_seen = 4;
  driver.reverse.held_back_frames = 12;
  driver.reverse.robot_behind_episodes = 2;
  driver.reverse.invalid_reports = 3;
  driver.reverse.failed_writes = 2;
  driver.streaming.write_failures = 3;
  driver.reverse.server.refused_connections = 1;
  driver.trajectory.server.refused_connections = 2;
  driver.script_sender.refused_connections = 4;
  driver.trajectory.unknown_results = 5;
  driver.trajectory.malformed_result_bytes = 6;
  driver.refused_settings = 1;
  driver.trajectories_lost = 7;
  driver.unexpected_trajectory_results = 8;
  driver.script_command_port = 50004;
  driver.script_command_connected = true;
  driver.tool_contact = core::ToolContactState::IN_CONTACT;
  driver.script_commands.server.refused_connections = 8;
  driver.script_commands.commands_sent = 20;
  driver.script_commands.refused_commands = 3;
  driver.script_commands.failed_commands = 1;
  driver.script_commands.unknown_results = 2;
  driver.script_commands.malformed_result_bytes = 3;
  driver.tool_contacts = 4;
  driver.streaming.refused_while_held = 6;
  driver.tool_contacts_lost = 1;
  driver.trajectories_cancel_unconfirmed = 2;
  driver.tool_contact_ends_unconfirmed = 3;
  return driver;
}

TEST(DriverDiagnostics, AConnectedRobotIsOkAndEveryFigureHasItsKey)
{
  NodeletStatistics nodelet;
  nodelet.command_thread = "SCHED_FIFO 79";
  nodelet.refused_settings = 2;
  nodelet.rejections[static_cast<std::size_t>(Rejection::NON_FINITE)] = 9;
  diagnostic_updater::DiagnosticStatusWrapper status;
  fillDriverDiagnostics(connectedDriver(), nodelet, 500.0, status);
  EXPECT_EQ(status.level, diagnostic_msgs::DiagnosticStatus::OK);
  EXPECT_EQ(status.message, "robot program connected");
  const auto values = valuesOf(status);
  EXPECT_EQ(values.at("robot address"), "192.168.56.101");
  EXPECT_EQ(values.at("reverse port"), "50001");
  EXPECT_EQ(values.at("control mode"), "SERVOJ");
  EXPECT_EQ(values.at("send rate [Hz]"), "500");
  EXPECT_EQ(values.at("command thread"), "SCHED_FIFO 79");
  EXPECT_EQ(values.at("write failures"), "5") << "the interface's and the loop's";
  EXPECT_EQ(values.at("refused connections"), "15") << "all four servers'";
  EXPECT_EQ(values.at("script command port"), "50004");
  EXPECT_EQ(values.at("script command socket connected"), "True");
  EXPECT_EQ(values.at("tool contact"), "IN_CONTACT");
  EXPECT_EQ(values.at("script commands sent"), "20");
  EXPECT_EQ(values.at("refused script commands"), "3");
  EXPECT_EQ(values.at("failed script commands"), "1");
  EXPECT_EQ(values.at("malformed tool contact results"), "5");
  EXPECT_EQ(values.at("tool contacts"), "4");
  EXPECT_EQ(values.at("motion refused while the tool is in contact"), "6");
  EXPECT_EQ(values.at("tool contact detections ended without a robot result"), "1");
  EXPECT_EQ(values.at("malformed trajectory results"), "11");
  EXPECT_EQ(values.at("refused settings"), "3") << "the nodelet's and the driver's";
  EXPECT_EQ(values.at("trajectories failed without a robot result"), "7");
  EXPECT_EQ(values.at("trajectory results while none ran"), "8");
  EXPECT_EQ(values.at("trajectory cancels the robot did not answer in time"), "2");
  EXPECT_EQ(values.at("tool contact ends the robot did not answer in time"), "3");
  EXPECT_EQ(values.at("rejected input: non_finite"), "9");
  EXPECT_EQ(values.count("rejected input: none"), 0u);
  const std::pair<const char*, const char*> read_reports[] = {
    { "robot reports frames read", "True" },    { "frames unread at the robot", "1" },
    { "most frames unread at the robot", "4" }, { "frames held back for a robot behind", "12" },
    { "times the robot fell behind", "2" },     { "invalid read reports", "3" },
  };
  for (const auto& [key, expected] : read_reports)
  {
    EXPECT_EQ(values.at(key), expected) << key;
  }
}

TEST(DriverDiagnostics, ARobotBehindOrOneThatDoesNotReportIsAWarning)
{
  core::DriverStatistics behind = connectedDriver();
  behind.reverse.robot_behind = true;
  diagnostic_updater::DiagnosticStatusWrapper behind_status;
  fillDriverDiagnostics(behind, NodeletStatistics{}, 0.0, behind_status);
  EXPECT_EQ(behind_status.level, diagnostic_msgs::DiagnosticStatus::WARN);
  EXPECT_NE(behind_status.message.find("robot program behind"), std::string::npos) << behind_status.message;

  core::DriverStatistics silent = connectedDriver();
  silent.reverse.robot_reports_reads = false;
  diagnostic_updater::DiagnosticStatusWrapper silent_status;
  fillDriverDiagnostics(silent, NodeletStatistics{}, 500.0, silent_status);
  EXPECT_EQ(silent_status.level, diagnostic_msgs::DiagnosticStatus::WARN);
  EXPECT_NE(silent_status.message.find("does not report the frames it read"), std::string::npos)
      << silent_status.message;

  silent.reverse.frames_sent_on_connection = core::FRAMES_BEFORE_NOT_REPORTING - 1;
  diagnostic_updater::DiagnosticStatusWrapper early_status;
  fillDriverDiagnostics(silent, NodeletStatistics{}, 500.0, early_status);
  EXPECT_EQ(early_status.level, diagnostic_msgs::DiagnosticStatus::OK)
      << "a connection that has had few frames (the total is 1000) may not have reported yet";
}

TEST(DriverDiagnostics, NoRobotIsAWarningAndNoServersAnErrorWithTheReason)
{
  core::DriverStatistics waiting = connectedDriver();
  waiting.robot_connected = false;
  diagnostic_updater::DiagnosticStatusWrapper warn;
  fillDriverDiagnostics(waiting, NodeletStatistics{}, 0.0, warn);
  EXPECT_EQ(warn.level, diagnostic_msgs::DiagnosticStatus::WARN);
  EXPECT_EQ(warn.message, "waiting for the robot program");

  core::DriverStatistics down;
  down.start_error = "reverse interface: cannot listen on 127.0.0.1:50001: Address already in use";
  diagnostic_updater::DiagnosticStatusWrapper error;
  fillDriverDiagnostics(down, NodeletStatistics{}, 0.0, error);
  EXPECT_EQ(error.level, diagnostic_msgs::DiagnosticStatus::ERROR);
  EXPECT_EQ(error.message, "servers not running: " + down.start_error);
}

TEST(DriverDiagnostics, TheRobotStateShowsAndASafetyStopIsAnError)
{
  core::DriverStatistics driver = connectedDriver();
  driver.robot_state_enabled = true;
  driver.robot_state.streaming = true;
  driver.robot_state.controller_version = "5.23.0.0";
  driver.robot_state.frequency = 500.0;
  driver.robot_state.data_packages = 1234;
  driver.robot_state.malformed_packages = 2;
  driver.robot_state.variables_left_out = 1;
  driver.robot_state.text_messages = 5;
  driver.robot_states_non_finite = 3;
  driver.robot_states_out_of_order = 4;
  core::rtde::RobotState state;
  state.present = (1u << core::rtde::OUTPUT_VARIABLE_COUNT) - 1;  // every variable, as a default recipe's state
  state.robot_mode = 7;
  state.safety_mode = 1;
  state.runtime_state = 2;
  state.speed_scaling = 1.0;
  state.target_speed_fraction = 0.5;
  driver.latest_robot_state = state;
  diagnostic_updater::DiagnosticStatusWrapper ok;
  fillDriverDiagnostics(driver, NodeletStatistics{}, 500.0, ok);
  EXPECT_EQ(ok.level, diagnostic_msgs::DiagnosticStatus::OK) << ok.message;
  auto values = valuesOf(ok);
  EXPECT_EQ(values["robot state (RTDE)"], "streaming");
  EXPECT_EQ(values["RTDE controller version"], "5.23.0.0");
  EXPECT_EQ(values["RTDE data packages"], "1234");
  EXPECT_EQ(values["RTDE malformed packages"], "2");
  EXPECT_EQ(values["RTDE variables the robot lacks"], "1");
  EXPECT_EQ(values["RTDE text messages"], "5");
  EXPECT_EQ(values["robot states ignored: NaN or infinite"], "3");
  EXPECT_EQ(values["robot states ignored: out of order"], "4");
  EXPECT_EQ(values["robot mode"], "RUNNING");
  EXPECT_EQ(values["safety mode"], "NORMAL");
  EXPECT_EQ(values["program state (runtime)"], "PLAYING");
  EXPECT_EQ(values["speed scaling"], "0.5");

  driver.safety_stopped = true;
  driver.safety_stops = 1;
  driver.trajectories_ended_by_safety_stop = 1;
  state.safety_mode = 3;
  driver.latest_robot_state = state;
  diagnostic_updater::DiagnosticStatusWrapper stopped;
  fillDriverDiagnostics(driver, NodeletStatistics{}, 500.0, stopped);
  EXPECT_EQ(stopped.level, diagnostic_msgs::DiagnosticStatus::ERROR);
  EXPECT_NE(stopped.message.find("safety mode PROTECTIVE_STOP"), std::string::npos) << stopped.message;
  values = valuesOf(stopped);
  EXPECT_EQ(values["trajectories ended by a safety stop"], "1");

  driver.safety_stopped = false;
  driver.robot_state.streaming = false;
  driver.robot_state.last_error = "cannot connect to 10.0.0.2:30004: Connection refused";
  diagnostic_updater::DiagnosticStatusWrapper lost;
  fillDriverDiagnostics(driver, NodeletStatistics{}, 500.0, lost);
  EXPECT_EQ(lost.level, diagnostic_msgs::DiagnosticStatus::WARN);
  EXPECT_NE(lost.message.find("Connection refused"), std::string::npos) << lost.message;

  NodeletStatistics no_ip;
  no_ip.robot_state_without_robot_ip = true;
  diagnostic_updater::DiagnosticStatusWrapper off;
  fillDriverDiagnostics(connectedDriver(), no_ip, 500.0, off);
  EXPECT_EQ(valuesOf(off)["robot state (RTDE)"], "off: robot_ip is empty");
}

TEST(DriverDiagnostics, TheTrajectoryActionsGoalsAreCounted)
{
  NodeletStatistics nodelet;
  diagnostic_updater::DiagnosticStatusWrapper without;
  fillDriverDiagnostics(connectedDriver(), nodelet, 500.0, without);
  EXPECT_EQ(valuesOf(without).at("follow_joint_trajectory"), "not built (no control_msgs)");

  nodelet.trajectory_action.available = true;
  nodelet.trajectory_action.goal_active = true;
  nodelet.trajectory_action.accepted = 7;
  nodelet.trajectory_action.rejected = 3;
  nodelet.trajectory_action.succeeded = 4;
  nodelet.trajectory_action.aborted = 2;
  nodelet.trajectory_action.canceled = 1;
  diagnostic_updater::DiagnosticStatusWrapper status;
  fillDriverDiagnostics(connectedDriver(), nodelet, 500.0, status);
  const auto values = valuesOf(status);
  EXPECT_EQ(values.at("follow_joint_trajectory"), "a goal runs");
  EXPECT_EQ(values.at("follow_joint_trajectory goals accepted"), "7");
  EXPECT_EQ(values.at("follow_joint_trajectory goals rejected"), "3");
  EXPECT_EQ(values.at("follow_joint_trajectory goals succeeded"), "4");
  EXPECT_EQ(values.at("follow_joint_trajectory goals aborted"), "2");
  EXPECT_EQ(values.at("follow_joint_trajectory goals canceled"), "1");
}

TEST(DriverDiagnostics, TheSendRateIsZeroForAFirstSnapshotOrNewServers)
{
  EXPECT_DOUBLE_EQ(sendRate(100, 600, 1.0), 500.0);
  EXPECT_DOUBLE_EQ(sendRate(100, 600, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(sendRate(600, 100, 1.0), 0.0) << "new servers count from zero";
}

}  // namespace
}  // namespace mapping
}  // namespace ur_reverse_interface
