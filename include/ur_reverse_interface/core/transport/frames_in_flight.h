/**
 * @file frames_in_flight.h
 * @brief How many reverse frames the robot program has not read yet, from the counts it reports back.
 */
#pragma once

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>

#include "ur_reverse_interface/core/protocol/protocol.h"

namespace ur_reverse_interface
{
namespace core
{
/// Frames that may wait unread at a reporting robot program: a frame is read at most this many robot reads after it was
/// sent (8 ms on e-Series, 32 ms on CB3 for a program that reads one frame per step).
constexpr uint32_t DEFAULT_MAX_FRAMES_IN_FLIGHT = 4;
/// Frames sent without any report before the robot program is taken for one that does not report (another driver's).
constexpr uint32_t FRAMES_BEFORE_NOT_REPORTING = 50;

/// Frames from count @p earlier to count @p later, both counted modulo FRAMES_READ_MODULUS (so across a wrap too).
constexpr uint32_t framesBetween(uint32_t earlier, uint32_t later)
{
  return (later - earlier) & static_cast<uint32_t>(FRAMES_READ_MODULUS - 1);
}

/// What a chunk of bytes from the robot held.
struct FrameReports
{
  /// Reports that moved the count of frames read on.
  uint32_t accepted = 0;
  /// Reports of more frames than were sent, or out of range; ignored.
  uint32_t invalid = 0;
};

/**
 * @brief Counts the frames sent on one robot connection against the robot program's reports of frames read
 *        (FRAMES_READ_REPORT_BYTES each, big-endian, modulo FRAMES_READ_MODULUS).
 *
 * Until the first report the program is not known to report, and nothing is held back (a program that never
 * reports is served as the reference PC side serves it). Once it reports, mayWrite() is false while @p max_in_flight
 * frames are unread.
 *
 * Threads: restart() and onBytes() on the connection's reading thread; onFrameSending() and onFrameNotSent() on the
 * sending thread; the queries on any thread. Lock-free, allocates nothing.
 */
class FramesInFlight
{
public:
  using Clock = std::chrono::steady_clock;

  explicit FramesInFlight(uint32_t max_in_flight = DEFAULT_MAX_FRAMES_IN_FLIGHT);

  /// A new connection @p connection_id: nothing sent, nothing read, not known to report.
  void restart(uint64_t connection_id, Clock::time_point now);
  /// A frame is about to go out on @p connection_id (ignored for any other connection). Counted before the send: the
  /// robot's report of reading it can arrive before the send call returns.
  void onFrameSending(uint64_t connection_id);
  /// The frame counted by onFrameSending() did not go out after all.
  void onFrameNotSent(uint64_t connection_id);
  /// Bytes the robot sent on @p connection_id (ignored for any other); a report may be split across calls.
  FrameReports onBytes(uint64_t connection_id, const uint8_t* data, std::size_t size, Clock::time_point now);

  /// True unless the program reports and max_in_flight frames wait unread.
  bool mayWrite() const;
  /// Frames sent that the program has not reported read; 0 while it does not report.
  uint32_t inFlight() const;
  /// True once the program reported a frame read on this connection.
  bool robotReports() const;
  /// Frames sent on this connection (modulo FRAMES_READ_MODULUS).
  uint32_t framesSent() const;
  /// When the count of frames read last moved on (or the connection began).
  Clock::time_point lastProgress() const;
  uint32_t maxInFlight() const
  {
    return max_in_flight_;
  }

private:
  const uint32_t max_in_flight_;
  std::atomic<uint64_t> connection_id_{ 0 };
  std::atomic<uint32_t> sent_{ 0 };
  std::atomic<uint32_t> read_{ 0 };
  std::atomic<bool> reports_{ false };
  std::atomic<Clock::rep> last_progress_{ 0 };
  // A report split across reads; reading thread only.
  uint8_t partial_[FRAMES_READ_REPORT_BYTES] = {};
  std::size_t partial_size_ = 0;
};

}  // namespace core
}  // namespace ur_reverse_interface
