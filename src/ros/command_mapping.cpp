#include "ur_reverse_interface/ros/command_mapping.h"

#include <cmath>

namespace ur_reverse_interface
{
namespace mapping
{
namespace
{
constexpr std::size_t NOT_FOUND = static_cast<std::size_t>(-1);

/// Checks finiteness and wire range; the failure names @p what and the joint or component.
MappingResult checkValues(const core::Vector6d& values, const char* what)
{
  for (std::size_t i = 0; i < values.size(); ++i)
  {
    if (!std::isfinite(values[i]))
    {
      return MappingResult::failure(Rejection::NON_FINITE,
                                    std::string(what) + " " + std::to_string(i) + " is not finite");
    }
    int32_t wire = 0;
    if (!core::scaleToWire(values[i], wire).ok())
    {
      return MappingResult::failure(Rejection::OUT_OF_RANGE, std::string(what) + " " + std::to_string(i) + " = " +
                                                                 std::to_string(values[i]) +
                                                                 " is out of range (|value| <= 2147.483647)");
    }
  }
  return MappingResult::success();
}

void reorder(const std::vector<double>& source, const std::array<std::size_t, 6>& order, core::Vector6d& target)
{
  for (std::size_t i = 0; i < 6; ++i)
  {
    target[i] = source[order[i]];
  }
}

}  // namespace

const char* toString(Rejection rejection)
{
  switch (rejection)
  {
    case Rejection::NONE:
      return "none";
    case Rejection::UNKNOWN_JOINT:
      return "unknown_joint";
    case Rejection::MISSING_JOINT:
      return "missing_joint";
    case Rejection::DUPLICATE_JOINT:
      return "duplicate_joint";
    case Rejection::LENGTH_MISMATCH:
      return "length_mismatch";
    case Rejection::NON_FINITE:
      return "non_finite";
    case Rejection::OUT_OF_RANGE:
      return "out_of_range";
    case Rejection::NO_VALUES:
      return "no_values";
    case Rejection::EMPTY_TRAJECTORY:
      return "empty_trajectory";
    case Rejection::TOO_MANY_POINTS:
      return "too_many_points";
    case Rejection::BAD_TIMING:
      return "bad_timing";
    case Rejection::INCONSISTENT_DERIVATIVES:
      return "inconsistent_derivatives";
    case Rejection::BAD_QUATERNION:
      return "bad_quaternion";
    case Rejection::TRANSFORM_UNAVAILABLE:
      return "transform_unavailable";
    case Rejection::NO_ROBOT:
      return "no_robot";
    case Rejection::COMMAND_REFUSED:
      return "command_refused";
  }
  return "invalid";
}

std::vector<std::string> defaultJointNames(const std::string& tf_prefix)
{
  std::vector<std::string> names;
  for (const char* joint : { "shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
                             "wrist_2_joint", "wrist_3_joint" })
  {
    names.push_back(tf_prefix + joint);
  }
  return names;
}

MappingResult matchJointNames(const std::vector<std::string>& message_names,
                              const std::vector<std::string>& joint_names, std::array<std::size_t, 6>& order)
{
  order.fill(NOT_FOUND);
  for (std::size_t j = 0; j < message_names.size(); ++j)
  {
    std::size_t joint = NOT_FOUND;
    for (std::size_t i = 0; i < joint_names.size() && i < 6; ++i)
    {
      if (message_names[j] == joint_names[i])
      {
        joint = i;
        break;
      }
    }
    if (joint == NOT_FOUND)
    {
      return MappingResult::failure(Rejection::UNKNOWN_JOINT, "unknown joint '" + message_names[j] + "'");
    }
    if (order[joint] != NOT_FOUND)
    {
      return MappingResult::failure(Rejection::DUPLICATE_JOINT, "joint '" + message_names[j] + "' appears twice");
    }
    order[joint] = j;
  }
  for (std::size_t i = 0; i < 6; ++i)
  {
    if (order[i] == NOT_FOUND)
    {
      return MappingResult::failure(
          Rejection::MISSING_JOINT,
          "joint '" + (i < joint_names.size() ? joint_names[i] : std::string("?")) + "' is missing");
    }
  }
  return MappingResult::success();
}

MappingResult mapJointState(const sensor_msgs::JointState& message, const std::vector<std::string>& joint_names,
                            core::ControlMode& mode, core::Vector6d& values)
{
  std::array<std::size_t, 6> order;
  MappingResult result = matchJointNames(message.name, joint_names, order);
  if (!result.ok())
  {
    return result;
  }
  const std::size_t joints = message.name.size();
  const bool has_positions = !message.position.empty();
  const bool has_velocities = !message.velocity.empty();
  if ((has_positions && message.position.size() != joints) || (has_velocities && message.velocity.size() != joints))
  {
    return MappingResult::failure(Rejection::LENGTH_MISMATCH,
                                  std::to_string(joints) + " names but " + std::to_string(message.position.size()) +
                                      " positions and " + std::to_string(message.velocity.size()) + " velocities");
  }
  if (!has_positions && !has_velocities)
  {
    return MappingResult::failure(Rejection::NO_VALUES, "the joint state has neither positions nor velocities");
  }
  core::Vector6d mapped;
  reorder(has_positions ? message.position : message.velocity, order, mapped);
  result = checkValues(mapped, has_positions ? "position of joint" : "velocity of joint");
  if (!result.ok())
  {
    return result;
  }
  mode = has_positions ? core::ControlMode::SERVOJ : core::ControlMode::SPEEDJ;
  values = mapped;
  return MappingResult::success();
}

MappingResult mapTwist(const geometry_msgs::Twist& twist, const Eigen::Matrix3d& base_from_frame,
                       core::Vector6d& values)
{
  const Eigen::Vector3d linear = base_from_frame * Eigen::Vector3d(twist.linear.x, twist.linear.y, twist.linear.z);
  const Eigen::Vector3d angular = base_from_frame * Eigen::Vector3d(twist.angular.x, twist.angular.y, twist.angular.z);
  const core::Vector6d mapped{ linear.x(), linear.y(), linear.z(), angular.x(), angular.y(), angular.z() };
  const MappingResult result = checkValues(mapped, "twist component");
  if (!result.ok())
  {
    return result;
  }
  values = mapped;
  return MappingResult::success();
}

Eigen::Vector3d rotationVector(const Eigen::Quaterniond& rotation)
{
  const Eigen::AngleAxisd angle_axis(rotation.normalized());
  if (angle_axis.angle() == 0.0)
  {
    return Eigen::Vector3d::Zero();
  }
  return angle_axis.axis() * angle_axis.angle();
}

MappingResult mapPose(const geometry_msgs::Pose& pose, const Eigen::Isometry3d& base_from_frame, core::Vector6d& values)
{
  const Eigen::Quaterniond orientation(pose.orientation.w, pose.orientation.x, pose.orientation.y, pose.orientation.z);
  const Eigen::Vector3d position(pose.position.x, pose.position.y, pose.position.z);
  if (!orientation.coeffs().allFinite() || !position.allFinite())
  {
    return MappingResult::failure(Rejection::NON_FINITE, "the pose has a non-finite component");
  }
  if (std::abs(orientation.norm() - 1.0) > 0.01)
  {
    return MappingResult::failure(Rejection::BAD_QUATERNION, "the orientation quaternion has norm " +
                                                                 std::to_string(orientation.norm()) + ", not 1");
  }
  const Eigen::Vector3d base_position = base_from_frame * position;
  const Eigen::Quaterniond base_orientation(base_from_frame.rotation() * orientation.normalized());
  const Eigen::Vector3d rotation = rotationVector(base_orientation);
  const core::Vector6d mapped{ base_position.x(), base_position.y(), base_position.z(),
                               rotation.x(),      rotation.y(),      rotation.z() };
  const MappingResult result = checkValues(mapped, "pose component");
  if (!result.ok())
  {
    return result;
  }
  values = mapped;
  return MappingResult::success();
}

MappingResult mapJointTrajectory(const trajectory_msgs::JointTrajectory& trajectory,
                                 const std::vector<std::string>& joint_names, std::size_t max_points,
                                 std::vector<core::TrajectoryPoint>& points)
{
  if (trajectory.points.empty())
  {
    return MappingResult::failure(Rejection::EMPTY_TRAJECTORY, "the trajectory has no points");
  }
  if (trajectory.points.size() > max_points)
  {
    return MappingResult::failure(Rejection::TOO_MANY_POINTS,
                                  "the trajectory has " + std::to_string(trajectory.points.size()) +
                                      " points; at most " + std::to_string(max_points) + " are accepted");
  }
  std::array<std::size_t, 6> order;
  MappingResult result = matchJointNames(trajectory.joint_names, joint_names, order);
  if (!result.ok())
  {
    return result;
  }
  const std::size_t joints = trajectory.joint_names.size();
  const bool with_velocities = !trajectory.points.front().velocities.empty();
  const bool with_accelerations = !trajectory.points.front().accelerations.empty();
  if (with_accelerations && !with_velocities)
  {
    return MappingResult::failure(Rejection::INCONSISTENT_DERIVATIVES,
                                  "accelerations without velocities cannot be executed as a spline");
  }

  std::vector<core::TrajectoryPoint> mapped;
  mapped.reserve(trajectory.points.size());
  double previous_time = 0.0;
  for (std::size_t k = 0; k < trajectory.points.size(); ++k)
  {
    const trajectory_msgs::JointTrajectoryPoint& point = trajectory.points[k];
    const std::string where = "point " + std::to_string(k);
    if (point.positions.size() != joints)
    {
      return MappingResult::failure(Rejection::LENGTH_MISMATCH,
                                    where + " has " + std::to_string(point.positions.size()) + " positions for " +
                                        std::to_string(joints) + " joints");
    }
    if (point.velocities.empty() == with_velocities || point.accelerations.empty() == with_accelerations)
    {
      return MappingResult::failure(Rejection::INCONSISTENT_DERIVATIVES,
                                    where + " carries other kinds of values (velocities, accelerations) than point 0");
    }
    if ((with_velocities && point.velocities.size() != joints) ||
        (with_accelerations && point.accelerations.size() != joints))
    {
      return MappingResult::failure(Rejection::LENGTH_MISMATCH,
                                    where + " has velocities or accelerations for " + "another number of joints");
    }
    const double time = point.time_from_start.toSec();
    if (time < 0.0 || (k > 0 && time <= previous_time))
    {
      return MappingResult::failure(Rejection::BAD_TIMING, where + " has time_from_start " + std::to_string(time) +
                                                               " s; times must be >= 0 and strictly increasing");
    }
    const double duration = time - previous_time;
    previous_time = time;

    core::Vector6d positions, velocities{}, accelerations{};
    reorder(point.positions, order, positions);
    result = checkValues(positions, (where + ": position of joint").c_str());
    if (result.ok() && with_velocities)
    {
      reorder(point.velocities, order, velocities);
      result = checkValues(velocities, (where + ": velocity of joint").c_str());
    }
    if (result.ok() && with_accelerations)
    {
      reorder(point.accelerations, order, accelerations);
      result = checkValues(accelerations, (where + ": acceleration of joint").c_str());
    }
    if (!result.ok())
    {
      return result;
    }
    core::TrajectoryPoint mapped_point =
        with_accelerations ? core::TrajectoryPoint::quinticSpline(positions, velocities, accelerations, duration)
        : with_velocities  ? core::TrajectoryPoint::cubicSpline(positions, velocities, duration)
                           : core::TrajectoryPoint::joint(positions, duration);
    core::TrajectoryPointFields fields;
    const core::Status encodable = core::encodeTrajectoryPoint(mapped_point, fields);
    if (!encodable.ok())
    {
      return MappingResult::failure(Rejection::BAD_TIMING, where + ": " + encodable.reason());
    }
    mapped.push_back(mapped_point);
  }
  points = std::move(mapped);
  return MappingResult::success();
}

}  // namespace mapping
}  // namespace ur_reverse_interface
