/**
 * @file frame_chooser.h
 * @brief What the streaming loop sends in one control cycle: the setpoint, a queued action, a deadman frame or a
 *        keepalive. Pure: no thread, no lock, no clock of its own (the caller passes the time), no I/O.
 */
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>

#include "ur_reverse_interface/core/protocol/frame_codec.h"
#include "ur_reverse_interface/core/protocol/protocol.h"
#include "ur_reverse_interface/core/streaming/streaming_config.h"

namespace ur_reverse_interface
{
namespace core
{
/// The latest realtime command (SERVOJ, SPEEDJ, SPEEDL or POSE); each new one supersedes the previous.
struct StreamingSetpoint
{
  ControlMode mode = ControlMode::IDLE;
  /// The command's frame, built (its values scaled and checked) once when the command came; FrameChooser fills in the
  /// read timeout of each cycle.
  ReverseFrame frame{};
  /// When the command arrived; the deadman counts from here.
  std::chrono::steady_clock::time_point received;
  /// Input number, shared with the actions: the higher one came last. 0: no setpoint.
  uint64_t sequence = 0;
};

/// A one-shot frame (trajectory START / CANCEL, freedrive START / STOP, IDLE, STOPPED), sent once, in order.
struct StreamingAction
{
  ReverseFrame frame{};
  /// The mode the loop keeps alive once the action was sent.
  ControlMode resulting_mode = ControlMode::IDLE;
  /// Input number, shared with the setpoint.
  uint64_t sequence = 0;
};

/// The inputs of one cycle, as the loop read them at its start.
struct CycleInputs
{
  /// The timeouts: the read timeouts sent, the keepalive interval, the deadman.
  StreamingConfig config;
  StreamingSetpoint setpoint;
  /// The oldest queued action, taken off the queue for this cycle.
  std::optional<StreamingAction> action;
  /// Trajectories started and not yet reported back: FORWARD is kept alive while there is one.
  int outstanding_trajectories = 0;
};

/// What one cycle sends.
struct FrameChoice
{
  /// Whether a frame goes out at all (a keepalive that is not due, or anything after STOPPED, does not).
  bool send = false;
  CheckedFrame frame;
  /// The control mode of @ref frame.
  ControlMode mode = ControlMode::UNINITIALIZED;
  /// The setpoint was older than the command timeout: @ref frame stops the arm and the loop falls back to IDLE.
  bool deadman_tripped = false;
  /// Not empty: the frame this cycle would have sent failed the protocol check (inputs no builder made, or settings
  /// no validation passed), so nothing is sent; the reason.
  std::string refused;
};

/**
 * @brief Chooses the frame of each control cycle, one frame per cycle:
 *
 * 1. a queued action, if there is one (a newer setpoint waits for the next cycle);
 * 2. otherwise the setpoint, if it came after the last action: as it is, or, once it is older than the command
 *    timeout, zero velocity (SPEEDJ, SPEEDL) or the last position (SERVOJ, POSE) once, and IDLE from then on;
 * 3. otherwise a keepalive of the mode the last action left (IDLE, FORWARD while a trajectory is outstanding,
 *    FREEDRIVE), when the last frame was realtime, the mode changed, or a quarter of the keepalive timeout passed;
 *    nothing at all after STOPPED.
 *
 * It assumes every frame it chose was sent (a failed write is the caller's to count). Not thread-safe: one caller.
 */
class FrameChooser
{
public:
  using Clock = std::chrono::steady_clock;

  /// @param step_time the robot's control period, for the read-timeout policy; must be positive.
  explicit FrameChooser(std::chrono::milliseconds step_time);

  /// Chooses the frame of the cycle at @p now and records it as sent.
  FrameChoice choose(const CycleInputs& inputs, Clock::time_point now);
  /// Forgets what was sent: a new robot connection starts from IDLE with nothing sent.
  void reset();

  /// The mode of the last frame chosen (UNINITIALIZED before any).
  ControlMode lastMode() const
  {
    return last_mode_;
  }

private:
  FrameChoice keepaliveIfDue(const CycleInputs& inputs, Clock::time_point now);
  FrameChoice record(const ReverseFrame& frame, Clock::time_point now);

  const std::chrono::milliseconds step_time_;
  /// The mode kept alive between realtime frames: what the last action left.
  ControlMode base_mode_ = ControlMode::IDLE;
  uint64_t last_action_sequence_ = 0;
  bool sent_anything_ = false;
  bool last_frame_realtime_ = false;
  ControlMode last_mode_ = ControlMode::UNINITIALIZED;
  Clock::time_point last_send_;
};

}  // namespace core
}  // namespace ur_reverse_interface
