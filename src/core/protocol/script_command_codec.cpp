#include "ur_reverse_interface/core/protocol/script_command_codec.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "format_number.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
// Where the arguments start (doc/protocol.md, section 7); field 0 is the command.
constexpr std::size_t FIRST_ARGUMENT = 1;
constexpr std::size_t PAYLOAD_COG = 2;
constexpr std::size_t PAYLOAD_INERTIA = 5;
constexpr const char* INERTIA_NAMES[6] = { "Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz" };
constexpr std::size_t PAYLOAD_TRANSITION_TIME = 11;
constexpr std::size_t FORCE_MODE_SELECTION = 7;
constexpr std::size_t FORCE_MODE_WRENCH = 13;
constexpr std::size_t FORCE_MODE_TYPE = 19;
constexpr std::size_t FORCE_MODE_LIMITS = 20;
constexpr std::size_t FORCE_MODE_DAMPING = 26;
constexpr std::size_t FORCE_MODE_GAIN_SCALING = 27;
constexpr std::size_t FT_SENSOR_MASS = 2;
constexpr std::size_t FT_SENSOR_OFFSET = 3;
constexpr std::size_t FT_SENSOR_COG = 6;
constexpr std::size_t COULOMB_SCALES = 7;

/// Scales @p count values into @p fields from @p first on; the reason names "@p what i" (i from 0).
Status scaleValues(const double* values, std::size_t count, const char* what, ScriptCommandFields& fields,
                   std::size_t first)
{
  for (std::size_t i = 0; i < count; ++i)
  {
    const std::string name = count == 1 ? std::string(what) : std::string(what) + " " + std::to_string(i);
    const Status scaled = scaleToWire(values[i], fields[first + i], name.c_str());
    if (!scaled.ok())
    {
      return scaled;
    }
  }
  return Status::success();
}

template <std::size_t N>
Status scaleArray(const std::array<double, N>& values, const char* what, ScriptCommandFields& fields, std::size_t first)
{
  return scaleValues(values.data(), N, what, fields, first);
}

/// @p value within [@p low, @p high] (finite); the reason names it.
Status checkRange(double value, double low, double high, const std::string& what)
{
  if (!std::isfinite(value) || value < low || value > high)
  {
    return Status::failure(what + " = " + formatNumber(value) + " is outside [" + formatNumber(low) + ", " +
                           formatNumber(high) + "]");
  }
  return Status::success();
}

Status checkNotNegative(double value, const std::string& what)
{
  if (std::isfinite(value) && value < 0.0)
  {
    return Status::failure(what + " = " + formatNumber(value) + " is negative");
  }
  return Status::success();  // NaN and infinity are refused with their own reason when scaled
}

/// @p fields gets @p built only when @p status is success: a refused command leaves the caller's fields unchanged.
Status keepIfValid(const Status& status, const ScriptCommandFields& built, ScriptCommandFields& fields)
{
  if (status.ok())
  {
    fields = built;
  }
  return status;
}

ScriptCommandFields commandFields(ScriptCommand command)
{
  ScriptCommandFields fields{};
  fields[0] = static_cast<int32_t>(command);
  return fields;
}

Status encodeMassAndCog(ScriptCommand command, double mass, const Vector3d& cog, ScriptCommandFields& built)
{
  built = commandFields(command);
  Status status = checkNotNegative(mass, "payload mass");
  if (status.ok())
  {
    status = scaleValues(&mass, 1, "payload mass", built, FIRST_ARGUMENT);
  }
  if (status.ok())
  {
    status = scaleArray(cog, "payload center of gravity", built, PAYLOAD_COG);
  }
  return status;
}

Status versionNeeded(ScriptCommand command, const std::optional<SoftwareVersion>& version, const char* what,
                     const std::string& needs)
{
  if (!version)
  {
    return Status::failure(std::string(what) + " needs " + needs +
                           "; robot_software_version is not set, so the driver cannot tell whether this robot runs " +
                           toString(command) + "; set it to the robot's PolyScope version");
  }
  return Status::failure(std::string(what) + " needs " + needs + "; this robot runs PolyScope " + version->toString());
}
}  // namespace

Status encodeCommandWithoutArguments(ScriptCommand command, ScriptCommandFields& fields)
{
  switch (command)
  {
    case ScriptCommand::ZERO_FTSENSOR:
    case ScriptCommand::END_FORCE_MODE:
    case ScriptCommand::START_TOOL_CONTACT:
    case ScriptCommand::END_TOOL_CONTACT:
      fields = commandFields(command);
      return Status::success();
    default:
      return Status::failure(std::string("script command ") + toString(command) + " (" +
                             std::to_string(static_cast<int32_t>(command)) + ") is not one without arguments");
  }
}

Status encodeSetPayload(double mass, const Vector3d& center_of_gravity, ScriptCommandFields& fields)
{
  ScriptCommandFields built;
  return keepIfValid(encodeMassAndCog(ScriptCommand::SET_PAYLOAD, mass, center_of_gravity, built), built, fields);
}

