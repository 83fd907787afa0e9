#include "ur_reverse_interface/core/protocol/protocol.h"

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

const char* toString(ScriptCommand command)
{
  switch (command)
  {
    case ScriptCommand::ZERO_FTSENSOR:
      return "ZERO_FTSENSOR";
    case ScriptCommand::SET_PAYLOAD:
      return "SET_PAYLOAD";
    case ScriptCommand::SET_TOOL_VOLTAGE:
      return "SET_TOOL_VOLTAGE";
    case ScriptCommand::START_FORCE_MODE:
      return "START_FORCE_MODE";
    case ScriptCommand::END_FORCE_MODE:
      return "END_FORCE_MODE";
    case ScriptCommand::START_TOOL_CONTACT:
      return "START_TOOL_CONTACT";
    case ScriptCommand::END_TOOL_CONTACT:
      return "END_TOOL_CONTACT";
    case ScriptCommand::SET_FRICTION_COMPENSATION:
      return "SET_FRICTION_COMPENSATION";
    case ScriptCommand::FT_RTDE_INPUT_ENABLE:
      return "FT_RTDE_INPUT_ENABLE";
    case ScriptCommand::SET_GRAVITY:
      return "SET_GRAVITY";
    case ScriptCommand::SET_TCP_OFFSET:
      return "SET_TCP_OFFSET";
    case ScriptCommand::SET_FRICTION_SCALES:
      return "SET_FRICTION_SCALES";
    case ScriptCommand::SET_TARGET_PAYLOAD:
      return "SET_TARGET_PAYLOAD";
  }
  return "INVALID";
}

const char* toString(ToolContactResult result)
{
  switch (result)
  {
    case ToolContactResult::SUCCESS:
      return "SUCCESS";
    case ToolContactResult::CANCELED:
      return "CANCELED";
  }
  return "INVALID";
}

bool toolContactResultFromWire(int32_t value, ToolContactResult& result)
{
  if (value != static_cast<int32_t>(ToolContactResult::SUCCESS) &&
      value != static_cast<int32_t>(ToolContactResult::CANCELED))
  {
    return false;
  }
  result = static_cast<ToolContactResult>(value);
  return true;
}

}  // namespace core
}  // namespace ur_reverse_interface
