// How fast the robot program's spline segments move the joints, and the trajectories refused for it.
#include <gtest/gtest.h>

#include <optional>
#include <vector>

#include "ur_reverse_interface/core/protocol/spline_speed.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
Vector6d joints(double first, double last = 0.0)
{
  return Vector6d{ first, 0.0, 0.0, 0.0, 0.0, last };
}

TEST(SplineSpeed, ASegmentFromRestToRestPeaksInItsMiddle)
{
  // q(t) = d (3 (t/T)^2 - 2 (t/T)^3) peaks at 1.5 d / T; the quintic d (10 s^3 - 15 s^4 + 6 s^5) at 1.875 d / T.
  const SplineState rest{ joints(0.0), Vector6d{}, Vector6d{} };
  const PeakJointSpeed cubic = peakSplineJointSpeed(rest, TrajectoryPoint::cubicSpline(joints(0.0, 0.3), {}, 0.5));
  EXPECT_NEAR(cubic.speed, 1.5 * 0.3 / 0.5, 1e-9);
  EXPECT_EQ(cubic.joint, 5u);
  const PeakJointSpeed quintic = peakSplineJointSpeed(rest, TrajectoryPoint::quinticSpline(joints(-0.2), {}, {}, 0.4));
  EXPECT_NEAR(quintic.speed, 1.875 * 0.2 / 0.4, 1e-9);
  EXPECT_EQ(quintic.joint, 0u);
}

TEST(SplineSpeed, TheStartAndEndVelocitiesCount)
{
  // A segment that keeps 1 rad/s from start to end moves at 1 rad/s throughout.
  const SplineState moving{ joints(0.0), joints(1.0), Vector6d{} };
  EXPECT_NEAR(peakSplineJointSpeed(moving, TrajectoryPoint::cubicSpline(joints(0.5), joints(1.0), 0.5)).speed, 1.0,
              1e-9);
  // Starting at 2 rad/s to end at rest after 0.1 rad: the start is the fastest.
  const SplineState fast{ joints(0.0), joints(2.0), Vector6d{} };
  EXPECT_NEAR(peakSplineJointSpeed(fast, TrajectoryPoint::cubicSpline(joints(0.1), {}, 0.1)).speed, 2.0, 1e-9);
  EXPECT_EQ(peakSplineJointSpeed(fast, TrajectoryPoint::cubicSpline(joints(0.0), {}, 0.0)).speed, 0.0);
}

TEST(SplineSpeed, AShortSegmentToADistantPointIsRefusedWithItsPointAndJoint)
{
  const Vector6d arm = joints(0.0);
  const std::vector<TrajectoryPoint> points{ TrajectoryPoint::cubicSpline(joints(0.1), joints(0.2), 0.5),
                                             TrajectoryPoint::cubicSpline(joints(0.1, 1.0), {}, 0.2) };
  const Status status = checkSplineSpeeds(points, arm, 3.14159);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.reason().find("point 1:"), std::string::npos) << status.reason();
  EXPECT_NE(status.reason().find("joint 5 at 7.5 rad/s"), std::string::npos) << status.reason();
  EXPECT_NE(status.reason().find("max_joint_speed 3.142"), std::string::npos) << status.reason();
  // The same at a quarter of the speed is within the limit.
  std::vector<TrajectoryPoint> slower = points;
  slower[1].duration = 0.8;
  EXPECT_TRUE(checkSplineSpeeds(slower, arm, 3.14159).ok());
}

TEST(SplineSpeed, TheFirstSegmentStartsAtTheArmOnlyWhenItsStateIsKnown)
{
  const std::vector<TrajectoryPoint> far{ TrajectoryPoint::cubicSpline(joints(2.0), {}, 0.1) };
  EXPECT_FALSE(checkSplineSpeeds(far, joints(0.0), 3.14159).ok());
  EXPECT_TRUE(checkSplineSpeeds(far, joints(1.99), 3.14159).ok());
  EXPECT_TRUE(checkSplineSpeeds(far, std::nullopt, 3.14159).ok()) << "left to the robot program";
}

TEST(SplineSpeed, AfterAMovejTheSegmentStartsThereAtRestAndAfterAMovelItIsLeftToTheRobot)
{
  const std::vector<TrajectoryPoint> after_movej{ TrajectoryPoint::joint(joints(1.0), 2.0),
                                                  TrajectoryPoint::cubicSpline(joints(1.2), {}, 0.05) };
  const Status status = checkSplineSpeeds(after_movej, joints(0.0), 3.14159);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.reason().find("point 1:"), std::string::npos) << status.reason();
  // From the movej point 0.05 rad in 0.05 s is within the limit; from the arm it would not be.
  const std::vector<TrajectoryPoint> near_the_movej{ TrajectoryPoint::joint(joints(1.0), 2.0),
                                                     TrajectoryPoint::cubicSpline(joints(1.05), {}, 0.05) };
  EXPECT_TRUE(checkSplineSpeeds(near_the_movej, joints(0.0), 3.14159).ok());
  const std::vector<TrajectoryPoint> after_movel{ TrajectoryPoint::cartesian(Vector6d{ 0.4, 0.1, 0.3, 0, 3.14, 0 },
                                                                             2.0),
                                                  TrajectoryPoint::cubicSpline(joints(1.2), {}, 0.05) };
  EXPECT_TRUE(checkSplineSpeeds(after_movel, joints(0.0), 3.14159).ok());
}

TEST(SplineSpeed, TheLastPointEndsAtRestWhateverItsVelocity)
{
  // The robot program ends at rest at the last point: its 5 rad/s are not part of the segment.
  const std::vector<TrajectoryPoint> points{ TrajectoryPoint::cubicSpline(joints(0.5), joints(5.0), 0.5) };
  EXPECT_TRUE(checkSplineSpeeds(points, joints(0.0), 3.14159).ok());
  // Not last, they are.
  const std::vector<TrajectoryPoint> two{ points[0], TrajectoryPoint::cubicSpline(joints(1.0), {}, 1.0) };
  EXPECT_FALSE(checkSplineSpeeds(two, joints(0.0), 3.14159).ok());
}

}  // namespace
}  // namespace core
}  // namespace ur_reverse_interface
