#include "ur_reverse_interface/core/protocol/request_line_reader.h"

#include <cstring>

namespace ur_reverse_interface
{
namespace core
{
RequestLineReader::RequestLineReader(std::size_t max_line_bytes) : max_line_bytes_(max_line_bytes)
{
}

RequestLineReader::Result RequestLineReader::feed(const uint8_t* data, std::size_t size, std::size_t& consumed,
                                                  std::string& line)
{
  const void* newline = size > 0 ? std::memchr(data, '\n', size) : nullptr;
  const std::size_t take = newline ? static_cast<std::size_t>(static_cast<const uint8_t*>(newline) - data) : size;
  if (partial_.size() + take > max_line_bytes_)
  {
    consumed = size;
    partial_.clear();
    return Result::TOO_LONG;
  }
  partial_.append(reinterpret_cast<const char*>(data), take);
  if (!newline)
  {
    consumed = size;
    return Result::NEED_MORE;
  }
  consumed = take + 1;
  line.swap(partial_);
  partial_.clear();
  if (!line.empty() && line.back() == '\r')
  {
    line.pop_back();
  }
  return Result::LINE;
}

}  // namespace core
}  // namespace ur_reverse_interface
