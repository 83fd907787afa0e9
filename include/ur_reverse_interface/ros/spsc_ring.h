/**
 * @file spsc_ring.h
 * @brief A bounded, lock-free queue for exactly one producer thread and one consumer thread (the nodelet's record of
 *        the frames the core sent, filled on the streaming thread and read on a ROS timer).
 */
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>

namespace ur_reverse_interface
{
namespace mapping
{
/**
 * @brief Fixed-capacity single-producer single-consumer ring buffer. push() and pop() never block or allocate.
 *
 * push() may only be called from one thread and pop() from one (other) thread at a time.
 */
template <typename T, std::size_t Capacity>
class SpscRing
{
  static_assert(Capacity > 0 && (Capacity & (Capacity - 1)) == 0, "Capacity must be a power of two");

public:
  /// Appends @p value; returns false (and drops nothing already queued) when the ring is full.
  bool push(const T& value)
  {
    const uint64_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_.load(std::memory_order_acquire) == Capacity)
    {
      return false;
    }
    buffer_[head % Capacity] = value;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  /// Takes the oldest value into @p value; returns false when the ring is empty.
  bool pop(T& value)
  {
    const uint64_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_.load(std::memory_order_acquire))
    {
      return false;
    }
    value = buffer_[tail % Capacity];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

private:
  std::array<T, Capacity> buffer_{};
  /// On cache lines of their own: the producer writes one and the consumer the other.
  alignas(64) std::atomic<uint64_t> head_{ 0 };
  alignas(64) std::atomic<uint64_t> tail_{ 0 };
};

}  // namespace mapping
}  // namespace ur_reverse_interface
