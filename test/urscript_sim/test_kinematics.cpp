// Unit tests of the UR kinematics and URScript pose arithmetic of the URScript controller simulator.

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <random>
#include <vector>

#include "ur_reverse_interface/urscript_sim/arm.h"
#include "ur_reverse_interface/urscript_sim/kinematics.h"

namespace ur_reverse_interface
{
namespace urscript_sim
{
namespace
{
constexpr double PI = 3.14159265358979323846;

/// Rotation matrix product a * b (row-major 3x3).
RotationMatrix multiply(const RotationMatrix& a, const RotationMatrix& b)
{
  RotationMatrix out{};
  for (int i = 0; i < 3; ++i)
  {
    for (int j = 0; j < 3; ++j)
    {
      for (int k = 0; k < 3; ++k)
      {
        out[i * 3 + j] += a[i * 3 + k] * b[k * 3 + j];
      }
    }
  }
  return out;
}

RotationMatrix transpose(const RotationMatrix& a)
{
  return { a[0], a[3], a[6], a[1], a[4], a[7], a[2], a[5], a[8] };
}

RotationMatrix rotationOf(const PoseVector& p)
{
  return rotationVectorToMatrix(p[3], p[4], p[5]);
}

double norm3(const std::array<double, 3>& v)
{
  return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

/// Angle (rad) of the rotation between the orientations of two poses.
double rotationError(const PoseVector& a, const PoseVector& b)
{
  return norm3(matrixToRotationVector(multiply(transpose(rotationOf(a)), rotationOf(b))));
}

double positionError(const PoseVector& a, const PoseVector& b)
{
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

void expectPoseNear(const PoseVector& expected, const PoseVector& actual, double tolerance)
{
  for (std::size_t i = 0; i < 6; ++i)
  {
    EXPECT_NEAR(expected[i], actual[i], tolerance) << "component " << i;
  }
}

void expectSamePose(const PoseVector& expected, const PoseVector& actual, double tolerance)
{
  EXPECT_LE(positionError(expected, actual), tolerance);
  EXPECT_LE(rotationError(expected, actual), tolerance);
}

void expectJointsNear(const JointVector& expected, const JointVector& actual, double tolerance)
{
  for (std::size_t j = 0; j < 6; ++j)
  {
    EXPECT_NEAR(expected[j], actual[j], tolerance) << "joint " << j;
  }
}

bool allFinite(const JointVector& q)
{
  for (const double v : q)
  {
    if (!std::isfinite(v))
    {
      return false;
    }
  }
  return true;
}

/// Distance of the wrist centre (origin of DH frame 5) from the base axis, minus d4: zero at the shoulder
/// singularity, where the two base-joint solutions meet.
double shoulderMargin(const ArmModel& arm, const JointVector& q)
{
  const PoseVector flange = forwardKinematics(arm, q);
  const RotationMatrix r = rotationOf(flange);
  const double x = flange[0] - arm.d[5] * r[2];
  const double y = flange[1] - arm.d[5] * r[5];
  return std::hypot(x, y) - std::abs(arm.d[3]);
}

TEST(ArmModel, Ur5eHasThePublishedFacts)
{
  const ArmModel arm = ArmModel::ur5e();
  EXPECT_EQ("UR5e", arm.name);
  const JointVector d{ 0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996 };
  const JointVector a{ 0.0, -0.425, -0.3922, 0.0, 0.0, 0.0 };
  const JointVector alpha{ PI / 2, 0.0, 0.0, PI / 2, -PI / 2, 0.0 };
  for (std::size_t j = 0; j < 6; ++j)
  {
    EXPECT_DOUBLE_EQ(d[j], arm.d[j]);
    EXPECT_DOUBLE_EQ(a[j], arm.a[j]);
    EXPECT_DOUBLE_EQ(alpha[j], arm.alpha[j]);
    EXPECT_DOUBLE_EQ(PI, arm.max_joint_speed[j]);  // 180 deg/s
    EXPECT_GT(arm.max_joint_acceleration[j], 0.0);
    EXPECT_DOUBLE_EQ(-2 * PI, arm.lower_position_limit[j]);  // -360 deg
    EXPECT_DOUBLE_EQ(2 * PI, arm.upper_position_limit[j]);   // +360 deg
  }
}

// At q = 0 every DH joint angle is zero, so the chain is Tz(d1) Rx(pi/2) Tx(a2) Tx(a3) Tz(d4) Rx(pi/2) Tz(d5)
// Rx(-pi/2) Tz(d6). After Rx(pi/2) frame 1 has z1 = -y0 and y1 = z0; a2 and a3 run along x0; d4 runs along
// z1 = -y0; after the second Rx(pi/2) z4 = -z0, so d5 runs down; after Rx(-pi/2) z5 = -y0 again, so d6 runs
// along -y0. Hence x = a2 + a3 = -0.8172, y = -(d4 + d6) = -0.2329, z = d1 - d5 = 0.0628, and the orientation is
// Rx(pi/2) Rx(pi/2) Rx(-pi/2) = Rx(pi/2), i.e. the rotation vector (pi/2, 0, 0).
TEST(ForwardKinematics, Ur5eAtZero)
{
  const PoseVector pose = forwardKinematics(ArmModel::ur5e(), JointVector{});
  expectPoseNear({ -0.8172, -0.2329, 0.0628, PI / 2, 0.0, 0.0 }, pose, 1e-12);
}

// Shoulder at -pi/2: the upper and lower arm point straight up. Frame 2 has x2 = -z0 (Rz(-pi/2) about z1 = -y0
// turns x0 into -z0), so a2 and a3 (both negative) raise the wrist by 0.8172 m to z = d1 + 0.8172 = 0.9797.
// d4 runs along -y0 as at q = 0; frame 4 then has z4 = -x0, so d5 runs along -x0 (x = -0.0997); frame 5 has
// z5 = -y0, so d6 runs along -y0 (y = -0.2329). The flange axes are x6 = -z0, y6 = x0, z6 = -y0:
// R = [[0, 1, 0], [0, 0, -1], [-1, 0, 0]], trace 0 so the angle is 2*pi/3, about (1, 1, -1)/sqrt(3).
TEST(ForwardKinematics, Ur5eShoulderUp)
{
  const PoseVector pose = forwardKinematics(ArmModel::ur5e(), JointVector{ 0.0, -PI / 2, 0.0, 0.0, 0.0, 0.0 });
  const double r = 2 * PI / 3 / std::sqrt(3.0);
  expectPoseNear({ -0.0997, -0.2329, 0.9797, r, r, -r }, pose, 1e-12);
  const RotationMatrix expected{ 0, 1, 0, 0, 0, -1, -1, 0, 0 };
  const RotationMatrix actual = rotationOf(pose);
  for (std::size_t i = 0; i < 9; ++i)
  {
    EXPECT_NEAR(expected[i], actual[i], 1e-12) << "element " << i;
  }
}

// Turning the base by pi/2 turns the zero pose about z0: (x, y) = (-0.8172, -0.2329) becomes (0.2329, -0.8172),
// and the orientation Rz(pi/2) Rx(pi/2) = [[0, 0, 1], [1, 0, 0], [0, 1, 0]], angle 2*pi/3 about (1, 1, 1)/sqrt(3).
TEST(ForwardKinematics, Ur5eBaseTurned)
{
  const PoseVector pose = forwardKinematics(ArmModel::ur5e(), JointVector{ PI / 2, 0.0, 0.0, 0.0, 0.0, 0.0 });
  const double r = 2 * PI / 3 / std::sqrt(3.0);
  expectPoseNear({ 0.2329, -0.8172, 0.0628, r, r, r }, pose, 1e-12);
}

// A TCP 0.1 m along the flange z axis (z6 = -y0 at q = 0) moves the TCP by -0.1 m in y; the orientation is the
// flange's. A TCP turned by pi/2 about the flange z axis gives Rx(pi/2) Rz(pi/2) = [[0,-1,0],[0,0,-1],[1,0,0]].
TEST(ForwardKinematics, TcpOffset)
{
  const ArmModel arm = ArmModel::ur5e();
  expectPoseNear({ -0.8172, -0.3329, 0.0628, PI / 2, 0.0, 0.0 },
                 forwardKinematics(arm, JointVector{}, PoseVector{ 0, 0, 0.1, 0, 0, 0 }), 1e-12);
  const PoseVector turned = forwardKinematics(arm, JointVector{}, PoseVector{ 0, 0, 0, 0, 0, PI / 2 });
  const double r = 2 * PI / 3 / std::sqrt(3.0);
  expectPoseNear({ -0.8172, -0.2329, 0.0628, r, -r, r }, turned, 1e-12);
}

TEST(InverseKinematics, RoundTripOnRandomConfigurations)
{
  const ArmModel arm = ArmModel::ur5e();
  std::mt19937 generator(20240611);
  std::uniform_real_distribution<double> joint(-2 * PI, 2 * PI);
  std::uniform_real_distribution<double> offset(-0.1, 0.1);
  int tested = 0;
  int attempts = 0;
  while (tested < 200)
  {
    ASSERT_LT(++attempts, 2000);
    JointVector q;
    for (double& value : q)
    {
      value = joint(generator);
    }
    // Stay away from the wrist, elbow and shoulder singularities, where the solution is not unique or not accurate.
    if (std::abs(std::sin(q[4])) < 0.1 || std::abs(std::sin(q[2])) < 0.1 || shoulderMargin(arm, q) < 0.02)
    {
      continue;
    }
    ++tested;
    // Every other configuration with a TCP offset.
    PoseVector tcp{};
    if (tested % 2 == 0)
    {
      tcp = { offset(generator), offset(generator), 0.1 + offset(generator), 0.3, -0.2, 0.5 };
    }
    const PoseVector target = forwardKinematics(arm, q, tcp);
    JointVector solution{};
    ASSERT_TRUE(inverseKinematics(arm, target, q, solution, tcp)) << "configuration " << tested;
    const PoseVector reached = forwardKinematics(arm, solution, tcp);
    EXPECT_LE(positionError(target, reached), 1e-9) << "configuration " << tested;
    EXPECT_LE(rotationError(target, reached), 1e-9) << "configuration " << tested;
    expectJointsNear(q, solution, 1e-6);

    // Up to 8 solutions (fewer where a branch of the base or wrist joint puts the wrist out of the arm's reach);
    // each one reaches the target, and one of them is q.
    const std::vector<JointVector> all = inverseKinematicsSolutions(arm, target, tcp);
    EXPECT_GE(all.size(), 1u);
    EXPECT_LE(all.size(), 8u);
    bool q_found = false;
    for (const JointVector& other : all)
    {
      expectSamePose(target, forwardKinematics(arm, other, tcp), 1e-9);
      bool same = true;
      for (std::size_t j = 0; j < 6; ++j)
      {
        same = same && std::abs(std::remainder(other[j] - q[j], 2 * PI)) < 1e-6;
      }
      q_found = q_found || same;
    }
    EXPECT_TRUE(q_found) << "configuration " << tested;
  }
}

TEST(InverseKinematics, AllSolutionsReachTheTargetAndDiffer)
{
  const ArmModel arm = ArmModel::ur5e();
  const JointVector q{ 0.3, -1.2, 1.4, -1.0, 1.2, 0.5 };
  const PoseVector target = forwardKinematics(arm, q);
  const std::vector<JointVector> solutions = inverseKinematicsSolutions(arm, target);
  ASSERT_EQ(8u, solutions.size());
  for (std::size_t i = 0; i < solutions.size(); ++i)
  {
    expectSamePose(target, forwardKinematics(arm, solutions[i]), 1e-9);
    for (const double value : solutions[i])
    {
      EXPECT_GT(value, -PI - 1e-12);
      EXPECT_LE(value, PI + 1e-12);
    }
    for (std::size_t k = 0; k < i; ++k)
    {
      double difference = 0.0;
      for (std::size_t j = 0; j < 6; ++j)
      {
        difference = std::max(difference, std::abs(std::remainder(solutions[i][j] - solutions[k][j], 2 * PI)));
      }
      EXPECT_GT(difference, 1e-3) << "solutions " << k << " and " << i;
    }
  }
}

TEST(InverseKinematics, PicksTheBranchNearestQnear)
{
  const ArmModel arm = ArmModel::ur5e();
  const JointVector q{ 0.3, -1.2, 1.4, -1.0, 1.2, 0.5 };
  const PoseVector target = forwardKinematics(arm, q);
  JointVector solution{};
  ASSERT_TRUE(inverseKinematics(arm, target, q, solution));
  expectJointsNear(q, solution, 1e-9);

  // Near the elbow-down branch (q3 < 0) the result is that branch, not q.
  int other_branches = 0;
  for (const JointVector& branch : inverseKinematicsSolutions(arm, target))
  {
    if (std::abs(std::remainder(branch[2] - q[2], 2 * PI)) < 1e-6 &&
        std::abs(std::remainder(branch[0] - q[0], 2 * PI)) < 1e-6 &&
        std::abs(std::remainder(branch[4] - q[4], 2 * PI)) < 1e-6)
    {
      continue;  // q itself
    }
    ++other_branches;
    JointVector qnear = branch;
    for (double& value : qnear)
    {
      value += 0.05;
    }
    ASSERT_TRUE(inverseKinematics(arm, target, qnear, solution));
    expectJointsNear(branch, solution, 1e-9);
    expectSamePose(target, forwardKinematics(arm, solution), 1e-9);
  }
  EXPECT_EQ(7, other_branches);
}

TEST(InverseKinematics, WrapsByTwoPiTowardQnearWithinLimits)
{
  ArmModel arm = ArmModel::ur5e();
  const JointVector q{ 0.3, -1.2, 1.4, -1.0, 1.2, 0.5 };
  const PoseVector target = forwardKinematics(arm, q);

  // Every joint one turn away from q, all inside the +-2 pi limits: that copy of q is exactly qnear.
  const JointVector turned{ q[0] - 2 * PI, q[1] + 2 * PI, q[2] - 2 * PI, q[3] + 2 * PI, q[4] - 2 * PI, q[5] - 2 * PI };
  JointVector solution{};
  ASSERT_TRUE(inverseKinematics(arm, target, turned, solution));
  expectJointsNear(turned, solution, 1e-9);

  // Keep only q's branch (tight limits on joints 2 to 6) to look at the base joint alone.
  for (std::size_t j = 1; j < 6; ++j)
  {
    arm.lower_position_limit[j] = q[j] - 0.3;
    arm.upper_position_limit[j] = q[j] + 0.3;
  }
  // qnear -5.0: 0.3 - 2 pi = -5.98 is nearer than 0.3.
  ASSERT_TRUE(inverseKinematics(arm, target, JointVector{ -5.0, q[1], q[2], q[3], q[4], q[5] }, solution));
  expectJointsNear({ q[0] - 2 * PI, q[1], q[2], q[3], q[4], q[5] }, solution, 1e-9);
  // qnear 6.5: 0.3 + 2 pi = 6.58 would be nearest but is beyond the 2 pi limit, so 0.3.
  ASSERT_TRUE(inverseKinematics(arm, target, JointVector{ 6.5, q[1], q[2], q[3], q[4], q[5] }, solution));
  expectJointsNear(q, solution, 1e-9);
  // Limits [-7, 7]: now 6.58 is allowed.
  arm.lower_position_limit[0] = -7.0;
  arm.upper_position_limit[0] = 7.0;
  ASSERT_TRUE(inverseKinematics(arm, target, JointVector{ 6.5, q[1], q[2], q[3], q[4], q[5] }, solution));
  expectJointsNear({ q[0] + 2 * PI, q[1], q[2], q[3], q[4], q[5] }, solution, 1e-9);
}

TEST(InverseKinematics, NoSolutionInsideTheLimitsGivesFalse)
{
  ArmModel arm = ArmModel::ur5e();
  const JointVector q{ 0.3, -1.2, 1.4, -1.0, 1.2, 0.5 };
  const PoseVector target = forwardKinematics(arm, q);
  arm.lower_position_limit[2] = 1.5;  // every solution has |q3| = 1.4
  arm.upper_position_limit[2] = 2.0;
  JointVector solution{ 9, 9, 9, 9, 9, 9 };
  EXPECT_FALSE(inverseKinematics(arm, target, q, solution));
  expectJointsNear({ 9, 9, 9, 9, 9, 9 }, solution, 0.0);  // untouched

  arm.lower_position_limit[2] = 1.3;  // now only the elbow-up branches fit
  ASSERT_TRUE(inverseKinematics(arm, target, JointVector{}, solution));
  EXPECT_NEAR(1.4, solution[2], 1e-9);
}

TEST(InverseKinematics, OutOfReachGivesFalse)
{
  const ArmModel arm = ArmModel::ur5e();
  JointVector solution{ 1, 2, 3, 4, 5, 6 };
  // 2 m away: far beyond the 0.85 m reach.
  EXPECT_FALSE(inverseKinematics(arm, PoseVector{ 2.0, 0.0, 0.3, 0.0, PI, 0.0 }, JointVector{}, solution));
  EXPECT_TRUE(inverseKinematicsSolutions(arm, PoseVector{ 2.0, 0.0, 0.3, 0.0, PI, 0.0 }).empty());
  // Wrist centre on the base axis (flange pointing down, 0.1 m off the axis): inside the d4 = 0.1333 m cylinder.
  EXPECT_FALSE(inverseKinematics(arm, PoseVector{ 0.0, 0.0, 0.5, PI, 0.0, 0.0 }, JointVector{}, solution));
  EXPECT_TRUE(inverseKinematicsSolutions(arm, PoseVector{ 0.0, 0.0, 0.5, PI, 0.0, 0.0 }).empty());
  // Just beyond the stretched arm: the zero pose moved 1 mm outward along x.
  EXPECT_FALSE(
      inverseKinematics(arm, PoseVector{ -0.8182, -0.2329, 0.0628, PI / 2, 0.0, 0.0 }, JointVector{}, solution));
  // Non-finite input.
  EXPECT_FALSE(inverseKinematics(arm, PoseVector{ NAN, 0.0, 0.3, 0.0, PI, 0.0 }, JointVector{}, solution));
  expectJointsNear({ 1, 2, 3, 4, 5, 6 }, solution, 0.0);  // untouched
}

TEST(InverseKinematics, SingularWristGivesFiniteSolutions)
{
  const ArmModel arm = ArmModel::ur5e();
  for (const double q5 : { 0.0, PI, 1e-12 })
  {
    const JointVector q{ 0.2, -1.0, 1.2, -0.5, q5, 0.7 };
    const PoseVector target = forwardKinematics(arm, q);
    const std::vector<JointVector> solutions = inverseKinematicsSolutions(arm, target);
    ASSERT_FALSE(solutions.empty()) << "q5 = " << q5;
    for (const JointVector& solution : solutions)
    {
      EXPECT_TRUE(allFinite(solution));
      expectSamePose(target, forwardKinematics(arm, solution), 1e-9);
    }
    // q6 is free: it is taken from qnear, and q then comes back.
    JointVector solution{};
    ASSERT_TRUE(inverseKinematics(arm, target, q, solution)) << "q5 = " << q5;
    EXPECT_TRUE(allFinite(solution));
    expectSamePose(target, forwardKinematics(arm, solution), 1e-9);
    expectJointsNear(q, solution, 1e-6);
  }
}

TEST(InverseKinematics, ZeroPoseAndShoulderSingularityGiveFiniteSolutions)
{
  const ArmModel arm = ArmModel::ur5e();
  // q = 0: wrist singular (q5 = 0) and the elbow stretched (q3 = 0) at once.
  // Shoulder up: the wrist centre is exactly d4 from the base axis, where the two base solutions meet.
  for (const JointVector& q : { JointVector{}, JointVector{ 0.0, -PI / 2, 0.0, -PI / 2, 0.8, 0.3 } })
  {
    const PoseVector target = forwardKinematics(arm, q);
    const std::vector<JointVector> solutions = inverseKinematicsSolutions(arm, target);
    ASSERT_FALSE(solutions.empty());
    for (const JointVector& solution : solutions)
    {
      EXPECT_TRUE(allFinite(solution));
      expectSamePose(target, forwardKinematics(arm, solution), 1e-7);
    }
    JointVector solution{};
    ASSERT_TRUE(inverseKinematics(arm, target, q, solution));
    expectSamePose(target, forwardKinematics(arm, solution), 1e-7);
    expectJointsNear(q, solution, 1e-6);
  }
}

// Script Manual example: pose_trans(p[.2,.5,.1,1.57,0,0], p[.2,.5,.6,1.57,0,0]) returns
// p[0.4,-0.0996,0.60048,3.14,0.0,0.0]. By hand: Rx(1.57) (0.2, 0.5, 0.6) = (0.2, 0.5 cos 1.57 - 0.6 sin 1.57,
// 0.5 sin 1.57 + 0.6 cos 1.57) = (0.2, -0.59960, 0.50048), plus (0.2, 0.5, 0.1); the rotations add up about x.
TEST(PoseFunctions, PoseTransManualExample)
{
  const PoseVector result = poseTrans({ 0.2, 0.5, 0.1, 1.57, 0, 0 }, { 0.2, 0.5, 0.6, 1.57, 0, 0 });
  const double c = std::cos(1.57), s = std::sin(1.57);
  expectPoseNear({ 0.4, 0.5 + 0.5 * c - 0.6 * s, 0.1 + 0.5 * s + 0.6 * c, 3.14, 0, 0 }, result, 1e-12);
  expectPoseNear({ 0.4, -0.0996, 0.60048, 3.14, 0.0, 0.0 }, result, 1e-5);
}

TEST(PoseFunctions, PoseTransComposesInOrder)
{
  // Rz(pi/2) then, in the rotated frame, 1 m along x: that is 1 m along base y.
  expectPoseNear({ 0.0, 1.0, 0.0, 0.0, 0.0, PI / 2 }, poseTrans({ 0, 0, 0, 0, 0, PI / 2 }, { 1, 0, 0, 0, 0, 0 }),
                 1e-12);
  // Rotations: Rz(pi/2) Rx(pi/2) = [[0, 0, 1], [1, 0, 0], [0, 1, 0]], angle 2 pi/3 about (1, 1, 1)/sqrt(3).
  const double r = 2 * PI / 3 / std::sqrt(3.0);
  expectPoseNear({ 0, 0, 0, r, r, r }, poseTrans({ 0, 0, 0, 0, 0, PI / 2 }, { 0, 0, 0, PI / 2, 0, 0 }), 1e-12);
}

// Script Manual example: pose_inv(p[.2,.5,.1,1.57,0,3.14]) returns p[0.19324,0.41794,-0.29662,1.23993,0.0,2.47985].
// The input angle |(1.57, 0, 3.14)| = 3.5106 exceeds pi; the inverse turns by 3.5106 about -(1.57, 0, 3.14)/3.5106,
// i.e. by 2 pi - 3.5106 = 2.7726 about +(1.57, 0, 3.14)/3.5106: (1.23993, 0, 2.47985).
TEST(PoseFunctions, PoseInvManualExample)
{
  expectPoseNear({ 0.19324, 0.41794, -0.29662, 1.23993, 0.0, 2.47985 }, poseInv({ 0.2, 0.5, 0.1, 1.57, 0, 3.14 }),
                 1e-4);
  // Pure translation and pure rotation by hand.
  expectPoseNear({ -0.1, -0.2, -0.3, 0, 0, 0 }, poseInv({ 0.1, 0.2, 0.3, 0, 0, 0 }), 1e-15);
  // Rz(pi/2) at (1, 0, 0): the inverse is Rz(-pi/2) at -Rz(-pi/2) (1, 0, 0) = (0, 1, 0).
  expectPoseNear({ 0.0, 1.0, 0.0, 0, 0, -PI / 2 }, poseInv({ 1, 0, 0, 0, 0, PI / 2 }), 1e-12);
}

TEST(PoseFunctions, PoseTransWithInverseIsIdentity)
{
  for (const PoseVector& p : { PoseVector{ 0.2, 0.5, 0.1, 1.57, 0, 3.14 }, PoseVector{ -0.4, 0.1, 0.7, 0.3, -2.0, 1.1 },
                               PoseVector{ 0.1, 0.0, 0.0, PI, 0.0, 0.0 } })
  {
    expectPoseNear({}, poseTrans(p, poseInv(p)), 1e-12);
    expectPoseNear({}, poseTrans(poseInv(p), p), 1e-12);
    expectSamePose(p, poseInv(poseInv(p)), 1e-12);
  }
}

// Script Manual example: pose_add(p[.2,.5,.1,1.57,0,0], p[.2,.5,.6,1.57,0,0]) returns p[0.4,1.0,0.7,3.14,0,0].
TEST(PoseFunctions, PoseAddManualExample)
{
  expectPoseNear({ 0.4, 1.0, 0.7, 3.14, 0, 0 }, poseAdd({ 0.2, 0.5, 0.1, 1.57, 0, 0 }, { 0.2, 0.5, 0.6, 1.57, 0, 0 }),
                 1e-12);
}

// "p_3.R = p_1.R * p_2.R": with R_1 = Rz(pi/2), R_2 = Rx(pi/2), R_1 R_2 = [[0, 0, 1], [1, 0, 0], [0, 1, 0]]
// (2 pi/3 about (1, 1, 1)/sqrt(3)), whereas R_2 R_1 would be [[0, -1, 0], [0, 0, -1], [1, 0, 0]]
// (2 pi/3 about (1, -1, 1)/sqrt(3)). Positions are added without any rotation.
TEST(PoseFunctions, PoseAddMultipliesRotationsInWrittenOrder)
{
  const double r = 2 * PI / 3 / std::sqrt(3.0);
  expectPoseNear({ 1.1, 2.2, 3.3, r, r, r }, poseAdd({ 1, 2, 3, 0, 0, PI / 2 }, { 0.1, 0.2, 0.3, PI / 2, 0, 0 }),
                 1e-12);
}

// Script Manual example: pose_sub(p[.2,.5,.1,1.57,0,0], p[.2,.5,.6,1.57,0,0]) returns p[0.0,0.0,-0.5,0.0,0.0,0.0].
TEST(PoseFunctions, PoseSubManualExampleAndHandValue)
{
  expectPoseNear({ 0, 0, -0.5, 0, 0, 0 }, poseSub({ 0.2, 0.5, 0.1, 1.57, 0, 0 }, { 0.2, 0.5, 0.6, 1.57, 0, 0 }), 1e-12);
  // R_to R_from^T = Rz(pi/2) Rx(-pi/2) = [[0, 0, -1], [1, 0, 0], [0, -1, 0]]: 2 pi/3 about (-1, -1, 1)/sqrt(3).
  const double r = 2 * PI / 3 / std::sqrt(3.0);
  expectPoseNear({ 0.9, 1.8, 2.7, -r, -r, r }, poseSub({ 1, 2, 3, 0, 0, PI / 2 }, { 0.1, 0.2, 0.3, PI / 2, 0, 0 }),
                 1e-12);
}

// Universal Robots: "pose_sub is basically created so the following expression becomes true
// pose_add(pose_sub(p_1, p_2), p_2) == p_1".
TEST(PoseFunctions, PoseSubUndoesPoseAdd)
{
  const std::vector<PoseVector> poses{ { 0.2, 0.5, 0.1, 1.57, 0, 3.14 },
                                       { -0.4, 0.1, 0.7, 0.3, -2.0, 1.1 },
                                       { 0.1, 0.0, -0.2, 0.0, 0.0, 0.0 } };
  for (const PoseVector& p_1 : poses)
  {
    for (const PoseVector& p_2 : poses)
    {
      expectSamePose(p_1, poseAdd(poseSub(p_1, p_2), p_2), 1e-12);
      expectSamePose(p_1, poseSub(poseAdd(p_1, p_2), p_2), 1e-12);
    }
  }
  expectPoseNear({}, poseSub(poses[1], poses[1]), 1e-12);
}

TEST(PoseFunctions, PoseDist)
{
  EXPECT_NEAR(0.0, poseDist({ 0.1, 0.2, 0.3, 0.4, 0.5, 0.6 }, { 0.1, 0.2, 0.3, 0.4, 0.5, 0.6 }), 1e-12);
  // Pure translation (0.3, 0.4, 0): 0.5 m, as point_dist.
  EXPECT_NEAR(0.5, poseDist({ 0, 0, 0, 0.2, 0, 0 }, { 0.3, 0.4, 0, 0.2, 0, 0 }), 1e-12);
  // Pure rotation by 0.5 rad: nonzero although the points coincide.
  EXPECT_NEAR(0.5, poseDist({ 1, 1, 1, 0, 0, 0.1 }, { 1, 1, 1, 0, 0, 0.6 }), 1e-12);
  // Both: sqrt(0.5^2 + 1.2^2) = 1.3, and symmetric.
  EXPECT_NEAR(1.3, poseDist({ 0, 0, 0, 0, 0, 0 }, { 0.3, 0, 0.4, 0, 1.2, 0 }), 1e-12);
  EXPECT_NEAR(1.3, poseDist({ 0.3, 0, 0.4, 0, 1.2, 0 }, { 0, 0, 0, 0, 0, 0 }), 1e-12);
  // Equal rotations written differently: (pi, 0, 0) and (-pi, 0, 0); (0, 0, 2 pi) is the identity.
  EXPECT_NEAR(0.0, poseDist({ 0, 0, 0, PI, 0, 0 }, { 0, 0, 0, -PI, 0, 0 }), 1e-12);
  EXPECT_NEAR(0.0, poseDist({ 0, 0, 0, 0, 0, 2 * PI }, { 0, 0, 0, 0, 0, 0 }), 1e-12);
}

TEST(RotationVector, HandValues)
{
  // Rz(pi/2) = [[0, -1, 0], [1, 0, 0], [0, 0, 1]].
  const RotationMatrix rz = rotationVectorToMatrix(0, 0, PI / 2);
  const RotationMatrix expected{ 0, -1, 0, 1, 0, 0, 0, 0, 1 };
  for (std::size_t i = 0; i < 9; ++i)
  {
    EXPECT_NEAR(expected[i], rz[i], 1e-15) << "element " << i;
  }
  const RotationMatrix identity = rotationVectorToMatrix(0, 0, 0);
  const RotationMatrix eye{ 1, 0, 0, 0, 1, 0, 0, 0, 1 };
  for (std::size_t i = 0; i < 9; ++i)
  {
    EXPECT_EQ(eye[i], identity[i]);
  }
  const std::array<double, 3> zero = matrixToRotationVector(eye);
  EXPECT_EQ(0.0, norm3(zero));
}

TEST(RotationVector, RoundTrips)
{
  const double axes[][3] = { { 1, 0, 0 }, { 0, 1, 0 }, { 0, 0, 1 }, { 0.48, -0.6, 0.64 }, { -0.36, 0.48, -0.8 } };
  const double angles[] = { 1e-12,  1e-9,          1e-6, 9e-5, 1e-4,      1e-3,      0.3,      PI / 2 - 1e-9,
                            PI / 2, PI / 2 + 1e-9, 2.0,  3.0,  PI - 1e-4, PI - 1e-6, PI - 1e-9 };
  for (const auto& axis : axes)
  {
    for (const double angle : angles)
    {
      const std::array<double, 3> rv{ axis[0] * angle, axis[1] * angle, axis[2] * angle };
      const RotationMatrix r = rotationVectorToMatrix(rv[0], rv[1], rv[2]);
      // Orthonormal.
      const RotationMatrix rrt = multiply(r, transpose(r));
      for (std::size_t i = 0; i < 9; ++i)
      {
        EXPECT_NEAR(i % 4 == 0 ? 1.0 : 0.0, rrt[i], 1e-15);
      }
      const std::array<double, 3> back = matrixToRotationVector(r);
      // Relative accuracy near 0, absolute 1e-15 elsewhere; near pi the axis is found from the symmetric part.
      const double tolerance = angle < 1e-3 ? angle * 1e-9 + 1e-20 : (angle > 3.0 ? 1e-8 : 1e-14);
      for (std::size_t i = 0; i < 3; ++i)
      {
        EXPECT_NEAR(rv[i], back[i], tolerance)
            << "axis " << axis[0] << " " << axis[1] << " " << axis[2] << " angle " << angle << " component " << i;
      }
    }
  }
}

TEST(RotationVector, HalfTurnHasCanonicalSignAndLargeAnglesAreFolded)
{
  const auto check = [](const std::array<double, 3>& in, const std::array<double, 3>& expected) {
    const std::array<double, 3> out = matrixToRotationVector(rotationVectorToMatrix(in[0], in[1], in[2]));
    for (std::size_t i = 0; i < 3; ++i)
    {
      EXPECT_NEAR(expected[i], out[i], 1e-12)
          << "input " << in[0] << " " << in[1] << " " << in[2] << ", component " << i;
    }
  };
  check({ PI, 0, 0 }, { PI, 0, 0 });
  check({ -PI, 0, 0 }, { PI, 0, 0 });
  check({ 0, -PI, 0 }, { 0, PI, 0 });
  check({ 0, 0, -PI }, { 0, 0, PI });
  const double h = PI / std::sqrt(2.0);
  check({ -h, h, 0 }, { h, -h, 0 });  // first nonzero component made positive
  check({ 0, -h, h }, { 0, h, -h });
  // Angles beyond pi come back as 2 pi - angle about the opposite axis; 2 pi is the identity.
  check({ 0, 0, 4.0 }, { 0, 0, 4.0 - 2 * PI });
  check({ 0, 2 * PI, 0 }, { 0, 0, 0 });
}

/// Angular velocity w with [w]x = dR/dt R^T, by central differences of the rotation.
std::array<double, 3> angularDifference(const PoseVector& minus, const PoseVector& plus, double step)
{
  const std::array<double, 3> rv = matrixToRotationVector(multiply(rotationOf(plus), transpose(rotationOf(minus))));
  return { rv[0] / (2 * step), rv[1] / (2 * step), rv[2] / (2 * step) };
}

TEST(Jacobian, MatchesFiniteDifferencesOfForwardKinematics)
{
  const ArmModel arm = ArmModel::ur5e();
  const std::vector<JointVector> configurations{ { 0.3, -1.2, 1.4, -1.0, 1.2, 0.5 },
                                                 { -2.0, -0.4, -1.9, 2.5, -0.7, 3.0 },
                                                 {},
                                                 { 0.0, -PI / 2, 0.0, -PI / 2, 0.0, 0.0 } };
  const std::vector<PoseVector> tcps{ {}, { 0.02, -0.03, 0.15, 0.4, 0.1, -0.2 } };
  const double step = 1e-6;
  for (const JointVector& q : configurations)
  {
    for (const PoseVector& tcp : tcps)
    {
      const std::array<double, 36> jac = jacobian(arm, q, tcp);
      for (std::size_t j = 0; j < 6; ++j)
      {
        JointVector q_minus = q, q_plus = q;
        q_minus[j] -= step;
        q_plus[j] += step;
        const PoseVector minus = forwardKinematics(arm, q_minus, tcp);
        const PoseVector plus = forwardKinematics(arm, q_plus, tcp);
        const std::array<double, 3> w = angularDifference(minus, plus, step);
        for (std::size_t i = 0; i < 3; ++i)
        {
          EXPECT_NEAR((plus[i] - minus[i]) / (2 * step), jac[i * 6 + j], 1e-8) << "row " << i << " joint " << j;
          EXPECT_NEAR(w[i], jac[(i + 3) * 6 + j], 1e-8) << "row " << i + 3 << " joint " << j;
        }
      }
    }
  }
  // Hand value at q = 0: the base joint turns about z0 through the origin; the TCP is at (-0.8172, -0.2329, 0.0628)
  // so the base column is z0 x p = (0.2329, -0.8172, 0) and (0, 0, 1).
  const std::array<double, 36> jac = jacobian(arm, JointVector{});
  const double base_column[6] = { 0.2329, -0.8172, 0.0, 0.0, 0.0, 1.0 };
  for (std::size_t i = 0; i < 6; ++i)
  {
    EXPECT_NEAR(base_column[i], jac[i * 6], 1e-12) << "row " << i;
  }
}

TEST(Jacobian, JointVelocitiesForTwistReproduceTheTwist)
{
  const ArmModel arm = ArmModel::ur5e();
  const PoseVector tcp{ 0.0, 0.0, 0.12, 0.0, 0.0, 0.0 };
  for (const JointVector& q :
       { JointVector{ 0.3, -1.2, 1.4, -1.0, 1.2, 0.5 }, JointVector{ -2.0, -0.4, -1.9, 2.5, -0.7, 3.0 } })
  {
    EXPECT_GT(jacobianSmallestSingularValue(arm, q, tcp), 10 * SINGULAR_VALUE_THRESHOLD);
    const PoseVector twist{ 0.05, -0.1, 0.02, 0.3, 0.0, -0.2 };
    JointVector qd{};
    ASSERT_TRUE(jointVelocitiesForTwist(arm, q, twist, qd, tcp));
    const std::array<double, 36> jac = jacobian(arm, q, tcp);
    for (std::size_t i = 0; i < 6; ++i)
    {
      double value = 0.0;
      for (std::size_t j = 0; j < 6; ++j)
      {
        value += jac[i * 6 + j] * qd[j];
      }
      EXPECT_NEAR(twist[i], value, 1e-12) << "row " << i;
    }
    // And the TCP really moves that way: a small step along qd changes the pose by twist * dt.
    const double dt = 1e-6;
    JointVector q_next = q;
    for (std::size_t j = 0; j < 6; ++j)
    {
      q_next[j] += qd[j] * dt;
    }
    const PoseVector before = forwardKinematics(arm, q, tcp);
    const PoseVector after = forwardKinematics(arm, q_next, tcp);
    for (std::size_t i = 0; i < 3; ++i)
    {
      EXPECT_NEAR(twist[i], (after[i] - before[i]) / dt, 1e-5);
    }
  }
}

TEST(Jacobian, SingularConfigurationsGiveFalse)
{
  const ArmModel arm = ArmModel::ur5e();
  const PoseVector twist{ 0.05, -0.1, 0.02, 0.3, 0.0, -0.2 };
  // Wrist (q5 = 0), elbow stretched (q3 = 0), and shoulder (wrist centre at d4 from the base axis).
  for (const JointVector& q :
       { JointVector{ 0.3, -1.2, 1.4, -1.0, 0.0, 0.5 }, JointVector{ 0.3, -1.2, 0.0, -1.0, 1.2, 0.5 },
         JointVector{ 0.0, -PI / 2, 0.0, -PI / 2, 0.8, 0.3 } })
  {
    EXPECT_LT(jacobianSmallestSingularValue(arm, q), SINGULAR_VALUE_THRESHOLD);
    JointVector qd{ 7, 7, 7, 7, 7, 7 };
    EXPECT_FALSE(jointVelocitiesForTwist(arm, q, twist, qd));
    expectJointsNear({ 7, 7, 7, 7, 7, 7 }, qd, 0.0);  // untouched
  }
  // Slightly off the wrist singularity it is solvable again, with large but finite speeds.
  JointVector qd{};
  EXPECT_TRUE(jointVelocitiesForTwist(arm, JointVector{ 0.3, -1.2, 1.4, -1.0, 0.05, 0.5 }, twist, qd));
  EXPECT_TRUE(allFinite(qd));
}

}  // namespace
}  // namespace urscript_sim
}  // namespace ur_reverse_interface

namespace ur_reverse_interface
{
namespace urscript_sim
{
namespace
{
TEST(ArmSimulatorTwist, SpeedlAccelerationBoundsTheToolsLinearAccelerationAsAVectorSoItsDirectionHolds)
{
  ArmSimulator arm(ArmModel::ur5e(), JointVector{ 0.0, -1.57, 1.57, -1.57, -1.57, 0.0 });
  MotionCommand speed_up;
  speed_up.kind = MotionCommand::Kind::TWIST;
  speed_up.twist = PoseVector{ 0.03, 0.0, 0.05, 0.0, 0.0, 0.0 };
  speed_up.acceleration = 0.5;
  speed_up.rotational_acceleration = 0.5;
  const double step = 0.002;
  const double target_speed = std::hypot(0.03, 0.05);
  for (int k = 1; k <= 100; ++k)
  {
    arm.command(speed_up);
    ASSERT_EQ(arm.step(step), "");
    const PoseVector& twist = arm.state().tcp_twist;
    EXPECT_NEAR(twist[0] / twist[2], 0.6, 1e-9) << "step " << k << ": the commanded direction all the way";
    EXPECT_NEAR(std::hypot(twist[0], twist[1], twist[2]), std::min(target_speed, 0.5 * step * k), 1e-9)
        << "step " << k << ": the speed grows at a (m/s^2) along it";
  }
  MotionCommand slow_down = speed_up;
  slow_down.twist = PoseVector{};
  for (int k = 1; k <= 10; ++k)
  {
    arm.command(slow_down);
    ASSERT_EQ(arm.step(step), "");
    const PoseVector& twist = arm.state().tcp_twist;
    EXPECT_NEAR(twist[0] / twist[2], 0.6, 1e-9) << "slowing down, step " << k;
    EXPECT_NEAR(std::hypot(twist[0], twist[1], twist[2]), target_speed - 0.5 * step * k, 1e-9);
  }
}
}  // namespace
}  // namespace urscript_sim
}  // namespace ur_reverse_interface
