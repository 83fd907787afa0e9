// The follow_joint_trajectory action as MoveIt and every FollowJointTrajectory client use it: an actionlib client
// against the driver and the simulated controller (trajectory_action.test).

#include <actionlib/client/simple_action_client.h>
#include <control_msgs/FollowJointTrajectoryAction.h>
#include <rosgraph_msgs/Log.h>
#include <std_msgs/Float64.h>
#include <std_srvs/Trigger.h>
#include <trajectory_msgs/JointTrajectory.h>

#include <atomic>
#include <cmath>
#include <mutex>

#include "rostest_helpers.h"
#include "ur_reverse_interface/RobotStatus.h"
#include "ur_reverse_interface/SetSpeedSlider.h"
#include "ur_reverse_interface/TrajectoryExecutionResult.h"

using namespace ur_reverse_interface;
using namespace ur_reverse_interface::rostest_helpers;
using Client = actionlib::SimpleActionClient<control_msgs::FollowJointTrajectoryAction>;
using control_msgs::FollowJointTrajectoryGoal;
using control_msgs::FollowJointTrajectoryResult;
using State = actionlib::SimpleClientGoalState;

namespace
{
/// A tolerance on joint @p joint of the default order: @p position rad and @p velocity rad/s (0: none given).
control_msgs::JointTolerance jointTolerance(std::size_t joint, double position, double velocity = 0.0)
{
  control_msgs::JointTolerance tolerance;
  tolerance.name = mapping::defaultJointNames()[joint];
  tolerance.position = position;
  tolerance.velocity = velocity;
  return tolerance;
}

class TrajectoryActionTest : public RobotStateCellTest
{
protected:
  void SetUp() override
  {
    RobotStateCellTest::SetUp();
    if (HasFatalFailure())
    {
      return;
    }
    client = std::make_unique<Client>(driver_ + "/follow_joint_trajectory", false);
    ASSERT_TRUE(client->waitForServer(ros::Duration(10.0))) << "no follow_joint_trajectory action server";
    ASSERT_TRUE(waitFor([&] { return robot_under_test->positions().size() == 6; }));
    ASSERT_TRUE(waitFor([&] { return atRest(); })) << "the arm is at rest before each test";
  }

  bool atRest()
  {
    const std::vector<double> velocities = robot_under_test->velocities();
    if (velocities.size() != 6)
    {
      return false;
    }
    for (double velocity : velocities)
    {
      if (std::abs(velocity) > 1e-3)
      {
        return false;
      }
    }
    return true;
  }

  /// A rest-to-rest quintic move of joint @p joint by @p offset from where the arm is, in @p seconds.
  FollowJointTrajectoryGoal moveBy(std::size_t joint, double offset, double seconds)
  {
    FollowJointTrajectoryGoal goal;
    goal.trajectory.joint_names = mapping::defaultJointNames();
    trajectory_msgs::JointTrajectoryPoint point;
    point.positions = robot_under_test->positions();
    point.positions[joint] += offset;
    point.velocities.assign(6, 0.0);
    point.accelerations.assign(6, 0.0);
    point.time_from_start = ros::Duration(seconds);
    goal.trajectory.points.push_back(point);
    return goal;
  }

  bool moving(std::size_t joint)
  {
    const std::vector<double> velocities = robot_under_test->velocities();
    return velocities.size() == 6 && std::abs(velocities[joint]) > 0.02;
  }

  /// Sends @p goal and waits for its end; the result's error code.
  State sendAndWait(Client& action, const FollowJointTrajectoryGoal& goal, double timeout = 20.0)
  {
    action.sendGoal(goal);
    EXPECT_TRUE(action.waitForResult(ros::Duration(timeout))) << "the goal ended";
    return action.getState();
  }

  void expectRejected(const FollowJointTrajectoryGoal& goal, int32_t error_code, const std::string& words)
  {
    const State state = sendAndWait(*client, goal);
    EXPECT_EQ(state, State::REJECTED) << state.toString();
    ASSERT_TRUE(client->getResult());
    EXPECT_EQ(client->getResult()->error_code, error_code) << client->getResult()->error_string;
    EXPECT_NE(client->getResult()->error_string.find(words), std::string::npos) << client->getResult()->error_string;
  }

