// libFuzzer target: the script sender's request reader only ever yields lines within the limit and without a newline,
// consumes every byte, and refuses an overlong line, however the input is cut into receives.

#include <cstdlib>
#include <string>

#include "ur_reverse_interface/core/protocol/request_line_reader.h"

using namespace ur_reverse_interface::core;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size)
{
  constexpr std::size_t LIMIT = 64;
  RequestLineReader reader(LIMIT);
  std::size_t offset = 0;
  while (offset < size)
  {
    // The first byte of each chunk sets its length (1 to 64), like receives of varying size.
    const std::size_t chunk = std::min<std::size_t>(1 + (data[offset] % 64), size - offset);
    std::size_t position = 0;
    while (position < chunk)
    {
      std::size_t consumed = 0;
      std::string line;
      const auto result = reader.feed(data + offset + position, chunk - position, consumed, line);
      if (consumed == 0 || consumed > chunk - position)
      {
        std::abort();
      }
      position += consumed;
      if (result == RequestLineReader::Result::TOO_LONG)
      {
        return 0;  // the session closes the connection here
      }
      if (result == RequestLineReader::Result::LINE && (line.size() > LIMIT || line.find('\n') != std::string::npos))
      {
        std::abort();
      }
      if (result == RequestLineReader::Result::NEED_MORE && position != chunk)
      {
        std::abort();
      }
    }
    offset += chunk;
  }
  return 0;
}
