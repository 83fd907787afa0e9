/**
 * @file software_version.h
 * @brief A PolyScope version ("5.11.4", "3.15.7.106331") and the features that need a newer one.
 */
#pragma once

#include <array>
#include <string>

#include "ur_reverse_interface/core/status.h"

namespace ur_reverse_interface
{
namespace core
{
/// A PolyScope version: major (3 CB3, 5 e-Series), minor, bugfix, build; missing parts are 0.
struct SoftwareVersion
{
  std::array<int, 4> parts{};

  /**
   * @brief Reads "5.11.4" or "3.15.7.106331": two to four dot-separated non-negative numbers.
   * @return failure naming @p text, leaving @p version unchanged, for anything else.
   */
  static Status parse(const std::string& text, SoftwareVersion& version);

  int major() const
  {
    return parts[0];
  }
  bool isCb3() const
  {
    return parts[0] == 3;
  }
  bool isESeries() const
  {
    return parts[0] == 5;
  }
  /// True when this version is @p major.@p minor.@p bugfix or later (build numbers are not compared).
  bool atLeast(int major, int minor, int bugfix = 0) const;
  /// "5.11.4" (the build number only when it is not 0).
  std::string toString() const;
};

}  // namespace core
}  // namespace ur_reverse_interface