  /// Sends @p goal and expects it aborted with @p error_code and a reason containing @p words.
  void expectAborted(const FollowJointTrajectoryGoal& goal, int32_t error_code, const std::string& words)
  {
    EXPECT_EQ(sendAndWait(*client, goal), State::ABORTED);
    EXPECT_EQ(client->getResult()->error_code, error_code);
    EXPECT_NE(client->getResult()->error_string.find(words), std::string::npos) << client->getResult()->error_string;
  }

  std::unique_ptr<Client> client;
};
}  // namespace

TEST_F(TrajectoryActionTest, AGoalSucceedsWithFeedbackFromTheRobotsState)
{
  const std::vector<double> start = robot_under_test->positions();
  FollowJointTrajectoryGoal goal = moveBy(0, 0.3, 1.5);
  goal.path_tolerance.push_back(jointTolerance(0, 0.05));  // servoj follows its target closely: a few mrad
  goal.goal_tolerance.push_back(jointTolerance(0, 0.001));

  std::mutex mutex;
  std::vector<control_msgs::FollowJointTrajectoryFeedback> feedback;
  client->sendGoal(goal, Client::SimpleDoneCallback(), Client::SimpleActiveCallback(),
                   [&](const control_msgs::FollowJointTrajectoryFeedbackConstPtr& message) {
                     std::lock_guard<std::mutex> lock(mutex);
                     feedback.push_back(*message);
                   });
  ASSERT_TRUE(client->waitForResult(ros::Duration(20.0)));
  EXPECT_EQ(client->getState(), State::SUCCEEDED) << client->getState().getText();
  EXPECT_EQ(client->getResult()->error_code, FollowJointTrajectoryResult::SUCCESSFUL);
  EXPECT_NEAR(robot_under_test->positions()[0], start[0] + 0.3, 0.001);

  std::lock_guard<std::mutex> lock(mutex);
  ASSERT_GT(feedback.size(), 10u) << "feedback at about 20 Hz during 1.5 s";
  bool mid_motion = false;
  for (const auto& message : feedback)
  {
    ASSERT_EQ(message.joint_names, mapping::defaultJointNames());
    ASSERT_EQ(message.desired.positions.size(), 6u);
    ASSERT_EQ(message.actual.positions.size(), 6u);
    ASSERT_EQ(message.error.positions.size(), 6u);
    EXPECT_NEAR(message.error.positions[0], message.desired.positions[0] - message.actual.positions[0], 1e-12);
    EXPECT_LT(std::abs(message.error.positions[0]), 0.05);
    mid_motion = mid_motion || (message.desired.time_from_start.toSec() > 0.5 &&
                                message.desired.time_from_start.toSec() < 1.0 && message.desired.velocities[0] > 0.1);
  }
  EXPECT_TRUE(mid_motion) << "feedback while the joint moves";
}

TEST_F(TrajectoryActionTest, AMoveItTrajectoryStartingAtTimeZeroWhereTheArmIsSucceeds)
{
  // MoveIt's first point is the current state at time 0, the rest with velocities and accelerations.
  FollowJointTrajectoryGoal goal;
  goal.trajectory.joint_names = mapping::defaultJointNames();
  trajectory_msgs::JointTrajectoryPoint point;
  point.positions = robot_under_test->positions();
  point.velocities.assign(6, 0.0);
  point.accelerations.assign(6, 0.0);
  point.time_from_start = ros::Duration(0.0);
  goal.trajectory.points.push_back(point);
  for (int k = 1; k <= 4; ++k)
  {
    point.positions[2] += 0.05;
    point.velocities[2] = k < 4 ? 0.1 : 0.0;
    point.time_from_start = ros::Duration(0.4 * k);
    goal.trajectory.points.push_back(point);
  }
  goal.path_tolerance.push_back(jointTolerance(2, 0.01));
  EXPECT_EQ(sendAndWait(*client, goal), State::SUCCEEDED) << client->getState().getText();

  // Its first point away from the arm: refused, nothing runs.
  goal.trajectory.points[0].positions[0] += 0.1;
  expectRejected(goal, FollowJointTrajectoryResult::INVALID_GOAL, "from where joint 'shoulder_pan_joint' is");
}

