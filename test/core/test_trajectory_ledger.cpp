// TrajectoryLedger in virtual time: whose each result is, what a START replaces, what the driver ends, and the answers
// a CANCEL is owed.
#include <gtest/gtest.h>

#include <vector>

#include "ur_reverse_interface/core/streaming/trajectory_ledger.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
using namespace std::chrono_literals;
using Clock = TrajectoryLedger::Clock;
using Owners = std::vector<uint64_t>;

const Clock::time_point T0 = Clock::time_point() + 1h;

class TrajectoryLedgerTest : public ::testing::Test
{
protected:
  /// The owner of the next result, or 0 for a result nobody waits for (ABANDONED or NOBODY, in @p whose).
  uint64_t resultAt(Clock::time_point now, ResultOwner* whose = nullptr)
  {
    const ResultClaim claim = ledger_.takeResult(now);
    if (whose)
    {
      *whose = claim.whose;
    }
    return claim.whose == ResultOwner::RUNNING ? claim.owner : 0;
  }

  TrajectoryLedger ledger_{ 5s };
};

TEST_F(TrajectoryLedgerTest, ResultsGoToTheirOwnersOldestFirst)
{
  EXPECT_FALSE(ledger_.start(7).has_value()) << "nothing ran: nothing replaced";
  EXPECT_EQ(ledger_.start(8), std::optional<uint64_t>(7)) << "the robot replaces the running one";
  EXPECT_EQ(ledger_.running(), 2);
  EXPECT_EQ(ledger_.newestRunning(), std::optional<uint64_t>(8));
  EXPECT_EQ(resultAt(T0), 7u) << "the replaced one's CANCELED comes first";
  EXPECT_EQ(ledger_.newestRunning(), std::optional<uint64_t>(8));
  EXPECT_EQ(resultAt(T0), 8u);
  ResultOwner whose = ResultOwner::RUNNING;
  EXPECT_EQ(resultAt(T0, &whose), 0u);
  EXPECT_EQ(whose, ResultOwner::NOBODY) << "a result while nothing runs is nobody's";
  EXPECT_FALSE(ledger_.newestRunning().has_value());
}

TEST_F(TrajectoryLedgerTest, AbandonedTrajectoriesTakeTheirLateResultsAndStartsAfterThemRunOn)
{
  ledger_.start(1);
  ledger_.start(2);
  Owners abandoned;
  EXPECT_EQ(ledger_.abandon(abandoned), 2);
  EXPECT_EQ(abandoned, (Owners{ 1, 2 }));
  EXPECT_EQ(ledger_.running(), 0);
  EXPECT_EQ(ledger_.abandoned(), 2);
  EXPECT_FALSE(ledger_.start(3).has_value()) << "an abandoned trajectory is not replaced: it has ended";
  ResultOwner whose = ResultOwner::RUNNING;
  resultAt(T0, &whose);
  EXPECT_EQ(whose, ResultOwner::ABANDONED);
  resultAt(T0, &whose);
  EXPECT_EQ(whose, ResultOwner::ABANDONED);
  EXPECT_EQ(resultAt(T0), 3u) << "the one started after them gets its own result";
}

TEST_F(TrajectoryLedgerTest, WithoutAWayForResultsNoneIsWaitedFor)
{
  ledger_.start(1);
  Owners abandoned;
  ledger_.abandon(abandoned);
  ledger_.start(2);
  abandoned.clear();
  EXPECT_EQ(ledger_.abandon(abandoned, false), 1);
  EXPECT_EQ(abandoned, Owners{ 2 });
  EXPECT_EQ(ledger_.entries(), 0u) << "the one abandoned earlier is not waited for either";
  ResultOwner whose = ResultOwner::RUNNING;
  resultAt(T0, &whose);
  EXPECT_EQ(whose, ResultOwner::NOBODY);
}

TEST_F(TrajectoryLedgerTest, AtMostTheOldestAreAbandoned)
{
  ledger_.start(1);
  ledger_.start(2);
  ledger_.start(3);
  Owners abandoned;
  EXPECT_EQ(ledger_.abandon(abandoned, true, 2), 2);
  EXPECT_EQ(abandoned, (Owners{ 1, 2 }));
  EXPECT_EQ(ledger_.newestRunning(), std::optional<uint64_t>(3));
  abandoned.clear();
  EXPECT_EQ(ledger_.abandon(abandoned, true, 0), 0);
  EXPECT_TRUE(abandoned.empty());
}

TEST_F(TrajectoryLedgerTest, AConnectionThatEndsTakesEveryEntryAndTellsTheRunningOnes)
{
  ledger_.start(1);
  ledger_.start(2);
  Owners owners;
  ledger_.abandon(owners, true, 1);
  owners.clear();
  EXPECT_EQ(ledger_.clear(owners), 1);
  EXPECT_EQ(owners, Owners{ 2 }) << "the abandoned one was told already";
  EXPECT_EQ(ledger_.entries(), 0u);
  EXPECT_FALSE(ledger_.start(3).has_value());
  EXPECT_EQ(resultAt(T0), 3u);
}

