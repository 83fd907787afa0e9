// Tests of which arrivals of the robot's states align the streaming loop with the robot's step: arrivals at virtual
// times in, verdicts out, no thread or clock.

#include <gtest/gtest.h>

#include <chrono>

#include "ur_reverse_interface/core/streaming/robot_step_pacing.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
using namespace std::chrono_literals;
using Clock = RobotStepPacing::Clock;

constexpr double STEP = 0.002;
const Clock::time_point T0 = Clock::time_point(1000s);

/// Arrivals one robot step apart, each paced when it tells the phase: how many did.
int paceRegularArrivals(RobotStepPacing& pacing, Clock::time_point first, int count, Clock::duration apart = 2ms)
{
  int paced = 0;
  for (int i = 0; i < count; ++i)
  {
    const Clock::time_point arrived = first + i * apart;
    if (pacing.tellsThePhase(STEP, arrived))
    {
      pacing.paced(arrived);
      ++paced;
    }
  }
  return paced;
}

TEST(RobotStepPacing, EveryStateOfAOnePerStepStreamThatArrivesAStepApartTellsThePhase)
{
  RobotStepPacing pacing(2ms);
  EXPECT_EQ(paceRegularArrivals(pacing, T0, 100), 100);
}

TEST(RobotStepPacing, TheFirstStateOfAStreamAndStatesOfAnotherRateDoNot)
{
  RobotStepPacing pacing(2ms);
  EXPECT_FALSE(pacing.tellsThePhase(std::nullopt, T0)) << "the stream's first state: no step before it";
  EXPECT_FALSE(pacing.tellsThePhase(2 * STEP, T0)) << "a 250 Hz stream, or a skipped package";
  EXPECT_FALSE(pacing.tellsThePhase(STEP / 2, T0)) << "a state half a step after the last";
  // Within a tenth of a step of one step: the robot's own timestamps jitter that little.
  EXPECT_TRUE(pacing.tellsThePhase(STEP * 1.09, T0));
  EXPECT_TRUE(pacing.tellsThePhase(STEP * 0.91, T0));
  EXPECT_FALSE(pacing.tellsThePhase(STEP * 1.11, T0));
  EXPECT_FALSE(pacing.tellsThePhase(STEP * 0.89, T0));
}

TEST(RobotStepPacing, OfStatesThePcReadInABurstOnlyTheFirstTellsThePhase)
{
  RobotStepPacing pacing(2ms);
  ASSERT_EQ(paceRegularArrivals(pacing, T0, 10), 10);
  // The PC stalled for 20 ms: ten states one robot step apart each arrive within 50 µs of each other.
  const Clock::time_point after_stall = T0 + 9 * 2ms + 20ms;
  EXPECT_EQ(paceRegularArrivals(pacing, after_stall, 10, 50us), 1);
  // Then a step apart again: each one does, from the first that comes half a step after the burst's first.
  EXPECT_EQ(paceRegularArrivals(pacing, after_stall + 2ms, 10), 10);
}

TEST(RobotStepPacing, HalfAStepAfterTheLastPacedStateIsNoBurst)
{
  RobotStepPacing pacing(2ms);
  ASSERT_TRUE(pacing.tellsThePhase(STEP, T0));
  pacing.paced(T0);
  EXPECT_FALSE(pacing.tellsThePhase(STEP, T0 + 999us));
  EXPECT_TRUE(pacing.tellsThePhase(STEP, T0 + 1ms));
}

TEST(RobotStepPacing, AStateTheLoopDidNotTakeLeavesTheNextFreeToPace)
{
  RobotStepPacing pacing(2ms);
  pacing.paced(T0);
  // Told the phase at T0 + 2 ms, but the loop was not streaming and did not take it: the burst rule still counts
  // from T0, so a state 0.6 steps later may pace.
  ASSERT_TRUE(pacing.tellsThePhase(STEP, T0 + 2ms));
  EXPECT_TRUE(pacing.tellsThePhase(STEP, T0 + 3200us));
}

TEST(RobotStepPacing, RecentlyPacedMeansWithinTheLastFiveSteps)
{
  RobotStepPacing pacing(8ms);  // CB3
  EXPECT_FALSE(pacing.recentlyPaced(T0)) << "never paced";
  pacing.paced(T0);
  EXPECT_TRUE(pacing.recentlyPaced(T0));
  EXPECT_TRUE(pacing.recentlyPaced(T0 + 39ms));
  EXPECT_FALSE(pacing.recentlyPaced(T0 + 40ms));
}

}  // namespace
}  // namespace core
}  // namespace ur_reverse_interface
