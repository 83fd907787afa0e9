// ConfirmationWatch in virtual time: when an answer the robot owes (a CANCEL's results, the END of tool contact) is
// overdue.
#include <gtest/gtest.h>

#include "ur_reverse_interface/core/confirmation_watch.h"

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
  EXPECT_FALSE(watch.takeOverdue(T0 + 1h));
  watch.requested(T0);
  ASSERT_TRUE(watch.due().has_value());
  EXPECT_EQ(*watch.due(), T0 + 5s);
  EXPECT_FALSE(watch.takeOverdue(T0 + 5s - 1ns));
  EXPECT_TRUE(watch.takeOverdue(T0 + 5s));
  EXPECT_FALSE(watch.takeOverdue(T0 + 6s)) << "told once";
  EXPECT_FALSE(watch.due().has_value());
  EXPECT_EQ(watch.owed(), 0);
}

TEST(ConfirmationWatch, AnAnswerInTimeEndsTheWait)
{
  ConfirmationWatch watch(5s);
  watch.requested(T0);
  watch.answered(T0 + 4s);
  EXPECT_FALSE(watch.due().has_value());
  EXPECT_FALSE(watch.takeOverdue(T0 + 1h));
}

TEST(ConfirmationWatch, ARepeatedRequestDoesNotPutTheFirstAnswerOff)
{
  ConfirmationWatch watch(5s);
  watch.requested(T0);
  watch.requested(T0 + 3s);
  EXPECT_EQ(*watch.due(), T0 + 5s);
  EXPECT_TRUE(watch.takeOverdue(T0 + 5s));
}

TEST(ConfirmationWatch, EachAnswerOwedIsGivenTheTimeoutFromTheAnswerBefore)
{
  ConfirmationWatch watch(5s);
  watch.requested(T0, 2);  // a CANCEL while two trajectories were outstanding
  watch.answered(T0 + 4s);
  ASSERT_TRUE(watch.due().has_value());
  EXPECT_EQ(*watch.due(), T0 + 9s);
  EXPECT_FALSE(watch.takeOverdue(T0 + 8s));
  watch.answered(T0 + 8s);
  EXPECT_FALSE(watch.due().has_value());
  EXPECT_FALSE(watch.takeOverdue(T0 + 1h));

  // A later request owing more than the one waiting raises what is owed, not the time.
  watch.requested(T0 + 2h, 1);
  watch.requested(T0 + 2h + 1s, 3);
  EXPECT_EQ(watch.owed(), 3);
  EXPECT_EQ(*watch.due(), T0 + 2h + 5s);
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
  watch.clear();
  EXPECT_FALSE(watch.takeOverdue(T0 + 1h));
  watch.requested(T0 + 2h);
  EXPECT_EQ(*watch.due(), T0 + 2h + 1s);
}

}  // namespace
}  // namespace core
}  // namespace ur_reverse_interface
