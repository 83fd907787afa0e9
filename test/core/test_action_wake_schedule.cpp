// Tests of the trajectory action thread's timed wake-ups in virtual time: the thread as a loop that waits until each
// wake-up the schedule gives (or for a notification, which none of these tests sends), counted over a span of time.

#include <gtest/gtest.h>

#include "ur_reverse_interface/core/execution/action_wake_schedule.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
using namespace std::chrono_literals;
using Clock = ActionWakeSchedule::Clock;

constexpr auto FEEDBACK_PERIOD = 50ms;  // 20 Hz, the default action_monitor_rate

/// Wake-ups of a thread that does what the action's thread does, from @p start for @p span with no notification:
/// wait until the schedule's next wake-up (none: sleep through the rest), then take feedback where it is due. A wake-up
/// at or before the one before it counts too and ends the run: such a thread would spin.
int wakeUpsWithoutNotification(ActionWakeSchedule& schedule, ActionGoalPhase phase, Clock::time_point start,
                               Clock::duration span, Clock::time_point goal_start = Clock::time_point::min())
{
  const Clock::time_point end = start + span;
  Clock::time_point now = start;
  int wake_ups = 0;
  for (;;)
  {
    const Clock::duration until_start =
        phase == ActionGoalPhase::WAITING_FOR_START ? goal_start - now : Clock::duration::zero();
    const auto wake = schedule.nextWake(phase, now, until_start);
    if (!wake || *wake > end)
    {
      return wake_ups;
    }
    ++wake_ups;
    if (wake_ups > 100000 || (*wake <= now && wake_ups > 1))
    {
      return wake_ups + 1000000;  // a deadline that never moves on: the thread would spin a core
    }
    now = std::max(now, *wake);
    if (phase == ActionGoalPhase::WAITING_FOR_START && now >= goal_start)
    {
      phase = ActionGoalPhase::RUNNING;  // the goal starts on this wake-up
    }
    if (phase == ActionGoalPhase::RUNNING)
    {
      schedule.takeFeedback(now);
    }
  }
}

TEST(ActionWakeSchedule, AnIdleActionThreadNeverWakesByItself)
{
  const Clock::time_point start = Clock::now();
  ActionWakeSchedule schedule(FEEDBACK_PERIOD);
  EXPECT_EQ(wakeUpsWithoutNotification(schedule, ActionGoalPhase::NONE, start, 5s), 0);
  EXPECT_FALSE(schedule.nextWake(ActionGoalPhase::NONE, start + 1h).has_value());
}

TEST(ActionWakeSchedule, AfterAGoalEndedTheThreadDoesNotWakeByItselfEither)
{
  const Clock::time_point start = Clock::now();
  ActionWakeSchedule schedule(FEEDBACK_PERIOD);
  EXPECT_EQ(wakeUpsWithoutNotification(schedule, ActionGoalPhase::RUNNING, start, 1s), 21);
  // The last feedback time is now in the past; idle, that must not be a deadline.
  EXPECT_EQ(wakeUpsWithoutNotification(schedule, ActionGoalPhase::NONE, start + 2s, 5s), 0);
}

TEST(ActionWakeSchedule, ARunningGoalWakesTheThreadAtTheFeedbackRate)
{
  const Clock::time_point start = Clock::now();
  ActionWakeSchedule schedule(FEEDBACK_PERIOD);
  EXPECT_EQ(schedule.nextWake(ActionGoalPhase::RUNNING, start), Clock::time_point::min()) << "the first feedback: now";
  EXPECT_TRUE(schedule.takeFeedback(start));
  EXPECT_FALSE(schedule.takeFeedback(start + 49ms)) << "a notification in between is no feedback time";
  EXPECT_EQ(schedule.nextWake(ActionGoalPhase::RUNNING, start + 49ms), start + 50ms);
  EXPECT_TRUE(schedule.takeFeedback(start + 53ms)) << "woken late: due";
  EXPECT_EQ(schedule.nextWake(ActionGoalPhase::RUNNING, start + 53ms), start + 103ms) << "a period after it";
}

TEST(ActionWakeSchedule, AGoalWaitingForItsStartWakesTheThreadOnceAtTheStart)
{
  const Clock::time_point start = Clock::now();
  ActionWakeSchedule schedule(FEEDBACK_PERIOD);
  EXPECT_EQ(schedule.nextWake(ActionGoalPhase::WAITING_FOR_START, start, 2s), start + 2s);
  EXPECT_EQ(schedule.nextWake(ActionGoalPhase::WAITING_FOR_START, start, -1s), start) << "a start in the past: now";
  // Waiting 2 s, then 1 s of feedback at 20 Hz: the start's wake-up and the feedback's (the first at the start).
  EXPECT_EQ(wakeUpsWithoutNotification(schedule, ActionGoalPhase::WAITING_FOR_START, start, 3s, start + 2s), 21);
}

}  // namespace
}  // namespace core
}  // namespace ur_reverse_interface
