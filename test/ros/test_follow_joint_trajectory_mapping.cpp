#include <control_msgs/FollowJointTrajectoryAction.h>
#include <control_msgs/JointTolerance.h>
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "ur_reverse_interface/ros/follow_joint_trajectory_mapping.h"

namespace mapping = ur_reverse_interface::mapping;
namespace core = ur_reverse_interface::core;
using control_msgs::FollowJointTrajectoryGoal;
using control_msgs::FollowJointTrajectoryResult;

namespace
{
const std::vector<std::string> JOINTS = mapping::defaultJointNames();

template <typename Message>
std::string md5()
{
  return ros::message_traits::MD5Sum<Message>::value();
}

FollowJointTrajectoryGoal twoPointGoal()
{
  FollowJointTrajectoryGoal goal;
  goal.trajectory.joint_names = JOINTS;
  for (double time : { 1.0, 2.0 })
  {
    trajectory_msgs::JointTrajectoryPoint point;
    point.positions.assign(6, time * 0.1);
    point.velocities.assign(6, 0.0);
    point.accelerations.assign(6, 0.0);
    point.time_from_start = ros::Duration(time);
    goal.trajectory.points.push_back(point);
  }
  return goal;
}

control_msgs::JointTolerance toleranceOf(const std::string& name, double position, double velocity = 0.0,
                                         double acceleration = 0.0)
{
  control_msgs::JointTolerance tolerance;
  tolerance.name = name;
  tolerance.position = position;
  tolerance.velocity = velocity;
  tolerance.acceleration = acceleration;
  return tolerance;
}

mapping::GoalMapping mapGoal(const FollowJointTrajectoryGoal& goal, mapping::MappedGoal& mapped,
                             const ros::Time& now = ros::Time(1000.0), core::TrajectoryTolerances defaults = {})
{
  return mapping::mapFollowJointTrajectoryGoal(goal, JOINTS, 100, defaults, now, mapped);
}
}  // namespace

// Real FollowJointTrajectory clients (MoveIt, rqt_joint_trajectory_controller) check these md5sums when they connect:
// the definitions built here (control_msgs itself, or the test-only stand-in in test/control_msgs) must have
// control_msgs' published ones (ROS Noetic, control_msgs 1.5).
TEST(FollowJointTrajectoryMapping, TheMessageDefinitionsHaveControlMsgsMd5sums)
{
  EXPECT_EQ(md5<control_msgs::FollowJointTrajectoryAction>(), "bc4f9b743838566551c0390c65f1a248");
  EXPECT_EQ(md5<control_msgs::FollowJointTrajectoryActionGoal>(), "cff5c1d533bf2f82dd0138d57f4304bb");
  EXPECT_EQ(md5<control_msgs::FollowJointTrajectoryActionResult>(), "c4fb3b000dc9da4fd99699380efcc5d9");
  EXPECT_EQ(md5<control_msgs::FollowJointTrajectoryActionFeedback>(), "d8920dc4eae9fc107e00999cce4be641");
  EXPECT_EQ(md5<control_msgs::FollowJointTrajectoryGoal>(), "69636787b6ecbde4d61d711979bc7ecb");
  EXPECT_EQ(md5<control_msgs::FollowJointTrajectoryResult>(), "493383b18409bfb604b4e26c676401d2");
  EXPECT_EQ(md5<control_msgs::FollowJointTrajectoryFeedback>(), "10817c60c2486ef6b33e97dcd87f4474");
  EXPECT_EQ(md5<control_msgs::JointTolerance>(), "f544fe9c16cf04547e135dd6063ff5be");
  EXPECT_EQ(std::string(ros::message_traits::DataType<control_msgs::FollowJointTrajectoryActionGoal>::value()),
            "control_msgs/FollowJointTrajectoryActionGoal");
}

