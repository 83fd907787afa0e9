// Internal to the simulator: big-endian values appended to a message under construction (the controller's RTDE
// packages and its primary/secondary interface messages).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace ur_reverse_interface
{
namespace urscript_sim
{
/// Appends big-endian values to a package under construction.
class Writer
{
public:
  explicit Writer(std::vector<uint8_t>& out) : out_(out)
  {
  }
  void u8(uint8_t value)
  {
    out_.push_back(value);
  }
  void u32(uint32_t value)
  {
    for (int shift = 24; shift >= 0; shift -= 8)
    {
      out_.push_back(static_cast<uint8_t>(value >> shift));
    }
  }
  void i32(int32_t value)
  {
    u32(static_cast<uint32_t>(value));
  }
  void u64(uint64_t value)
  {
    for (int shift = 56; shift >= 0; shift -= 8)
    {
      out_.push_back(static_cast<uint8_t>(value >> shift));
    }
  }
  void f32(float value)
  {
    uint32_t bits = 0;
    std::memcpy(&bits, &value, sizeof bits);
    u32(bits);
  }
  void f64(double value)
  {
    uint64_t bits = 0;
    std::memcpy(&bits, &value, sizeof bits);
    u64(bits);
  }
  template <std::size_t N>
  void f64s(const std::array<double, N>& values)
  {
    for (double value : values)
    {
      f64(value);
    }
  }
  void text(const std::string& text)
  {
    out_.insert(out_.end(), text.begin(), text.end());
  }

  /// Where the next value goes: remember it to fill in a size with sizeAt().
  std::size_t position() const
  {
    return out_.size();
  }
  /// Writes the number of bytes from @p start to the end as the int32 at @p start (a size field written as 0).
  void sizeAt(std::size_t start)
  {
    const auto size = static_cast<uint32_t>(out_.size() - start);
    for (std::size_t i = 0; i < 4; ++i)
    {
      out_[start + i] = static_cast<uint8_t>(size >> (24 - 8 * i));
    }
  }

private:
  std::vector<uint8_t>& out_;
};

}  // namespace urscript_sim
}  // namespace ur_reverse_interface
