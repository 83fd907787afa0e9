// TrajectoryExecution in virtual time: the rules of a trajectory goal's life, from its acceptance to its end, driven by
// scripted robot states (one per 2 ms control step of robot time), robot results and the caller's clock.
#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "ur_reverse_interface/core/execution/trajectory_execution.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
using rtde::OutputVariable;
using rtde::RobotState;
using rtde::RuntimeState;
using Kind = GoalEvent::Kind;

constexpr double STEP = 0.002;
/// The goals' motion: joint 0 from 0 to TARGET rad in DURATION s, from rest to rest.
constexpr double TARGET = 0.2;
constexpr double DURATION = 0.5;

const std::vector<std::string> JOINTS{ "shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
                                       "wrist_1_joint",      "wrist_2_joint",       "wrist_3_joint" };

Vector6d joint0(double value)
{
  Vector6d values{};
  values[0] = value;
  return values;
}

std::vector<TrajectoryPoint> motion()
{
  return { TrajectoryPoint::quinticSpline(joint0(TARGET), {}, {}, DURATION) };
}

/// The minimum-jerk rest-to-rest motion a quintic segment with zero end speeds and accelerations is, at @p time.
double plannedPosition(double time)
{
  const double s = std::min(std::max(time / DURATION, 0.0), 1.0);
  return TARGET * (10 * std::pow(s, 3) - 15 * std::pow(s, 4) + 6 * std::pow(s, 5));
}

double plannedSpeed(double time)
{
  const double s = std::min(std::max(time / DURATION, 0.0), 1.0);
  return TARGET / DURATION * (30 * std::pow(s, 2) - 60 * std::pow(s, 3) + 30 * std::pow(s, 4));
}

/// A robot state with every variable a goal needs: the program plays at full speed, target and actual joint 0 at
/// @p position moving at @p speed.
RobotState stateAt(double timestamp, double position, double speed = 0.0, RuntimeState runtime = RuntimeState::PLAYING)
{
  RobotState state;
  state.timestamp = timestamp;
  state.target_q = state.actual_q = joint0(position);
  state.target_qd = state.actual_qd = joint0(speed);
  state.speed_scaling = 1.0;
  state.target_speed_fraction = 1.0;
  state.runtime_state = static_cast<uint32_t>(runtime);
  state.safety_mode = static_cast<int32_t>(rtde::SafetyMode::NORMAL);
  for (OutputVariable variable :
       { OutputVariable::TIMESTAMP, OutputVariable::TARGET_Q, OutputVariable::TARGET_QD, OutputVariable::ACTUAL_Q,
         OutputVariable::ACTUAL_QD, OutputVariable::SPEED_SCALING, OutputVariable::TARGET_SPEED_FRACTION,
         OutputVariable::RUNTIME_STATE, OutputVariable::SAFETY_MODE })
  {
    state.present |= 1u << static_cast<unsigned>(variable);
  }
  return state;
}

TrajectoryTolerances goalTolerance(double position)
{
  TrajectoryTolerances tolerances;
  tolerances.goal.position.fill(position);
  return tolerances;
}

TrajectoryTolerances pathTolerance(double position)
{
  TrajectoryTolerances tolerances;
  tolerances.path.position.fill(position);
  return tolerances;
}

class TrajectoryExecutionTest : public ::testing::Test
{
protected:
  static TrajectoryExecution::Settings settings(double start_timeout = 2.0)
  {
    TrajectoryExecution::Settings settings;
    settings.joint_names = JOINTS;
    settings.max_points = 100;  // a replaced trajectory's points take at most 10 steps to read away
    settings.start_timeout = start_timeout;
    settings.step_time = STEP;
    return settings;
  }

  /// Records what a call says to do, and sends a start it asks for as the driver would (@p sent).
  void take(const ExecutionEffects& effects)
  {
    events_.insert(events_.end(), effects.events.begin(), effects.events.end());
    cancels_.insert(cancels_.end(), effects.cancel_on_robot.begin(), effects.cancel_on_robot.end());
  }

  /// Accepts goal @p id to start at once and reports its start as @p sent.
  void startNow(uint64_t id, TrajectoryTolerances tolerances = {}, const Status& sent = Status::success())
  {
    const std::optional<TrajectoryStartRequest> start = accept(id, std::nullopt, tolerances);
    ASSERT_TRUE(start.has_value());
    ASSERT_EQ(start->goal, id);
    ASSERT_EQ(start->points.size(), 1u);
    take(execution_.startSent(id, sent));
  }

