/**
 * @file result_stream_reader.h
 * @brief Turns the byte stream of results the robot sends (trajectory results, tool contact results) into results.
 *        No I/O.
 */
#pragma once

#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>

#include "ur_reverse_interface/core/protocol/frame_codec.h"
#include "ur_reverse_interface/core/protocol/protocol.h"

namespace ur_reverse_interface
{
namespace core
{
/**
 * @brief Reads a stream of 4-byte big-endian results and converts each with @p FROM_WIRE.
 *
 * A message split over several receives is reassembled when its bytes arrive within the reassembly window; bytes of a
 * message that stays incomplete longer are discarded when the next bytes arrive (or on reset()). A complete message
 * with a value that @p FROM_WIRE does not know is reported as unknown. Not thread-safe; allocation-free.
 */
template <typename Result, bool (*FROM_WIRE)(int32_t, Result&)>
class ResultStreamReader
{
public:
  /// What feed() and reset() report.
  struct Events
  {
    std::function<void(Result result)> on_result;
    std::function<void(int32_t value)> on_unknown;
    std::function<void(std::size_t bytes)> on_discarded;
  };

  explicit ResultStreamReader(std::chrono::steady_clock::duration reassembly_window)
    : reassembly_window_(reassembly_window)
  {
  }

  /// Consumes @p size bytes received at @p now and reports what they complete.
  void feed(const uint8_t* data, std::size_t size, std::chrono::steady_clock::time_point now, const Events& events)
  {
    if (pending_size_ > 0 && now - pending_since_ > reassembly_window_)
    {
      reset(events);
    }
    for (std::size_t i = 0; i < size; ++i)
    {
      if (pending_size_ == 0)
      {
        pending_since_ = now;
      }
      pending_[pending_size_++] = data[i];
      if (pending_size_ < pending_.size())
      {
        continue;
      }
      pending_size_ = 0;
      int32_t value = 0;
      decodeFields(pending_.data(), 1, &value);
      Result result{};
      if (FROM_WIRE(value, result))
      {
        if (events.on_result)
        {
          events.on_result(result);
        }
      }
      else if (events.on_unknown)
      {
        events.on_unknown(value);
      }
    }
  }

  /// Discards an incomplete message (the connection ended), reporting its bytes.
  void reset(const Events& events)
  {
    const std::size_t discarded = pending_size_;
    pending_size_ = 0;
    if (discarded > 0 && events.on_discarded)
    {
      events.on_discarded(discarded);
    }
  }

  /// Bytes of the incomplete message held now (0 to 3).
  std::size_t pendingBytes() const
  {
    return pending_size_;
  }

private:
  const std::chrono::steady_clock::duration reassembly_window_;
  std::array<uint8_t, sizeof(int32_t)> pending_{};
  std::size_t pending_size_ = 0;
  std::chrono::steady_clock::time_point pending_since_;
};

/// The trajectory socket's results (TRAJECTORY_RESULT_BYTES each).
using TrajectoryResultReader = ResultStreamReader<TrajectoryResult, trajectoryResultFromWire>;
/// The script command socket's tool contact results (TOOL_CONTACT_RESULT_BYTES each).
using ToolContactResultReader = ResultStreamReader<ToolContactResult, toolContactResultFromWire>;

static_assert(TRAJECTORY_RESULT_BYTES == sizeof(int32_t) && TOOL_CONTACT_RESULT_BYTES == sizeof(int32_t),
              "results are one int32 each");

}  // namespace core
}  // namespace ur_reverse_interface
