// libFuzzer target: the trajectory result reader accounts for every byte (results, unknown values, discarded and
// pending fragments) however the stream is cut into receives and however much time passes between them.

#include <chrono>
#include <cstdlib>

#include "ur_reverse_interface/core/protocol/result_stream_reader.h"

using namespace ur_reverse_interface::core;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size)
{
  TrajectoryResultReader reader(std::chrono::milliseconds(100));
  std::size_t results = 0;
  std::size_t unknown = 0;
  std::size_t discarded = 0;
  TrajectoryResultReader::Events events;
  events.on_result = [&](TrajectoryResult result) {
    if (static_cast<int32_t>(result) < 0 || static_cast<int32_t>(result) > 2)
    {
      std::abort();
    }
    ++results;
  };
  events.on_unknown = [&](int32_t value) {
    if (value >= 0 && value <= 2)
    {
      std::abort();  // a known value must never be reported as unknown
    }
    ++unknown;
  };
  events.on_discarded = [&](std::size_t bytes) { discarded += bytes; };

  auto now = std::chrono::steady_clock::time_point{};
  std::size_t fed = 0;
  std::size_t offset = 0;
  // Each chunk: one control byte (low nibble: chunk length, high nibble: time step in 16 ms units), then the data.
  while (offset < size)
  {
    const uint8_t control = data[offset++];
    const std::size_t length = std::min<std::size_t>(control & 0x0f, size - offset);
    now += std::chrono::milliseconds(16 * (control >> 4));
    reader.feed(data + offset, length, now, events);
    offset += length;
    fed += length;
    if (4 * (results + unknown) + discarded + reader.pendingBytes() != fed)
    {
      std::abort();
    }
  }
  reader.reset(events);
  if (reader.pendingBytes() != 0 || 4 * (results + unknown) + discarded != fed)
  {
    std::abort();
  }
  return 0;
}