  /// One robot state per step for @p seconds of robot time, each made by @p make(time since the first), and the
  /// caller's thread settling after each; stops early once the active goal ended.
  template <typename Make>
  void feed(double seconds, Make make)
  {
    const double from = robot_time_;
    const long steps = std::lround(seconds / STEP);
    for (long k = 0; k < steps && execution_.activeGoal() != 0; ++k, robot_time_ += STEP)
    {
      take(execution_.onRobotState(make(robot_time_ - from)));
      settle();
    }
  }

  /// The robot reads START for two steps at rest, then follows the plan from rest to rest, then stands at the end.
  void robotFollowsThePlan(double position_error = 0.0)
  {
    feed(2 * STEP, [&](double) { return stateAt(robot_time_, 0.0); });
    feed(DURATION, [&](double since) {
      return stateAt(robot_time_, plannedPosition(since + STEP) + position_error * since / DURATION,
                     plannedSpeed(since + STEP));
    });
    feed(4 * STEP, [&](double) { return stateAt(robot_time_, TARGET + position_error); });
  }

  /// The robot's (or the driver's) result for goal @p id, and the caller's thread settling after it.
  void report(uint64_t id, TrajectoryResult result, const std::string& reason = "")
  {
    take(execution_.onTrajectoryResult(id, result, reason));
    settle();
  }

  /// Accepts goal @p id to start at @p start_at (at once without it); returns the start it asks for.
  std::optional<TrajectoryStartRequest> accept(uint64_t id, std::optional<double> start_at = std::nullopt,
                                               TrajectoryTolerances tolerances = {})
  {
    std::optional<TrajectoryStartRequest> start;
    take(execution_.accept(id, motion(), tolerances, start_at, start));
    return start;
  }

  void settle(double now = 0.0)
  {
    std::optional<TrajectoryStartRequest> start;
    take(execution_.settle(now, start));
    if (start)
    {
      starts_.push_back(start->goal);
    }
  }

  /// The last event.
  const GoalEvent& last() const
  {
    return events_.back();
  }

  TrajectoryExecution execution_{ settings() };
  double robot_time_ = 1000.0;
  std::vector<GoalEvent> events_;
  std::vector<uint64_t> cancels_;
  std::vector<uint64_t> starts_;
};

void expectEnded(const GoalEvent& event, uint64_t goal, GoalOutcome outcome, GoalError error,
                 const std::string& message_part)
{
  EXPECT_EQ(event.goal, goal);
  EXPECT_EQ(event.kind, Kind::ENDED);
  EXPECT_EQ(event.outcome, outcome) << event.message;
  EXPECT_EQ(event.error, error) << event.message;
  EXPECT_NE(event.message.find(message_part), std::string::npos) << event.message;
}

TEST_F(TrajectoryExecutionTest, AGoalTheRobotRunsAndEndsSucceeds)
{
  startNow(1);
  ASSERT_EQ(events_.size(), 1u);
  EXPECT_EQ(events_[0].kind, Kind::ACCEPTED);
  EXPECT_EQ(events_[0].message, "executing on the robot");
  EXPECT_EQ(execution_.activeGoal(), 1u);
  EXPECT_EQ(execution_.phase(), ActionGoalPhase::RUNNING);
  robotFollowsThePlan();
  EXPECT_EQ(events_.size(), 1u) << "nothing ends it before the robot does (no goal tolerances)";
  report(1, TrajectoryResult::SUCCESS);
  ASSERT_EQ(events_.size(), 2u);
  expectEnded(last(), 1, GoalOutcome::SUCCEEDED, GoalError::NONE, "within the goal tolerances");
  EXPECT_TRUE(cancels_.empty());
  EXPECT_EQ(execution_.activeGoal(), 0u);
  EXPECT_EQ(execution_.phase(), ActionGoalPhase::NONE);
  EXPECT_EQ(execution_.counts().accepted, 1u);
  EXPECT_EQ(execution_.counts().succeeded, 1u);
}

