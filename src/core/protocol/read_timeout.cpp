#include "ur_reverse_interface/core/protocol/read_timeout.h"

#include <algorithm>
#include <limits>
#include <string>

namespace ur_reverse_interface
{
namespace core
{
Status resolveReadTimeout(ControlMode mode, std::chrono::milliseconds requested, std::chrono::milliseconds step_time,
                          int32_t& timeout_ms)
{
  if (step_time.count() <= 0)
  {
    return Status::failure("robot step time " + std::to_string(step_time.count()) + " ms is not positive");
  }
  if (mode == ControlMode::STOPPED)
  {
    timeout_ms = static_cast<int32_t>(STOPPED_READ_TIMEOUT.count());
    return Status::success();
  }
  if (!isRealtimeMode(mode) && !isNonRealtimeMode(mode))
  {
    return Status::failure(std::string("control mode ") + toString(mode) + " (" +
                           std::to_string(static_cast<int32_t>(mode)) + ") is status only and is never sent");
  }
  if (requested.count() < 0)
  {
    return Status::failure("read timeout " + std::to_string(requested.count()) + " ms is negative");
  }
  if (requested.count() > std::numeric_limits<int32_t>::max())
  {
    return Status::failure("read timeout " + std::to_string(requested.count()) + " ms does not fit int32");
  }

  std::chrono::milliseconds resolved = requested;
  if (isRealtimeMode(mode))
  {
    resolved = std::clamp(requested, std::min(step_time, MAX_REALTIME_READ_TIMEOUT), MAX_REALTIME_READ_TIMEOUT);
  }
  else if (requested != BLOCKING_READ && requested < step_time)
  {
    resolved = step_time;
  }
  timeout_ms = static_cast<int32_t>(resolved.count());
  return Status::success();
}

int32_t validReadTimeout(ControlMode mode, std::chrono::milliseconds requested, std::chrono::milliseconds step_time)
{
  int32_t timeout_ms = 0;
  (void)resolveReadTimeout(mode, requested, step_time, timeout_ms);
  return timeout_ms;
}

}  // namespace core
}  // namespace ur_reverse_interface
