// TrajectoryStartWatch in the robot's own time: a scripted stream of RTDE states, as a robot that reads a trajectory's
// points and then neither moves nor answers would send them.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <string>

#include "ur_reverse_interface/core/execution/trajectory_start_watch.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
using rtde::OutputVariable;
using rtde::RobotState;
using rtde::RuntimeState;
using rtde::SafetyMode;

constexpr double STEP = 0.002;

/// A state of a robot whose program plays at full speed in NORMAL safety mode, at robot time @p timestamp.
RobotState playing(double timestamp)
{
  RobotState state;
  state.timestamp = timestamp;
  state.runtime_state = static_cast<uint32_t>(RuntimeState::PLAYING);
  state.safety_mode = static_cast<int32_t>(SafetyMode::NORMAL);
  state.speed_scaling = 1.0;
  state.target_speed_fraction = 1.0;
  for (OutputVariable variable :
       { OutputVariable::TIMESTAMP, OutputVariable::RUNTIME_STATE, OutputVariable::SAFETY_MODE,
         OutputVariable::SPEED_SCALING, OutputVariable::TARGET_SPEED_FRACTION })
  {
    state.present |= 1u << static_cast<unsigned>(variable);
  }
  return state;
}

/// Feeds @p watch one state per robot step from robot time @p time for @p seconds, each made by @p make from the
/// playing state at its time; returns the robot time at which it became overdue, NaN if it did not.
template <typename Make>
double feed(TrajectoryStartWatch& watch, double& time, double seconds, TrajectoryStartStage stage,
            double planned_departure, Make make)
{
  const long steps = std::lround(seconds / STEP);
  for (long k = 0; k < steps; ++k, time += STEP)
  {
    if (watch.onRobotState(make(playing(time)), stage, planned_departure))
    {
      return time;
    }
  }
  return std::nan("");
}

RobotState asIs(RobotState state)
{
  return state;
}

TEST(TrajectoryStartWatch, ARobotThatNeverLeavesTheStartIsOverdueTheTimeoutAfterThePlannedDeparture)
{
  TrajectoryStartWatch watch(2.0);
  double time = 1000.0;
  // The plan itself holds the start for 1.5 s: nothing is overdue before 1.5 s + 2 s.
  EXPECT_TRUE(std::isnan(feed(watch, time, 3.4, TrajectoryStartStage::DEPARTURE, 1.5, asIs)));
  EXPECT_FALSE(watch.overdue());
  EXPECT_EQ(watch.reason(), "");
  const double overdue_at = feed(watch, time, 1.0, TrajectoryStartStage::DEPARTURE, 1.5, asIs);
  ASSERT_FALSE(std::isnan(overdue_at));
  EXPECT_NEAR(overdue_at - 1000.0, 3.5, 2 * STEP);
  EXPECT_TRUE(watch.overdue());
  EXPECT_NE(watch.reason().find("did not start the trajectory"), std::string::npos) << watch.reason();
  EXPECT_NE(watch.reason().find("2 s"), std::string::npos) << watch.reason();
  EXPECT_NE(watch.reason().find("no result"), std::string::npos) << watch.reason();
  // It stays overdue.
  EXPECT_TRUE(watch.onRobotState(playing(time + 1.0), TrajectoryStartStage::DEPARTURE, 1.5));
}

TEST(TrajectoryStartWatch, AnArmThatNeverComesToRestIsOverdueTheTimeoutAfterTheWaitBegan)
{
  TrajectoryStartWatch watch(2.0);
  double time = 0.0;
  const double overdue_at = feed(watch, time, 5.0, TrajectoryStartStage::ARM_AT_REST, 0.0, asIs);
  ASSERT_FALSE(std::isnan(overdue_at));
  EXPECT_NEAR(overdue_at, 2.0, 2 * STEP);
  EXPECT_NE(watch.reason().find("did not come to rest"), std::string::npos) << watch.reason();
}

TEST(TrajectoryStartWatch, APausedProgramASafetyStopOrASliderAtZeroStopTheCount)
{
  const auto paused = [](RobotState state) {
    state.runtime_state = static_cast<uint32_t>(RuntimeState::PAUSED);
    return state;
  };
  const auto pausing = [](RobotState state) {
    state.runtime_state = static_cast<uint32_t>(RuntimeState::PAUSING);
    return state;
  };
  const auto protective_stop = [](RobotState state) {
    state.safety_mode = static_cast<int32_t>(SafetyMode::PROTECTIVE_STOP);
    return state;
  };
  const auto slider_at_zero = [](RobotState state) {
    state.target_speed_fraction = 0.0;
    return state;
  };
  TrajectoryStartWatch watch(2.0);
  double time = 0.0;
  EXPECT_TRUE(std::isnan(feed(watch, time, 1.0, TrajectoryStartStage::DEPARTURE, 0.0, asIs)));
  for (const auto& hold : { +paused, +pausing, +protective_stop, +slider_at_zero })
  {
    EXPECT_TRUE(std::isnan(feed(watch, time, 60.0, TrajectoryStartStage::DEPARTURE, 0.0, hold)));
  }
  EXPECT_NEAR(watch.waited(), 1.0, 2 * STEP) << "only the playing second counted";
  const double resumed = time;
  const double overdue_at = feed(watch, time, 2.0, TrajectoryStartStage::DEPARTURE, 0.0, asIs);
  ASSERT_FALSE(std::isnan(overdue_at));
  EXPECT_NEAR(overdue_at - resumed, 1.0, 2 * STEP) << "the second playing second after the holds";
}