TEST_F(TrajectoryExecutionTest, FeedbackHasAMonitorOncePerFreshRobotState)
{
  startNow(1);
  EXPECT_EQ(execution_.takeFreshMonitor(), nullptr) << "no state yet";
  take(execution_.onRobotState(stateAt(robot_time_, 0.0)));
  const TrajectoryMonitor* monitor = execution_.takeFreshMonitor();
  ASSERT_NE(monitor, nullptr);
  EXPECT_NEAR(monitor->plannedAt(DURATION).positions[0], TARGET, 1e-12);
  EXPECT_EQ(execution_.takeFreshMonitor(), nullptr) << "the same state gives no second feedback";
  take(execution_.onRobotState(stateAt(robot_time_ + STEP, 0.0)));
  EXPECT_NE(execution_.takeFreshMonitor(), nullptr);
}

TEST_F(TrajectoryExecutionTest, AGoalStampedAheadIsAcceptedAtOnceAndStartsAtItsTime)
{
  std::optional<TrajectoryStartRequest> start = accept(1, 50.0);
  EXPECT_FALSE(start.has_value());
  ASSERT_EQ(events_.size(), 1u);
  EXPECT_EQ(last().kind, Kind::ACCEPTED);
  EXPECT_EQ(last().message, "starts at its header.stamp");
  EXPECT_EQ(execution_.phase(), ActionGoalPhase::WAITING_FOR_START);
  EXPECT_DOUBLE_EQ(execution_.secondsUntilStart(49.25), 0.75);
  settle(49.999);
  EXPECT_TRUE(starts_.empty());
  settle(50.0);
  ASSERT_EQ(starts_, std::vector<uint64_t>{ 1 });
  settle(50.1);
  EXPECT_EQ(starts_.size(), 1u) << "one start while it is being sent";
  take(execution_.startSent(1, Status::success()));
  EXPECT_EQ(execution_.phase(), ActionGoalPhase::RUNNING);
  robotFollowsThePlan();
  report(1, TrajectoryResult::SUCCESS);
  expectEnded(last(), 1, GoalOutcome::SUCCEEDED, GoalError::NONE, "within the goal tolerances");
}

TEST_F(TrajectoryExecutionTest, ADelayedGoalTheDriverCannotStartIsAbortedWithInvalidGoal)
{
  accept(1, 5.0);
  settle(5.0);
  take(execution_.startSent(1, Status::failure("the robot program is not connected")));
  expectEnded(last(), 1, GoalOutcome::ABORTED, GoalError::INVALID_GOAL,
              "the trajectory could not start: the robot program is not connected");
  EXPECT_TRUE(cancels_.empty());
}

TEST_F(TrajectoryExecutionTest, ADelayedGoalCanceledWhileItsStartIsSentHasWhatStartedCanceledOnTheRobot)
{
  accept(1, 5.0);
  settle(5.0);
  ASSERT_EQ(starts_.size(), 1u);
  take(execution_.cancel(1));
  expectEnded(last(), 1, GoalOutcome::CANCELED, GoalError::NONE, "canceled before it started");
  EXPECT_TRUE(cancels_.empty());
  take(execution_.startSent(1, Status::success()));
  EXPECT_EQ(cancels_, std::vector<uint64_t>{ 1 }) << "what started must not run for nobody";
  EXPECT_EQ(execution_.activeGoal(), 0u);
}

TEST_F(TrajectoryExecutionTest, LeavingThePathToleranceAbortsAndCancelsOnTheRobot)
{
  startNow(1, pathTolerance(0.01));
  robotFollowsThePlan(0.05);
  expectEnded(last(), 1, GoalOutcome::ABORTED, GoalError::PATH_TOLERANCE_VIOLATED, "; the trajectory was canceled");
  EXPECT_EQ(cancels_, std::vector<uint64_t>{ 1 });
  EXPECT_EQ(execution_.counts().aborted, 1u);
}

TEST_F(TrajectoryExecutionTest, MissingTheGoalToleranceOnceTheRobotEndedAbortsWithoutACancel)
{
  startNow(1, goalTolerance(0.01));
  robotFollowsThePlan(0.05);
  EXPECT_EQ(events_.size(), 1u) << "without a goal time the robot's end is awaited";
  report(1, TrajectoryResult::SUCCESS);
  ASSERT_EQ(events_.size(), 2u);
  EXPECT_EQ(last().kind, Kind::ENDED);
  EXPECT_EQ(last().outcome, GoalOutcome::ABORTED);
  EXPECT_EQ(last().error, GoalError::GOAL_TOLERANCE_VIOLATED) << last().message;
  EXPECT_EQ(last().message.find("canceled"), std::string::npos) << last().message;
  EXPECT_TRUE(cancels_.empty()) << "nothing is canceled for a trajectory the robot ended";
}

