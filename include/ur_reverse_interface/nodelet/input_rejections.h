/**
 * @file input_rejections.h
 * @brief The count of refused inputs by reason, with one throttled log line per reason, shared by every input of one
 *        nodelet (topics, services, actions).
 */
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <string>

#include "ur_reverse_interface/core/logging.h"
#include "ur_reverse_interface/ros/command_mapping.h"

namespace ur_reverse_interface
{
/// Counts and logs refused inputs; any thread.
class InputRejections
{
public:
  explicit InputRejections(core::LogHandler log_handler) : log_handler_(std::move(log_handler))
  {
  }

  /// @p input ("a joint_command") was refused for @p rejection, because of @p message; nothing was sent.
  void reject(mapping::Rejection rejection, const std::string& input, const std::string& message)
  {
    const std::size_t index = static_cast<std::size_t>(rejection);
    ++counts_[index];
    throttles_[index].log(log_handler_, core::LogLevel::ERROR, [&] {
      return "refused " + input + ": " + message + " (" + mapping::toString(rejection) + "); nothing was sent";
    });
  }

  /// The counts by reason (index: mapping::Rejection).
  std::array<uint64_t, mapping::REJECTION_COUNT> counts() const
  {
    std::array<uint64_t, mapping::REJECTION_COUNT> counts{};
    for (std::size_t i = 0; i < mapping::REJECTION_COUNT; ++i)
    {
      counts[i] = counts_[i];
    }
    return counts;
  }

private:
  const core::LogHandler log_handler_;
  std::array<std::atomic<uint64_t>, mapping::REJECTION_COUNT> counts_{};
  std::array<core::LogThrottle, mapping::REJECTION_COUNT> throttles_;
};

}  // namespace ur_reverse_interface
