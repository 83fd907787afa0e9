// Unit tests of the I/O-free stream readers: request lines for the script sender, results on the trajectory socket.

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "ur_reverse_interface/core/protocol/request_line_reader.h"
#include "ur_reverse_interface/core/protocol/result_stream_reader.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
using namespace std::chrono_literals;

/// Feeds @p text in one go and returns every complete line; "TOO_LONG" marks a refusal.
std::vector<std::string> lines(RequestLineReader& reader, const std::string& text)
{
  std::vector<std::string> found;
  std::size_t offset = 0;
  while (offset < text.size())
  {
    std::size_t consumed = 0;
    std::string line;
    const auto result =
        reader.feed(reinterpret_cast<const uint8_t*>(text.data()) + offset, text.size() - offset, consumed, line);
    EXPECT_GT(consumed, 0u);
    offset += consumed;
    if (result == RequestLineReader::Result::LINE)
    {
      found.push_back(line);
    }
    else if (result == RequestLineReader::Result::TOO_LONG)
    {
      found.push_back("TOO_LONG");
      break;
    }
  }
  return found;
}

TEST(RequestLineReader, SplitsLinesAndStripsOneCarriageReturn)
{
  RequestLineReader reader(64);
  EXPECT_EQ(lines(reader, "request_program\nhello\r\n\n"),
            (std::vector<std::string>{ "request_program", "hello", "" }));
}

TEST(RequestLineReader, ReassemblesALineFedInPieces)
{
  RequestLineReader reader(64);
  EXPECT_EQ(lines(reader, "requ"), std::vector<std::string>{});
  EXPECT_EQ(lines(reader, "est_pro"), std::vector<std::string>{});
  EXPECT_EQ(lines(reader, "gram\nnext"), std::vector<std::string>{ "request_program" });
  EXPECT_EQ(lines(reader, "\n"), std::vector<std::string>{ "next" });
}

TEST(RequestLineReader, RefusesLinesBeyondTheLimitEvenInPieces)
{
  RequestLineReader exact(5);
  EXPECT_EQ(lines(exact, "12345\n"), std::vector<std::string>{ "12345" }) << "the limit itself is allowed";
  RequestLineReader reader(5);
  EXPECT_EQ(lines(reader, "123"), std::vector<std::string>{});
  EXPECT_EQ(lines(reader, "456"), std::vector<std::string>{ "TOO_LONG" });
  RequestLineReader binary(8);
  EXPECT_EQ(lines(binary, std::string(100, '\0')), std::vector<std::string>{ "TOO_LONG" });
}

struct ReaderLog
{
  std::vector<TrajectoryResult> results;
  std::vector<int32_t> unknown;
  std::size_t discarded = 0;
  TrajectoryResultReader::Events events()
  {
    TrajectoryResultReader::Events events;
    events.on_result = [this](TrajectoryResult result) { results.push_back(result); };
    events.on_unknown = [this](int32_t value) { unknown.push_back(value); };
    events.on_discarded = [this](std::size_t bytes) { discarded += bytes; };
    return events;
  }
};

TEST(TrajectoryResultReader, DecodesWholeSplitAndCoalescedResults)
{
  TrajectoryResultReader reader(100ms);
  ReaderLog log;
  const auto events = log.events();
  const auto t0 = std::chrono::steady_clock::now();
  const uint8_t whole[] = { 0, 0, 0, 1 };
  reader.feed(whole, sizeof(whole), t0, events);
  const uint8_t first_half[] = { 0, 0 };
  const uint8_t second_half[] = { 0, 2 };
  reader.feed(first_half, 2, t0, events);
  EXPECT_EQ(reader.pendingBytes(), 2u);
  reader.feed(second_half, 2, t0 + 50ms, events);
  const uint8_t two[] = { 0, 0, 0, 0, 0, 0, 0, 1 };
  reader.feed(two, sizeof(two), t0 + 60ms, events);
  EXPECT_EQ(log.results, (std::vector<TrajectoryResult>{ TrajectoryResult::CANCELED, TrajectoryResult::FAILURE,
                                                         TrajectoryResult::SUCCESS, TrajectoryResult::CANCELED }));
  EXPECT_TRUE(log.unknown.empty());
  EXPECT_EQ(log.discarded, 0u);
}

TEST(TrajectoryResultReader, ReportsUnknownValuesAndDiscardsStaleFragments)
{
  TrajectoryResultReader reader(100ms);
  ReaderLog log;
  const auto events = log.events();
  const auto t0 = std::chrono::steady_clock::now();
  const uint8_t unknown[] = { 0, 0, 0, 3, 0xff, 0xff, 0xff, 0xff };
  reader.feed(unknown, sizeof(unknown), t0, events);
  EXPECT_EQ(log.unknown, (std::vector<int32_t>{ 3, -1 }));
  const uint8_t fragment[] = { 0, 0, 0 };
  reader.feed(fragment, sizeof(fragment), t0, events);
  const uint8_t success[] = { 0, 0, 0, 0 };
  reader.feed(success, sizeof(success), t0 + 101ms, events);
  EXPECT_EQ(log.discarded, 3u) << "the stale fragment is dropped, not completed by new bytes";
  EXPECT_EQ(log.results, std::vector<TrajectoryResult>{ TrajectoryResult::SUCCESS });
  reader.feed(fragment, 2, t0 + 200ms, events);
  reader.reset(events);
  EXPECT_EQ(log.discarded, 5u);
  EXPECT_EQ(reader.pendingBytes(), 0u);
}

}  // namespace
}  // namespace core
}  // namespace ur_reverse_interface