TEST_F(TrajectoryExecutionTest, JointsOutsideTheGoalToleranceAfterTheGoalTimeAbortTheGoalAndCancelIt)
{
  TrajectoryTolerances tolerances = goalTolerance(0.01);
  tolerances.goal_time = 0.1;
  startNow(1, tolerances);
  robotFollowsThePlan(0.05);
  feed(0.2, [&](double) { return stateAt(robot_time_, TARGET + 0.05); });
  ASSERT_EQ(events_.size(), 2u) << "the robot has not ended it, yet the goal time is over";
  expectEnded(last(), 1, GoalOutcome::ABORTED, GoalError::GOAL_TOLERANCE_VIOLATED, "; the trajectory was canceled");
  EXPECT_EQ(cancels_, std::vector<uint64_t>{ 1 });
}

TEST_F(TrajectoryExecutionTest, WithGoalPositionsCheckedAGoalSucceedsAtThePlannedEndBeforeTheRobotReports)
{
  TrajectoryTolerances tolerances = goalTolerance(0.01);
  tolerances.goal_time = 0.5;
  startNow(1, tolerances);
  robotFollowsThePlan();
  ASSERT_EQ(events_.size(), 2u);
  expectEnded(last(), 1, GoalOutcome::SUCCEEDED, GoalError::NONE, "within the goal tolerances");
  EXPECT_TRUE(cancels_.empty());
}

TEST_F(TrajectoryExecutionTest, AClientsCancelGoesToTheRobotAndItsAnswerEndsTheGoalCanceled)
{
  startNow(1);
  feed(0.1, [&](double) { return stateAt(robot_time_, 0.0); });
  take(execution_.cancel(1));
  EXPECT_EQ(cancels_, std::vector<uint64_t>{ 1 });
  EXPECT_EQ(events_.size(), 1u) << "the goal waits for the robot's answer";
  report(1, TrajectoryResult::CANCELED);
  expectEnded(last(), 1, GoalOutcome::CANCELED, GoalError::NONE, "canceled on the robot");
  take(execution_.cancel(1));
  EXPECT_EQ(cancels_.size(), 1u) << "a cancel for an ended goal does nothing";
}

TEST_F(TrajectoryExecutionTest, ACancelTheRobotCannotAnswerEndsTheGoalWithTheDriversReason)
{
  startNow(1);
  take(execution_.cancel(1));
  report(1, TrajectoryResult::FAILURE, "the robot did not answer the CANCEL in 1 s");
  expectEnded(last(), 1, GoalOutcome::ABORTED, GoalError::PATH_TOLERANCE_VIOLATED,
              "the robot did not answer the CANCEL in 1 s");
}

TEST_F(TrajectoryExecutionTest, ANewGoalReplacesTheRunningOneOnceItsStartIsSent)
{
  startNow(1, pathTolerance(0.01));
  feed(0.1, [&](double since) { return stateAt(robot_time_, plannedPosition(since), plannedSpeed(since)); });
  std::optional<TrajectoryStartRequest> start = accept(2);
  ASSERT_TRUE(start.has_value());
  EXPECT_EQ(events_.size(), 1u) << "the running goal is superseded, not ended, while the new start is sent";
  // Meanwhile the robot stops the old trajectory far off its path, and answers CANCELED for it: neither is held
  // against the old goal.
  feed(0.02, [&](double) { return stateAt(robot_time_, 0.1, 0.2); });
  take(execution_.onTrajectoryResult(1, TrajectoryResult::CANCELED, ""));
  EXPECT_EQ(events_.size(), 1u);
  take(execution_.startSent(2, Status::success()));
  ASSERT_EQ(events_.size(), 3u);
  EXPECT_EQ(events_[1].goal, 2u);
  EXPECT_EQ(events_[1].kind, Kind::ACCEPTED);
  expectEnded(events_[2], 1, GoalOutcome::CANCELED, GoalError::NONE, "replaced by a newer goal");
  EXPECT_EQ(execution_.activeGoal(), 2u);
  EXPECT_TRUE(cancels_.empty()) << "the robot replaces a trajectory by itself";
}