TEST(FollowJointTrajectoryMapping, AGoodGoalBecomesPointsAndTolerances)
{
  FollowJointTrajectoryGoal goal = twoPointGoal();
  goal.path_tolerance.push_back(toleranceOf(JOINTS[1], 0.2, 0.3));
  goal.goal_tolerance.push_back(toleranceOf(JOINTS[5], 0.01));
  goal.goal_time_tolerance = ros::Duration(0.25);
  mapping::MappedGoal mapped;
  const mapping::GoalMapping result = mapGoal(goal, mapped);
  ASSERT_TRUE(result.ok()) << result.result.message;
  ASSERT_EQ(mapped.points.size(), 2u);
  EXPECT_EQ(mapped.points[0].type, core::TrajectoryPointType::SPLINE);
  EXPECT_EQ(mapped.points[0].spline_type, core::SplineType::QUINTIC);
  EXPECT_DOUBLE_EQ(mapped.points[1].duration, 1.0);
  EXPECT_DOUBLE_EQ(mapped.tolerances.path.position[1], 0.2);
  EXPECT_DOUBLE_EQ(mapped.tolerances.path.velocity[1], 0.3);
  EXPECT_DOUBLE_EQ(mapped.tolerances.path.position[0], 0.0);
  EXPECT_DOUBLE_EQ(mapped.tolerances.goal.position[5], 0.01);
  EXPECT_DOUBLE_EQ(mapped.tolerances.goal_time, 0.25);
  EXPECT_TRUE(mapped.start.isZero());
  EXPECT_FALSE(mapped.acceleration_tolerances_ignored);
}

TEST(FollowJointTrajectoryMapping, ToleranceZeroKeepsTheDefaultAndMinusOneRemovesIt)
{
  core::TrajectoryTolerances defaults;
  defaults.goal.position.fill(0.05);
  defaults.goal.velocity.fill(0.01);
  defaults.goal_time = 0.5;
  FollowJointTrajectoryGoal goal = twoPointGoal();
  goal.goal_tolerance.push_back(toleranceOf(JOINTS[0], 0.0, -1.0));
  goal.goal_tolerance.push_back(toleranceOf(JOINTS[1], -1.0, 0.02));
  mapping::MappedGoal mapped;
  ASSERT_TRUE(mapGoal(goal, mapped, ros::Time(1000.0), defaults).ok());
  EXPECT_DOUBLE_EQ(mapped.tolerances.goal.position[0], 0.05);
  EXPECT_DOUBLE_EQ(mapped.tolerances.goal.velocity[0], 0.0);
  EXPECT_DOUBLE_EQ(mapped.tolerances.goal.position[1], 0.0);
  EXPECT_DOUBLE_EQ(mapped.tolerances.goal.velocity[1], 0.02);
  EXPECT_DOUBLE_EQ(mapped.tolerances.goal.position[2], 0.05);
  EXPECT_DOUBLE_EQ(mapped.tolerances.goal_time, 0.5) << "goal_time_tolerance 0 keeps the default";
}

TEST(FollowJointTrajectoryMapping, JointProblemsAreInvalidJoints)
{
  mapping::MappedGoal mapped;
  FollowJointTrajectoryGoal unknown = twoPointGoal();
  unknown.trajectory.joint_names[3] = "gripper";
  mapping::GoalMapping result = mapGoal(unknown, mapped);
  EXPECT_EQ(result.error_code, FollowJointTrajectoryResult::INVALID_JOINTS);
  EXPECT_EQ(result.result.rejection, mapping::Rejection::UNKNOWN_JOINT);

  FollowJointTrajectoryGoal missing = twoPointGoal();
  missing.trajectory.joint_names.pop_back();
  for (auto& point : missing.trajectory.points)
  {
    point.positions.pop_back();
    point.velocities.pop_back();
    point.accelerations.pop_back();
  }
  EXPECT_EQ(mapGoal(missing, mapped).error_code, FollowJointTrajectoryResult::INVALID_JOINTS);

  FollowJointTrajectoryGoal tolerance_twice = twoPointGoal();
  tolerance_twice.path_tolerance.push_back(toleranceOf(JOINTS[2], 0.1));
  tolerance_twice.path_tolerance.push_back(toleranceOf(JOINTS[2], 0.2));
  result = mapGoal(tolerance_twice, mapped);
  EXPECT_EQ(result.error_code, FollowJointTrajectoryResult::INVALID_JOINTS);
  EXPECT_EQ(result.result.rejection, mapping::Rejection::DUPLICATE_JOINT);

  FollowJointTrajectoryGoal tolerance_unknown = twoPointGoal();
  tolerance_unknown.goal_tolerance.push_back(toleranceOf("gripper", 0.1));
  result = mapGoal(tolerance_unknown, mapped);
  EXPECT_EQ(result.error_code, FollowJointTrajectoryResult::INVALID_JOINTS);
  EXPECT_NE(result.result.message.find("goal_tolerance names the unknown joint 'gripper'"), std::string::npos);
}