Status encodeSetToolVoltage(int32_t volts, ScriptCommandFields& fields)
{
  if (std::find(std::begin(TOOL_VOLTAGES), std::end(TOOL_VOLTAGES), volts) == std::end(TOOL_VOLTAGES))
  {
    return Status::failure("tool voltage " + std::to_string(volts) + " V: the tool supplies 0, 12 or 24 V");
  }
  fields = commandFields(ScriptCommand::SET_TOOL_VOLTAGE);
  fields[FIRST_ARGUMENT] = volts * MULT_JOINTSTATE;
  return Status::success();
}

Status encodeStartForceMode(const ForceModeParameters& parameters, ScriptCommandFields& fields)
{
  ScriptCommandFields built = commandFields(ScriptCommand::START_FORCE_MODE);
  Status status = scaleArray(parameters.task_frame, "force mode task frame", built, FIRST_ARGUMENT);
  for (std::size_t i = 0; status.ok() && i < parameters.selection.size(); ++i)
  {
    if (parameters.selection[i] != 0 && parameters.selection[i] != 1)
    {
      status = Status::failure("force mode selection " + std::to_string(i) + " = " +
                               std::to_string(parameters.selection[i]) + ": each axis is 0 (not compliant) or 1");
    }
    built[FORCE_MODE_SELECTION + i] = parameters.selection[i] * MULT_JOINTSTATE;
  }
  if (status.ok())
  {
    status = scaleArray(parameters.wrench, "force mode wrench", built, FORCE_MODE_WRENCH);
  }
  const int32_t type = static_cast<int32_t>(parameters.type);
  if (status.ok() &&
      (type < static_cast<int32_t>(ForceModeType::POINT) || type > static_cast<int32_t>(ForceModeType::MOTION)))
  {
    status = Status::failure("force mode type " + std::to_string(type) + ": it is 1, 2 or 3");
  }
  built[FORCE_MODE_TYPE] = type * MULT_JOINTSTATE;
  for (std::size_t i = 0; status.ok() && i < parameters.limits.size(); ++i)
  {
    status = checkNotNegative(parameters.limits[i], "force mode limit " + std::to_string(i));
  }
  if (status.ok())
  {
    status = scaleArray(parameters.limits, "force mode limit", built, FORCE_MODE_LIMITS);
  }
  if (status.ok())
  {
    status = checkRange(parameters.damping, 0.0, 1.0, "force mode damping");
  }
  if (status.ok())
  {
    status = scaleValues(&parameters.damping, 1, "force mode damping", built, FORCE_MODE_DAMPING);
  }
  const double gain_scaling = parameters.gain_scaling.value_or(1.0);
  if (status.ok())
  {
    status = checkRange(gain_scaling, 0.0, 2.0, "force mode gain scaling");
  }
  if (status.ok())
  {
    status = scaleValues(&gain_scaling, 1, "force mode gain scaling", built, FORCE_MODE_GAIN_SCALING);
  }
  return keepIfValid(status, built, fields);
}

Status encodeSetFrictionCompensation(bool enabled, ScriptCommandFields& fields)
{
  fields = commandFields(ScriptCommand::SET_FRICTION_COMPENSATION);
  fields[FIRST_ARGUMENT] = enabled ? 1 : 0;
  return Status::success();
}

Status encodeFtRtdeInputEnable(const FtRtdeInput& input, ScriptCommandFields& fields)
{
  ScriptCommandFields built = commandFields(ScriptCommand::FT_RTDE_INPUT_ENABLE);
  built[FIRST_ARGUMENT] = input.enabled ? 1 : 0;
  Status status = checkNotNegative(input.sensor_mass, "force/torque sensor mass");
  if (status.ok())
  {
    status = scaleValues(&input.sensor_mass, 1, "force/torque sensor mass", built, FT_SENSOR_MASS);
  }
  if (status.ok())
  {
    status = scaleArray(input.sensor_measuring_offset, "force/torque sensor measuring offset", built, FT_SENSOR_OFFSET);
  }
  if (status.ok())
  {
    status = scaleArray(input.sensor_center_of_gravity, "force/torque sensor center of gravity", built, FT_SENSOR_COG);
  }
  return keepIfValid(status, built, fields);
}

Status encodeSetGravity(const Vector3d& gravity, ScriptCommandFields& fields)
{
  ScriptCommandFields built = commandFields(ScriptCommand::SET_GRAVITY);
  return keepIfValid(scaleArray(gravity, "gravity", built, FIRST_ARGUMENT), built, fields);
}

Status encodeSetTcpOffset(const Vector6d& tcp_offset, ScriptCommandFields& fields)
{
  ScriptCommandFields built = commandFields(ScriptCommand::SET_TCP_OFFSET);
  return keepIfValid(scaleArray(tcp_offset, "TCP offset", built, FIRST_ARGUMENT), built, fields);
}