TEST_F(TrajectoryExecutionTest, TheRobotsCancelOfASupersededGoalEndsItReplacedEvenBeforeTheNewStartReturns)
{
  startNow(1);
  accept(2);
  report(1, TrajectoryResult::CANCELED);
  ASSERT_EQ(events_.size(), 2u);
  expectEnded(last(), 1, GoalOutcome::CANCELED, GoalError::NONE, "replaced by a newer goal");
  take(execution_.startSent(2, Status::success()));
  EXPECT_EQ(last().goal, 2u);
  EXPECT_EQ(last().kind, Kind::ACCEPTED);
  EXPECT_EQ(last().point_count, 1u);
  EXPECT_EQ(execution_.activeGoal(), 2u);
}

TEST_F(TrajectoryExecutionTest, AResultForAGoalWhoseStartIsBeingSentIsKeptForItsEnd)
{
  accept(1);
  take(execution_.onRobotState(stateAt(robot_time_, TARGET)));
  const ExecutionEffects answered = execution_.onTrajectoryResult(1, TrajectoryResult::SUCCESS, "");
  EXPECT_TRUE(answered.wake);
  take(answered);
  take(execution_.startSent(1, Status::success()));
  settle();
  ASSERT_EQ(events_.size(), 2u);
  expectEnded(last(), 1, GoalOutcome::SUCCEEDED, GoalError::NONE, "within the goal tolerances");
}

TEST_F(TrajectoryExecutionTest, AClientsCancelWhileTheStartIsSentGoesToTheRobotOnceItStarted)
{
  accept(1);
  take(execution_.cancel(1));
  EXPECT_TRUE(cancels_.empty()) << "nothing to cancel on the robot before its START is queued";
  take(execution_.startSent(1, Status::success()));
  EXPECT_EQ(cancels_, std::vector<uint64_t>{ 1 });
  report(1, TrajectoryResult::CANCELED);
  expectEnded(last(), 1, GoalOutcome::CANCELED, GoalError::NONE, "canceled on the robot");
}

TEST_F(TrajectoryExecutionTest, AGoalToStartAtOnceEndsADelayedOneThatStillWaitsWithoutACancel)
{
  std::optional<TrajectoryStartRequest> start = accept(1, 30.0);
  start = accept(2);
  ASSERT_EQ(events_.size(), 2u);
  expectEnded(last(), 1, GoalOutcome::CANCELED, GoalError::NONE, "replaced by a newer goal");
  EXPECT_TRUE(cancels_.empty()) << "nothing of the delayed goal reached the robot";
  ASSERT_TRUE(start.has_value());
  EXPECT_EQ(start->goal, 2u);
}

TEST_F(TrajectoryExecutionTest, ANewGoalTheDriverRefusesIsRejectedAndTheRunningOneIsJudgedAgain)
{
  startNow(1, pathTolerance(0.01));
  accept(2);
  take(execution_.startSent(2, Status::failure("3 actions are already waiting to be sent")));
  ASSERT_EQ(events_.size(), 2u);
  EXPECT_EQ(last().goal, 2u);
  EXPECT_EQ(last().kind, Kind::REJECTED);
  EXPECT_EQ(last().error, GoalError::INVALID_GOAL);
  EXPECT_EQ(last().message, "3 actions are already waiting to be sent");
  EXPECT_EQ(execution_.activeGoal(), 1u);
  robotFollowsThePlan(0.05);
  expectEnded(last(), 1, GoalOutcome::ABORTED, GoalError::PATH_TOLERANCE_VIOLATED, "the trajectory was canceled");
}

TEST_F(TrajectoryExecutionTest, ADelayedGoalEndsTheRunningOneAtOnceAndCancelsItOnTheRobot)
{
  startNow(1);
  accept(2, 30.0);
  ASSERT_EQ(events_.size(), 3u);
  expectEnded(events_[1], 1, GoalOutcome::CANCELED, GoalError::NONE, "replaced by a newer goal");
  EXPECT_EQ(events_[2].goal, 2u);
  EXPECT_EQ(events_[2].kind, Kind::ACCEPTED);
  EXPECT_EQ(cancels_, std::vector<uint64_t>{ 1 });
}