TEST(FollowJointTrajectoryMapping, OtherProblemsAreInvalidGoal)
{
  mapping::MappedGoal mapped;
  FollowJointTrajectoryGoal empty = twoPointGoal();
  empty.trajectory.points.clear();
  EXPECT_EQ(mapGoal(empty, mapped).error_code, FollowJointTrajectoryResult::INVALID_GOAL);

  FollowJointTrajectoryGoal not_increasing = twoPointGoal();
  not_increasing.trajectory.points[1].time_from_start = ros::Duration(0.5);
  mapping::GoalMapping result = mapGoal(not_increasing, mapped);
  EXPECT_EQ(result.error_code, FollowJointTrajectoryResult::INVALID_GOAL);
  EXPECT_EQ(result.result.rejection, mapping::Rejection::BAD_TIMING);

  FollowJointTrajectoryGoal bad_tolerance = twoPointGoal();
  bad_tolerance.path_tolerance.push_back(toleranceOf(JOINTS[0], -0.5));
  result = mapGoal(bad_tolerance, mapped);
  EXPECT_EQ(result.error_code, FollowJointTrajectoryResult::INVALID_GOAL);
  EXPECT_EQ(result.result.rejection, mapping::Rejection::OUT_OF_RANGE);

  FollowJointTrajectoryGoal nan_tolerance = twoPointGoal();
  nan_tolerance.goal_tolerance.push_back(toleranceOf(JOINTS[0], std::nan("")));
  EXPECT_EQ(mapGoal(nan_tolerance, mapped).error_code, FollowJointTrajectoryResult::INVALID_GOAL);

  FollowJointTrajectoryGoal negative_time = twoPointGoal();
  negative_time.goal_time_tolerance = ros::Duration(-0.1);
  EXPECT_EQ(mapGoal(negative_time, mapped).error_code, FollowJointTrajectoryResult::INVALID_GOAL);
}

TEST(FollowJointTrajectoryMapping, TheHeaderStampDecidesWhenItStarts)
{
  const ros::Time now(1000.0);
  mapping::MappedGoal mapped;
  FollowJointTrajectoryGoal goal = twoPointGoal();

  goal.trajectory.header.stamp = now + ros::Duration(3.0);
  ASSERT_TRUE(mapGoal(goal, mapped, now).ok());
  EXPECT_EQ(mapped.start, now + ros::Duration(3.0)) << "a stamp ahead: then";

  goal.trajectory.header.stamp = now - ros::Duration(0.1);
  ASSERT_TRUE(mapGoal(goal, mapped, now).ok());
  EXPECT_TRUE(mapped.start.isZero()) << "a stamp just past: at once";

  goal.trajectory.header.stamp = now - ros::Duration(1.0);
  mapping::GoalMapping result = mapGoal(goal, mapped, now);
  EXPECT_EQ(result.error_code, FollowJointTrajectoryResult::OLD_HEADER_TIMESTAMP);
  EXPECT_NE(result.result.message.find("should have started"), std::string::npos) << result.result.message;

  goal.trajectory.header.stamp = now - ros::Duration(5.0);
  result = mapGoal(goal, mapped, now);
  EXPECT_EQ(result.error_code, FollowJointTrajectoryResult::OLD_HEADER_TIMESTAMP);
  EXPECT_NE(result.result.message.find("ended"), std::string::npos) << result.result.message;
}

TEST(FollowJointTrajectoryMapping, AccelerationTolerancesAreAcceptedButSaidToBeUnchecked)
{
  FollowJointTrajectoryGoal goal = twoPointGoal();
  goal.path_tolerance.push_back(toleranceOf(JOINTS[0], 0.1, 0.0, 2.0));
  mapping::MappedGoal mapped;
  ASSERT_TRUE(mapGoal(goal, mapped).ok());
  EXPECT_TRUE(mapped.acceleration_tolerances_ignored);
}