TEST_F(TrajectoryActionTest, AFirstPointWithinTheStartToleranceOfTheArmStartsWhereTheRobotIs)
{
  // MoveIt allows 0.01 rad a joint between its start state and the arm (allowed_start_tolerance); so does the action
  // (trajectory_start_tolerance). The plan starts at the robot's target, and the robot runs the trajectory from
  // there: 5 mrad on two joints is within it, 20 mrad is not.
  FollowJointTrajectoryGoal goal;
  goal.trajectory.joint_names = mapping::defaultJointNames();
  trajectory_msgs::JointTrajectoryPoint point;
  point.positions = robot_under_test->positions();
  point.positions[1] += 0.005;
  point.positions[4] -= 0.005;
  point.velocities.assign(6, 0.0);
  point.time_from_start = ros::Duration(0.0);
  goal.trajectory.points.push_back(point);
  point.positions = robot_under_test->positions();
  point.positions[2] += 0.05;
  point.time_from_start = ros::Duration(0.5);
  goal.trajectory.points.push_back(point);
  EXPECT_EQ(sendAndWait(*client, goal), State::SUCCEEDED) << client->getState().getText();

  goal.trajectory.points[0].positions = robot_under_test->positions();
  goal.trajectory.points[0].positions[3] += 0.02;
  expectRejected(goal, FollowJointTrajectoryResult::INVALID_GOAL, "rad from where joint 'wrist_1_joint' is");

  // While the arm moves the robot would first stop it, elsewhere than where the point at time 0 is: refused, and
  // the running goal goes on.
  Client running(driver_ + "/follow_joint_trajectory", false);
  ASSERT_TRUE(running.waitForServer(ros::Duration(10.0)));
  running.sendGoal(moveBy(0, 0.3, 1.5));
  ASSERT_TRUE(waitFor([&] { return moving(0); })) << "the first goal moves the arm";
  goal.trajectory.points[0].positions = robot_under_test->positions();
  expectRejected(goal, FollowJointTrajectoryResult::INVALID_GOAL, "the arm moves");
  ASSERT_TRUE(running.waitForResult(ros::Duration(20.0)));
  EXPECT_EQ(running.getState(), State::SUCCEEDED) << running.getState().getText();
}

TEST_F(TrajectoryActionTest, GoalsNamingOtherJointsAreRejectedWithInvalidJoints)
{
  FollowJointTrajectoryGoal goal = moveBy(0, 0.1, 1.0);
  goal.trajectory.joint_names[2] = "gripper_joint";
  expectRejected(goal, FollowJointTrajectoryResult::INVALID_JOINTS, "gripper_joint");

  goal = moveBy(0, 0.1, 1.0);
  control_msgs::JointTolerance tolerance;
  tolerance.name = "gripper_joint";
  tolerance.position = 0.1;
  goal.path_tolerance.push_back(tolerance);
  expectRejected(goal, FollowJointTrajectoryResult::INVALID_JOINTS, "path_tolerance names the unknown joint");
}

TEST_F(TrajectoryActionTest, MalformedGoalsAreRejectedWithInvalidGoal)
{
  FollowJointTrajectoryGoal empty = moveBy(0, 0.1, 1.0);
  empty.trajectory.points.clear();
  expectRejected(empty, FollowJointTrajectoryResult::INVALID_GOAL, "no points");

  FollowJointTrajectoryGoal negative_time = moveBy(0, 0.1, 1.0);
  negative_time.goal_time_tolerance = ros::Duration(-1.0);
  expectRejected(negative_time, FollowJointTrajectoryResult::INVALID_GOAL, "goal_time_tolerance");

  FollowJointTrajectoryGoal bad_tolerance = moveBy(0, 0.1, 1.0);
  bad_tolerance.goal_tolerance.push_back(jointTolerance(1, 0.0, -2.0));
  expectRejected(bad_tolerance, FollowJointTrajectoryResult::INVALID_GOAL, "-1 (no limit)");
  EXPECT_TRUE(atRest()) << "nothing was sent";
}

TEST_F(TrajectoryActionTest, AGoalStampedInThePastIsRejectedWithOldHeaderTimestamp)
{
  FollowJointTrajectoryGoal goal = moveBy(0, 0.1, 1.0);
  goal.trajectory.header.stamp = ros::Time::now() - ros::Duration(10.0);
  expectRejected(goal, FollowJointTrajectoryResult::OLD_HEADER_TIMESTAMP, "ended");
}