TEST_F(TrajectoryExecutionTest, WhatTheRobotReportsDecidesHowTheGoalEnds)
{
  struct Case
  {
    TrajectoryResult result;
    std::string reason;
    GoalError error;
    std::string says;
  };
  const Case cases[] = {
    { TrajectoryResult::FAILURE, "", GoalError::INVALID_GOAL, "the robot program reported FAILURE" },
    { TrajectoryResult::FAILURE, "the robot is in a protective stop", GoalError::PATH_TOLERANCE_VIOLATED,
      "the robot is in a protective stop" },
    { TrajectoryResult::FAILURE, "the robot program disconnected", GoalError::PATH_TOLERANCE_VIOLATED,
      "the robot program disconnected" },
    { TrajectoryResult::CANCELED, "", GoalError::PATH_TOLERANCE_VIOLATED, "another request to the driver ended it" },
  };
  uint64_t id = 0;
  for (const Case& c : cases)
  {
    startNow(++id);
    report(id, c.result, c.reason);
    expectEnded(last(), id, GoalOutcome::ABORTED, c.error, c.says);
  }
  EXPECT_TRUE(cancels_.empty());
}

TEST_F(TrajectoryExecutionTest, ATrajectoryFromATopicAbortsTheGoal)
{
  startNow(1);
  take(execution_.onOtherTrajectoryStarted());
  expectEnded(last(), 1, GoalOutcome::ABORTED, GoalError::PATH_TOLERANCE_VIOLATED, "joint_trajectory topic");
  EXPECT_TRUE(cancels_.empty());
}

TEST_F(TrajectoryExecutionTest, ARobotThatNeitherStartsNorReportsIsAbortedAfterTheStartTimeoutAndCanceled)
{
  startNow(1);
  // The program paused: its time does not count.
  feed(10.0, [&](double) { return stateAt(robot_time_, 0.0, 0.0, RuntimeState::PAUSED); });
  EXPECT_EQ(execution_.activeGoal(), 1u) << "a paused program holds the goal";
  const double playing_since = robot_time_;
  feed(3.0, [&](double) { return stateAt(robot_time_, 0.0); });
  // The plan's own departure, 2 s of start timeout, 10 steps to read away a replaced trajectory's 100 points.
  const double departure = TrajectoryMonitor(motion(), {}, {}, JOINTS).departureTime();
  EXPECT_GT(departure, 0.0);
  EXPECT_NEAR(robot_time_ - playing_since, departure + 2.0 + 10 * STEP, 1.5 * STEP);
  expectEnded(last(), 1, GoalOutcome::ABORTED, GoalError::PATH_TOLERANCE_VIOLATED, "; the trajectory was canceled");
  EXPECT_EQ(cancels_, std::vector<uint64_t>{ 1 });
}

TEST_F(TrajectoryExecutionTest, AnArmThatNeverComesToRestForTheNewGoalIsAbortedAfterTheStartTimeout)
{
  startNow(1);
  feed(1.9, [&](double since) { return stateAt(robot_time_, 0.1 * since, 0.1); });
  EXPECT_EQ(events_.size(), 1u);
  feed(0.2, [&](double since) { return stateAt(robot_time_, 0.19 + 0.1 * since, 0.1); });
  expectEnded(last(), 1, GoalOutcome::ABORTED, GoalError::PATH_TOLERANCE_VIOLATED, "; the trajectory was canceled");
  EXPECT_EQ(cancels_, std::vector<uint64_t>{ 1 });
}

TEST_F(TrajectoryExecutionTest, ARobotStateThatEndsAGoalOrItsStartWatchWakesTheCallersThread)
{
  startNow(1, pathTolerance(0.01));
  take(execution_.onRobotState(stateAt(robot_time_, 0.0)));
  robot_time_ += STEP;
  const ExecutionEffects on_plan = execution_.onRobotState(stateAt(robot_time_, 0.0));
  EXPECT_FALSE(on_plan.wake) << "a state that changes nothing needs no wake-up";
  robot_time_ += STEP;
  const ExecutionEffects off_path = execution_.onRobotState(stateAt(robot_time_, 0.5, 0.0));
  EXPECT_TRUE(off_path.wake) << "the monitor's verdict is for the thread to settle";
  EXPECT_TRUE(execution_.onRobotStateStream(false).wake);
}