TEST_F(TrajectoryLedgerTest, ACancelUnansweredInTimeAbandonsWhatOwesTheAnswerOnly)
{
  ledger_.start(1);
  ledger_.start(2);
  EXPECT_EQ(ledger_.cancelRequested(T0), 2);
  EXPECT_EQ(ledger_.cancelAnswerDue(), std::optional<Clock::time_point>(T0 + 5s));
  ledger_.start(3);  // after the CANCEL: owes nothing
  Owners abandoned;
  EXPECT_FALSE(ledger_.abandonOverdue(T0 + 5s - 1ns, abandoned).has_value());
  const auto timeout = ledger_.abandonOverdue(T0 + 5s, abandoned);
  ASSERT_TRUE(timeout.has_value());
  EXPECT_EQ(*timeout, 5s);
  EXPECT_EQ(abandoned, (Owners{ 1, 2 }));
  EXPECT_EQ(ledger_.newestRunning(), std::optional<uint64_t>(3)) << "started after the CANCEL: runs on";
  abandoned.clear();
  EXPECT_FALSE(ledger_.abandonOverdue(T0 + 1h, abandoned).has_value()) << "told once";
  EXPECT_TRUE(abandoned.empty());
}

TEST_F(TrajectoryLedgerTest, EachAnswerToACancelGivesTheNextTheTimeoutAgainAndTheLastEndsTheWait)
{
  ledger_.start(1);
  ledger_.start(2);
  ledger_.cancelRequested(T0);
  EXPECT_EQ(resultAt(T0 + 4s), 1u);
  EXPECT_EQ(ledger_.cancelAnswerDue(), std::optional<Clock::time_point>(T0 + 9s));
  Owners abandoned;
  const auto timeout = ledger_.abandonOverdue(T0 + 9s, abandoned);
  ASSERT_TRUE(timeout.has_value());
  EXPECT_EQ(abandoned, Owners{ 2 }) << "the one answered meanwhile is no longer owed";

  ledger_.start(3);
  ledger_.cancelRequested(T0 + 10s);
  ResultOwner whose = ResultOwner::RUNNING;
  resultAt(T0 + 11s, &whose);
  ASSERT_EQ(whose, ResultOwner::ABANDONED) << "the abandoned one's late result";
  EXPECT_EQ(ledger_.cancelAnswerDue(), std::optional<Clock::time_point>(T0 + 15s));
  EXPECT_EQ(resultAt(T0 + 12s), 3u);
  EXPECT_FALSE(ledger_.cancelAnswerDue().has_value()) << "nothing more is owed";
}

TEST_F(TrajectoryLedgerTest, AnAbandonedResultAnswersNothingAndEndingTrajectoriesForgetsTheAnswersOwed)
{
  ledger_.start(1);
  Owners owners;
  ledger_.abandon(owners);
  ledger_.start(2);
  ledger_.cancelRequested(T0);
  ResultOwner whose = ResultOwner::RUNNING;
  resultAt(T0 + 1s, &whose);
  ASSERT_EQ(whose, ResultOwner::ABANDONED);
  EXPECT_EQ(ledger_.cancelAnswerDue(), std::optional<Clock::time_point>(T0 + 5s))
      << "the abandoned one's result is not the answer owed";
  ledger_.clear(owners);
  EXPECT_FALSE(ledger_.cancelAnswerDue().has_value());

  ledger_.start(3);
  ledger_.cancelRequested(T0 + 10s);
  ledger_.abandon(owners);
  EXPECT_FALSE(ledger_.cancelAnswerDue().has_value());
}

TEST_F(TrajectoryLedgerTest, ACancelWhileNothingRunsOwesNothing)
{
  EXPECT_EQ(ledger_.cancelRequested(T0), 0);
  EXPECT_FALSE(ledger_.cancelAnswerDue().has_value());
}

TEST_F(TrajectoryLedgerTest, ItsPlacesAreFixedAndGoAroundTheRing)
{
  for (uint64_t owner = 1; owner <= TrajectoryLedger::CAPACITY; ++owner)
  {
    ASSERT_FALSE(ledger_.full());
    ledger_.start(owner);
  }
  EXPECT_TRUE(ledger_.full());
  ledger_.start(999);
  EXPECT_EQ(ledger_.entries(), TrajectoryLedger::CAPACITY) << "nothing is recorded while full";
  EXPECT_EQ(ledger_.newestRunning(), std::optional<uint64_t>(TrajectoryLedger::CAPACITY));
  // Half out, as many in again: the ring wraps and the order holds.
  for (uint64_t owner = 1; owner <= TrajectoryLedger::CAPACITY / 2; ++owner)
  {
    ASSERT_EQ(resultAt(T0), owner);
  }
  for (uint64_t owner = 1; owner <= TrajectoryLedger::CAPACITY / 2; ++owner)
  {
    ledger_.start(1000 + owner);
  }
  Owners owners;
  owners.reserve(TrajectoryLedger::CAPACITY);
  EXPECT_EQ(ledger_.clear(owners), static_cast<int>(TrajectoryLedger::CAPACITY));
  EXPECT_EQ(owners.front(), TrajectoryLedger::CAPACITY / 2 + 1);
  EXPECT_EQ(owners.back(), 1000 + TrajectoryLedger::CAPACITY / 2);
}

}  // namespace
}  // namespace core
}  // namespace ur_reverse_interface