TEST_F(TrajectoryActionTest, AGoalStampedAheadStartsThen)
{
  FollowJointTrajectoryGoal goal = moveBy(1, -0.1, 0.5);
  const ros::Time start = ros::Time::now() + ros::Duration(2.0);
  goal.trajectory.header.stamp = start;
  client->sendGoal(goal);
  EXPECT_TRUE(waitFor([&] { return client->getState() == State::ACTIVE; }, ros::WallDuration(1.0)));
  const double before_stamp = (start - ros::Time::now()).toSec() - 0.2;
  if (before_stamp > 0.0)
  {
    EXPECT_FALSE(waitFor([&] { return moving(1); }, ros::WallDuration(before_stamp))) << "not before its stamp";
  }
  ASSERT_TRUE(client->waitForResult(ros::Duration(10.0)));
  EXPECT_EQ(client->getState(), State::SUCCEEDED) << client->getState().getText();
  // Its 0.5 s on the robot's clock, which may run a little ahead of this one after a catch-up.
  EXPECT_GE(ros::Time::now(), start + ros::Duration(0.4));
}

TEST_F(TrajectoryActionTest, LeavingThePathToleranceAbortsAndStopsTheArm)
{
  MessageRecorder<TrajectoryExecutionResult> results("/driver/trajectory_result");
  ASSERT_TRUE(waitFor([&] { return results.connected(); }));
  FollowJointTrajectoryGoal goal = moveBy(2, 0.4, 2.0);
  // The arm's velocity follows the plan a control step at a time (each servoj step is a straight line), never
  // within 10 µrad/s while it accelerates.
  goal.path_tolerance.push_back(jointTolerance(2, 0.0, 1e-5));
  expectAborted(goal, FollowJointTrajectoryResult::PATH_TOLERANCE_VIOLATED, "elbow_joint moves");
  ASSERT_TRUE(waitFor([&] { return results.count() > 0; }));
  EXPECT_EQ(results.latest().result, TrajectoryExecutionResult::CANCELED) << "canceled on the robot";
  EXPECT_TRUE(waitFor([&] { return atRest(); }));
}

TEST_F(TrajectoryActionTest, APausedRobotHoldsTheTrajectoryTimeSoTheGoalStillSucceeds)
{
  // While paused the robot reports speed scaling 0: the plan waits with the arm. Measured against the wall clock, the
  // plan would run a second ahead of the arm, far beyond this path tolerance.
  FollowJointTrajectoryGoal goal = moveBy(1, 0.3, 2.0);
  goal.path_tolerance.push_back(jointTolerance(1, 0.01));
  client->sendGoal(goal);
  ASSERT_TRUE(waitFor([&] { return moving(1); })) << "the arm moves";
  EXPECT_TRUE((callService<std_srvs::Trigger>(robot_, "pause").success));
  EXPECT_TRUE(waitFor([&] { return status.latest().runtime_state_name == "PAUSED"; }));
  EXPECT_FALSE(waitFor([&] { return client->getState().isDone(); }, ros::WallDuration(1.0)))
      << "the goal waits while the robot is paused";
  EXPECT_TRUE((callService<std_srvs::Trigger>(robot_, "resume").success));
  ASSERT_TRUE(client->waitForResult(ros::Duration(10.0)));
  EXPECT_EQ(client->getState(), State::SUCCEEDED) << client->getState().getText();
}

TEST_F(TrajectoryActionTest, AtHalfSpeedOnTheSliderTheGoalTakesTwiceAsLongAndStillFollowsItsPath)
{
  // The robot runs the trajectory at half speed: measured against the wall clock the plan would run ahead of the arm
  // by far more than this path tolerance, and past its end plus the goal time long before the robot ends it.
  SetSpeedSlider::Request half;
  half.fraction = 0.5;
  ASSERT_TRUE((callService<SetSpeedSlider>(robot_, "set_speed_slider", half).success));
  MessageRecorder<std_msgs::Float64> factor("/driver/speed_scaling_factor");
  ASSERT_TRUE(waitFor([&] { return factor.count() > 0 && factor.latest().data == 0.5; }));
  FollowJointTrajectoryGoal goal = moveBy(0, 0.2, 1.0);
  goal.path_tolerance.push_back(jointTolerance(0, 0.01));
  goal.goal_time_tolerance = ros::Duration(0.6);  // the robot settles at its end (half speed: up to 1 s)
  const ros::WallTime sent = ros::WallTime::now();
  const State state = sendAndWait(*client, goal);
  const double took = (ros::WallTime::now() - sent).toSec();
  SetSpeedSlider::Request full;
  full.fraction = 1.0;
  EXPECT_TRUE((callService<SetSpeedSlider>(robot_, "set_speed_slider", full).success));
  EXPECT_EQ(state, State::SUCCEEDED) << client->getState().getText();
  EXPECT_GT(took, 1.9) << "a 1 s trajectory at half speed";
}

