// Tests of which robot states the driver acts on and of the safety stop's debounce: states in, verdicts out, no
// thread or clock.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "ur_reverse_interface/core/driver/robot_state_screen.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
using rtde::OutputVariable;
using rtde::RobotState;
using rtde::SafetyMode;

/// A state at @p timestamp with joint positions, velocities and a safety mode.
RobotState stateAt(double timestamp, SafetyMode mode = SafetyMode::NORMAL)
{
  RobotState state;
  state.timestamp = timestamp;
  state.actual_q = { 0.1, -1.5, 1.5, -1.5, -1.5, 0.0 };
  state.safety_mode = static_cast<int32_t>(mode);
  for (const OutputVariable variable :
       { OutputVariable::TIMESTAMP, OutputVariable::ACTUAL_Q, OutputVariable::ACTUAL_QD, OutputVariable::SAFETY_MODE })
  {
    state.present |= 1u << static_cast<unsigned>(variable);
  }
  return state;
}

TEST(RobotStateScreen, AStateWithANaNOrInfiniteValueIsNotActedOn)
{
  RobotStateScreen screen(10);
  EXPECT_TRUE(screen.onState(stateAt(0.002)).usable());
  RobotState nan_joint = stateAt(0.004);
  nan_joint.actual_q[3] = std::nan("");
  EXPECT_EQ(screen.onState(nan_joint).refusal, StateRefusal::NON_FINITE);
  RobotState infinite_speed = stateAt(0.006);
  infinite_speed.actual_qd[0] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(screen.onState(infinite_speed).refusal, StateRefusal::NON_FINITE);
  RobotState nan_time = stateAt(0.0);
  nan_time.timestamp = std::nan("");
  EXPECT_EQ(screen.onState(nan_time).refusal, StateRefusal::NON_FINITE);
  RobotState absent = stateAt(0.008);
  absent.target_q[0] = std::nan("");  // not in the recipe: not looked at
  EXPECT_TRUE(screen.onState(absent).usable());
}

TEST(RobotStateScreen, ATimestampNotAfterTheLastUsableOneIsNotActedOnUntilANewStream)
{
  RobotStateScreen screen(10);
  EXPECT_TRUE(screen.onState(stateAt(1.000)).usable());
  EXPECT_EQ(screen.onState(stateAt(1.000)).refusal, StateRefusal::NOT_AFTER_THE_LAST) << "the same again";
  EXPECT_EQ(screen.onState(stateAt(0.500)).refusal, StateRefusal::NOT_AFTER_THE_LAST) << "backwards";
  EXPECT_TRUE(screen.onState(stateAt(1.002)).usable()) << "after the last usable one, not after the refused one";
  RobotState nan_joint = stateAt(2.0);
  nan_joint.actual_q[0] = std::nan("");
  EXPECT_FALSE(screen.onState(nan_joint).usable());
  EXPECT_TRUE(screen.onState(stateAt(1.004)).usable()) << "a refused state's timestamp does not count";
  screen.onNewStream();
  EXPECT_TRUE(screen.onState(stateAt(0.002)).usable()) << "a restarted controller counts from zero";
}

TEST(RobotStateScreen, AUsableStateSaysHowLongAfterTheUsableOneBeforeItCame)
{
  RobotStateScreen screen(10);
  EXPECT_FALSE(screen.onState(stateAt(1.000)).since_last.has_value()) << "the stream's first";
  EXPECT_DOUBLE_EQ(screen.onState(stateAt(1.002)).since_last.value_or(-1.0), 0.002);
  EXPECT_FALSE(screen.onState(stateAt(0.5)).since_last.has_value()) << "out of order: not usable";
  RobotState nan_joint = stateAt(1.004);
  nan_joint.actual_q[0] = std::nan("");
  EXPECT_FALSE(screen.onState(nan_joint).since_last.has_value());
  EXPECT_DOUBLE_EQ(screen.onState(stateAt(1.006)).since_last.value_or(-1.0), 0.004) << "from the last usable one";
  screen.onNewStream();
  EXPECT_FALSE(screen.onState(stateAt(0.002)).since_last.has_value()) << "a new stream's first";
}

