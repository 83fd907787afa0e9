#include "ur_reverse_interface/core/protocol/software_version.h"

#include <charconv>
#include <tuple>

namespace ur_reverse_interface
{
namespace core
{
Status SoftwareVersion::parse(const std::string& text, SoftwareVersion& version)
{
  const Status malformed = Status::failure("'" + text +
                                           "' is not a PolyScope version such as 5.11.4 (two to four dot-separated "
                                           "numbers)");
  SoftwareVersion parsed;
  std::size_t count = 0;
  std::size_t begin = 0;
  while (true)
  {
    const std::size_t end = text.find('.', begin);
    const std::size_t stop = end == std::string::npos ? text.size() : end;
    if (count == parsed.parts.size() || stop == begin)
    {
      return malformed;
    }
    int value = 0;
    const auto result = std::from_chars(text.data() + begin, text.data() + stop, value);
    if (result.ec != std::errc() || result.ptr != text.data() + stop || value < 0)
    {
      return malformed;
    }
    parsed.parts[count++] = value;
    if (end == std::string::npos)
    {
      break;
    }
    begin = end + 1;
  }
  if (count < 2)
  {
    return malformed;
  }
  version = parsed;
  return Status::success();
}

bool SoftwareVersion::atLeast(int wanted_major, int wanted_minor, int wanted_bugfix) const
{
  return std::make_tuple(parts[0], parts[1], parts[2]) >= std::make_tuple(wanted_major, wanted_minor, wanted_bugfix);
}

std::string SoftwareVersion::toString() const
{
  std::string text = std::to_string(parts[0]) + "." + std::to_string(parts[1]) + "." + std::to_string(parts[2]);
  if (parts[3] != 0)
  {
    text += "." + std::to_string(parts[3]);
  }
  return text;
}

}  // namespace core
}  // namespace ur_reverse_interface
