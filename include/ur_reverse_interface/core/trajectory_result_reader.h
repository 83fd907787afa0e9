/**
 * @file trajectory_result_reader.h
 * @brief Turns the byte stream the robot sends on the trajectory socket into trajectory results. No I/O.
 */
#pragma once

#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>

#include "ur_reverse_interface/core/protocol.h"

namespace ur_reverse_interface
{
namespace core
{
/**
 * @brief Reads the trajectory socket's stream as 4-byte big-endian messages.
 *
 * A message split over several receives is reassembled when its bytes arrive within the reassembly window; bytes of a
 * message that stays incomplete longer are discarded when the next bytes arrive (or on reset()). A complete message
 * with a value that is no TrajectoryResult is reported as unknown. Not thread-safe; allocation-free.
 */
class TrajectoryResultReader
{
public:
  /// What feed() and reset() report.
  struct Events
  {
    std::function<void(TrajectoryResult result)> on_result;
    std::function<void(int32_t value)> on_unknown;
    std::function<void(std::size_t bytes)> on_discarded;
  };

  explicit TrajectoryResultReader(std::chrono::steady_clock::duration reassembly_window);

  /// Consumes @p size bytes received at @p now and reports what they complete.
  void feed(const uint8_t* data, std::size_t size, std::chrono::steady_clock::time_point now, const Events& events);

  /// Discards an incomplete message (the connection ended), reporting its bytes.
  void reset(const Events& events);

  /// Bytes of the incomplete message held now (0 to 3).
  std::size_t pendingBytes() const
  {
    return pending_size_;
  }

private:
  const std::chrono::steady_clock::duration reassembly_window_;
  std::array<uint8_t, TRAJECTORY_RESULT_BYTES> pending_{};
  std::size_t pending_size_ = 0;
  std::chrono::steady_clock::time_point pending_since_;
};

}  // namespace core
}  // namespace ur_reverse_interface
