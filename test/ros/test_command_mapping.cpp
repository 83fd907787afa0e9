// Unit tests of the ROS message mapping, as pure functions with no ROS master.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "ur_reverse_interface/ros/command_mapping.h"

namespace ur_reverse_interface
{
namespace mapping
{
namespace
{
using core::ControlMode;
using core::Vector6d;

constexpr double NaN = std::numeric_limits<double>::quiet_NaN();
const std::vector<std::string> JOINTS = defaultJointNames();

void expectNear(const Vector6d& actual, const Vector6d& expected, double tolerance = 1e-12)
{
  for (std::size_t i = 0; i < 6; ++i)
  {
    EXPECT_NEAR(actual[i], expected[i], tolerance) << "index " << i;
  }
}

sensor_msgs::JointState jointState(const std::vector<std::string>& names, const std::vector<double>& positions,
                                   const std::vector<double>& velocities = {})
{
  sensor_msgs::JointState message;
  message.name = names;
  message.position = positions;
  message.velocity = velocities;
  return message;
}

TEST(JointNames, DefaultsAreTheSixUrJointsWithAPrefix)
{
  EXPECT_EQ(defaultJointNames(), (std::vector<std::string>{ "shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
                                                            "wrist_1_joint", "wrist_2_joint", "wrist_3_joint" }));
  EXPECT_EQ(defaultJointNames("left_")[3], "left_wrist_1_joint");
}

TEST(JointState, PositionsInAnyOrderGiveServoj)
{
  const std::vector<std::string> shuffled = { JOINTS[5], JOINTS[0], JOINTS[3], JOINTS[1], JOINTS[4], JOINTS[2] };
  ControlMode mode = ControlMode::IDLE;
  Vector6d values{};
  const MappingResult result =
      mapJointState(jointState(shuffled, { 5.0, 0.0, 3.0, 1.0, 4.0, 2.0 }), JOINTS, mode, values);
  ASSERT_TRUE(result.ok()) << result.message;
  EXPECT_EQ(mode, ControlMode::SERVOJ);
  EXPECT_EQ(values, (Vector6d{ 0.0, 1.0, 2.0, 3.0, 4.0, 5.0 }));
}

TEST(JointState, VelocitiesWithoutPositionsGiveSpeedj)
{
  const std::vector<std::string> reversed(JOINTS.rbegin(), JOINTS.rend());
  ControlMode mode = ControlMode::IDLE;
  Vector6d values{};
  const MappingResult result =
      mapJointState(jointState(reversed, {}, { -0.6, -0.5, -0.4, -0.3, -0.2, -0.1 }), JOINTS, mode, values);
  ASSERT_TRUE(result.ok()) << result.message;
  EXPECT_EQ(mode, ControlMode::SPEEDJ);
  EXPECT_EQ(values, (Vector6d{ -0.1, -0.2, -0.3, -0.4, -0.5, -0.6 }));
}

TEST(JointState, PositionsWinOverVelocities)
{
  ControlMode mode = ControlMode::IDLE;
  Vector6d values{};
  ASSERT_TRUE(mapJointState(jointState(JOINTS, { 1, 2, 3, 4, 5, 6 }, { 9, 9, 9, 9, 9, 9 }), JOINTS, mode, values).ok());
  EXPECT_EQ(mode, ControlMode::SERVOJ);
  EXPECT_EQ(values, (Vector6d{ 1, 2, 3, 4, 5, 6 }));
}

TEST(JointState, EveryRejectionReason)
{
  struct Case
  {
    sensor_msgs::JointState message;
    Rejection rejection;
    const char* message_part;
  };
  std::vector<std::string> with_unknown = JOINTS;
  with_unknown[2] = "gripper_joint";
  std::vector<std::string> with_duplicate = JOINTS;
  with_duplicate[4] = JOINTS[1];
  const std::vector<std::string> five(JOINTS.begin(), JOINTS.begin() + 5);
  std::vector<std::string> seven = JOINTS;
  seven.push_back("extra_joint");
  const Case cases[] = {
    { jointState(with_unknown, { 0, 0, 0, 0, 0, 0 }), Rejection::UNKNOWN_JOINT, "gripper_joint" },
    { jointState(with_duplicate, { 0, 0, 0, 0, 0, 0 }), Rejection::DUPLICATE_JOINT, "shoulder_lift_joint" },
    { jointState(five, { 0, 0, 0, 0, 0 }), Rejection::MISSING_JOINT, "wrist_3_joint" },
    { jointState(seven, { 0, 0, 0, 0, 0, 0, 0 }), Rejection::UNKNOWN_JOINT, "extra_joint" },
    { jointState({}, {}), Rejection::MISSING_JOINT, "shoulder_pan_joint" },
    { jointState(JOINTS, { 0, 0, 0, 0, 0 }), Rejection::LENGTH_MISMATCH, "6 names but 5 positions" },
    { jointState(JOINTS, { 0, 0, 0, 0, 0, 0 }, { 1 }), Rejection::LENGTH_MISMATCH, "1 velocities" },
    { jointState(JOINTS, {}, { 0, 0, 0, 0, 0, 0, 0 }), Rejection::LENGTH_MISMATCH, "7 velocities" },
    { jointState(JOINTS, {}), Rejection::NO_VALUES, "neither positions nor velocities" },
    { jointState(JOINTS, { 0, 0, 0, NaN, 0, 0 }), Rejection::NON_FINITE, "joint 3" },
    { jointState(JOINTS, {}, { 0, std::numeric_limits<double>::infinity(), 0, 0, 0, 0 }), Rejection::NON_FINITE,
      "velocity of joint 1" },
    { jointState(JOINTS, { 0, 0, 0, 0, 0, 2147.4837 }), Rejection::OUT_OF_RANGE, "joint 5" },
  };
  for (const Case& c : cases)
  {
    ControlMode mode = ControlMode::FREEDRIVE;
    Vector6d values{ 7, 7, 7, 7, 7, 7 };
    const MappingResult result = mapJointState(c.message, JOINTS, mode, values);
    EXPECT_EQ(result.rejection, c.rejection) << c.message_part << ": " << result.message;
    EXPECT_NE(result.message.find(c.message_part), std::string::npos) << result.message;
    EXPECT_EQ(mode, ControlMode::FREEDRIVE) << "a refused message leaves the outputs alone";
    EXPECT_EQ(values, (Vector6d{ 7, 7, 7, 7, 7, 7 }));
  }
}

TEST(Twist, InTheBaseFrameIsPassedThrough)
{
  geometry_msgs::Twist twist;
  twist.linear.x = 0.1;
  twist.linear.y = -0.2;
  twist.linear.z = 0.3;
  twist.angular.x = -0.4;
  twist.angular.y = 0.5;
  twist.angular.z = -0.6;
  Vector6d values{};
  ASSERT_TRUE(mapTwist(twist, Eigen::Matrix3d::Identity(), values).ok());
  EXPECT_EQ(values, (Vector6d{ 0.1, -0.2, 0.3, -0.4, 0.5, -0.6 }));
}

TEST(Twist, InARotatedFrameIsRotatedIntoTheBase)
{
  // The tool frame is the base frame turned by +90 degrees about z: its x axis points along base y.
  const Eigen::Matrix3d base_from_tool = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  geometry_msgs::Twist twist;
  twist.linear.x = 1.0;
  twist.linear.z = 0.5;
  twist.angular.y = 2.0;
  Vector6d values{};
  ASSERT_TRUE(mapTwist(twist, base_from_tool, values).ok());
  expectNear(values, { 0.0, 1.0, 0.5, -2.0, 0.0, 0.0 });

  // Turned by 180 degrees about x: y and z flip.
  const Eigen::Matrix3d flipped = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  ASSERT_TRUE(mapTwist(twist, flipped, values).ok());
  expectNear(values, { 1.0, 0.0, -0.5, 0.0, -2.0, 0.0 });
}

TEST(Twist, RefusesNonFiniteAndOutOfRangeComponents)
{
  geometry_msgs::Twist twist;
  twist.angular.z = NaN;
  Vector6d values{ 1, 1, 1, 1, 1, 1 };
  EXPECT_EQ(mapTwist(twist, Eigen::Matrix3d::Identity(), values).rejection, Rejection::NON_FINITE);
  twist.angular.z = 0;
  twist.linear.y = 1e9;
  EXPECT_EQ(mapTwist(twist, Eigen::Matrix3d::Identity(), values).rejection, Rejection::OUT_OF_RANGE);
  EXPECT_EQ(values, (Vector6d{ 1, 1, 1, 1, 1, 1 }));
}

geometry_msgs::Pose pose(double x, double y, double z, const Eigen::Quaterniond& q)
{
  geometry_msgs::Pose pose;
  pose.position.x = x;
  pose.position.y = y;
  pose.position.z = z;
  pose.orientation.w = q.w();
  pose.orientation.x = q.x();
  pose.orientation.y = q.y();
  pose.orientation.z = q.z();
  return pose;
}

TEST(Pose, IdentityOrientationIsAZeroRotationVector)
{
  Vector6d values{};
  ASSERT_TRUE(
      mapPose(pose(0.4, -0.1, 0.3, Eigen::Quaterniond::Identity()), Eigen::Isometry3d::Identity(), values).ok());
  EXPECT_EQ(values, (Vector6d{ 0.4, -0.1, 0.3, 0.0, 0.0, 0.0 }));
}

TEST(Pose, RotationVectorIsAxisTimesAngle)
{
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, -2).normalized();
  Vector6d values{};
  ASSERT_TRUE(
      mapPose(pose(0, 0, 0, Eigen::Quaterniond(Eigen::AngleAxisd(0.7, axis))), Eigen::Isometry3d::Identity(), values)
          .ok());
  expectNear(values, { 0, 0, 0, 0.7 * axis.x(), 0.7 * axis.y(), 0.7 * axis.z() });
}

TEST(Pose, HalfTurnGivesAnAngleOfPi)
{
  Vector6d values{};
  // Pointing the tool down: 180 degrees about x, the usual UR home orientation [pi, 0, 0].
  ASSERT_TRUE(mapPose(pose(0.1, 0.2, 0.3, Eigen::Quaterniond(0, 1, 0, 0)), Eigen::Isometry3d::Identity(), values).ok());
  expectNear(values, { 0.1, 0.2, 0.3, M_PI, 0.0, 0.0 });
  // The same rotation written with the opposite quaternion sign gives the same vector's length.
  ASSERT_TRUE(mapPose(pose(0, 0, 0, Eigen::Quaterniond(0, -1, 0, 0)), Eigen::Isometry3d::Identity(), values).ok());
  EXPECT_NEAR(std::hypot(values[3], values[4], values[5]), M_PI, 1e-12);
}

TEST(Pose, IsTransformedIntoTheBaseFrame)
{
  // The pose's frame sits 1 m above the base, turned by 90 degrees about z.
  Eigen::Isometry3d base_from_frame = Eigen::Isometry3d::Identity();
  base_from_frame.translate(Eigen::Vector3d(0, 0, 1));
  base_from_frame.rotate(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()));
  Vector6d values{};
  ASSERT_TRUE(mapPose(pose(0.5, 0, 0, Eigen::Quaterniond::Identity()), base_from_frame, values).ok());
  expectNear(values, { 0.0, 0.5, 1.0, 0.0, 0.0, M_PI / 2 });
}

TEST(Pose, RefusesBadOrientationsAndNonFiniteValues)
{
  Vector6d values{ 3, 3, 3, 3, 3, 3 };
  EXPECT_EQ(mapPose(pose(0, 0, 0, Eigen::Quaterniond(0, 0, 0, 0)), Eigen::Isometry3d::Identity(), values).rejection,
            Rejection::BAD_QUATERNION);
  EXPECT_EQ(mapPose(pose(0, 0, 0, Eigen::Quaterniond(1.1, 0, 0, 0)), Eigen::Isometry3d::Identity(), values).rejection,
            Rejection::BAD_QUATERNION);
  EXPECT_EQ(mapPose(pose(NaN, 0, 0, Eigen::Quaterniond::Identity()), Eigen::Isometry3d::Identity(), values).rejection,
            Rejection::NON_FINITE);
  EXPECT_EQ(mapPose(pose(5000, 0, 0, Eigen::Quaterniond::Identity()), Eigen::Isometry3d::Identity(), values).rejection,
            Rejection::OUT_OF_RANGE);
  EXPECT_EQ(values, (Vector6d{ 3, 3, 3, 3, 3, 3 }));
  EXPECT_TRUE(mapPose(pose(0, 0, 0, Eigen::Quaterniond(1.005, 0, 0, 0)), Eigen::Isometry3d::Identity(), values).ok())
      << "a slightly denormalized quaternion is normalized";
}

trajectory_msgs::JointTrajectory trajectory(const std::vector<std::string>& names, std::size_t points, bool velocities,
                                            bool accelerations)
{
  trajectory_msgs::JointTrajectory message;
  message.joint_names = names;
  for (std::size_t k = 0; k < points; ++k)
  {
    trajectory_msgs::JointTrajectoryPoint point;
    for (std::size_t j = 0; j < names.size(); ++j)
    {
      point.positions.push_back(0.1 * static_cast<double>(k + 1) + static_cast<double>(j));
      if (velocities)
      {
        point.velocities.push_back(0.01 * static_cast<double>(j + 1));
      }
      if (accelerations)
      {
        point.accelerations.push_back(-0.001 * static_cast<double>(j + 1));
      }
    }
    point.time_from_start = ros::Duration(0.5 * static_cast<double>(k + 1));
    message.points.push_back(point);
  }
  return message;
}

TEST(Trajectory, PositionsOnlyBecomeJointPoints)
{
  std::vector<core::TrajectoryPoint> points;
  const MappingResult result = mapJointTrajectory(trajectory(JOINTS, 3, false, false), JOINTS, 100, points);
  ASSERT_TRUE(result.ok()) << result.message;
  ASSERT_EQ(points.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k)
  {
    EXPECT_EQ(points[k].type, core::TrajectoryPointType::JOINT);
    EXPECT_DOUBLE_EQ(points[k].duration, 0.5) << "each point's duration is the time since the previous one";
    EXPECT_DOUBLE_EQ(points[k].positions[2], 0.1 * static_cast<double>(k + 1) + 2.0);
  }
}

TEST(Trajectory, VelocitiesGiveCubicAndAccelerationsQuinticSplines)
{
  std::vector<core::TrajectoryPoint> points;
  ASSERT_TRUE(mapJointTrajectory(trajectory(JOINTS, 2, true, false), JOINTS, 100, points).ok());
  EXPECT_EQ(points[0].type, core::TrajectoryPointType::SPLINE);
  EXPECT_EQ(points[0].spline_type, core::SplineType::CUBIC);
  EXPECT_DOUBLE_EQ(points[1].velocities[5], 0.06);
  EXPECT_EQ(points[1].accelerations, Vector6d{});

  ASSERT_TRUE(mapJointTrajectory(trajectory(JOINTS, 2, true, true), JOINTS, 100, points).ok());
  EXPECT_EQ(points[1].spline_type, core::SplineType::QUINTIC);
  EXPECT_DOUBLE_EQ(points[1].accelerations[0], -0.001);
}

TEST(Trajectory, ReordersJointsByName)
{
  const std::vector<std::string> reversed(JOINTS.rbegin(), JOINTS.rend());
  std::vector<core::TrajectoryPoint> points;
  ASSERT_TRUE(mapJointTrajectory(trajectory(reversed, 1, true, false), JOINTS, 100, points).ok());
  // In the message, column j holds joint 5 - j with position 0.1 + j and velocity 0.01 * (j + 1).
  EXPECT_DOUBLE_EQ(points[0].positions[0], 5.1);
  EXPECT_DOUBLE_EQ(points[0].positions[5], 0.1);
  EXPECT_DOUBLE_EQ(points[0].velocities[0], 0.06);
}

TEST(Trajectory, EveryRejectionReason)
{
  std::vector<core::TrajectoryPoint> points{ core::TrajectoryPoint::joint({}, 9.0) };
  auto expectRejection = [&](const trajectory_msgs::JointTrajectory& message, Rejection rejection,
                             const char* message_part, std::size_t max_points = 100) {
    const MappingResult result = mapJointTrajectory(message, JOINTS, max_points, points);
    EXPECT_EQ(result.rejection, rejection) << message_part << ": " << result.message;
    EXPECT_NE(result.message.find(message_part), std::string::npos) << result.message;
    ASSERT_EQ(points.size(), 1u) << "a refused trajectory leaves the output alone";
  };
  expectRejection(trajectory(JOINTS, 0, false, false), Rejection::EMPTY_TRAJECTORY, "no points");
  expectRejection(trajectory(JOINTS, 5, false, false), Rejection::TOO_MANY_POINTS, "at most 4", 4);
  std::vector<std::string> wrong = JOINTS;
  wrong[0] = "other_joint";
  expectRejection(trajectory(wrong, 2, false, false), Rejection::UNKNOWN_JOINT, "other_joint");

  auto message = trajectory(JOINTS, 3, false, false);
  message.points[2].time_from_start = message.points[1].time_from_start;
  expectRejection(message, Rejection::BAD_TIMING, "strictly increasing");
  message = trajectory(JOINTS, 3, false, false);
  message.points[1].time_from_start = ros::Duration(0.1);
  expectRejection(message, Rejection::BAD_TIMING, "point 1");
  message = trajectory(JOINTS, 1, false, false);
  message.points[0].time_from_start = ros::Duration(-1.0);
  expectRejection(message, Rejection::BAD_TIMING, "point 0");
  message = trajectory(JOINTS, 2, false, false);
  message.points[1].time_from_start = ros::Duration(3000.0);
  expectRejection(message, Rejection::BAD_TIMING, "duration");

  message = trajectory(JOINTS, 2, false, false);
  message.points[1].positions.pop_back();
  expectRejection(message, Rejection::LENGTH_MISMATCH, "point 1 has 5 positions");
  message = trajectory(JOINTS, 2, true, false);
  message.points[1].velocities.clear();
  expectRejection(message, Rejection::INCONSISTENT_DERIVATIVES, "point 1");
  message = trajectory(JOINTS, 2, true, false);
  message.points[0].velocities.push_back(1.0);
  expectRejection(message, Rejection::LENGTH_MISMATCH, "point 0");
  message = trajectory(JOINTS, 1, false, false);
  message.points[0].accelerations = { 0, 0, 0, 0, 0, 0 };
  expectRejection(message, Rejection::INCONSISTENT_DERIVATIVES, "accelerations without velocities");
  message = trajectory(JOINTS, 2, true, true);
  message.points[1].accelerations[3] = NaN;
  expectRejection(message, Rejection::NON_FINITE, "point 1: acceleration of joint 3");
  message = trajectory(JOINTS, 2, false, false);
  message.points[0].positions[1] = 1e6;
  expectRejection(message, Rejection::OUT_OF_RANGE, "point 0: position of joint 1");
}

TEST(Trajectory, AFirstPointAtTimeZeroIsAllowed)
{
  auto message = trajectory(JOINTS, 2, false, false);
  message.points[0].time_from_start = ros::Duration(0.0);
  std::vector<core::TrajectoryPoint> points;
  ASSERT_TRUE(mapJointTrajectory(message, JOINTS, 100, points).ok());
  EXPECT_DOUBLE_EQ(points[0].duration, 0.0);
  EXPECT_DOUBLE_EQ(points[1].duration, 1.0);
}

TEST(Rejections, EveryReasonHasAName)
{
  for (std::size_t i = 0; i < REJECTION_COUNT; ++i)
  {
    EXPECT_STRNE(toString(static_cast<Rejection>(i)), "invalid") << i;
  }
}

}  // namespace
}  // namespace mapping
}  // namespace ur_reverse_interface
