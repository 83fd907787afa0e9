#include "ur_reverse_interface/core/streaming/frame_chooser.h"

#include <algorithm>
#include <stdexcept>

#include "ur_reverse_interface/core/protocol/read_timeout.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
std::chrono::milliseconds keepaliveInterval(std::chrono::milliseconds keepalive_timeout)
{
  if (keepalive_timeout.count() == 0)
  {
    return std::chrono::milliseconds(1000);
  }
  return std::max(std::chrono::milliseconds(1), keepalive_timeout / 4);
}
}  // namespace

FrameChooser::FrameChooser(std::chrono::milliseconds step_time) : step_time_(step_time)
{
  if (step_time.count() <= 0)
  {
    throw std::invalid_argument("frame chooser: needs a positive step time");
  }
}

void FrameChooser::reset()
{
  base_mode_ = ControlMode::IDLE;
  last_action_sequence_ = 0;
  sent_anything_ = false;
  last_frame_realtime_ = false;
  last_mode_ = ControlMode::UNINITIALIZED;
}

FrameChoice FrameChooser::record(const ReverseFrame& frame, Clock::time_point now)
{
  FrameChoice choice;
  // The one layout check on the loop's path (the values were checked when their command was built); allocates only
  // when it fails.
  const Status valid = CheckedFrame::check(frame, step_time_, choice.frame);
  if (!valid.ok())
  {
    choice.refused = valid.reason();
    return choice;
  }
  choice.send = true;
  controlModeFromWire(frame[FRAME_CONTROL_MODE_INDEX], choice.mode);
  last_mode_ = choice.mode;
  sent_anything_ = true;
  last_send_ = now;
  last_frame_realtime_ = isRealtimeMode(choice.mode);
  return choice;
}

FrameChoice FrameChooser::choose(const CycleInputs& inputs, Clock::time_point now)
{
  if (inputs.action)
  {
    base_mode_ = inputs.action->resulting_mode;
    last_action_sequence_ = inputs.action->sequence;
    return record(inputs.action->frame, now);  // a newer setpoint goes in the next cycle
  }

  const StreamingSetpoint& setpoint = inputs.setpoint;
  if (setpoint.sequence != 0 && setpoint.sequence > last_action_sequence_)
  {
    ReverseFrame frame = setpoint.frame;
    frame[FRAME_READ_TIMEOUT_INDEX] = validReadTimeout(setpoint.mode, inputs.config.robot_receive_timeout, step_time_);
    const bool deadman = now - setpoint.received > inputs.config.command_timeout;
    if (deadman)
    {
      // The publisher went quiet: stop moving (zero velocity, or the last position again), then fall back to IDLE from
      // the next cycle on.
      if (isVelocityMode(setpoint.mode))
      {
        std::fill(frame.begin() + FRAME_FIRST_VALUE_INDEX, frame.begin() + FRAME_CONTROL_MODE_INDEX, 0);
      }
      base_mode_ = ControlMode::IDLE;
      last_action_sequence_ = setpoint.sequence;  // the setpoint is done with
    }
    FrameChoice choice = record(frame, now);
    choice.deadman_tripped = deadman;
    return choice;
  }
  return keepaliveIfDue(inputs, now);
}

FrameChoice FrameChooser::keepaliveIfDue(const CycleInputs& inputs, Clock::time_point now)
{
  if (base_mode_ == ControlMode::FORWARD && inputs.outstanding_trajectories == 0)
  {
    base_mode_ = ControlMode::IDLE;
  }
  if (base_mode_ == ControlMode::STOPPED)
  {
    return {};  // the robot program is leaving; nothing more to say
  }
  const bool due = !sent_anything_ || last_frame_realtime_ ||
                   now - last_send_ >= keepaliveInterval(inputs.config.keepalive_timeout) || base_mode_ != last_mode_;
  if (!due)
  {
    return {};
  }
  ReverseFrame frame;
  const int32_t timeout = validReadTimeout(base_mode_, inputs.config.keepalive_timeout, step_time_);
  switch (base_mode_)
  {
    case ControlMode::FORWARD:
      (void)buildTrajectoryControlFrame(TrajectoryControlMessage::NOOP, 0, timeout, frame);
      break;
    case ControlMode::FREEDRIVE:
      (void)buildFreedriveFrame(FreedriveControlMessage::NOOP, timeout, frame);
      break;
    default:
      frame = buildIdleFrame(timeout);
      break;
  }
  return record(frame, now);
}

}  // namespace core
}  // namespace ur_reverse_interface