TEST(FollowJointTrajectoryMapping, FeedbackErrorIsDesiredMinusActual)
{
  core::TrajectoryMonitor monitor({ core::TrajectoryPoint::quinticSpline({ 1, 1, 1, 1, 1, 1 }, {}, {}, 1.0) }, {}, {});
  monitor.onRobotState({}, {}, 0.0, 1.0);
  monitor.onRobotState({ 0.1, 0.2, 0.3, 0.4, 0.5, 0.6 }, { 1, 1, 1, 1, 1, 1 }, 0.5, 1.0);
  const control_msgs::FollowJointTrajectoryFeedback feedback = mapping::feedbackOf(monitor, JOINTS, ros::Time(7.0));
  EXPECT_EQ(feedback.header.stamp, ros::Time(7.0));
  EXPECT_EQ(feedback.joint_names, JOINTS);
  ASSERT_EQ(feedback.desired.positions.size(), 6u);
  EXPECT_DOUBLE_EQ(feedback.desired.positions[0], 0.5);  // minimum jerk, half way
  EXPECT_DOUBLE_EQ(feedback.actual.positions[2], 0.3);
  EXPECT_DOUBLE_EQ(feedback.error.positions[2], 0.5 - 0.3);
  EXPECT_DOUBLE_EQ(feedback.error.velocities[2], monitor.desired().velocities[2] - 1.0);
  EXPECT_DOUBLE_EQ(feedback.desired.time_from_start.toSec(), 0.5);
  EXPECT_EQ(feedback.desired.accelerations.size(), 6u);
  EXPECT_TRUE(feedback.actual.accelerations.empty()) << "the robot reports none";
}

TEST(FollowJointTrajectoryMapping, AFirstPointAtTimeZeroWithinTheToleranceOfTheArmStartsAtTheRobotsTarget)
{
  const core::Vector6d actual{ 0.1, -1.5, 1.5, -1.5, -1.5, 0.0 };
  const core::Vector6d target{ 0.1001, -1.5, 1.5, -1.5, -1.5, 0.0 };
  core::Vector6d near_the_arm = actual;
  near_the_arm[1] += 0.009;  // MoveIt's allowed_start_tolerance is 0.01 a joint
  near_the_arm[4] -= 0.0099;
  std::vector<core::TrajectoryPoint> points{ core::TrajectoryPoint::cubicSpline(near_the_arm, {}, 0.0),
                                             core::TrajectoryPoint::cubicSpline(actual, {}, 1.0) };
  ASSERT_TRUE(mapping::startAtTheArm(points, actual, target, 0.01, JOINTS).ok());
  EXPECT_EQ(points[0].positions, target) << "the plan and the robot start at the robot's target";
  EXPECT_EQ(points[1].positions, actual) << "the rest as given";

  core::Vector6d too_far = actual;
  too_far[3] += 0.0101;
  points[0].positions = too_far;
  const mapping::GoalMapping refused = mapping::startAtTheArm(points, actual, target, 0.01, JOINTS);
  EXPECT_EQ(refused.error_code, FollowJointTrajectoryResult::INVALID_GOAL);
  EXPECT_EQ(refused.result.rejection, mapping::Rejection::OUT_OF_RANGE);
  EXPECT_NE(refused.result.message.find("0.0101 rad from where joint '" + JOINTS[3] + "' is"), std::string::npos)
      << refused.result.message;
  EXPECT_EQ(points[0].positions, too_far) << "a refused goal is left as it was";

  points[0].positions[0] = std::nan("");
  EXPECT_FALSE(mapping::startAtTheArm(points, actual, target, 0.01, JOINTS).ok()) << "NaN is no distance";

  // A first point with a duration is a segment of its own: the rule does not apply.
  std::vector<core::TrajectoryPoint> timed{ core::TrajectoryPoint::cubicSpline(too_far, {}, 0.5) };
  EXPECT_TRUE(mapping::startAtTheArm(timed, actual, target, 0.01, JOINTS).ok());
  EXPECT_EQ(timed[0].positions, too_far);
}

namespace
{
/// A state with every variable a goal is followed by, the arm at rest at @p q (target and actual).
core::rtde::RobotState restingAt(const core::Vector6d& q)
{
  using core::rtde::OutputVariable;
  core::rtde::RobotState state;
  state.target_q = state.actual_q = q;
  for (OutputVariable variable : { OutputVariable::TIMESTAMP, OutputVariable::TARGET_Q, OutputVariable::TARGET_QD,
                                   OutputVariable::ACTUAL_Q, OutputVariable::ACTUAL_QD, OutputVariable::SPEED_SCALING,
                                   OutputVariable::TARGET_SPEED_FRACTION, OutputVariable::RUNTIME_STATE })
  {
    state.present |= 1u << static_cast<unsigned>(variable);
  }
  return state;
}
}  // namespace

