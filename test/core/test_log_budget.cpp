// Tests of how many repeated log messages get through, in virtual time.

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "ur_reverse_interface/core/logging.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

TEST(LogBudget, TheFirstOfAPeriodGetsThroughWithTheCountOfThoseHeldBack)
{
  const Clock::time_point start = Clock::now();
  LogBudget budget(1s);
  uint64_t suppressed = 99;
  EXPECT_TRUE(budget.admit(start, suppressed));
  EXPECT_EQ(suppressed, 0u);
  for (int i = 1; i <= 500; ++i)
  {
    EXPECT_FALSE(budget.admit(start + i * 1ms, suppressed)) << i;
  }
  EXPECT_FALSE(budget.admit(start + 999ms, suppressed));
  EXPECT_TRUE(budget.admit(start + 1s, suppressed));
  EXPECT_EQ(suppressed, 501u);
}

TEST(LogBudget, ABurstGetsThroughEachPeriodAndAFloodOfAMinuteGivesSixtyOfThem)
{
  const Clock::time_point start = Clock::now();
  LogBudget budget(10s, 10);
  int emitted = 0;
  uint64_t reported = 0;
  // 1000 messages a second for a minute, as a flooding controller sends them.
  for (int i = 0; i < 60000; ++i)
  {
    uint64_t suppressed = 0;
    if (budget.admit(start + i * 1ms, suppressed))
    {
      ++emitted;
      reported += suppressed;
    }
  }
  EXPECT_EQ(emitted, 60) << "ten in each of six periods";
  EXPECT_EQ(reported + static_cast<uint64_t>(emitted), 60000u - (10000u - 10u))
      << "every held-back message is reported by a later one, but those after the last";
}

static_assert(noexcept(logTo(LogHandler(), LogLevel::INFO, std::string())), "logTo() lets nothing through");

TEST(LogTo, AHandlerThatThrowsDoesNotReachTheCallerAndTheMessageGoesToStderr)
{
  const LogHandler throwing = [](LogLevel, const std::string&) { throw std::runtime_error("disk full"); };
  testing::internal::CaptureStderr();
  EXPECT_NO_THROW(logTo(throwing, LogLevel::ERROR, "the robot program disconnected"));
  EXPECT_NO_THROW(logTo([](LogLevel, const std::string&) { throw 7; }, LogLevel::WARN, "behind"));
  const std::string written = testing::internal::GetCapturedStderr();
  EXPECT_NE(written.find("[ERROR] the robot program disconnected (the log handler threw: disk full)\n"),
            std::string::npos)
      << written;
  EXPECT_NE(written.find("[WARN] behind (the log handler threw)\n"), std::string::npos) << written;
}

TEST(LogTo, AHandlerThatWorksGetsEveryMessageAndNothingGoesToStderr)
{
  std::string received;
  testing::internal::CaptureStderr();
  logTo([&](LogLevel level, const std::string& message) { received += std::string(toString(level)) + " " + message; },
        LogLevel::INFO, "connected");
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
  EXPECT_EQ(received, "INFO connected");
}

}  // namespace
}  // namespace core
}  // namespace ur_reverse_interface
