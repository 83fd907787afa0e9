// Internal: numbers in refusal reasons, as people write them ("2200", "-0.1", "1.01", "nan").
#pragma once

#include <cstdio>
#include <string>

namespace ur_reverse_interface
{
namespace core
{
/// @p value with up to @p significant_digits significant digits and no trailing zeros.
inline std::string formatNumber(double value, int significant_digits = 10)
{
  char text[48];
  std::snprintf(text, sizeof(text), "%.*g", significant_digits, value);
  return text;
}

}  // namespace core
}  // namespace ur_reverse_interface