TEST(RobotStateScreen, AStopBeginsAtOnceAndEndsAfterItsReleaseCountOfStatesThatAllowMotion)
{
  RobotStateScreen screen(10);
  double t = 0.0;
  EXPECT_EQ(screen.onState(stateAt(t += 0.002)).safety, SafetyChange::NONE);
  EXPECT_EQ(screen.onState(stateAt(t += 0.002, SafetyMode::PROTECTIVE_STOP)).safety, SafetyChange::STOPPED);
  EXPECT_TRUE(screen.safetyStopped());
  for (int i = 1; i < 10; ++i)
  {
    EXPECT_EQ(screen.onState(stateAt(t += 0.002, SafetyMode::REDUCED)).safety, SafetyChange::NONE) << i;
  }
  EXPECT_EQ(screen.onState(stateAt(t += 0.002)).safety, SafetyChange::RELEASED) << "the tenth";
  EXPECT_FALSE(screen.safetyStopped());
}

TEST(RobotStateScreen, ASafetyModeFlippingEveryStateStopsOnceAndIsNeverReleased)
{
  RobotStateScreen screen(10);
  int stops = 0;
  int releases = 0;
  for (int i = 0; i < 1000; ++i)
  {
    const SafetyChange change =
        screen.onState(stateAt(0.002 * (i + 1), i % 2 == 0 ? SafetyMode::PROTECTIVE_STOP : SafetyMode::NORMAL)).safety;
    stops += change == SafetyChange::STOPPED ? 1 : 0;
    releases += change == SafetyChange::RELEASED ? 1 : 0;
  }
  EXPECT_EQ(stops, 1);
  EXPECT_EQ(releases, 0);
  EXPECT_TRUE(screen.safetyStopped());
}

TEST(RobotStateScreen, AnUnusableStateStopsButDoesNotCountTowardsTheRelease)
{
  RobotStateScreen screen(3);
  RobotState nan_stop = stateAt(0.002, SafetyMode::PROTECTIVE_STOP);
  nan_stop.actual_q[0] = std::nan("");
  const ScreenedState screened = screen.onState(nan_stop);
  EXPECT_FALSE(screened.usable());
  EXPECT_EQ(screened.safety, SafetyChange::STOPPED) << "stopping is never the wrong way";
  EXPECT_EQ(screen.onState(stateAt(0.004)).safety, SafetyChange::NONE);
  EXPECT_EQ(screen.onState(stateAt(0.006)).safety, SafetyChange::NONE);
  RobotState nan_clear = stateAt(0.008);
  nan_clear.actual_q[0] = std::nan("");
  EXPECT_EQ(screen.onState(nan_clear).safety, SafetyChange::NONE) << "no release from a state not acted on";
  EXPECT_EQ(screen.onState(stateAt(0.010)).safety, SafetyChange::NONE) << "the count started again";
  EXPECT_EQ(screen.onState(stateAt(0.012)).safety, SafetyChange::NONE);
  EXPECT_EQ(screen.onState(stateAt(0.014)).safety, SafetyChange::RELEASED);
}

TEST(RobotStateScreen, AStopSeenOnAnEarlierStreamHoldsUntilTheNewStreamReleasesIt)
{
  RobotStateScreen screen(2, true);
  EXPECT_TRUE(screen.safetyStopped());
  EXPECT_EQ(screen.onState(stateAt(0.002)).safety, SafetyChange::NONE);
  EXPECT_EQ(screen.onState(stateAt(0.004)).safety, SafetyChange::RELEASED);
  RobotState without_mode = stateAt(0.006);
  without_mode.present &= ~(1u << static_cast<unsigned>(OutputVariable::SAFETY_MODE));
  without_mode.safety_mode = static_cast<int32_t>(SafetyMode::PROTECTIVE_STOP);
  EXPECT_EQ(screen.onState(without_mode).safety, SafetyChange::NONE) << "a recipe without the safety mode says none";
}

}  // namespace
}  // namespace core
}  // namespace ur_reverse_interface
