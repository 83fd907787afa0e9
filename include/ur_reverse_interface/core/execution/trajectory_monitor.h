/**
 * @file trajectory_monitor.h
 * @brief Follows a trajectory the robot executes from its reported state: the planned motion at the trajectory's
 *        time (advanced by the robot's speed scaling), path and goal tolerances, the goal time. ROS-free and clock
 *        free: time comes from the robot's own timestamps.
 */
#pragma once

#include <array>
#include <string>
#include <vector>

#include "ur_reverse_interface/core/protocol/frame_codec.h"

namespace ur_reverse_interface
{
namespace core
{
/// Limits on each joint's distance from its setpoint; a limit of 0 (or less) is not checked.
struct JointTolerances
{
  Vector6d position{};
  Vector6d velocity{};
  Vector6d acceleration{};
};

/// What a TrajectoryMonitor checks.
struct TrajectoryTolerances
{
  /// While the trajectory runs: the actual state against the planned one at the trajectory's time. Accelerations are
  /// not checked: the robot reports none.
  JointTolerances path;
  /// Once the robot ended the trajectory: positions against the last point, velocities against rest.
  JointTolerances goal;
  /// How much trajectory time after the planned end the joints may take to get within the goal tolerances; 0: until
  /// the robot ends the trajectory (checked once then).
  double goal_time = 0.0;
};

/// One state of the six joints at a trajectory time (s from the trajectory's start).
struct JointSample
{
  double time = 0.0;
  Vector6d positions{};
  Vector6d velocities{};
  Vector6d accelerations{};
};

/// Trajectory time after the planned end (plus the goal time) by which a robot that has not reported the end, with the
/// joints outside the goal tolerances, is given up on.
constexpr double ROBOT_END_BACKSTOP_SECONDS = 5.0;

/// How far (rad) a joint's target must be from the plan's start to have left it (the wire carries µrad).
constexpr double MOVED_POSITION_RAD = 1e-6;

/// Where a monitored trajectory stands.
enum class TrajectoryVerdict
{
  /// Still running, or past its planned end and waiting (within the goal time) for the joints to be within the goal
  /// tolerances.
  RUNNING,
  /// Ended by the robot with the joints within the goal tolerances; or past its planned end within them, where every
  /// joint has a goal position tolerance (as joint_trajectory_controller).
  SUCCEEDED,
  /// A joint left its path tolerance while a spline segment ran.
  PATH_TOLERANCE_VIOLATED,
  /// The joints were not within the goal tolerances by the goal time (without one: when the robot ended the
  /// trajectory), or the robot had not ended it by the backstop.
  GOAL_TOLERANCE_VIOLATED,
};
const char* toString(TrajectoryVerdict verdict);

/**
 * @brief Follows one trajectory of joint points (movej and spline points, as sent to the robot) from the robot's
 *        reported state.
 *
 * The plan is what the robot program executes: spline segments as cubic or quintic polynomials from the end state of
 * the segment before (the first from @p start at rest), a zero-length segment as its point, a last point with a
 * velocity ended at rest. movej points follow the robot's own speed profile: the plan has a straight line at constant
 * speed there (for feedback) and checks no path tolerance on them. The trajectory time starts at the first robot state
 * and advances by the robot's elapsed time times its speed scaling, so a robot slowed by its speed slider or a safety
 * reduction, or paused, is measured against a plan slowed or paused alike. As joint_trajectory_controller, from the
 * planned end on the trajectory succeeds once the joints are within the goal tolerances, if every joint has a goal
 * position tolerance (else an arm that has not left yet would pass): otherwise at the robot's end. Once a verdict
 * other than RUNNING is given it stays.
 */
class TrajectoryMonitor
{
public:
  /**
   * @param points JOINT or SPLINE points, each with the duration of the segment that ends at it.
   * @param start the joint positions the robot starts from (its target positions when the trajectory starts).
   * @param joint_names the names used in reasons; empty: "joint 0" to "joint 5".
   * @throws std::invalid_argument for no points, a CARTESIAN point, or a negative or non-finite duration.
   */
  TrajectoryMonitor(const std::vector<TrajectoryPoint>& points, const Vector6d& start, TrajectoryTolerances tolerances,
                    std::vector<std::string> joint_names = {});

  /// The planned duration, s.
  double duration() const
  {
    return duration_;
  }
  /// The plan at trajectory time @p time (before 0: the start; after the end: the last point at rest).
  JointSample plannedAt(double time) const;
  /// The trajectory time at which the plan's positions first leave its start by more than MOVED_POSITION_RAD on a joint
  /// (what the robot's target must do to have left it); the duration for a plan that holds the start throughout.
  double departureTime() const
  {
    return departure_time_;
  }

  /**
   * @brief A state of the robot: advances the trajectory time and checks the path tolerances (while the trajectory
   *        runs), the goal tolerances (once the robot ended it) and the goal time.
   * @param timestamp the robot's time of the state, s; the first state starts the trajectory time at 0.
   * @param speed_scaling the fraction of planned speed the robot runs at, clamped to [0, 1].
   */
  TrajectoryVerdict onRobotState(const Vector6d& positions, const Vector6d& velocities, double timestamp,
                                 double speed_scaling);
  /// The robot reported that it completed the trajectory: checked against the goal tolerances with the latest state.
  TrajectoryVerdict onRobotFinished();

  TrajectoryVerdict verdict() const
  {
    return verdict_;
  }
  /// Why the verdict is a violation; empty otherwise.
  const std::string& reason() const
  {
    return reason_;
  }
  /// The trajectory time reached, s.
  double trajectoryTime() const
  {
    return time_;
  }
  /// A robot state has arrived since the trajectory started.
  bool hasState() const
  {
    return has_state_;
  }
  bool robotFinished() const
  {
    return robot_finished_;
  }
  /// The plan at the trajectory time of the latest state, and that state (accelerations zero: not reported).
  const JointSample& desired() const
  {
    return desired_;
  }
  const JointSample& actual() const
  {
    return actual_;
  }

private:
  struct Segment
  {
    double start_time = 0.0;
    double duration = 0.0;
    /// A movej point: the robot's own profile; no path check.
    bool movej = false;
    /// Polynomial coefficients per joint: q(t) = c[0] + c[1] t + ... + c[5] t^5, t from the segment's start.
    std::array<Vector6d, 6> coefficients{};
  };
  const std::string& jointName(std::size_t joint) const
  {
    return joint_names_[joint];
  }
  /// The first joint outside @p limits (position against @p target, velocity against @p target_velocity), as a
  /// reason; empty when all are within.
  std::string firstViolation(const JointTolerances& limits, const JointSample& target, const char* which) const;
  TrajectoryVerdict checkGoal();
  double firstTimeAwayFromStart() const;
  const Segment* segmentAt(double time) const;

  std::vector<Segment> segments_;
  JointSample start_;
  JointSample end_;
  double duration_ = 0.0;
  double departure_time_ = -1.0;
  TrajectoryTolerances tolerances_;
  std::vector<std::string> joint_names_;

  bool has_state_ = false;
  double last_timestamp_ = 0.0;
  double time_ = 0.0;
  bool robot_finished_ = false;
  JointSample desired_;
  JointSample actual_;
  TrajectoryVerdict verdict_ = TrajectoryVerdict::RUNNING;
  std::string reason_;
};

}  // namespace core
}  // namespace ur_reverse_interface
