/**
 * @file spline_speed.h
 * @brief How fast the robot program's spline segments move the joints, so that a trajectory with a segment the arm
 *        cannot follow is refused before anything is sent (the robot program refuses it too, with FAILURE).
 *
 * The robot program interpolates a SPLINE point from the state the previous segment ended in: a cubic from positions
 * and velocities, a quintic also from accelerations. The first segment of a trajectory, and one after a movej point,
 * starts from the arm's target at rest; the last point ends at rest whatever velocity it has.
 */
#pragma once

#include <cstddef>
#include <optional>
#include <vector>

#include "ur_reverse_interface/core/protocol/frame_codec.h"
#include "ur_reverse_interface/core/status.h"

namespace ur_reverse_interface
{
namespace core
{
/// The state a spline segment starts in.
struct SplineState
{
  Vector6d positions{};
  Vector6d velocities{};
  Vector6d accelerations{};
};

/// The fastest joint of a segment and its speed.
struct PeakJointSpeed
{
  /// rad/s, >= 0; 0 for a segment of no duration.
  double speed = 0.0;
  std::size_t joint = 0;
};

/**
 * @brief The fastest any joint moves on the segment from @p start to the SPLINE point @p end (end.duration s, cubic or
 *        quintic as end.spline_type says), as the robot program interpolates it.
 */
PeakJointSpeed peakSplineJointSpeed(const SplineState& start, const TrajectoryPoint& end);

/**
 * @brief Refuses a trajectory with a spline segment that needs a joint faster than @p max_joint_speed (rad/s).
 * @param arm_target the arm's target positions, where the first segment starts; nothing (no robot state) leaves the
 *        first segment to the robot program's own check. A segment after a movel point is left to it too (its joint
 *        positions are the controller's inverse kinematics).
 * @return failure naming the point (counted from 0), the joint, the speed it needs and the limit.
 */
Status checkSplineSpeeds(const std::vector<TrajectoryPoint>& points, const std::optional<Vector6d>& arm_target,
                         double max_joint_speed);

}  // namespace core
}  // namespace ur_reverse_interface
