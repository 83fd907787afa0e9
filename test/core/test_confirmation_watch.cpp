// ConfirmationWatch in virtual time: when an answer the robot owes (a CANCEL's results, the END of tool contact) is
// overdue.
#include <gtest/gtest.h>

#include "ur_reverse_interface/core/driver/confirmation_watch.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
using namespace std::chrono_literals;
using Clock = ConfirmationWatch::Clock;

const Clock::time_point T0 = Clock::time_point() + 1h;

TEST(ConfirmationWatch, AnUnansweredRequestIsOverdueAtItsTimeoutAndToldOnce)
{
  ConfirmationWatch watch(5s);
  EXPECT_FALSE(watch.due().has_value()) << "nothing owed: the worker sleeps";
  EXPECT_FALSE(watch.takeOverdue(T0 + 1h).has_value());
  watch.requested(T0);
  ASSERT_TRUE(watch.due().has_value());
  EXPECT_EQ(*watch.due(), T0 + 5s);
  EXPECT_FALSE(watch.takeOverdue(T0 + 5s - 1ns).has_value());
  const auto overdue = watch.takeOverdue(T0 + 5s);
  ASSERT_TRUE(overdue.has_value());
  EXPECT_EQ(overdue->owed, 1);
  EXPECT_EQ(overdue->timeout, 5s);
  EXPECT_FALSE(watch.takeOverdue(T0 + 6s).has_value()) << "told once";
  EXPECT_FALSE(watch.due().has_value());
  EXPECT_EQ(watch.owed(), 0);
}

TEST(ConfirmationWatch, AnAnswerInTimeEndsTheWait)
{
  ConfirmationWatch watch(5s);
  watch.requested(T0);
  watch.answered(T0 + 4s);
  EXPECT_FALSE(watch.due().has_value());
  EXPECT_FALSE(watch.takeOverdue(T0 + 1h).has_value());
}

TEST(ConfirmationWatch, ARepeatedRequestDoesNotPutTheFirstAnswerOff)
{
  ConfirmationWatch watch(5s);
  watch.requested(T0);
  watch.requested(T0 + 3s);
  EXPECT_EQ(*watch.due(), T0 + 5s);
  EXPECT_TRUE(watch.takeOverdue(T0 + 5s).has_value());
}

TEST(ConfirmationWatch, EachAnswerOwedIsGivenTheTimeoutFromTheAnswerBefore)
{
  ConfirmationWatch watch(5s);
  watch.requested(T0, 2);  // a CANCEL while two trajectories were outstanding
  watch.answered(T0 + 4s);
  ASSERT_TRUE(watch.due().has_value());
  EXPECT_EQ(*watch.due(), T0 + 9s);
  EXPECT_FALSE(watch.takeOverdue(T0 + 8s).has_value());
  watch.answered(T0 + 8s);
  EXPECT_FALSE(watch.due().has_value());
  EXPECT_FALSE(watch.takeOverdue(T0 + 1h).has_value());

  // A later request owing more than the one waiting raises what is owed, not the time.
  watch.requested(T0 + 2h, 1);
  watch.requested(T0 + 2h + 1s, 3);
  EXPECT_EQ(watch.owed(), 3);
  EXPECT_EQ(*watch.due(), T0 + 2h + 5s);
  // One answer of three, then none: the two oldest still owed are what the caller ends.
  watch.answered(T0 + 2h + 2s);
  const auto overdue = watch.takeOverdue(T0 + 2h + 7s);
  ASSERT_TRUE(overdue.has_value());
  EXPECT_EQ(overdue->owed, 2);
}

TEST(ConfirmationWatch, AnswersNobodyAskedForAndRequestsOwingNothingChangeNothing)
{
  ConfirmationWatch watch(5s);
  watch.answered(T0);
  watch.requested(T0, 0);
  EXPECT_FALSE(watch.due().has_value());
  EXPECT_EQ(watch.owed(), 0);
  watch.requested(T0, 1);
  watch.answered(T0 + 1s);
  watch.answered(T0 + 2s);
  EXPECT_EQ(watch.owed(), 0);
  EXPECT_FALSE(watch.due().has_value());
}

TEST(ConfirmationWatch, ClearEndsTheWaitAndANewTimeoutTakesEffectWithTheNextRequest)
{
  ConfirmationWatch watch(5s);
  watch.requested(T0);
  watch.setTimeout(1s);
  EXPECT_EQ(*watch.due(), T0 + 5s) << "the wait that runs keeps its time";
  const auto overdue = watch.takeOverdue(T0 + 5s);
  ASSERT_TRUE(overdue.has_value());
  EXPECT_EQ(overdue->timeout, 5s) << "and says so";
  watch.requested(T0 + 1h);
  watch.clear();
  EXPECT_FALSE(watch.takeOverdue(T0 + 2h).has_value());
  watch.requested(T0 + 2h);
  EXPECT_EQ(*watch.due(), T0 + 2h + 1s);
}

}  // namespace
}  // namespace core
}  // namespace ur_reverse_interface
