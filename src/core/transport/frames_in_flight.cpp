#include "ur_reverse_interface/core/transport/frames_in_flight.h"

namespace ur_reverse_interface
{
namespace core
{
FramesInFlight::FramesInFlight(uint32_t max_in_flight) : max_in_flight_(max_in_flight > 0 ? max_in_flight : 1)
{
}

void FramesInFlight::restart(uint64_t connection_id, Clock::time_point now)
{
  // Frames sent on the old connection while this runs must not count for the new one: the id changes last.
  connection_id_ = 0;
  sent_ = 0;
  read_ = 0;
  reports_ = false;
  last_progress_ = now.time_since_epoch().count();
  partial_size_ = 0;
  connection_id_ = connection_id;
}

void FramesInFlight::onFrameSending(uint64_t connection_id)
{
  if (connection_id != 0 && connection_id == connection_id_)
  {
    sent_.fetch_add(1);
  }
}

void FramesInFlight::onFrameNotSent(uint64_t connection_id)
{
  if (connection_id != 0 && connection_id == connection_id_)
  {
    sent_.fetch_sub(1);
  }
}

FrameReports FramesInFlight::onBytes(uint64_t connection_id, const uint8_t* data, std::size_t size,
                                     Clock::time_point now)
{
  FrameReports reports;
  if (connection_id == 0 || connection_id != connection_id_)
  {
    return reports;
  }
  for (std::size_t i = 0; i < size; ++i)
  {
    partial_[partial_size_++] = data[i];
    if (partial_size_ < FRAMES_READ_REPORT_BYTES)
    {
      continue;
    }
    partial_size_ = 0;
    const uint32_t count = (static_cast<uint32_t>(partial_[0]) << 24) | (static_cast<uint32_t>(partial_[1]) << 16) |
                           (static_cast<uint32_t>(partial_[2]) << 8) | static_cast<uint32_t>(partial_[3]);
    const uint32_t read = read_;
    const uint32_t advance = framesBetween(read, count);
    const uint32_t unread = framesBetween(read, sent_);
    if (count >= static_cast<uint32_t>(FRAMES_READ_MODULUS) || advance > unread)
    {
      ++reports.invalid;
      continue;
    }
    ++reports.accepted;
    reports_ = true;
    if (advance > 0)
    {
      read_ = count;
      last_progress_ = now.time_since_epoch().count();
    }
  }
  return reports;
}

bool FramesInFlight::mayWrite() const
{
  return !reports_ || inFlight() < max_in_flight_;
}

uint32_t FramesInFlight::inFlight() const
{
  return reports_ ? framesBetween(read_, sent_) : 0;
}

bool FramesInFlight::robotReports() const
{
  return reports_;
}

uint32_t FramesInFlight::framesSent() const
{
  return framesBetween(0, sent_);
}

FramesInFlight::Clock::time_point FramesInFlight::lastProgress() const
{
  return Clock::time_point(Clock::duration(last_progress_.load()));
}

}  // namespace core
}  // namespace ur_reverse_interface