Status encodeSetFrictionScales(const Vector6d& viscous, const Vector6d& coulomb, ScriptCommandFields& fields)
{
  ScriptCommandFields built = commandFields(ScriptCommand::SET_FRICTION_SCALES);
  Status status = Status::success();
  for (std::size_t i = 0; status.ok() && i < 6; ++i)
  {
    status = checkRange(viscous[i], 0.0, 1.0, "viscous friction scale " + std::to_string(i));
    if (status.ok())
    {
      status = checkRange(coulomb[i], 0.0, 1.0, "Coulomb friction scale " + std::to_string(i));
    }
  }
  if (status.ok())
  {
    status = scaleArray(viscous, "viscous friction scale", built, FIRST_ARGUMENT);
  }
  if (status.ok())
  {
    status = scaleArray(coulomb, "Coulomb friction scale", built, COULOMB_SCALES);
  }
  return keepIfValid(status, built, fields);
}

Status encodeSetTargetPayload(const TargetPayload& payload, ScriptCommandFields& fields)
{
  ScriptCommandFields built;
  Status status = encodeMassAndCog(ScriptCommand::SET_TARGET_PAYLOAD, payload.mass, payload.center_of_gravity, built);
  // The manual: set_target_payload throws (and the program stops) beyond these. NaN and Inf: scaleArray says so.
  for (std::size_t i = 0; status.ok() && i < payload.inertia.size(); ++i)
  {
    if (!std::isfinite(payload.inertia[i]))
    {
      continue;
    }
    status = checkRange(payload.inertia[i], i < 3 ? 0.0 : -MAX_PAYLOAD_INERTIA, MAX_PAYLOAD_INERTIA,
                        std::string("payload inertia ") + INERTIA_NAMES[i] + " [kg*m^2]");
  }
  if (status.ok())
  {
    status = scaleArray(payload.inertia, "payload inertia", built, PAYLOAD_INERTIA);
  }
  if (status.ok())
  {
    status = checkNotNegative(payload.transition_time, "payload transition time");
  }
  if (status.ok())
  {
    status = scaleValues(&payload.transition_time, 1, "payload transition time", built, PAYLOAD_TRANSITION_TIME);
  }
  return keepIfValid(status, built, fields);
}

Status checkScriptCommandSupported(ScriptCommand command, const std::optional<SoftwareVersion>& version,
                                   bool uses_gain_scaling)
{
  switch (command)
  {
    case ScriptCommand::FT_RTDE_INPUT_ENABLE:
      if (!version || !(version->isCb3() ? version->atLeast(3, 14, 1) : version->atLeast(5, 9, 1)))
      {
        return versionNeeded(command, version, "FT_RTDE_INPUT_ENABLE (ft_rtde_input_enable)",
                             "PolyScope 3.14.1 (CB3) or 5.9.1 (e-Series) or later");
      }
      return Status::success();
    case ScriptCommand::SET_TARGET_PAYLOAD:
      if (!version || !version->isESeries() || !version->atLeast(5, 10, 0))
      {
        return versionNeeded(command, version, "SET_TARGET_PAYLOAD (set_target_payload)",
                             "an e-Series robot with PolyScope 5.10 or later (SET_PAYLOAD, mass and center of gravity, "
                             "runs on every robot)");
      }
      return Status::success();
    case ScriptCommand::SET_FRICTION_COMPENSATION:
      if (!version || !version->isESeries() || !version->atLeast(5, 23, 0))
      {
        return versionNeeded(command, version, toString(command),
                             "torque control, an e-Series robot with PolyScope 5.23 or later");
      }
      return Status::success();
    case ScriptCommand::SET_FRICTION_SCALES:
      // direct_torque's viscous_scale and coulomb_scale came with 5.25.1 (5.23 has only friction_comp).
      if (!version || !version->isESeries() || !version->atLeast(5, 25, 1))
      {
        return versionNeeded(command, version, toString(command),
                             "torque control's friction scales, an e-Series robot with PolyScope 5.25.1 or later");
      }
      return Status::success();
    case ScriptCommand::START_FORCE_MODE:
      if (uses_gain_scaling && (!version || !version->isESeries()))
      {
        return versionNeeded(command, version, "force mode gain scaling (force_mode_set_gain_scaling)",
                             "an e-Series robot (PolyScope 5); leave it unset on CB3");
      }
      return Status::success();
    case ScriptCommand::ZERO_FTSENSOR:
    case ScriptCommand::SET_PAYLOAD:
    case ScriptCommand::SET_TOOL_VOLTAGE:
    case ScriptCommand::END_FORCE_MODE:
    case ScriptCommand::START_TOOL_CONTACT:
    case ScriptCommand::END_TOOL_CONTACT:
    case ScriptCommand::SET_GRAVITY:
    case ScriptCommand::SET_TCP_OFFSET:
      return Status::success();
  }
  return Status::failure("unknown script command " + std::to_string(static_cast<int32_t>(command)));
}

ScriptCommandBytes encodeScriptCommandFields(const ScriptCommandFields& fields)
{
  return encodeFieldArray(fields);
}

}  // namespace core
}  // namespace ur_reverse_interface
