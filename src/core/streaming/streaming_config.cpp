#include "ur_reverse_interface/core/streaming/streaming_config.h"

#include <cmath>
#include <limits>
#include <string>

#include "format_number.h"
#include "ur_reverse_interface/core/protocol/read_timeout.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
/// A number as people write it: "500", "0.5", "2.5".
std::string asWritten(double value)
{
  return formatNumber(value, 6);
}
}  // namespace

Status validateStreamingConfig(const StreamingConfig& config, std::chrono::milliseconds step_time)
{
  if (!(config.control_rate >= 1.0 && config.control_rate <= 1000.0))
  {
    return Status::failure("control_rate " + std::to_string(config.control_rate) + " Hz is outside [1, 1000]");
  }
  if (config.robot_receive_timeout.count() < 0 || config.keepalive_timeout.count() < 0)
  {
    return Status::failure("read timeouts must not be negative");
  }
  constexpr int64_t MAX_WIRE_MS = std::numeric_limits<int32_t>::max();
  if (config.robot_receive_timeout.count() > MAX_WIRE_MS || config.keepalive_timeout.count() > MAX_WIRE_MS)
  {
    return Status::failure("read timeouts must fit the frame's int32 milliseconds (at most " +
                           std::to_string(MAX_WIRE_MS) + " ms)");
  }
  if (config.command_timeout.count() <= 0)
  {
    return Status::failure("command_timeout must be positive");
  }
  if (step_time.count() <= 0)
  {
    return Status::failure("robot step time " + std::to_string(step_time.count()) + " ms is not positive");
  }
  const double robot_rate = 1000.0 / static_cast<double>(step_time.count());
  if (config.control_rate > robot_rate * (1.0 + 1e-9))
  {
    return Status::failure("control_rate " + asWritten(config.control_rate) +
                           " Hz is faster than the robot reads (one frame per " + std::to_string(step_time.count()) +
                           " ms step, " + asWritten(robot_rate) +
                           " Hz): frames would only queue at the robot; use at most " + asWritten(robot_rate) +
                           " Hz or set the robot generation");
  }
  // The rule holds for the timeout the robot gets, which resolveReadTimeout() clamps to [step time, 200 ms].
  const double period_ms = 1000.0 / config.control_rate;
  const double needed_ms = MIN_RECEIVE_TIMEOUT_PERIODS * period_ms;
  const int32_t sent_ms = validReadTimeout(ControlMode::SERVOJ, config.robot_receive_timeout, step_time);
  if (static_cast<double>(sent_ms) < needed_ms * (1.0 - 1e-9))
  {
    std::string reason = "robot_receive_timeout_ms " + std::to_string(config.robot_receive_timeout.count());
    if (sent_ms != config.robot_receive_timeout.count())
    {
      reason += " reaches the robot as " + std::to_string(sent_ms) + " ms (realtime read timeouts are clamped to [" +
                std::to_string(step_time.count()) + ", " + std::to_string(MAX_REALTIME_READ_TIMEOUT.count()) +
                "] ms), which";
    }
    reason += " is not well above the control period (" + asWritten(period_ms) + " ms at " +
              asWritten(config.control_rate) +
              " Hz): frames can be two periods apart, the robot would time out between them and halt; ";
    if (config.control_rate < SLOWEST_CONTROL_RATE * (1.0 - 1e-9))
    {
      reason +=
          "no read timeout covers that: use a control_rate of at least " + asWritten(SLOWEST_CONTROL_RATE) + " Hz";
    }
    else
    {
      reason += "use at least " + asWritten(std::ceil(needed_ms * (1.0 - 1e-9))) + " ms or a higher control_rate";
    }
    return Status::failure(reason);
  }
  return Status::success();
}

}  // namespace core
}  // namespace ur_reverse_interface
