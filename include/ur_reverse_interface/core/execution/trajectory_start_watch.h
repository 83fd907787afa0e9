/**
 * @file trajectory_start_watch.h
 * @brief Bounds how long a started trajectory may keep the arm still without the robot saying why: counted in the
 *        robot's own time, only while its program plays. ROS-free and clock free.
 */
#pragma once

#include <cmath>
#include <cstddef>
#include <string>

#include "ur_reverse_interface/core/protocol/rtde_protocol.h"

namespace ur_reverse_interface
{
namespace core
{
/// How long (s, robot time beyond the planned departure) a started trajectory may keep the arm still by default.
constexpr double DEFAULT_TRAJECTORY_START_TIMEOUT = 5.0;

/// Points of an ended trajectory the robot program reads away per control step before it starts the next one (its
/// READS_PER_STEP).
constexpr int ROBOT_PROGRAM_DISCARDS_PER_STEP = 10;

/// The robot time the robot program may take, at most, to read away the points a replaced trajectory left unread
/// (up to @p max_points of them) before it starts the next, s.
inline double leftoverPointsAllowance(std::size_t max_points, double step_time_s)
{
  return std::ceil(static_cast<double>(max_points) / ROBOT_PROGRAM_DISCARDS_PER_STEP) * step_time_s;
}

/// What a started trajectory waits for before its arm follows the plan.
enum class TrajectoryStartStage
{
  /// The arm still moves (the robot stops what ran before): the plan starts from rest.
  ARM_AT_REST,
  /// The arm is at rest at the plan's start; the plan waits for the robot's target to leave it.
  DEPARTURE,
};

/**
 * @brief Watches a trajectory the robot was told to start but has neither started (its target still at the start, or
 *        the arm not yet at rest) nor reported on.
 *
 * A robot that reads the points and never moves or answers would otherwise hold the goal for ever: the trajectory's
 * time (TrajectoryMonitor) only runs once the robot's target leaves the start, so no tolerance or backstop can end it.
 * The wait is counted in the robot's time (the RTDE timestamps), and only what the robot could have used to move:
 * time while its program is PLAYING and it is in no safety stop, scaled by the speed it runs at (speed scaling times
 * the speed slider, as the plan is). A paused program, a safety stop or a slider at 0 stop the count, so a goal waits
 * for them as long as they last. The limit: the timeout after the plan's own departure, plus the time the robot may
 * take to read away the points of a trajectory it replaced (DEPARTURE), or the timeout after the wait began
 * (ARM_AT_REST). A change of stage starts the count again. A timestamp before the one before (a stream whose clock
 * started again) is taken as the new base: nothing is counted for it. Once overdue it stays overdue.
 */
class TrajectoryStartWatch
{
public:
  /// @param timeout_s the robot time beyond the planned departure the robot may take, s (> 0; else 0 is taken).
  /// @param leftover_points_s what DEPARTURE allows besides for leftover points (leftoverPointsAllowance()), s.
  explicit TrajectoryStartWatch(double timeout_s, double leftover_points_s = 0.0);

  /**
   * @brief A usable robot state while the trajectory waits in @p stage.
   * @param planned_departure for DEPARTURE: the trajectory time at which the plan leaves its start
   *        (TrajectoryMonitor::departureTime()).
   * @return whether the wait is overdue.
   */
  bool onRobotState(const rtde::RobotState& state, TrajectoryStartStage stage, double planned_departure = 0.0);

  bool overdue() const
  {
    return overdue_;
  }
  /// The counted wait in the current stage, s.
  double waited() const
  {
    return waited_;
  }
  /// Why the wait is overdue; empty before.
  const std::string& reason() const
  {
    return reason_;
  }

private:
  double timeout_;
  double leftover_points_;
  bool has_state_ = false;
  double last_timestamp_ = 0.0;
  TrajectoryStartStage stage_ = TrajectoryStartStage::ARM_AT_REST;
  double waited_ = 0.0;
  bool overdue_ = false;
  std::string reason_;
};

}  // namespace core
}  // namespace ur_reverse_interface
