/**
 * @file request_line_reader.h
 * @brief Splits the script sender's byte stream into request lines, with a bound on their length. No I/O.
 */
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace ur_reverse_interface
{
namespace core
{
/**
 * @brief Collects bytes into newline-terminated lines of at most max_line_bytes (newline excluded).
 *
 * Not thread-safe. Memory stays bounded by max_line_bytes whatever the input.
 */
class RequestLineReader
{
public:
  enum class Result
  {
    NEED_MORE,  ///< Every byte was consumed and no line is complete yet.
    LINE,       ///< A line is complete; more bytes may remain unconsumed.
    TOO_LONG,   ///< More than max_line_bytes arrived without a newline; the peer should be disconnected.
  };

  explicit RequestLineReader(std::size_t max_line_bytes);

  /**
   * @brief Consumes bytes up to and including the first newline.
   * @param consumed how many of the @p size bytes were used; the rest belongs to later lines.
   * @param line on LINE, the line without its "\n" and without one trailing "\r".
   */
  Result feed(const uint8_t* data, std::size_t size, std::size_t& consumed, std::string& line);

private:
  const std::size_t max_line_bytes_;
  std::string partial_;
};

}  // namespace core
}  // namespace ur_reverse_interface
