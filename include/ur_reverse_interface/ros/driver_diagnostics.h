/**
 * @file driver_diagnostics.h
 * @brief The driver's diagnostics as a pure function of a statistics snapshot, so that what an operator sees in
 *        rqt_robot_monitor is testable without a running node.
 */
#pragma once

#include <diagnostic_updater/DiagnosticStatusWrapper.h>

#include <array>
#include <cstdint>
#include <string>

#include "ur_reverse_interface/core/driver/driver.h"
#include "ur_reverse_interface/core/execution/trajectory_execution.h"
#include "ur_reverse_interface/ros/command_mapping.h"

namespace ur_reverse_interface
{
namespace mapping
{
/// What the ROS shell counts itself, beside the core's DriverStatistics.
/// The follow_joint_trajectory action's goals (FollowJointTrajectoryServer; core::GoalCounts: accepted, succeeded,
/// aborted, canceled), for diagnostics.
struct TrajectoryActionStatistics : core::GoalCounts
{
  /// Built (control_msgs found) and offered.
  bool available = false;
  uint64_t rejected = 0;
  bool goal_active = false;
};

struct NodeletStatistics
{
  /// Scheduling of the thread that runs the realtime command callbacks.
  std::string command_thread = "not started";
  /// Reconfigure requests refused before they reached the driver.
  uint64_t refused_settings = 0;
  /// Frames sent that the sent_frames topic could not keep up with.
  uint64_t sent_frames_overflows = 0;
  /// robot_state is on but robot_ip is empty: there is no robot to read the state from.
  bool robot_state_without_robot_ip = false;
  /// Refused inputs by reason (index: Rejection).
  std::array<uint64_t, REJECTION_COUNT> rejections{};
  TrajectoryActionStatistics trajectory_action;
};

/**
 * @brief Fills @p status from @p driver and @p nodelet: the summary (ERROR without servers or in a safety stop, WARN
 *        while no robot program is connected or the robot state does not stream, OK when connected) and one key per
 *        figure.
 * @param send_rate_hz frames per second since the previous update, computed by the caller.
 */
void fillDriverDiagnostics(const core::DriverStatistics& driver, const NodeletStatistics& nodelet, double send_rate_hz,
                           diagnostic_updater::DiagnosticStatusWrapper& status);

/**
 * @brief Frames per second between two snapshots @p elapsed_seconds apart; 0 for a first snapshot, a non-positive
 *        interval, or a counter that went back (new servers start from zero).
 */
double sendRate(uint64_t frames_before, uint64_t frames_now, double elapsed_seconds);

}  // namespace mapping
}  // namespace ur_reverse_interface