TEST_F(TrajectoryActionTest, MissingTheGoalToleranceAbortsWithGoalToleranceViolated)
{
  // The wire carries positions in µrad: a goal 0.4 µrad off that grid cannot be met within 10 nrad.
  FollowJointTrajectoryGoal goal = moveBy(3, 0.2, 1.0);
  goal.trajectory.points[0].positions[3] = std::round(goal.trajectory.points[0].positions[3] * 1e6) / 1e6 + 4e-7;
  goal.goal_tolerance.push_back(jointTolerance(3, 1e-8));
  expectAborted(goal, FollowJointTrajectoryResult::GOAL_TOLERANCE_VIOLATED, "wrist_1_joint is");
}

TEST_F(TrajectoryActionTest, ACancelPreemptsTheGoalAndStopsTheArm)
{
  client->sendGoal(moveBy(0, -0.5, 4.0));
  ASSERT_TRUE(waitFor([&] { return moving(0); })) << "the arm moves";
  client->cancelGoal();
  ASSERT_TRUE(client->waitForResult(ros::Duration(10.0)));
  EXPECT_EQ(client->getState(), State::PREEMPTED) << client->getState().getText();
  EXPECT_TRUE(waitFor([&] { return atRest(); }, ros::WallDuration(3.0))) << "the arm stops";
}

TEST_F(TrajectoryActionTest, ANewGoalReplacesTheRunningOne)
{
  Client other(driver_ + "/follow_joint_trajectory", false);
  ASSERT_TRUE(other.waitForServer(ros::Duration(10.0)));
  const std::vector<double> start = robot_under_test->positions();
  client->sendGoal(moveBy(4, 0.6, 4.0));
  ASSERT_TRUE(waitFor([&] { return moving(4); })) << "the arm moves";
  FollowJointTrajectoryGoal back;
  back.trajectory.joint_names = mapping::defaultJointNames();
  trajectory_msgs::JointTrajectoryPoint point;
  point.positions = start;
  point.velocities.assign(6, 0.0);
  point.accelerations.assign(6, 0.0);
  point.time_from_start = ros::Duration(1.5);
  back.trajectory.points.push_back(point);
  other.sendGoal(back);
  ASSERT_TRUE(client->waitForResult(ros::Duration(5.0)));
  EXPECT_EQ(client->getState(), State::PREEMPTED) << client->getState().getText();
  EXPECT_NE(client->getState().getText().find("replaced by a newer goal"), std::string::npos);
  ASSERT_TRUE(other.waitForResult(ros::Duration(10.0)));
  EXPECT_EQ(other.getState(), State::SUCCEEDED) << other.getState().getText();
  EXPECT_NEAR(robot_under_test->positions()[4], start[4], 0.001) << "the replacing goal's motion ran";
}

TEST_F(TrajectoryActionTest, ATrajectoryFromTheTopicAbortsTheRunningGoal)
{
  ros::NodeHandle nh;
  ros::Publisher topic = nh.advertise<trajectory_msgs::JointTrajectory>(driver_ + "/joint_trajectory", 1);
  ASSERT_TRUE(waitFor([&] { return topic.getNumSubscribers() > 0; })) << "the driver subscribes joint_trajectory";
  const std::vector<double> start = robot_under_test->positions();
  client->sendGoal(moveBy(3, 0.5, 4.0));
  ASSERT_TRUE(waitFor([&] { return moving(3); })) << "the arm moves";
  trajectory_msgs::JointTrajectory back;
  back.joint_names = mapping::defaultJointNames();
  trajectory_msgs::JointTrajectoryPoint point;
  point.positions = start;
  point.velocities.assign(6, 0.0);
  point.accelerations.assign(6, 0.0);
  point.time_from_start = ros::Duration(1.5);
  back.points.push_back(point);
  topic.publish(back);
  ASSERT_TRUE(client->waitForResult(ros::Duration(5.0)));
  EXPECT_EQ(client->getState(), State::ABORTED) << client->getState().getText();
  EXPECT_EQ(client->getResult()->error_code, FollowJointTrajectoryResult::PATH_TOLERANCE_VIOLATED);
  EXPECT_NE(client->getResult()->error_string.find("replaced on the robot by a trajectory from the joint_trajectory"),
            std::string::npos)
      << client->getResult()->error_string;
  EXPECT_TRUE(waitFor([&] { return std::abs(robot_under_test->positions()[3] - start[3]) < 0.001 && atRest(); },
                      ros::WallDuration(10.0)))
      << "the topic's trajectory ran";
}

