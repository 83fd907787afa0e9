// The count of frames the robot program has not read, from its reports, without sockets.
#include <gtest/gtest.h>

#include <vector>

#include "test_helpers.h"
#include "ur_reverse_interface/core/transport/frames_in_flight.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
using testing_helpers::bigEndian;
using namespace std::chrono_literals;

class FramesInFlightTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    frames_.restart(CONNECTION, start_);
  }

  void send(int count)
  {
    for (int i = 0; i < count; ++i)
    {
      frames_.onFrameSending(CONNECTION);
    }
  }

  FrameReports report(std::initializer_list<int64_t> counts, FramesInFlight::Clock::time_point at)
  {
    const std::vector<uint8_t> bytes = bigEndian(counts);
    return frames_.onBytes(CONNECTION, bytes.data(), bytes.size(), at);
  }

  static constexpr uint64_t CONNECTION = 7;
  const FramesInFlight::Clock::time_point start_ = FramesInFlight::Clock::now();
  FramesInFlight frames_{ 3 };
};

TEST_F(FramesInFlightTest, NothingIsHeldBackBeforeTheFirstReport)
{
  send(100);
  EXPECT_FALSE(frames_.robotReports());
  EXPECT_TRUE(frames_.mayWrite());
  EXPECT_EQ(frames_.inFlight(), 0u);
  EXPECT_EQ(frames_.framesSent(), 100u);
}

TEST_F(FramesInFlightTest, AReportingProgramMayHaveAtMostTheLimitUnread)
{
  send(1);
  const FrameReports first = report({ 1 }, start_ + 2ms);
  EXPECT_EQ(first.accepted, 1u);
  EXPECT_TRUE(frames_.robotReports());
  EXPECT_EQ(frames_.lastProgress(), start_ + 2ms);
  send(2);
  EXPECT_TRUE(frames_.mayWrite());
  send(1);
  EXPECT_EQ(frames_.inFlight(), 3u);
  EXPECT_FALSE(frames_.mayWrite());
  report({ 2, 3 }, start_ + 6ms);
  EXPECT_EQ(frames_.inFlight(), 1u);
  EXPECT_TRUE(frames_.mayWrite());
  EXPECT_EQ(frames_.lastProgress(), start_ + 6ms);
  report({ 3 }, start_ + 8ms);
  EXPECT_EQ(frames_.lastProgress(), start_ + 6ms) << "a repeated count is no progress";
}

TEST_F(FramesInFlightTest, AReportOfMoreThanWasSentOrOutOfRangeIsInvalidAndChangesNothing)
{
  send(2);
  EXPECT_EQ(report({ 3 }, start_).invalid, 1u);
  EXPECT_EQ(report({ FRAMES_READ_MODULUS }, start_).invalid, 1u);
  EXPECT_EQ(report({ -1 }, start_).invalid, 1u);
  EXPECT_FALSE(frames_.robotReports());
  EXPECT_EQ(report({ 2 }, start_).accepted, 1u);
  EXPECT_EQ(report({ 1 }, start_).invalid, 1u) << "counting backwards";
  EXPECT_EQ(frames_.inFlight(), 0u);
}

TEST_F(FramesInFlightTest, AFrameThatDidNotGoOutIsNotCounted)
{
  send(2);
  frames_.onFrameNotSent(CONNECTION);
  EXPECT_EQ(frames_.framesSent(), 1u);
  EXPECT_EQ(report({ 2 }, start_).invalid, 1u);
  EXPECT_EQ(report({ 1 }, start_).accepted, 1u);
}

TEST_F(FramesInFlightTest, AReportSplitAcrossChunksCounts)
{
  send(5);
  const std::vector<uint8_t> bytes = bigEndian({ 4 });
  EXPECT_EQ(frames_.onBytes(CONNECTION, bytes.data(), 1, start_).accepted, 0u);
  EXPECT_EQ(frames_.onBytes(CONNECTION, bytes.data() + 1, 3, start_).accepted, 1u);
  EXPECT_EQ(frames_.inFlight(), 1u);
}

TEST_F(FramesInFlightTest, OtherConnectionsAndARestartDoNotMix)
{
  frames_.onFrameSending(CONNECTION + 1);
  EXPECT_EQ(frames_.framesSent(), 0u) << "a frame for another connection";
  send(3);
  const std::vector<uint8_t> bytes = bigEndian({ 3 });
  EXPECT_EQ(frames_.onBytes(CONNECTION + 1, bytes.data(), bytes.size(), start_).accepted, 0u);
  EXPECT_FALSE(frames_.robotReports());
  report({ 1 }, start_);
  EXPECT_TRUE(frames_.robotReports());

  frames_.restart(CONNECTION + 1, start_ + 1s);
  EXPECT_FALSE(frames_.robotReports());
  EXPECT_EQ(frames_.framesSent(), 0u);
  EXPECT_EQ(frames_.lastProgress(), start_ + 1s);
  frames_.onFrameSending(CONNECTION);
  EXPECT_EQ(frames_.framesSent(), 0u) << "a late frame of the old connection";
}

TEST(FramesBetween, CountsAcrossTheWrapOfEitherSide)
{
  constexpr uint32_t LAST = FRAMES_READ_MODULUS - 1;
  EXPECT_EQ(framesBetween(3, 7), 4u);
  EXPECT_EQ(framesBetween(LAST, 0), 1u) << "the robot's count wrapped";
  EXPECT_EQ(framesBetween(LAST - 1, 2), 4u);
  // The PC's count is a uint32 that wraps at 2^32, a multiple of the modulus.
  EXPECT_EQ(framesBetween(LAST, static_cast<uint32_t>(FRAMES_READ_MODULUS) * 3u + 1u), 2u);
  EXPECT_EQ(framesBetween(0xFFFFFFFFu, 1u), 2u);
}

}  // namespace
}  // namespace core
}  // namespace ur_reverse_interface
