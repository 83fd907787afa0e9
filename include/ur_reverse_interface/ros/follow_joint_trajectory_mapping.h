/**
 * @file follow_joint_trajectory_mapping.h
 * @brief Pure functions between control_msgs/FollowJointTrajectory and the core: a goal to trajectory points and
 *        tolerances (or the action's error code and why), a monitored trajectory to feedback. Built where
 *        control_msgs is found.
 */
#pragma once

#include <control_msgs/FollowJointTrajectoryAction.h>
#include <ros/time.h>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "ur_reverse_interface/core/execution/trajectory_monitor.h"
#include "ur_reverse_interface/core/logging.h"
#include "ur_reverse_interface/core/protocol/frame_codec.h"
#include "ur_reverse_interface/core/protocol/rtde_protocol.h"
#include "ur_reverse_interface/ros/command_mapping.h"

namespace ur_reverse_interface
{
namespace mapping
{
/// A goal whose header.stamp is further in the past than this is refused (OLD_HEADER_TIMESTAMP): the driver executes
/// a trajectory whole, from its first point; a stamp this recent starts it at once.
constexpr double GOAL_START_GRACE_SECONDS = 0.5;

/// A goal as the driver executes it.
struct MappedGoal
{
  std::vector<core::TrajectoryPoint> points;
  core::TrajectoryTolerances tolerances;
  /// When to start it: zero: at once.
  ros::Time start;
  /// The goal sets acceleration tolerances, which are not checked (the robot reports no accelerations).
  bool acceleration_tolerances_ignored = false;
};

/// The outcome of mapping a goal: ok(), or the action's error code, the rejection counted and the message.
struct GoalMapping
{
  MappingResult result;
  int32_t error_code = control_msgs::FollowJointTrajectoryResult::SUCCESSFUL;
  bool ok() const
  {
    return result.ok();
  }
};

/**
 * @brief A goal's tolerances over @p defaults: a value of 0 keeps the default, -1 removes it (no limit), a positive
 *        one replaces it; names must be among @p joint_names.
 * @return UNKNOWN_JOINT or DUPLICATE_JOINT (INVALID_JOINTS) naming the tolerance, OUT_OF_RANGE (INVALID_GOAL) for
 *         another negative or a non-finite value.
 */
GoalMapping mapJointTolerances(const std::vector<control_msgs::JointTolerance>& tolerances,
                               const std::vector<std::string>& joint_names, const char* which,
                               core::JointTolerances& limits);

/**
 * @brief Maps @p goal for the arm of @p joint_names (in the driver's order).
 *
 * The trajectory as on the joint_trajectory topic (mapJointTrajectory(): joint names: INVALID_JOINTS; everything else:
 * INVALID_GOAL); the tolerances over @p defaults (mapJointTolerances()); goal_time_tolerance: 0 keeps the default,
 * negative: INVALID_GOAL. header.stamp: zero starts at once, a future one then; one past the trajectory's end, or more
 * than GOAL_START_GRACE_SECONDS before @p now: OLD_HEADER_TIMESTAMP.
 */
GoalMapping mapFollowJointTrajectoryGoal(const control_msgs::FollowJointTrajectoryGoal& goal,
                                         const std::vector<std::string>& joint_names, std::size_t max_points,
                                         const core::TrajectoryTolerances& defaults, const ros::Time& now,
                                         MappedGoal& mapped);

/**
 * @brief The action's rule for a first point at time_from_start 0: every joint within @p tolerance (rad) of @p actual,
 *        the arm's actual positions. A point that passes is moved onto @p target, the robot's target positions:
 *        the robot program starts a trajectory there (a zero-length segment only from where its target is), and the
 *        plan and the feedback start there too. A first point with a duration is left alone.
 * @return ok, or OUT_OF_RANGE (INVALID_GOAL) naming the joint of @p joint_names, its distance and the tolerance.
 */
GoalMapping startAtTheArm(std::vector<core::TrajectoryPoint>& points, const core::Vector6d& actual,
                          const core::Vector6d& target, double tolerance, const std::vector<std::string>& joint_names);

/**
 * @brief The action's rules against the robot's state, for a goal that mapped: the state must be read (@p state), hold
 *        every variable a goal is followed by (core::missingGoalVariables()), and a first point at time 0 needs the
 *        arm at rest (core::goalStartRefusal()) and within @p tolerance of it (startAtTheArm(), which moves the point
 *        onto the robot's target).
 * @return ok, or INVALID_GOAL with NO_ROBOT (no state, or one that lacks variables) or OUT_OF_RANGE and the reason.
 */
GoalMapping checkGoalAgainstRobotState(std::vector<core::TrajectoryPoint>& points,
                                       const std::optional<core::rtde::RobotState>& state, double tolerance,
                                       const std::vector<std::string>& joint_names);

/// Reads a parameter: its value, or @p fallback where it is not set.
using ParameterReader = std::function<double(const std::string& name, double fallback)>;

/**
 * @brief The tolerances a goal falls back on, from the constraints/... parameters as joint_trajectory_controller
 *        names them (goal_time, stopped_velocity_tolerance, JOINT/trajectory, JOINT/goal; 0: not checked); a negative
 *        or non-finite one is logged through @p log and its default used.
 */
core::TrajectoryTolerances defaultTrajectoryTolerances(const ParameterReader& read,
                                                       const std::vector<std::string>& joint_names,
                                                       const core::LogHandler& log);

/// The action's feedback for @p monitor's latest state: desired, actual, error = desired - actual (positions and
/// velocities; desired accelerations too), each with time_from_start = the trajectory time.
control_msgs::FollowJointTrajectoryFeedback feedbackOf(const core::TrajectoryMonitor& monitor,
                                                       const std::vector<std::string>& joint_names,
                                                       const ros::Time& stamp);

}  // namespace mapping
}  // namespace ur_reverse_interface
