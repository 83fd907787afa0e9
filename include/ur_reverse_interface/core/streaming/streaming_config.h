/**
 * @file streaming_config.h
 * @brief The streaming loop's settings and the rules the robot needs them to keep.
 */
#pragma once

#include <chrono>

#include "ur_reverse_interface/core/protocol/protocol.h"
#include "ur_reverse_interface/core/status.h"

namespace ur_reverse_interface
{
namespace core
{
/// Settings of the streaming loop; may change at runtime (StreamingLoop::setConfig()).
struct StreamingConfig
{
  /// Cycles per second; 500 for e-Series, 125 for CB3.
  double control_rate = 500.0;
  /// Read timeout sent with realtime frames (SERVOJ, SPEEDJ, SPEEDL, POSE).
  std::chrono::milliseconds robot_receive_timeout = DEFAULT_REALTIME_READ_TIMEOUT;
  /// Read timeout sent with IDLE, FORWARD and FREEDRIVE keepalives; a keepalive goes out every quarter of it.
  /// 0 makes the robot's reads block; keepalives then go out once a second.
  std::chrono::milliseconds keepalive_timeout = DEFAULT_NON_REALTIME_READ_TIMEOUT;
  /// Deadman: a realtime command older than this is replaced by zero velocity (SPEEDJ, SPEEDL) or the last position
  /// (SERVOJ, POSE), and the loop falls back to IDLE.
  std::chrono::milliseconds command_timeout{ 100 };
  /// SCHED_FIFO priority asked for the loop thread when it starts; 0 keeps the normal scheduler. Without the
  /// privilege the loop runs on, normally scheduled, and says so (realtimeStatus()).
  int realtime_priority = 80;
  /// Whether the loop thread locks the process's memory (mlockall) when it starts, so no page fault stalls a cycle.
  /// Off by default: mlockall locks the whole process, every other nodelet of a shared manager included, and makes
  /// their allocations fail under a normal user's memlock limit. An opt-in for a manager that runs the driver alone.
  bool lock_memory = false;
};

/// The read timeout the robot gets with realtime frames (robot_receive_timeout as resolveReadTimeout() clamps it to
/// [step time, 200 ms]) must cover this many control periods: the schedule lets two frames be up to two periods
/// apart, and one more is the margin for a late cycle. So no control_rate below SLOWEST_CONTROL_RATE is accepted.
constexpr double MIN_RECEIVE_TIMEOUT_PERIODS = 3.0;

/// The slowest control rate whose MIN_RECEIVE_TIMEOUT_PERIODS periods fit the longest realtime read timeout: 15 Hz.
constexpr double SLOWEST_CONTROL_RATE =
    MIN_RECEIVE_TIMEOUT_PERIODS * 1000.0 / static_cast<double>(MAX_REALTIME_READ_TIMEOUT.count());

/**
 * @brief Checks rate (1..1000 Hz) and timeouts (non-negative; command_timeout positive), and that the robot can live
 *        with them: the control rate no faster than one frame per robot step of @p step_time (frames would only
 *        queue), and the realtime read timeout the robot gets (robot_receive_timeout clamped to [@p step_time,
 *        200 ms], 0 included) at least MIN_RECEIVE_TIMEOUT_PERIODS control periods (the robot would time out between
 *        frames and halt). The reason names the numbers and what to change.
 * @param step_time the robot's control period; a non-positive one is refused.
 */
Status validateStreamingConfig(const StreamingConfig& config, std::chrono::milliseconds step_time);

}  // namespace core
}  // namespace ur_reverse_interface