TEST(TrajectoryStartWatch, ASlowedRobotIsGivenTheTimeItsSlowedPlanTakes)
{
  const auto half_speed = [](RobotState state) {
    state.target_speed_fraction = 0.5;
    return state;
  };
  TrajectoryStartWatch watch(1.0);
  double time = 0.0;
  const double overdue_at = feed(watch, time, 10.0, TrajectoryStartStage::DEPARTURE, 1.0, half_speed);
  ASSERT_FALSE(std::isnan(overdue_at));
  EXPECT_NEAR(overdue_at, 4.0, 2 * STEP) << "(1 s departure + 1 s) at half speed";
}

TEST(TrajectoryStartWatch, ANewStageStartsTheCountAgain)
{
  TrajectoryStartWatch watch(2.0);
  double time = 0.0;
  EXPECT_TRUE(std::isnan(feed(watch, time, 1.8, TrajectoryStartStage::ARM_AT_REST, 0.0, asIs)));
  // At rest now: the plan's wait at its start is counted from here.
  EXPECT_TRUE(std::isnan(feed(watch, time, 1.8, TrajectoryStartStage::DEPARTURE, 0.0, asIs)));
  EXPECT_LT(watch.waited(), 2.0);
  EXPECT_FALSE(std::isnan(feed(watch, time, 0.5, TrajectoryStartStage::DEPARTURE, 0.0, asIs)));
}

TEST(TrajectoryStartWatch, ATimestampThatStandsStillCountsNothingAndOneBackInTimeIsTheNewBase)
{
  TrajectoryStartWatch watch(0.5);
  EXPECT_FALSE(watch.onRobotState(playing(10.0), TrajectoryStartStage::DEPARTURE));
  for (int k = 0; k < 1000; ++k)
  {
    EXPECT_FALSE(watch.onRobotState(playing(10.0), TrajectoryStartStage::DEPARTURE));
  }
  EXPECT_FALSE(watch.onRobotState(playing(std::nan("")), TrajectoryStartStage::DEPARTURE));
  EXPECT_DOUBLE_EQ(watch.waited(), 0.0);
  // A stream whose clock started again (the controller restarted): counted on from its new time, at once.
  EXPECT_FALSE(watch.onRobotState(playing(2.0), TrajectoryStartStage::DEPARTURE));
  EXPECT_DOUBLE_EQ(watch.waited(), 0.0);
  EXPECT_FALSE(watch.onRobotState(playing(2.3), TrajectoryStartStage::DEPARTURE));
  EXPECT_NEAR(watch.waited(), 0.3, 1e-9);
  EXPECT_TRUE(watch.onRobotState(playing(2.6), TrajectoryStartStage::DEPARTURE));
}

TEST(TrajectoryStartWatch, TheRobotIsGivenTheTimeToReadAwayTheLeftoverPointsOfAReplacedTrajectory)
{
  // A replaced trajectory of up to 10000 points: the program reads away 10 a step, 8 s on a CB3.
  const double leftover = leftoverPointsAllowance(10000, 0.008);
  EXPECT_DOUBLE_EQ(leftover, 8.0);
  EXPECT_DOUBLE_EQ(leftoverPointsAllowance(10001, 0.002), 1001 * 0.002);
  TrajectoryStartWatch watch(1.0, leftover);
  double time = 0.0;
  EXPECT_TRUE(std::isnan(feed(watch, time, 9.4, TrajectoryStartStage::DEPARTURE, 0.5, asIs)));
  const double overdue_at = feed(watch, time, 1.0, TrajectoryStartStage::DEPARTURE, 0.5, asIs);
  ASSERT_FALSE(std::isnan(overdue_at));
  EXPECT_NEAR(overdue_at, 0.5 + 8.0 + 1.0, 2 * STEP);
  EXPECT_NE(watch.reason().find("read away a replaced trajectory's points (8 s)"), std::string::npos) << watch.reason();
  // Only the wait for the departure: an arm that does not come to rest is not reading points.
  TrajectoryStartWatch not_at_rest(1.0, leftover);
  time = 0.0;
  EXPECT_NEAR(feed(not_at_rest, time, 3.0, TrajectoryStartStage::ARM_AT_REST, 0.0, asIs), 1.0, 2 * STEP);
}

TEST(TrajectoryStartWatch, TheRobotProgramReadsAwayAsManyPointsAStepAsTheAllowanceCounts)
{
  std::ifstream file(ROBOT_PROGRAM_PATH);
  ASSERT_TRUE(file) << ROBOT_PROGRAM_PATH;
  const std::string program((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
  EXPECT_NE(program.find("\nREADS_PER_STEP = " + std::to_string(ROBOT_PROGRAM_DISCARDS_PER_STEP) + "\n"),
            std::string::npos);
}

}  // namespace
}  // namespace core
}  // namespace ur_reverse_interface
