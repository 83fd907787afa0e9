#include "ur_reverse_interface/core/protocol/robot_program.h"

#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <locale>
#include <sstream>
#include <system_error>
#include <vector>

#include "format_number.h"
#include "ur_reverse_interface/core/protocol/software_version.h"

namespace ur_reverse_interface
{
namespace core
{
namespace
{
std::string formatInClassicLocale(double value, bool fixed, int precision)
{
  std::ostringstream out;
  out.imbue(std::locale::classic());
  if (fixed)
  {
    out << std::fixed;
  }
  out.precision(precision);
  out << value;
  return out.str();
}

bool readsBackAs(const std::string& text, double value)
{
  std::istringstream in(text);
  in.imbue(std::locale::classic());
  double read_back = 0.0;
  return static_cast<bool>(in >> read_back) && read_back == value;
}

/// Shortest text that reads back as the same double, e.g. "0.03", "2000", "1e-07", as std::to_chars writes it (which
/// for a double needs GCC 11; ROS Noetic cells build with GCC 9), and whatever the process's locale: another driver
/// in the same manager may have set one with a decimal comma.
std::string formatDouble(double value)
{
  if (!std::isfinite(value))
  {
    return formatNumber(value);  // "nan", "inf": for a refusal's reason, never for the program
  }
  std::string shortest;
  for (const bool fixed : { true, false })
  {
    for (int precision = fixed ? 0 : 1; precision <= 17; ++precision)
    {
      const std::string text = formatInClassicLocale(value, fixed, precision);
      if (readsBackAs(text, value))
      {
        if (shortest.empty() || text.size() < shortest.size())
        {
          shortest = text;
        }
        break;
      }
    }
  }
  return shortest;
}

template <typename Enum>
std::string wire(Enum value)
{
  return std::to_string(static_cast<int32_t>(value));
}

bool inRange(double value, double low, double high)
{
  return value >= low && value <= high;  // false for NaN
}

std::size_t lineOf(const std::string& text, std::size_t offset)
{
  std::size_t line = 1;
  for (std::size_t i = 0; i < offset && i < text.size(); ++i)
  {
    line += text[i] == '\n' ? 1 : 0;
  }
  return line;
}

}  // namespace

Status validateRobotProgramSettings(const RobotProgramSettings& settings)
{
  if (settings.reverse_port == 0 || settings.trajectory_port == 0 || settings.script_command_port == 0)
  {
    return Status::failure("the robot program needs the ports actually bound; got reverse port " +
                           std::to_string(settings.reverse_port) + ", trajectory port " +
                           std::to_string(settings.trajectory_port) + " and script command port " +
                           std::to_string(settings.script_command_port));
  }
  if (settings.step_time.count() <= 0)
  {
    return Status::failure("step_time " + std::to_string(settings.step_time.count()) + " ms is not positive");
  }
  return validateRobotProgramTuning(settings);
}

Status validateRobotProgramTuning(const RobotProgramSettings& settings)
{
  if (!inRange(settings.servoj_gain, MIN_SERVOJ_GAIN, MAX_SERVOJ_GAIN))
  {
    return Status::failure("servoj_gain " + formatDouble(settings.servoj_gain) + " is outside [100, 2000]");
  }
  if (!inRange(settings.servoj_lookahead_time, MIN_SERVOJ_LOOKAHEAD_TIME, MAX_SERVOJ_LOOKAHEAD_TIME))
  {
    return Status::failure("servoj_lookahead_time " + formatDouble(settings.servoj_lookahead_time) +
                           " s is outside [0.03, 0.2]");
  }
  if (!inRange(settings.speedj_acceleration, MIN_SPEEDJ_ACCELERATION, MAX_SPEEDJ_ACCELERATION))
  {
    return Status::failure("speedj_acceleration " + formatDouble(settings.speedj_acceleration) +
                           " rad/s^2 is outside [0.1, 40]");
  }
  if (!inRange(settings.speedl_acceleration, MIN_SPEEDL_ACCELERATION, MAX_SPEEDL_ACCELERATION))
  {
    return Status::failure("speedl_acceleration " + formatDouble(settings.speedl_acceleration) +
                           " m/s^2 is outside [0.05, 10]");
  }
  if (!inRange(settings.max_joint_speed, MIN_JUMP_GUARD_JOINT_SPEED, MAX_JUMP_GUARD_JOINT_SPEED))
  {
    return Status::failure("max_joint_speed " + formatDouble(settings.max_joint_speed) +
                           " rad/s is outside [0.1, 6.3]");
  }
  if (!settings.robot_software_version.empty())
  {
    return checkRobotSoftwareVersion(settings.robot_software_version);
  }
  return Status::success();
}

Status checkRobotSoftwareVersion(const std::string& version)
{
  SoftwareVersion parsed;
  const Status readable = SoftwareVersion::parse(version, parsed);
  if (!readable.ok())
  {
    return Status::failure("robot_software_version " + readable.reason());
  }
  const int* minimum = nullptr;
  if (parsed.isCb3())
  {
    minimum = MIN_CB3_SOFTWARE_VERSION;
  }
  else if (parsed.isESeries())
  {
    minimum = MIN_E_SERIES_SOFTWARE_VERSION;
  }
  else
  {
    return Status::failure("robot_software_version '" + version +
                           "' is neither a CB3 (3.x) nor an e-Series (5.x) PolyScope; the robot program runs on 3.14.3 "
                           "and later or 5.9.4 and later");
  }
  if (!parsed.atLeast(minimum[0], minimum[1], minimum[2]))
  {
    const std::string minimum_text =
        std::to_string(minimum[0]) + "." + std::to_string(minimum[1]) + "." + std::to_string(minimum[2]);
    return Status::failure("robot_software_version " + version +
                           " is too old: the robot program computes with lists, "
                           "which PolyScope supports from " +
                           minimum_text + " on; update the robot");
  }
  return Status::success();
}

std::vector<std::pair<std::string, std::string>> robotProgramPlaceholders(const RobotProgramSettings& settings)
{
  const bool e_series = settings.step_time < CB3_STEP_TIME;
  SoftwareVersion version;
  const bool version_known = SoftwareVersion::parse(settings.robot_software_version, version).ok();
  const bool has_target_payload = e_series && version_known && version.isESeries() && version.atLeast(5, 10, 0);
  // Only the stricter of the sources (3.15 / 5.10, not 5.9): a controller refuses a program that names it otherwise.
  const bool has_ik_solution_check =
      version_known && (version.isCb3() ? version.atLeast(3, 15, 0) : version.isESeries() && version.atLeast(5, 10, 0));
  return {
    { "PC_ADDRESS", settings.pc_address },
    { "REVERSE_PORT", std::to_string(settings.reverse_port) },
    { "TRAJECTORY_PORT", std::to_string(settings.trajectory_port) },
    { "SCRIPT_COMMAND_PORT", std::to_string(settings.script_command_port) },
    { "SERVOJ_GAIN", formatDouble(settings.servoj_gain) },
    { "SERVOJ_LOOKAHEAD_TIME", formatDouble(settings.servoj_lookahead_time) },
    { "STEP_TIME", formatDouble(static_cast<double>(settings.step_time.count()) / 1000.0) },
    { "SPEEDJ_ACCELERATION", formatDouble(settings.speedj_acceleration) },
    { "SPEEDL_ACCELERATION", formatDouble(settings.speedl_acceleration) },
    { "MAX_JOINT_SPEED", formatDouble(settings.max_joint_speed) },
    { "MULT_JOINTSTATE", std::to_string(MULT_JOINTSTATE) },
    { "REVERSE_FRAME_FIELDS", std::to_string(REVERSE_FRAME_FIELDS) },
    { "TRAJECTORY_POINT_FIELDS", std::to_string(TRAJECTORY_POINT_FIELDS) },
    { "SCRIPT_COMMAND_FIELDS", std::to_string(SCRIPT_COMMAND_FIELDS) },
    { "FRAMES_READ_MODULUS", std::to_string(FRAMES_READ_MODULUS) },
    { "MODE_STOPPED", wire(ControlMode::STOPPED) },
    { "MODE_UNINITIALIZED", wire(ControlMode::UNINITIALIZED) },
    { "MODE_IDLE", wire(ControlMode::IDLE) },
    { "MODE_SERVOJ", wire(ControlMode::SERVOJ) },
    { "MODE_SPEEDJ", wire(ControlMode::SPEEDJ) },
    { "MODE_FORWARD", wire(ControlMode::FORWARD) },
    { "MODE_SPEEDL", wire(ControlMode::SPEEDL) },
    { "MODE_POSE", wire(ControlMode::POSE) },
    { "MODE_FREEDRIVE", wire(ControlMode::FREEDRIVE) },
    { "MODE_TOOL_IN_CONTACT", wire(ControlMode::TOOL_IN_CONTACT) },
    { "TRAJECTORY_START", wire(TrajectoryControlMessage::START) },
    { "TRAJECTORY_CANCEL", wire(TrajectoryControlMessage::CANCEL) },
    { "TRAJECTORY_NOOP", wire(TrajectoryControlMessage::NOOP) },
    { "FREEDRIVE_START", wire(FreedriveControlMessage::START) },
    { "FREEDRIVE_STOP", wire(FreedriveControlMessage::STOP) },
    { "FREEDRIVE_NOOP", wire(FreedriveControlMessage::NOOP) },
    { "RESULT_SUCCESS", wire(TrajectoryResult::SUCCESS) },
    { "RESULT_CANCELED", wire(TrajectoryResult::CANCELED) },
    { "RESULT_FAILURE", wire(TrajectoryResult::FAILURE) },
    { "POINT_JOINT", wire(TrajectoryPointType::JOINT) },
    { "POINT_CARTESIAN", wire(TrajectoryPointType::CARTESIAN) },
    { "POINT_SPLINE", wire(TrajectoryPointType::SPLINE) },
    { "SPLINE_CUBIC", wire(SplineType::CUBIC) },
    { "SPLINE_QUINTIC", wire(SplineType::QUINTIC) },
    { "COMMAND_ZERO_FTSENSOR", wire(ScriptCommand::ZERO_FTSENSOR) },
    { "COMMAND_SET_PAYLOAD", wire(ScriptCommand::SET_PAYLOAD) },
    { "COMMAND_SET_TOOL_VOLTAGE", wire(ScriptCommand::SET_TOOL_VOLTAGE) },
    { "COMMAND_START_FORCE_MODE", wire(ScriptCommand::START_FORCE_MODE) },
    { "COMMAND_END_FORCE_MODE", wire(ScriptCommand::END_FORCE_MODE) },
    { "COMMAND_START_TOOL_CONTACT", wire(ScriptCommand::START_TOOL_CONTACT) },
    { "COMMAND_END_TOOL_CONTACT", wire(ScriptCommand::END_TOOL_CONTACT) },
    { "COMMAND_SET_FRICTION_COMPENSATION", wire(ScriptCommand::SET_FRICTION_COMPENSATION) },
    { "COMMAND_FT_RTDE_INPUT_ENABLE", wire(ScriptCommand::FT_RTDE_INPUT_ENABLE) },
    { "COMMAND_SET_GRAVITY", wire(ScriptCommand::SET_GRAVITY) },
    { "COMMAND_SET_TCP_OFFSET", wire(ScriptCommand::SET_TCP_OFFSET) },
    { "COMMAND_SET_FRICTION_SCALES", wire(ScriptCommand::SET_FRICTION_SCALES) },
    { "COMMAND_SET_TARGET_PAYLOAD", wire(ScriptCommand::SET_TARGET_PAYLOAD) },
    { "TOOL_CONTACT_SUCCESS", wire(ToolContactResult::SUCCESS) },
    { "TOOL_CONTACT_CANCELED", wire(ToolContactResult::CANCELED) },
    { "TOOL_CONTACT_FUNCTION", e_series ? "tool_contact" : "toolContactUnavailable" },
    { "GAIN_SCALING_FUNCTION", e_series ? "force_mode_set_gain_scaling" : "gainScalingUnavailable" },
    { "TARGET_PAYLOAD_FUNCTION", has_target_payload ? "set_target_payload" : "targetPayloadUnavailable" },
    { "IK_HAS_SOLUTION_FUNCTION", has_ik_solution_check ? "get_inverse_kin_has_solution" : "ikSolutionUnchecked" },
  };
}

Status loadRobotProgramTemplate(const std::string& path, std::string& template_text)
{
  std::ifstream file(path, std::ios::binary);
  if (!file)
  {
    return Status::failure("cannot read the robot program '" + path + "'");
  }
  std::ostringstream contents;
  contents << file.rdbuf();
  if (file.bad())
  {
    return Status::failure("reading the robot program '" + path + "' failed");
  }
  if (contents.str().empty())
  {
    return Status::failure("the robot program '" + path + "' is empty");
  }
  template_text = contents.str();
  return Status::success();
}

Status fillRobotProgram(const std::string& template_text, const RobotProgramSettings& settings, std::string& program)
{
  const Status valid = validateRobotProgramSettings(settings);
  if (!valid.ok())
  {
    return valid;
  }
  if (settings.pc_address.empty())
  {
    return Status::failure("the robot program needs the PC address, but none was given");
  }
  const auto placeholders = robotProgramPlaceholders(settings);
  std::string filled;
  filled.reserve(template_text.size() + 256);
  std::size_t position = 0;
  while (true)
  {
    const std::size_t open = template_text.find("{{", position);
    if (open == std::string::npos)
    {
      filled.append(template_text, position, std::string::npos);
      break;
    }
    const std::size_t close = template_text.find("}}", open + 2);
    if (close == std::string::npos)
    {
      return Status::failure("unterminated placeholder at line " + std::to_string(lineOf(template_text, open)) +
                             " of the robot program");
    }
    const std::string name = template_text.substr(open + 2, close - open - 2);
    const std::string* value = nullptr;
    for (const auto& placeholder : placeholders)
    {
      if (placeholder.first == name)
      {
        value = &placeholder.second;
      }
    }
    if (value == nullptr)
    {
      return Status::failure("unknown placeholder {{" + name + "}} at line " +
                             std::to_string(lineOf(template_text, open)) + " of the robot program");
    }
    filled.append(template_text, position, open - position);
    filled += *value;
    position = close + 2;
  }
  program = std::move(filled);
  return Status::success();
}

std::string wrapAsProgram(const std::string& body, const std::string& name)
{
  std::string program = "def " + name + "():\n";
  std::istringstream lines(body);
  std::string line;
  while (std::getline(lines, line))
  {
    program += line.empty() ? "\n" : "  " + line + "\n";
  }
  program += "end\n";
  return program;
}

}  // namespace core
}  // namespace ur_reverse_interface