TEST_F(TrajectoryExecutionTest, APausedRobotHoldsThePlansTimeSoTheGoalStillSucceeds)
{
  startNow(1, pathTolerance(0.02));
  feed(2 * STEP, [&](double) { return stateAt(robot_time_, 0.0); });
  feed(DURATION / 2,
       [&](double since) { return stateAt(robot_time_, plannedPosition(since + STEP), plannedSpeed(since + STEP)); });
  const double held = plannedPosition(DURATION / 2);
  feed(3.0, [&](double) { return stateAt(robot_time_, held, 0.0, RuntimeState::PAUSED); });
  feed(DURATION / 2, [&](double since) {
    return stateAt(robot_time_, plannedPosition(DURATION / 2 + since + STEP),
                   plannedSpeed(DURATION / 2 + since + STEP));
  });
  feed(4 * STEP, [&](double) { return stateAt(robot_time_, TARGET); });
  EXPECT_EQ(events_.size(), 1u) << (events_.size() > 1 ? last().message : "");
  report(1, TrajectoryResult::SUCCESS);
  expectEnded(last(), 1, GoalOutcome::SUCCEEDED, GoalError::NONE, "within the goal tolerances");
}

TEST_F(TrajectoryExecutionTest, AReplacingGoalStartsItsPlanFromWhereTheRobotStoppedThePreviousOne)
{
  startNow(1, pathTolerance(0.01));
  // The robot still stops what ran before: the plan waits for the arm at rest, then starts there.
  feed(0.05, [&](double since) { return stateAt(robot_time_, 0.05 + 0.1 * since, 0.1); });
  EXPECT_EQ(execution_.takeFreshMonitor(), nullptr) << "no plan is followed while the arm still moves";
  feed(2 * STEP, [&](double) { return stateAt(robot_time_, 0.06); });
  const TrajectoryMonitor* monitor = execution_.takeFreshMonitor();
  ASSERT_NE(monitor, nullptr);
  EXPECT_DOUBLE_EQ(monitor->plannedAt(0.0).positions[0], 0.06);
  EXPECT_EQ(events_.size(), 1u);
}

TEST_F(TrajectoryExecutionTest, ARobotsEndWhileItsStateIsNotReadCannotBeChecked)
{
  startNow(1);
  robotFollowsThePlan();
  take(execution_.onRobotStateStream(false));
  report(1, TrajectoryResult::SUCCESS);
  expectEnded(last(), 1, GoalOutcome::ABORTED, GoalError::GOAL_TOLERANCE_VIOLATED, "RTDE stream down");
}

TEST_F(TrajectoryExecutionTest, ARobotsEndBeforeAnyOfItsStatesCannotBeChecked)
{
  take(execution_.onRobotStateStream(true));
  startNow(1);
  report(1, TrajectoryResult::SUCCESS);
  expectEnded(last(), 1, GoalOutcome::ABORTED, GoalError::GOAL_TOLERANCE_VIOLATED, "before any of its states");
}

TEST_F(TrajectoryExecutionTest, AVeryShortTrajectoryEndedBeforeAStateAtRestIsJudgedOnTheLatestState)
{
  startNow(1, goalTolerance(0.01));
  feed(0.02, [&](double) { return stateAt(robot_time_, TARGET, 0.01); });  // never at rest: no monitor yet
  report(1, TrajectoryResult::SUCCESS);
  expectEnded(last(), 1, GoalOutcome::SUCCEEDED, GoalError::NONE, "within the goal tolerances");
}

TEST_F(TrajectoryExecutionTest, AStateStreamThatStopsOnceTheRobotEndedLeavesTheGoalOutsideItsTolerancesAborted)
{
  TrajectoryTolerances tolerances = goalTolerance(0.01);
  tolerances.goal_time = 5.0;  // the joints may take 5 s beyond the plan to settle
  startNow(1, tolerances);
  robotFollowsThePlan(0.05);
  report(1, TrajectoryResult::SUCCESS);
  EXPECT_EQ(events_.size(), 1u) << "still settling within the goal time";
  take(execution_.onRobotStateStream(false));
  settle();
  expectEnded(last(), 1, GoalOutcome::ABORTED, GoalError::GOAL_TOLERANCE_VIOLATED, "RTDE stream down");
}