TEST(FollowJointTrajectoryMapping, AGoalIsCheckedAgainstTheRobotsStateBeforeItStarts)
{
  const core::Vector6d arm{ 0.1, -1.5, 1.5, -1.5, -1.5, 0.0 };
  std::vector<core::TrajectoryPoint> points{ core::TrajectoryPoint::cubicSpline(arm, {}, 0.0),
                                             core::TrajectoryPoint::cubicSpline({}, {}, 1.0) };
  const mapping::GoalMapping unread = mapping::checkGoalAgainstRobotState(points, std::nullopt, 0.01, JOINTS);
  EXPECT_EQ(unread.error_code, FollowJointTrajectoryResult::INVALID_GOAL);
  EXPECT_EQ(unread.result.rejection, mapping::Rejection::NO_ROBOT);
  EXPECT_NE(unread.result.message.find("the robot's state is not read"), std::string::npos);

  core::rtde::RobotState old_controller = restingAt(arm);
  old_controller.present &= ~(1u << static_cast<unsigned>(core::rtde::OutputVariable::TARGET_SPEED_FRACTION));
  const mapping::GoalMapping lacking = mapping::checkGoalAgainstRobotState(points, old_controller, 0.01, JOINTS);
  EXPECT_EQ(lacking.result.rejection, mapping::Rejection::NO_ROBOT);
  EXPECT_NE(lacking.result.message.find("lacks target_speed_fraction"), std::string::npos) << lacking.result.message;

  core::rtde::RobotState moving = restingAt(arm);
  moving.target_qd[2] = 0.2;
  const mapping::GoalMapping while_moving = mapping::checkGoalAgainstRobotState(points, moving, 0.01, JOINTS);
  EXPECT_EQ(while_moving.error_code, FollowJointTrajectoryResult::INVALID_GOAL);
  EXPECT_EQ(while_moving.result.rejection, mapping::Rejection::OUT_OF_RANGE);
  EXPECT_NE(while_moving.result.message.find("the arm moves"), std::string::npos);

  core::rtde::RobotState resting = restingAt(arm);
  resting.target_q[0] = 0.1002;
  ASSERT_TRUE(mapping::checkGoalAgainstRobotState(points, resting, 0.01, JOINTS).ok());
  EXPECT_EQ(points[0].positions, resting.target_q) << "a time-0 point starts at the robot's target";
}

TEST(FollowJointTrajectoryMapping, DefaultTolerancesComeFromTheConstraintsParametersAndABadOneIsLogged)
{
  const std::map<std::string, double> parameters{
    { "constraints/goal_time", 0.6 },
    { "constraints/stopped_velocity_tolerance", 0.05 },
    { "constraints/" + JOINTS[0] + "/goal", 0.02 },
    { "constraints/" + JOINTS[1] + "/trajectory", 0.1 },
    { "constraints/" + JOINTS[2] + "/goal", -1.0 },
  };
  std::vector<std::string> logged;
  const core::TrajectoryTolerances tolerances = mapping::defaultTrajectoryTolerances(
      [&](const std::string& name, double fallback) {
        const auto found = parameters.find(name);
        return found == parameters.end() ? fallback : found->second;
      },
      JOINTS, [&](core::LogLevel, const std::string& message) { logged.push_back(message); });
  EXPECT_DOUBLE_EQ(tolerances.goal_time, 0.6);
  EXPECT_DOUBLE_EQ(tolerances.goal.position[0], 0.02);
  EXPECT_DOUBLE_EQ(tolerances.path.position[1], 0.1);
  EXPECT_DOUBLE_EQ(tolerances.goal.position[2], 0.0) << "the default, for a negative value";
  EXPECT_DOUBLE_EQ(tolerances.goal.velocity[5], 0.05);
  EXPECT_DOUBLE_EQ(tolerances.path.position[5], 0.0);
  ASSERT_EQ(logged.size(), 1u);
  EXPECT_NE(logged[0].find("constraints/" + JOINTS[2] + "/goal"), std::string::npos) << logged[0];
}