TEST_F(TrajectoryActionTest, GoalsSentAsFastAsAClientCanDoNotFloodTheLog)
{
  LineRecorder<rosgraph_msgs::Log> goal_lines("/rosout", [](const rosgraph_msgs::Log& message, Lines& lines) {
    if (message.msg.rfind("follow_joint_trajectory: executing a goal", 0) == 0 ||
        message.msg.rfind("follow_joint_trajectory: goal ", 0) == 0)
    {
      lines.push_back(message.msg);
    }
  });
  // The driver's log reaches this checker: a goal's end line comes through.
  ASSERT_EQ(sendAndWait(*client, moveBy(0, 0.01, 0.5)), State::SUCCEEDED);
  ASSERT_TRUE(waitFor([&] { return goal_lines.contains("goal succeeded"); }));
  const std::size_t before = goal_lines.count();

  // Each goal replaces the one before: unthrottled, two lines a goal. Fewer goals than the streaming loop's action
  // queue holds; a goal refused for a full queue (a loaded machine) changes nothing here.
  constexpr int GOALS = 20;
  const ros::WallTime first_sent = ros::WallTime::now();
  for (int k = 0; k < GOALS; ++k)
  {
    client->sendGoal(moveBy(0, k % 2 == 0 ? 0.01 : -0.01, 0.5));
  }
  // The last one runs long enough to end in a later second than the burst, so its line gets through with the count
  // of those held back.
  State last = State::REJECTED;
  for (int attempt = 0; attempt < 10 && last == State::REJECTED; ++attempt)
  {
    last = sendAndWait(*client, moveBy(0, 0.01, 1.5), 30.0);
  }
  EXPECT_EQ(last, State::SUCCEEDED) << client->getState().getText();
  EXPECT_TRUE(waitFor([&] { return goal_lines.contains("similar messages suppressed"); }))
      << "the lines held back are counted in the next one";
  const double elapsed = (ros::WallTime::now() - first_sent).toSec();
  const std::size_t lines = goal_lines.count() - before;
  EXPECT_LE(lines, 4 * (static_cast<std::size_t>(std::ceil(elapsed)) + 1))
      << lines << " goal lines in " << elapsed << " s; four a second get through";
}

TEST_F(TrajectoryActionTest, AProtectiveStopAbortsTheGoalWithTheReason)
{
  client->sendGoal(moveBy(5, 0.5, 3.0));
  ASSERT_TRUE(waitFor([&] { return moving(5); })) << "the arm moves";
  EXPECT_TRUE((callService<std_srvs::Trigger>(robot_, "protective_stop").success));
  ASSERT_TRUE(client->waitForResult(ros::Duration(10.0)));
  EXPECT_EQ(client->getState(), State::ABORTED) << client->getState().getText();
  EXPECT_NE(client->getResult()->error_string.find("PROTECTIVE_STOP"), std::string::npos)
      << client->getResult()->error_string;

  // A goal while the robot is held is not run.
  const State held = sendAndWait(*client, moveBy(5, -0.1, 1.0));
  EXPECT_TRUE(held == State::REJECTED || held == State::ABORTED) << held.toString();
  EXPECT_TRUE((callService<std_srvs::Trigger>(robot_, "unlock_protective_stop").success));
  EXPECT_TRUE(waitFor([&] { return !status.latest().safety_stopped; }));
  EXPECT_TRUE((callService<std_srvs::Trigger>(robot_, "resume").success));
  EXPECT_TRUE(waitFor([&] { return status.latest().runtime_state_name == "PLAYING"; }));
}

int main(int argc, char** argv)
{
  return runChecker(argc, argv, "trajectory_action_checker");
}