TEST_F(TrajectoryExecutionTest, ShutdownAbortsAWaitingDelayedGoalWithoutACancel)
{
  accept(1, 30.0);
  take(execution_.shutdown());
  expectEnded(last(), 1, GoalOutcome::ABORTED, GoalError::PATH_TOLERANCE_VIOLATED, "the driver shut down");
  EXPECT_TRUE(cancels_.empty());
  settle(31.0);
  EXPECT_TRUE(starts_.empty()) << "nothing starts after shutdown";
  EXPECT_EQ(execution_.counts().accepted, 1u);
  EXPECT_EQ(execution_.counts().aborted, 1u);
}

TEST_F(TrajectoryExecutionTest, ShutdownAbortsTheRunningGoalAndCancelsIt)
{
  startNow(1);
  take(execution_.shutdown());
  expectEnded(last(), 1, GoalOutcome::ABORTED, GoalError::PATH_TOLERANCE_VIOLATED, "the driver shut down");
  EXPECT_EQ(cancels_, std::vector<uint64_t>{ 1 });
  std::optional<TrajectoryStartRequest> start = accept(2);
  EXPECT_FALSE(start.has_value());
  EXPECT_EQ(last().goal, 2u);
  EXPECT_EQ(last().kind, Kind::REJECTED);
  EXPECT_EQ(last().message, "the driver shut down");
}

TEST_F(TrajectoryExecutionTest, AStartSentWhileTheDriverShutDownIsAbortedAndCanceled)
{
  accept(1);
  take(execution_.shutdown());
  EXPECT_TRUE(events_.empty());
  take(execution_.startSent(1, Status::success()));
  ASSERT_EQ(events_.size(), 2u);
  EXPECT_EQ(events_[0].kind, Kind::ACCEPTED);
  expectEnded(events_[1], 1, GoalOutcome::ABORTED, GoalError::PATH_TOLERANCE_VIOLATED, "the driver shut down");
  EXPECT_EQ(cancels_, std::vector<uint64_t>{ 1 });
}

TEST_F(TrajectoryExecutionTest, AResultForAGoalThatEndedAlreadyChangesNothing)
{
  startNow(1);
  take(execution_.onOtherTrajectoryStarted());
  const std::size_t before = events_.size();
  take(execution_.onTrajectoryResult(1, TrajectoryResult::CANCELED, ""));
  report(7, TrajectoryResult::SUCCESS);
  EXPECT_EQ(events_.size(), before);
}

TEST(GoalChecks, AGoalNeedsEveryVariableItIsFollowedByAndATimeZeroStartNeedsTheArmAtRest)
{
  RobotState state = stateAt(1.0, 0.0);
  EXPECT_EQ(missingGoalVariables(state), "");
  state.present &= ~(1u << static_cast<unsigned>(OutputVariable::TARGET_SPEED_FRACTION));
  state.present &= ~(1u << static_cast<unsigned>(OutputVariable::ACTUAL_QD));
  EXPECT_EQ(missingGoalVariables(state), "actual_qd, target_speed_fraction");
  std::vector<TrajectoryPoint> from_here{ TrajectoryPoint::quinticSpline(joint0(0.0), {}, {}, 0.0),
                                          TrajectoryPoint::quinticSpline(joint0(TARGET), {}, {}, 1.0) };
  EXPECT_EQ(goalStartRefusal(from_here, stateAt(1.0, 0.0)), "");
  EXPECT_NE(goalStartRefusal(from_here, stateAt(1.0, 0.0, 0.1)).find("the arm moves"), std::string::npos);
  EXPECT_EQ(goalStartRefusal(motion(), stateAt(1.0, 0.0, 0.1)), "") << "a first point with a duration starts anywhere";
  RobotState without_target = stateAt(1.0, 0.3);
  without_target.target_q = joint0(0.1);
  EXPECT_DOUBLE_EQ(trajectoryStartOf(without_target)[0], 0.1);
  without_target.present &= ~(1u << static_cast<unsigned>(OutputVariable::TARGET_Q));
  EXPECT_DOUBLE_EQ(trajectoryStartOf(without_target)[0], 0.3);
}

}  // namespace
}  // namespace core
}  // namespace ur_reverse_interface
