/**
 * @file read_timeout.h
 * @brief The read-timeout policy of doc/protocol.md (section 3): what goes into field 0 of a reverse frame.
 */
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdint>

#include "ur_reverse_interface/core/protocol/protocol.h"
#include "ur_reverse_interface/core/status.h"

namespace ur_reverse_interface
{
namespace core
{
/**
 * @brief Resolves the read timeout the robot should use for its next read after a frame of @p mode.
 *
 * - realtime modes (SERVOJ, SPEEDJ, SPEEDL, POSE): @p requested clamped to [@p step_time, 200 ms];
 * - non-realtime modes (IDLE, FORWARD, FREEDRIVE): 0 stays 0 (blocking read), a value between 0 and
 *   @p step_time is raised to @p step_time, larger values are kept;
 * - STOPPED: always 100 ms.
 *
 * Pure and thread-safe; does not allocate on success.
 * @param step_time the robot's control period (2 ms e-Series, 8 ms CB3); must be positive.
 * @return failure, leaving @p timeout_ms unchanged, for a status-only or unknown mode, a negative @p requested,
 *         a @p requested that does not fit int32 milliseconds, or a non-positive @p step_time.
 */
Status resolveReadTimeout(ControlMode mode, std::chrono::milliseconds requested, std::chrono::milliseconds step_time,
                          int32_t& timeout_ms);

/// The robot's read timeout in the shipped configurations (robot_receive_timeout_ms): 20 ms, or five control steps
/// where that is longer (40 ms on CB3). A robot that reads nothing for longer is taken as stalled.
constexpr std::chrono::milliseconds shippedRobotReceiveTimeout(std::chrono::milliseconds step_time)
{
  return std::max(DEFAULT_REALTIME_READ_TIMEOUT, 5 * step_time);
}

/// resolveReadTimeout() for arguments known to be valid (a sendable mode, a validated StreamingConfig's timeout, a
/// positive step time); 0 if they were not.
int32_t validReadTimeout(ControlMode mode, std::chrono::milliseconds requested, std::chrono::milliseconds step_time);

}  // namespace core
}  // namespace ur_reverse_interface
