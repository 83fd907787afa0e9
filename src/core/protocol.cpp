#include "ur_reverse_interface/core/protocol.h"

namespace ur_reverse_interface
{
namespace core
{
const char* toString(ControlMode mode)
{
  switch (mode)
  {
    case ControlMode::STOPPED:
      return "STOPPED";
    case ControlMode::UNINITIALIZED:
      return "UNINITIALIZED";
    case ControlMode::IDLE:
      return "IDLE";
    case ControlMode::SERVOJ:
      return "SERVOJ";
    case ControlMode::SPEEDJ:
      return "SPEEDJ";
    case ControlMode::FORWARD:
      return "FORWARD";
    case ControlMode::SPEEDL:
      return "SPEEDL";
    case ControlMode::POSE:
      return "POSE";
    case ControlMode::FREEDRIVE:
      return "FREEDRIVE";
    case ControlMode::TOOL_IN_CONTACT:
      return "TOOL_IN_CONTACT";
  }
  return "INVALID";
}

const char* toString(TrajectoryControlMessage action)
{
  switch (action)
  {
    case TrajectoryControlMessage::CANCEL:
      return "CANCEL";
    case TrajectoryControlMessage::NOOP:
      return "NOOP";
    case TrajectoryControlMessage::START:
      return "START";
  }
  return "INVALID";
}

const char* toString(FreedriveControlMessage action)
{
  switch (action)
  {
    case FreedriveControlMessage::STOP:
      return "STOP";
    case FreedriveControlMessage::NOOP:
      return "NOOP";
    case FreedriveControlMessage::START:
      return "START";
  }
  return "INVALID";
}

const char* toString(TrajectoryResult result)
{
  switch (result)
  {
    case TrajectoryResult::SUCCESS:
      return "SUCCESS";
    case TrajectoryResult::CANCELED:
      return "CANCELED";
    case TrajectoryResult::FAILURE:
      return "FAILURE";
  }
  return "INVALID";
}

const char* toString(TrajectoryPointType type)
{
  switch (type)
  {
    case TrajectoryPointType::JOINT:
      return "JOINT";
    case TrajectoryPointType::CARTESIAN:
      return "CARTESIAN";
    case TrajectoryPointType::SPLINE:
      return "SPLINE";
  }
  return "INVALID";
}

bool controlModeFromWire(int32_t value, ControlMode& mode)
{
  if (value < static_cast<int32_t>(ControlMode::STOPPED) || value > static_cast<int32_t>(ControlMode::TOOL_IN_CONTACT))
  {
    return false;
  }
  mode = static_cast<ControlMode>(value);
  return true;
}

bool trajectoryResultFromWire(int32_t value, TrajectoryResult& result)
{
  if (value < static_cast<int32_t>(TrajectoryResult::SUCCESS) ||
      value > static_cast<int32_t>(TrajectoryResult::FAILURE))
  {
    return false;
  }
  result = static_cast<TrajectoryResult>(value);
  return true;
}

}  // namespace core
}  // namespace ur_reverse_interface
