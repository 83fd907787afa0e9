#include "ur_reverse_interface/core/trajectory_result_reader.h"

#include "ur_reverse_interface/core/frame_codec.h"

namespace ur_reverse_interface
{
namespace core
{
TrajectoryResultReader::TrajectoryResultReader(std::chrono::steady_clock::duration reassembly_window)
  : reassembly_window_(reassembly_window)
{
}

void TrajectoryResultReader::feed(const uint8_t* data, std::size_t size, std::chrono::steady_clock::time_point now,
                                  const Events& events)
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
    TrajectoryResult result = TrajectoryResult::FAILURE;
    if (trajectoryResultFromWire(value, result))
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

void TrajectoryResultReader::reset(const Events& events)
{
  const std::size_t discarded = pending_size_;
  pending_size_ = 0;
  if (discarded > 0 && events.on_discarded)
  {
    events.on_discarded(discarded);
  }
}

}  // namespace core
}  // namespace ur_reverse_interface
