#include "ur_reverse_interface/ros/follow_joint_trajectory_mapping.h"

#include <cmath>
#include <cstdio>

#include "ur_reverse_interface/core/execution/trajectory_execution.h"

namespace ur_reverse_interface
{
namespace mapping
{
namespace
{
using Result = control_msgs::FollowJointTrajectoryResult;

GoalMapping refused(int32_t error_code, Rejection rejection, std::string message)
{
  GoalMapping mapping;
  mapping.result = MappingResult::failure(rejection, std::move(message));
  mapping.error_code = error_code;
  return mapping;
}

std::string seconds(double value)
{
  char text[32];
  std::snprintf(text, sizeof(text), "%.3f s", value);
  return text;
}

/// 0 keeps @p limit, -1 removes it, a positive value replaces it; false for anything else.
bool overlay(double value, double& limit)
{
  if (value == 0.0)
  {
    return true;
  }
  if (value == -1.0)
  {
    limit = 0.0;
    return true;
  }
  if (std::isfinite(value) && value > 0.0)
  {
    limit = value;
    return true;
  }
  return false;
}

trajectory_msgs::JointTrajectoryPoint pointOf(const core::JointSample& sample, bool with_accelerations)
{
  trajectory_msgs::JointTrajectoryPoint point;
  point.positions.assign(sample.positions.begin(), sample.positions.end());
  point.velocities.assign(sample.velocities.begin(), sample.velocities.end());
  if (with_accelerations)
  {
    point.accelerations.assign(sample.accelerations.begin(), sample.accelerations.end());
  }
  point.time_from_start = ros::Duration(sample.time);
  return point;
}
}  // namespace

GoalMapping mapJointTolerances(const std::vector<control_msgs::JointTolerance>& tolerances,
                               const std::vector<std::string>& joint_names, const char* which,
                               core::JointTolerances& limits)
{
  std::array<bool, 6> seen{};
  for (const control_msgs::JointTolerance& tolerance : tolerances)
  {
    std::size_t joint = 0;
    while (joint < joint_names.size() && joint_names[joint] != tolerance.name)
    {
      ++joint;
    }
    if (joint >= joint_names.size() || joint >= 6)
    {
      return refused(Result::INVALID_JOINTS, Rejection::UNKNOWN_JOINT,
                     std::string(which) + " names the unknown joint '" + tolerance.name + "'");
    }
    if (seen[joint])
    {
      return refused(Result::INVALID_JOINTS, Rejection::DUPLICATE_JOINT,
                     std::string(which) + " names joint '" + tolerance.name + "' twice");
    }
    seen[joint] = true;
    if (!overlay(tolerance.position, limits.position[joint]) || !overlay(tolerance.velocity, limits.velocity[joint]) ||
        !overlay(tolerance.acceleration, limits.acceleration[joint]))
    {
      return refused(Result::INVALID_GOAL, Rejection::OUT_OF_RANGE,
                     std::string(which) + " of joint '" + tolerance.name +
                         "': each tolerance is positive, 0 (the default) or -1 (no limit)");
    }
  }
  return GoalMapping{};
}

GoalMapping mapFollowJointTrajectoryGoal(const control_msgs::FollowJointTrajectoryGoal& goal,
                                         const std::vector<std::string>& joint_names, std::size_t max_points,
                                         const core::TrajectoryTolerances& defaults, const ros::Time& now,
                                         MappedGoal& mapped)
{
  MappedGoal result;
  const MappingResult trajectory = mapJointTrajectory(goal.trajectory, joint_names, max_points, result.points);
  if (!trajectory.ok())
  {
    const bool joints = trajectory.rejection == Rejection::UNKNOWN_JOINT ||
                        trajectory.rejection == Rejection::MISSING_JOINT ||
                        trajectory.rejection == Rejection::DUPLICATE_JOINT;
    return refused(joints ? Result::INVALID_JOINTS : Result::INVALID_GOAL, trajectory.rejection, trajectory.message);
  }
  result.tolerances = defaults;
  GoalMapping tolerances =
      mapJointTolerances(goal.path_tolerance, joint_names, "path_tolerance", result.tolerances.path);
  if (!tolerances.ok())
  {
    return tolerances;
  }
  tolerances = mapJointTolerances(goal.goal_tolerance, joint_names, "goal_tolerance", result.tolerances.goal);
  if (!tolerances.ok())
  {
    return tolerances;
  }
  for (std::size_t joint = 0; joint < 6; ++joint)
  {
    result.acceleration_tolerances_ignored = result.acceleration_tolerances_ignored ||
                                             result.tolerances.path.acceleration[joint] > 0.0 ||
                                             result.tolerances.goal.acceleration[joint] > 0.0;
  }
  const double goal_time = goal.goal_time_tolerance.toSec();
  if (goal_time < 0.0)
  {
    return refused(Result::INVALID_GOAL, Rejection::OUT_OF_RANGE,
                   "goal_time_tolerance is " + seconds(goal_time) + "; it is >= 0 (0: the default)");
  }
  if (goal_time > 0.0)
  {
    result.tolerances.goal_time = goal_time;
  }

  const ros::Time stamp = goal.trajectory.header.stamp;
  if (!stamp.isZero())
  {
    const double late = (now - stamp).toSec();
    const double duration = goal.trajectory.points.back().time_from_start.toSec();
    if (late > duration)
    {
      return refused(Result::OLD_HEADER_TIMESTAMP, Rejection::BAD_TIMING,
                     "the trajectory (header.stamp " + seconds(stamp.toSec()) + ", " + seconds(duration) +
                         " long) ended " + seconds(late - duration) + " ago");
    }
    if (late > GOAL_START_GRACE_SECONDS)
    {
      return refused(Result::OLD_HEADER_TIMESTAMP, Rejection::BAD_TIMING,
                     "the trajectory should have started " + seconds(late) +
                         " ago (header.stamp); the driver executes a trajectory whole: stamp it 0 to start at once, "
                         "or with a time ahead");
    }
    if (late < 0.0)
    {
      result.start = stamp;
    }
  }
  mapped = std::move(result);
  return GoalMapping{};
}

GoalMapping startAtTheArm(std::vector<core::TrajectoryPoint>& points, const core::Vector6d& actual,
                          const core::Vector6d& target, double tolerance, const std::vector<std::string>& joint_names)
{
  if (points.empty() || points.front().duration > 0.0)
  {
    return GoalMapping{};
  }
  core::TrajectoryPoint& first = points.front();
  for (std::size_t joint = 0; joint < 6; ++joint)
  {
    const double distance = std::fabs(first.positions[joint] - actual[joint]);
    if (!(distance <= tolerance))
    {
      char text[160];
      std::snprintf(text, sizeof(text), "the first point (time_from_start 0) is %.4g rad from where joint '%s' is",
                    distance, joint < joint_names.size() ? joint_names[joint].c_str() : "?");
      char limit[96];
      std::snprintf(limit, sizeof(limit), "; a trajectory starts where the arm is (within %.4g rad a joint)",
                    tolerance);
      return refused(Result::INVALID_GOAL, Rejection::OUT_OF_RANGE, std::string(text) + limit);
    }
  }
  first.positions = target;
  return GoalMapping{};
}

GoalMapping checkGoalAgainstRobotState(std::vector<core::TrajectoryPoint>& points,
                                       const std::optional<core::rtde::RobotState>& state, double tolerance,
                                       const std::vector<std::string>& joint_names)
{
  if (!state)
  {
    return refused(Result::INVALID_GOAL, Rejection::NO_ROBOT,
                   "the robot's state is not read (robot_state off, robot_ip empty, or its RTDE stream is down); the "
                   "action checks its tolerances against it");
  }
  const std::string missing = core::missingGoalVariables(*state);
  if (!missing.empty())
  {
    return refused(Result::INVALID_GOAL, Rejection::NO_ROBOT,
                   "the robot's state lacks " + missing +
                       " (its controller does not offer them); the action follows the trajectory by them");
  }
  const std::string refusal = core::goalStartRefusal(points, *state);
  if (!refusal.empty())
  {
    return refused(Result::INVALID_GOAL, Rejection::OUT_OF_RANGE, refusal);
  }
  return startAtTheArm(points, state->actual_q, core::trajectoryStartOf(*state), tolerance, joint_names);
}

core::TrajectoryTolerances defaultTrajectoryTolerances(const ParameterReader& read_parameter,
                                                       const std::vector<std::string>& joint_names,
                                                       const core::LogHandler& log)
{
  const auto read = [&](const std::string& name, double fallback) {
    const double value = read_parameter(name, fallback);
    if (std::isfinite(value) && value >= 0.0)
    {
      return value;
    }
    core::logTo(log, core::LogLevel::ERROR,
                "follow_joint_trajectory: parameter " + name + " is " + std::to_string(value) +
                    "; it is >= 0 (0: not checked). Using " + std::to_string(fallback));
    return fallback;
  };
  core::TrajectoryTolerances tolerances;
  tolerances.goal_time = read("constraints/goal_time", 0.0);
  const double stopped_velocity = read("constraints/stopped_velocity_tolerance", 0.01);
  for (std::size_t joint = 0; joint < 6 && joint < joint_names.size(); ++joint)
  {
    const std::string prefix = "constraints/" + joint_names[joint] + "/";
    tolerances.path.position[joint] = read(prefix + "trajectory", 0.0);
    tolerances.goal.position[joint] = read(prefix + "goal", 0.0);
    tolerances.goal.velocity[joint] = stopped_velocity;
  }
  return tolerances;
}

control_msgs::FollowJointTrajectoryFeedback feedbackOf(const core::TrajectoryMonitor& monitor,
                                                       const std::vector<std::string>& joint_names,
                                                       const ros::Time& stamp)
{
  control_msgs::FollowJointTrajectoryFeedback feedback;
  feedback.header.stamp = stamp;
  feedback.joint_names = joint_names;
  feedback.desired = pointOf(monitor.desired(), true);
  feedback.actual = pointOf(monitor.actual(), false);
  core::JointSample error;
  error.time = monitor.desired().time;
  for (std::size_t joint = 0; joint < 6; ++joint)
  {
    error.positions[joint] = monitor.desired().positions[joint] - monitor.actual().positions[joint];
    error.velocities[joint] = monitor.desired().velocities[joint] - monitor.actual().velocities[joint];
  }
  feedback.error = pointOf(error, false);
  return feedback;
}

}  // namespace mapping
}  // namespace ur_reverse_interface
