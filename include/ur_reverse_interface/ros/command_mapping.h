/**
 * @file command_mapping.h
 * @brief Pure functions from ROS messages to control modes and the six values (or trajectory points) of the core.
 *
 * Nothing here talks to ROS at runtime: transforms come in as Eigen types looked up by the caller. Every function is
 * thread-safe; the streaming inputs (joint states, twists, poses) allocate nothing when they succeed.
 */
#pragma once

#include <geometry_msgs/Pose.h>
#include <geometry_msgs/Twist.h>
#include <sensor_msgs/JointState.h>
#include <trajectory_msgs/JointTrajectory.h>

#include <Eigen/Geometry>
#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include "ur_reverse_interface/core/protocol/frame_codec.h"

namespace ur_reverse_interface
{
namespace mapping
{
/// Why an input was refused; diagnostics count each separately.
enum class Rejection
{
  NONE,
  UNKNOWN_JOINT,
  MISSING_JOINT,
  DUPLICATE_JOINT,
  LENGTH_MISMATCH,
  NON_FINITE,
  OUT_OF_RANGE,
  NO_VALUES,
  EMPTY_TRAJECTORY,
  TOO_MANY_POINTS,
  BAD_TIMING,
  INCONSISTENT_DERIVATIVES,
  BAD_QUATERNION,
  TRANSFORM_UNAVAILABLE,
  NO_ROBOT,
  COMMAND_REFUSED,
};
/// How far (rad, per joint) the action's first point at time_from_start 0 may be from the arm's actual position by
/// default (parameter trajectory_start_tolerance): MoveIt's trajectory_execution/allowed_start_tolerance.
constexpr double DEFAULT_TRAJECTORY_START_TOLERANCE = 0.01;

/// Number of Rejection values, for counters indexed by reason.
constexpr std::size_t REJECTION_COUNT = static_cast<std::size_t>(Rejection::COMMAND_REFUSED) + 1;

/// Short name of a rejection reason ("unknown_joint", ...), used as diagnostics key.
const char* toString(Rejection rejection);

/// Outcome of a mapping: Rejection::NONE, or the reason with a message for the log.
struct MappingResult
{
  Rejection rejection = Rejection::NONE;
  std::string message;

  bool ok() const
  {
    return rejection == Rejection::NONE;
  }
  static MappingResult success()
  {
    return MappingResult{};
  }
  static MappingResult failure(Rejection rejection, std::string message)
  {
    return MappingResult{ rejection, std::move(message) };
  }
};

/// The six UR joint names, each prefixed with @p tf_prefix.
std::vector<std::string> defaultJointNames(const std::string& tf_prefix = "");

/**
 * @brief Finds, for each of the six @p joint_names, its index in @p message_names.
 * @return UNKNOWN_JOINT, DUPLICATE_JOINT or MISSING_JOINT naming the joint; @p order is then unspecified.
 */
MappingResult matchJointNames(const std::vector<std::string>& message_names,
                              const std::vector<std::string>& joint_names, std::array<std::size_t, 6>& order);

/**
 * @brief Maps a joint command: positions give SERVOJ, velocities without positions give SPEEDJ.
 *
 * Joints may come in any order and are matched by name. Velocities that accompany positions are not sent (SERVOJ takes
 * positions only) but must still have the right length.
 */
MappingResult mapJointState(const sensor_msgs::JointState& message, const std::vector<std::string>& joint_names,
                            core::ControlMode& mode, core::Vector6d& values);

/**
 * @brief Maps a twist given in some frame to SPEEDL values [vx vy vz wx wy wz] in the base frame.
 * @param base_from_frame rotation taking vectors from the twist's frame into the base frame.
 */
MappingResult mapTwist(const geometry_msgs::Twist& twist, const Eigen::Matrix3d& base_from_frame,
                       core::Vector6d& values);

/// Rotation vector (axis * angle, angle in [0, pi]) of a rotation; zero for the identity.
Eigen::Vector3d rotationVector(const Eigen::Quaterniond& rotation);

/**
 * @brief Maps a pose given in some frame to POSE values [x y z rx ry rz] in the base frame.
 * @param base_from_frame transform taking poses from the pose's frame into the base frame.
 * @return BAD_QUATERNION for an orientation whose norm is off 1 by more than 1 %, NON_FINITE, OUT_OF_RANGE.
 */
MappingResult mapPose(const geometry_msgs::Pose& pose, const Eigen::Isometry3d& base_from_frame,
                      core::Vector6d& values);

/**
 * @brief Maps a joint trajectory to trajectory points, reordering joints by name.
 *
 * Points with velocities and accelerations become quintic splines, with velocities only cubic splines, with positions
 * only joint points (movej reaching each point at its time). Every point must carry the same kinds of values.
 * time_from_start must be >= 0 and strictly increasing; each point's duration is the time since the previous one.
 * @param max_points refuse trajectories with more points (TOO_MANY_POINTS).
 */
MappingResult mapJointTrajectory(const trajectory_msgs::JointTrajectory& trajectory,
                                 const std::vector<std::string>& joint_names, std::size_t max_points,
                                 std::vector<core::TrajectoryPoint>& points);

}  // namespace mapping
}  // namespace ur_reverse_interface
